"""Clamped-free Euler–Bernoulli modes: frequencies, normalisation, boundary conditions."""

from __future__ import annotations

import math

import analytic_5r as ref
import numpy as np
import pytest

from flexpin.exceptions import SpecError
from flexpin.modes import MAX_MODES, ClampedFreeModes, clamped_free_beta_l

N_CHECK = 8


def _gauss(L: float, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    return ref.gauss(L, n)


def test_paper_link_frequencies(paper_robot) -> None:
    # omega_i = (beta_i L)^2 / L^2 sqrt(EI / rho A), link 5 of the paper:
    # beta L = 1.8751, 4.6941 -> 76.965, 482.33 rad/s (within 0.1 %)
    w = paper_robot.frequencies()["clamped_free"]
    np.testing.assert_allclose(w, [76.965, 482.33], rtol=1e-3, atol=0.0)
    EI = 69e9 * 0.015**4 / 12.0
    w_ref = np.array([1.8751, 4.6941]) ** 2 * math.sqrt(EI / (2700.0 * 0.015**2))
    np.testing.assert_allclose(w, w_ref, rtol=1e-4, atol=0.0)  # beta L to 5 digits
    np.testing.assert_allclose(w / (2 * math.pi), [12.249, 76.766], rtol=1e-3, atol=0.0)
    np.testing.assert_allclose(paper_robot.beams[0].frequencies, w, rtol=0.0, atol=0.0)


def test_beta_l_roots() -> None:
    bl = clamped_free_beta_l(N_CHECK)
    np.testing.assert_allclose(bl[:2], [1.8751, 4.6941], rtol=0.0, atol=5e-5)
    residual = (np.cos(bl) * np.cosh(bl) + 1.0) / np.cosh(bl)  # relative to the terms' size
    np.testing.assert_allclose(residual, 0.0, rtol=0.0, atol=1e-14)
    np.testing.assert_allclose(bl, ref.cf_beta_l(N_CHECK), rtol=1e-13, atol=0.0)
    # asymptotically (2k - 1) pi / 2
    np.testing.assert_allclose(bl[-1], (2 * N_CHECK - 1) * math.pi / 2, rtol=1e-9, atol=0.0)


@pytest.mark.parametrize("L", [1.0, 0.37])
def test_orthonormality(L: float) -> None:
    # int_0^L phi_i phi_j dx = L delta_ij (flexpin's normalisation), 8 modes
    modes = ClampedFreeModes(L, N_CHECK)
    x, w = _gauss(L)
    phi = modes.phi(x)
    gram = (phi * w) @ phi.T
    np.testing.assert_allclose(gram, L * np.eye(N_CHECK), rtol=0.0, atol=1e-10 * L)
    # |phi(L)| = 2 for every clamped-free mode with this normalisation
    np.testing.assert_allclose(np.abs(modes.phi(L)[:, 0]), 2.0, rtol=0.0, atol=1e-10)


def test_stiffness_integral() -> None:
    # int phi_i'' phi_j'' dx = beta_i^4 L delta_ij (the modal stiffness / EI)
    L = 1.3
    modes = ClampedFreeModes(L, N_CHECK)
    x, w = _gauss(L)
    dd = modes.ddphi(x)
    beta4 = modes.beta**4
    K = (dd * w) @ dd.T
    np.testing.assert_allclose(K, np.diag(beta4 * L), rtol=0.0, atol=1e-9 * beta4.max() * L)


def test_boundary_conditions() -> None:
    L = 1.0
    modes = ClampedFreeModes(L, N_CHECK)
    b = modes.beta
    np.testing.assert_allclose(modes.phi(0.0)[:, 0], 0.0, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(modes.dphi(0.0)[:, 0] / b, 0.0, rtol=0.0, atol=1e-12)
    # free end: bending moment phi''(L) = 0 and shear phi'''(L) = 0, relative to beta^k
    np.testing.assert_allclose(modes.ddphi(L)[:, 0] / b**2, 0.0, rtol=0.0, atol=1e-9)
    h = 1e-4 * L  # phi''' by a second-order one-sided difference of phi''
    d3 = (3 * modes.ddphi(L) - 4 * modes.ddphi(L - h) + modes.ddphi(L - 2 * h))[:, 0] / (2 * h)
    # truncation (h beta)^2 / 3 <= 2e-6 relative to beta^3 |phi'| ~ 2 beta^3
    np.testing.assert_allclose(d3 / b**3, 0.0, rtol=0.0, atol=1e-5)


def test_derivatives_against_finite_differences() -> None:
    L = 0.8
    modes = ClampedFreeModes(L, N_CHECK)
    rng = np.random.default_rng(40)
    x = rng.uniform(0.05 * L, 0.95 * L, 25)
    h = 1e-5 * L
    b = modes.beta[:, None]
    fd1 = (modes.phi(x + h) - modes.phi(x - h)) / (2 * h)
    fd2 = (modes.dphi(x + h) - modes.dphi(x - h)) / (2 * h)
    # central differences: truncation (h beta)^2 / 6 ~ 1e-8, round-off 1e-16 / (h beta)
    np.testing.assert_allclose(fd1 / b, modes.dphi(x) / b, rtol=0.0, atol=1e-7)
    np.testing.assert_allclose(fd2 / b**2, modes.ddphi(x) / b**2, rtol=0.0, atol=1e-7)
    # the Euler-Bernoulli equation phi'''' = beta^4 phi, from phi'' by differences
    fd4 = (modes.ddphi(x + h) - 2 * modes.ddphi(x) + modes.ddphi(x - h)) / h**2
    np.testing.assert_allclose(fd4 / b**4, modes.phi(x), rtol=0.0, atol=1e-3)


def test_shapes_match_textbook_formula() -> None:
    # the first four modes, where cosh - sinh cancellation is harmless
    L = 1.0
    mine = ref.CFModes(L, 4)
    modes = ClampedFreeModes(L, 4)
    x = np.linspace(0.0, L, 41)
    np.testing.assert_allclose(modes.phi(x), mine.phi(x), rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(modes.dphi(x), mine.dphi(x), rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(modes.ddphi(x), mine.ddphi(x), rtol=0.0, atol=1e-8)


def test_high_modes_stay_accurate() -> None:
    # at the maximum mode count the stable evaluation still satisfies phi(0) = 0 and
    # |phi(L)| = 2 (the naive formula loses ~cosh(beta L) * eps there)
    modes = ClampedFreeModes(1.0, MAX_MODES)
    np.testing.assert_allclose(modes.phi(0.0)[:, 0], 0.0, rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(np.abs(modes.phi(1.0)[:, 0]), 2.0, rtol=0.0, atol=1e-8)


def test_modal_integrals() -> None:
    L, mu = 1.0, 0.6075
    I = ClampedFreeModes(L, 3).integrals(mu)
    x, w = _gauss(L)
    phi = ref.CFModes(L, 3).phi(x)
    np.testing.assert_allclose(I.mass, mu * L, rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(I.g_phi, mu * phi @ w, rtol=1e-11, atol=0.0)
    np.testing.assert_allclose(I.g_xphi, mu * phi @ (w * x), rtol=1e-11, atol=0.0)
    np.testing.assert_allclose(I.gram, mu * L * np.eye(3), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("n", [0, -1, 1.5, 31, "2"])
def test_bad_mode_count(n: object) -> None:
    with pytest.raises(SpecError, match=r"n_modes must be an integer in 1\.\.30"):
        clamped_free_beta_l(n)  # type: ignore[arg-type]
    with pytest.raises(SpecError, match="n_modes must be an integer"):
        ClampedFreeModes(1.0, n)  # type: ignore[arg-type]


@pytest.mark.parametrize("L", [0.0, -1.0, float("nan")])
def test_bad_length(L: float) -> None:
    with pytest.raises(SpecError, match="length must be positive and finite"):
        ClampedFreeModes(L, 2)
