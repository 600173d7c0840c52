"""Pinocchio on the rigid 5R URDF against the hand-written planar Lagrange equations.

Two independent algorithms must agree to round-off: Pinocchio's CRBA / RNEA /
Jacobians on ``urdf/planar_5r.urdf`` and the closed forms of ``analytic_5r``. Entries
of M are O(1..60) kg m^2 and every quantity is a sum of a few dozen O(1) terms, so
agreement to 1e-9 relative (with an absolute floor of 1e-9 times the quantity's own
scale) leaves 6 orders of magnitude above round-off and catches any wrong lever, sign
or inertia.
"""

from __future__ import annotations

import analytic_5r as ref
import numpy as np
import pinocchio as pin
import pytest

N_SAMPLES = 60
RTOL = 1e-9


def _states(seed: int, n: int = N_SAMPLES) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 5), rng.uniform(-3.0, 3.0, 5)) for _ in range(n)]


def test_urdf_matches_reference_parameters(rigid_model: pin.Model) -> None:
    # the reference chain is built from the paper's numbers, not read from the URDF
    masses = [rigid_model.inertias[j].mass for j in range(1, 6)]
    izz = [rigid_model.inertias[j].inertia[2, 2] for j in range(1, 6)]
    coms = [rigid_model.inertias[j].lever for j in range(1, 6)]
    np.testing.assert_allclose(masses, ref.PAPER.masses, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(izz, ref.PAPER.inertias, rtol=1e-11, atol=0.0)
    np.testing.assert_allclose(coms, [[0.5, 0.0, 0.0]] * 5, rtol=0.0, atol=1e-15)
    np.testing.assert_allclose(ref.PAPER.masses, [3.6] * 4 + [0.6075], rtol=1e-12, atol=0.0)


def test_mass_matrix_crba(rigid_model: pin.Model) -> None:
    data = rigid_model.createData()
    for q, _ in _states(1):
        M = pin.crba(rigid_model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # Pinocchio guarantees the upper triangle
        M_ref = ref.mass_matrix(ref.PAPER, q)
        np.testing.assert_allclose(M, M_ref, rtol=RTOL, atol=RTOL * np.abs(M_ref).max())


def test_coriolis_centrifugal_rnea(rigid_model: pin.Model) -> None:
    data = rigid_model.createData()
    for q, v in _states(2):
        h = pin.nonLinearEffects(rigid_model, data, q, v)
        g = pin.computeGeneralizedGravity(rigid_model, data, q)
        # planar arm, gravity along -z: no in-plane work, so h is all Coriolis/centrifugal
        np.testing.assert_allclose(g, 0.0, rtol=0.0, atol=1e-12)
        c_ref = ref.coriolis_centrifugal(ref.PAPER, q, v)
        scale = np.abs(ref.mass_matrix(ref.PAPER, q)).max() * (v @ v)
        np.testing.assert_allclose(h, c_ref, rtol=RTOL, atol=RTOL * scale)


def test_inverse_dynamics_rnea(rigid_model: pin.Model) -> None:
    data = rigid_model.createData()
    rng = np.random.default_rng(3)
    for q, v in _states(4):
        a = rng.normal(size=5)
        tau = pin.rnea(rigid_model, data, q, v, a)
        tau_ref = ref.mass_matrix(ref.PAPER, q) @ a + ref.coriolis_centrifugal(ref.PAPER, q, v)
        scale = np.abs(ref.mass_matrix(ref.PAPER, q)).max() * (v @ v + np.abs(a).max())
        np.testing.assert_allclose(tau, tau_ref, rtol=RTOL, atol=RTOL * scale)


def test_christoffel_reference_against_finite_differences() -> None:
    # guards the reference itself: dM/dq (closed form) vs central differences of M
    rng = np.random.default_rng(5)
    eps = 1e-6
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 5)
        dM = ref.mass_matrix_derivative(ref.PAPER, q)
        for l in range(5):
            e = np.zeros(5)
            e[l] = eps
            fd = (ref.mass_matrix(ref.PAPER, q + e) - ref.mass_matrix(ref.PAPER, q - e)) / (2 * eps)
            # truncation eps^2 |M'''| ~ 1e-12 * 60, round-off 1e-16 * 60 / eps ~ 6e-9
            np.testing.assert_allclose(dM[l], fd, rtol=0.0, atol=1e-7)


def test_end_effector_kinematics(rigid_model: pin.Model) -> None:
    data = rigid_model.createData()
    fid = rigid_model.getFrameId("ee")
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for q, v in _states(6):
        pin.forwardKinematics(rigid_model, data, q, v, np.zeros(5))
        pin.updateFramePlacements(rigid_model, data)
        x = data.oMf[fid].translation
        np.testing.assert_allclose(x[:2], ref.ee_position(ref.PAPER, q), rtol=0.0, atol=1e-13)
        np.testing.assert_allclose(x[2], 0.0, rtol=0.0, atol=1e-15)
        J = pin.computeFrameJacobian(rigid_model, data, q, fid, lwa)[:2]
        np.testing.assert_allclose(J, ref.ee_jacobian(ref.PAPER, q), rtol=0.0, atol=1e-13)
        pin.forwardKinematics(rigid_model, data, q, v, np.zeros(5))
        acc = pin.getFrameClassicalAcceleration(rigid_model, data, fid, lwa).linear
        bias = ref.ee_bias_acceleration(ref.PAPER, q, v)
        # |bias| <= sum_a L_a dalpha_a^2: that is its scale
        scale = np.sum(np.cumsum(v) ** 2)
        np.testing.assert_allclose(acc[:2], bias, rtol=RTOL, atol=RTOL * scale)


def test_flexible_robot_rigid_block_equals_rigid_model(paper_robot, rigid_model: pin.Model) -> None:
    # at q_f = 0 the beam's rigid-equivalent inertia (mu L^3/12 + rho I_z L) is the
    # URDF box inertia m (L^2 + a^2)/12: M_rr and h_r must be those of the rigid arm
    data = rigid_model.createData()
    for q, v in _states(7, 20):
        th = paper_robot.theta(q)
        dth = np.r_[v, 0.0, 0.0]
        blk = paper_robot.blocks(th, dth)
        M = pin.crba(rigid_model, data, q)
        np.testing.assert_allclose(blk.M_rr, M, rtol=1e-12, atol=1e-12 * np.abs(M).max())
        h = pin.nonLinearEffects(rigid_model, data, q, v)
        np.testing.assert_allclose(blk.h_r, h, rtol=1e-11, atol=1e-11 * np.abs(M).max() * (v @ v))
        np.testing.assert_allclose(
            paper_robot.ee_position(th), ref.ee_position(ref.PAPER, q), rtol=0.0, atol=1e-13
        )


@pytest.mark.parametrize("joint", range(5))
def test_single_joint_inertia_about_axis(rigid_model: pin.Model, joint: int) -> None:
    # M_jj at the stretched pose: sum over links beyond j of I_c + m d^2 (parallel axes)
    data = rigid_model.createData()
    M = pin.crba(rigid_model, data, np.zeros(5))
    d = np.arange(5) - joint + 0.5  # distance of each centre from joint j [m]
    beyond = np.arange(5) >= joint
    expected = np.sum((ref.PAPER.inertias + ref.PAPER.masses * d**2)[beyond])
    np.testing.assert_allclose(M[joint, joint], expected, rtol=1e-13, atol=0.0)
