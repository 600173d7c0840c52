"""Secondary task through tau_eps0 (eq. 26): no effect on the task or the vibration objective."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.paper import PaperController, PostureTask
from controllers.reproduction import PAPER_Q0_DEG, manoeuvres
from controllers.terms import TermEvaluator
from flexpin.exceptions import ControllerError

Q0 = np.deg2rad(PAPER_Q0_DEG)
KW = {
    "case": 2,
    "vibration": "damping",
    "xi_d": 0.2,
    "coordinates": "equivalent-rigid",
    "self_motion_damping": 20.0,
}


def _pair(robot, space, seed):
    traj = manoeuvres(robot, Q0)["bang-bang"]
    rng = np.random.default_rng(seed)
    q = np.concatenate([Q0 + 0.2 * rng.standard_normal(5), 1e-4 * rng.standard_normal(2)])
    v = np.concatenate([rng.standard_normal(5), 1e-2 * rng.standard_normal(2)])
    t = float(rng.uniform(0, 4.5))
    task = PostureTask(Q0 + 0.3, stiffness=25.0, damping=2.0)
    with_ = PaperController(robot, traj, secondary=task, secondary_space=space, **KW)
    without = PaperController(robot, traj, **KW)
    (tau_w, d_w), (tau_o, d_o) = with_.compute(t, q, v), without.compute(t, q, v)
    T = TermEvaluator(robot, "decoupled", "equivalent-rigid")(q, v)
    return tau_w, d_w, tau_o, d_o, T


@pytest.mark.parametrize("seed", range(5))
def test_task_null_space_keeps_task_and_vibration(paper_robot, seed):
    tau_w, d_w, tau_o, d_o, T = _pair(paper_robot, "task-null", seed)
    theta, _, G_phi, _ = T.torque_maps()
    dtau = tau_w - tau_o
    assert np.linalg.norm(dtau) > 1e-3  # the secondary task acts...
    scale = np.linalg.norm(theta) * np.linalg.norm(dtau)
    np.testing.assert_allclose(theta @ dtau, 0.0, rtol=0, atol=1e-9 * scale)  # ...not on x_dd
    np.testing.assert_allclose(
        G_phi @ dtau, 0.0, rtol=0, atol=1e-8 * np.linalg.norm(G_phi) * np.linalg.norm(dtau)
    )
    np.testing.assert_allclose(d_w.residual, d_o.residual, rtol=1e-12, atol=0)  # eq. (23) optimum
    np.testing.assert_allclose(d_w.tau_eps, d_o.tau_eps, rtol=1e-12, atol=1e-15)
    assert d_w.extra["secondary_dim"] in (1.0, 2.0)  # n_r - n_t - rank(A_0) on the paper arm


def test_paper_space_has_no_freedom_on_the_paper_arm(paper_robot):
    # eq. (26) as written: m - n_t - rank(A) = 3 - 2 - 1 = 0 directions left for tau_eps0
    tau_w, d_w, tau_o, _, _ = _pair(paper_robot, "paper", 7)
    assert d_w.extra["secondary_dim"] == 0.0
    np.testing.assert_allclose(tau_w, tau_o, rtol=0, atol=1e-12)


def test_posture_task_limits_push_inwards():
    task = PostureTask(
        np.zeros(2),
        stiffness=0.0,
        lower=np.array([-1.0, -1.0]),
        upper=np.array([1.0, 1.0]),
        margin=0.2,
        limit_gain=10.0,
    )

    class _T:
        q_r = np.array([-0.9, 0.95])
        v_r = np.zeros(2)

    np.testing.assert_allclose(task(_T()), [1.0, -1.5], rtol=1e-12, atol=1e-12)


def test_bad_secondary_input(paper_robot):
    traj = manoeuvres(paper_robot, Q0)["bang-bang"]
    with pytest.raises(ControllerError, match="only case 2 has"):
        PaperController(paper_robot, traj, case=1, secondary=PostureTask(Q0))
    with pytest.raises(ControllerError, match="secondary_space must be 'paper' or 'task-null'"):
        PaperController(paper_robot, traj, case=2, secondary=PostureTask(Q0), secondary_space="x")
    with pytest.raises(ControllerError, match="lower >= upper at joint 0"):
        PostureTask(Q0, lower=Q0 + 1, upper=Q0)
    with pytest.raises(ControllerError, match="give both lower and upper"):
        PostureTask(Q0, lower=Q0 - 1)
    with pytest.raises(ControllerError, match="stiffness must be >= 0"):
        PostureTask(Q0, stiffness=-1.0)
