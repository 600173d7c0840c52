"""Torque-limited QP: bounds hold at every step; loose bounds give the unconstrained law."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.closed_loop import run_closed_loop
from controllers.nullspace import NullSpaceController
from controllers.qp import TorqueLimitedController, torque_bounds
from controllers.reproduction import PAPER_Q0_DEG, manoeuvres
from flexpin.exceptions import ControllerError, FlexpinWarning

Q0 = np.deg2rad(PAPER_Q0_DEG)
# peak |tau| of the recommended law on the eq. (27) manoeuvre (measured, docs/beyond.md)
PEAK = np.array([7.48, 6.69, 4.72, 2.05, 0.179])


@pytest.fixture(scope="module")
def bang_bang(paper_robot):
    return manoeuvres(paper_robot, Q0)["bang-bang"]


def test_bounds_hold_at_every_step(paper_robot, bang_bang):
    lo, hi = -0.4 * PEAK, 0.3 * PEAK  # asymmetric, active from the first steps
    ctrl = TorqueLimitedController(paper_robot, bang_bang, tau_min=lo, tau_max=hi)
    # ProxQP hits its iteration cap on a few steps here; the clipped iterate is used
    with pytest.warns(FlexpinWarning, match="QP not solved"):
        res = run_closed_loop(paper_robot, ctrl, Q0, 0.4)
    tol = 1e-9 * np.abs(PEAK)
    assert np.all(res.tau >= lo - tol) and np.all(res.tau <= hi + tol)
    active = [d.extra["active_bounds"] for _, d in ctrl.log]
    assert max(active) >= 1  # the limits did bind
    assert max(d.extra["path_lag"] for _, d in ctrl.log) > 0.0  # and the path slowed


def test_loose_bounds_reduce_to_the_unconstrained_law(paper_robot, bang_bang):
    ref = NullSpaceController(paper_robot, bang_bang)
    qp = TorqueLimitedController(paper_robot, bang_bang, tau_max=1e3)
    res_ref = run_closed_loop(paper_robot, ref, Q0, 0.3)
    res_qp = run_closed_loop(paper_robot, qp, Q0, 0.3)
    np.testing.assert_allclose(res_qp.tau, res_ref.tau, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res_qp.q_f, res_ref.q_f, rtol=0, atol=1e-10)
    assert max(d.extra["path_lag"] for _, d in qp.log) < 1e-9  # [s]: the path never slowed


def test_bad_limits(paper_robot, bang_bang):
    with pytest.raises(ControllerError, match="tau_min > tau_max at joint 2"):
        torque_bounds(5, [1, 1, 1, 1, 1], [0, 0, 2, 0, 0])
    with pytest.raises(ControllerError, match=r"must be a scalar or have shape \(5,\)"):
        TorqueLimitedController(paper_robot, bang_bang, tau_max=[1.0, 2.0])
    with pytest.raises(ControllerError, match="must be finite"):
        TorqueLimitedController(paper_robot, bang_bang, tau_max=np.inf)
    with pytest.raises(ControllerError, match="joint_weight must be positive"):
        TorqueLimitedController(paper_robot, bang_bang, tau_max=1.0, joint_weight=-1.0)
    with pytest.raises(ControllerError, match="must return a Controller on the same robot"):
        TorqueLimitedController(paper_robot, bang_bang, tau_max=1.0, reference=lambda r, t: None)
