r"""Torque-limited redundancy resolution: one small QP per control step (ProxQP).

Decision variable :math:`z = [\tau;\ \ddot s;\ e]`: joint torques [N m], the path
clock's acceleration [1/s] and a task slack [m/s^2]. The reference follows the desired
motion along a path clock :math:`s(t)` (:math:`s = t`, :math:`\dot s = 1` while the
limits allow it): :math:`x_d(s)`, :math:`\dot x_d = x_d'\dot s`,
:math:`\ddot x_d = x_d''\dot s^2 + x_d'\ddot s` (online time scaling). With the
controller-model maps of :mod:`controllers.terms`
(:math:`\ddot x = \vartheta\tau + \chi`, :math:`\ddot\phi = G_\phi\tau + a_\phi`,
:math:`\ddot q_r = M_{eff}^{-1}(\tau - b_r)`) and the torque :math:`\tau_{ref}` of a
reference law on the same (scaled) reference — default: the recommended
:class:`~controllers.nullspace.NullSpaceController`, task exact, modal damping in the
null space, self-motion damping —

.. math::

    \min_{\tau, \ddot s, e}\ \tfrac{w_t}{\|\vartheta\|^2}\|e\|^2
      + \tfrac{w_s\,\max(\|x_d'\|^2, v_0^2)}{\|\vartheta\|^2}(\ddot s - k_s(1 - \dot s))^2
      + \tfrac{w_v}{\|G_\phi\|^2}\|G_\phi(\tau - \tau_{ref})\|^2
      + \tfrac{w_n}{\|M_{eff}^{-1}\|^2}\|M_{eff}^{-1}(\tau - \tau_{ref})\|^2

subject to the task equation

.. math::

    \vartheta\tau - x_d'\ddot s - e
      = x_d''\dot s^2 + K_d(x_d'\dot s - \dot x) + K_p(x_d - x) - \chi

and the bounds :math:`\tau_{min} \le \tau \le \tau_{max}`,
:math:`0 \le \dot s + \ddot s\,\Delta t \le 1`, :math:`|\ddot s| \le \ddot s_{max}`
(norms Frobenius, per step, so that the weights are dimensionless). Default weights
:math:`w_t = 10^6 \gg w_n = 10 > w_v = 1 > w_s = 10^{-2}`: the task equation first
(its slack is the last resort of an infeasible step); then the reference's joint
accelerations (its self-motion damping and its null-space modal-damping correction);
then its modal accelerations (the vibration objective as least squares); the schedule
last — the path slows down whenever the torques cannot follow it, and never runs ahead
of it. With the self-motion last (:math:`w_n = 10^{-2}`), saturated steps were resolved
by self-motion, which then ran away: on the quintic manoeuvre at 60 % of the peak
torques the tip ended 1.4 m off the path (docs/beyond.md). :math:`\tau_{ref}` satisfies
the task equation exactly, so when no bound is active the optimum is
:math:`\tau = \tau_{ref}`, :math:`\ddot s = 0`, :math:`e = 0`: the QP reduces to the
unconstrained law. ProxQP (dense, box constraints) is warm started from the previous
step; the torque returned is clipped to the box (ProxQP's primal residual is
``eps_abs``), so the bounds hold exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import proxsuite
from numpy.typing import ArrayLike, NDArray

from controllers.base import Controller, Diagnostics, Gains
from controllers.linalg import spd_solve
from controllers.nullspace import NullSpaceController
from controllers.terms import TermEvaluator
from controllers.trajectory import TaskTrajectory
from flexpin.exceptions import ControllerError
from flexpin.robot import FlexibleRobot

__all__ = ["TorqueLimitedController", "torque_bounds"]

Array = NDArray[np.float64]
_INF = 1e20  # ProxQP's "no bound"


def torque_bounds(
    n_r: int, tau_max: ArrayLike, tau_min: ArrayLike | None = None, where: str = "torque limits"
) -> tuple[Array, Array]:
    """Validated ``(tau_min, tau_max)``, ``(n_r,)`` each [N m].

    Args:
        n_r: Number of joints.
        tau_max: Upper bounds, scalar or ``(n_r,)`` [N m].
        tau_min: Lower bounds (default ``-tau_max``).
        where: Owner's name for messages.

    Raises:
        ControllerError: Wrong shape, non-finite values, or ``tau_min > tau_max``.
    """

    def vec(x: ArrayLike, name: str) -> Array:
        a = np.asarray(x, dtype=float)
        if a.ndim == 0:
            a = np.full(n_r, float(a))
        if a.shape != (n_r,):
            raise ControllerError(
                f"{where}: {name} must be a scalar or have shape ({n_r},), got shape {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise ControllerError(f"{where}: {name} must be finite, got {a.tolist()}")
        return a.copy()

    hi = vec(tau_max, "tau_max")
    lo = -hi if tau_min is None else vec(tau_min, "tau_min")
    bad = np.nonzero(lo > hi)[0]
    if bad.size:
        j = int(bad[0])
        raise ControllerError(
            f"{where}: inconsistent limits, tau_min > tau_max at joint {j} "
            f"({lo[j]!r} > {hi[j]!r} N m)"
        )
    return lo, hi


class _PathClock(TaskTrajectory):
    """The desired motion along the path clock ``s`` of a :class:`TorqueLimitedController`.

    Called at any ``t`` it returns the reference at the clock's current state
    ``(s, s_dot, s_ddot)``: ``(x_d(s), x_d'(s) s_dot, x_d''(s) s_dot^2 + x_d'(s) s_ddot)``.
    """

    def __init__(self, base: TaskTrajectory) -> None:
        self.base = base
        self.reset()

    @property
    def n_t(self) -> int:  # type: ignore[override]
        """Task dimension."""
        return self.base.n_t

    @property
    def t_end(self) -> float:  # type: ignore[override]
        """End of the nominal motion [s]."""
        return self.base.t_end

    def reset(self) -> None:
        """Back on schedule: lag 0, rate 1."""
        self.lag, self.rate, self.accel = 0.0, 1.0, 0.0
        self.t: float | None = None

    def advance(self, t: float) -> None:
        """Integrate the clock to ``t`` with the held acceleration; snap back onto schedule."""
        if self.t is not None:
            h = t - self.t
            self.lag += (1.0 - self.rate) * h - 0.5 * self.accel * h * h
            self.rate = min(1.0, max(0.0, self.rate + self.accel * h))
            if self.rate > 1.0 - 1e-9 and abs(self.lag) < 1e-9:
                self.rate, self.lag = 1.0, 0.0
        self.t = t

    def derivatives(self) -> tuple[Array, Array, Array]:
        """``(x_d(s), x_d'(s), x_d''(s))`` at the current ``s``."""
        assert self.t is not None
        return self.base(self.t - self.lag)

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        """See :meth:`TaskTrajectory.__call__` (``t`` is ignored: the clock's state is used)."""
        x, dx, ddx = self.derivatives()
        return x, dx * self.rate, ddx * self.rate**2 + dx * self.accel


ReferenceFactory = Callable[[FlexibleRobot, TaskTrajectory], Controller]


class TorqueLimitedController(Controller):
    """A reference law made torque-limited by a per-step QP (see the module docstring).

    Args:
        robot: The controller's model.
        trajectory: Desired end-effector motion (the schedule).
        tau_max: Upper torque bounds, scalar or ``(n_r,)`` [N m].
        tau_min: Lower bounds (default ``-tau_max``) [N m].
        reference: ``reference(robot, trajectory) -> Controller``: the law whose
            torques the QP tracks, built on the time-scaled reference (default: the
            recommended :class:`~controllers.nullspace.NullSpaceController` with this
            controller's model, coordinates and gains). Give it the same gains.
        gains: Outer-loop PD gains.
        model: ``"decoupled"`` or ``"exact"`` (the QP's maps, and the default reference's).
        coordinates: ``"joint"`` or ``"equivalent-rigid"``.
        task_weight: w_t (task slack).
        schedule_weight: w_s (path-clock acceleration off its nominal value).
        vibration_weight: w_v (modal accelerations).
        joint_weight: w_n (joint accelerations: the self-motion).
        schedule_gain: k_s [1/s], rate at which the clock returns to speed 1.
        max_clock_acceleration: Bound of ``|s_ddot|`` [1/s] (the clock's rate changes
            smoothly: from 1 to 0 in ``1 / max_clock_acceleration`` s at most).
        time_scaling: Allow the path clock to slow down (else ``s = t`` always).
        control_dt: Control period [s] (modes above 0.8 pi / control_dt are ignored).
        eps_abs: ProxQP absolute tolerance.
        max_iter: ProxQP iteration cap per step.
        name: Label for tables.
    """

    def __init__(
        self,
        robot: FlexibleRobot,
        trajectory: TaskTrajectory,
        *,
        tau_max: ArrayLike,
        tau_min: ArrayLike | None = None,
        reference: ReferenceFactory | None = None,
        gains: Gains | None = None,
        model: str = "decoupled",
        coordinates: str = "equivalent-rigid",
        task_weight: float = 1e6,
        schedule_weight: float = 1e-2,
        vibration_weight: float = 1.0,
        joint_weight: float = 10.0,
        schedule_gain: float = 5.0,
        max_clock_acceleration: float = 2.0,
        time_scaling: bool = True,
        control_dt: float = 1e-3,
        eps_abs: float = 1e-9,
        max_iter: int = 1000,
        name: str | None = None,
    ) -> None:
        self.name = name or "torque-limited QP"
        super().__init__(robot, trajectory, gains)
        self.tau_min, self.tau_max = torque_bounds(robot.n_r, tau_max, tau_min, self.name)
        pos = {
            "task_weight": task_weight,
            "schedule_weight": schedule_weight,
            "vibration_weight": vibration_weight,
            "joint_weight": joint_weight,
            "schedule_gain": schedule_gain,
            "max_clock_acceleration": max_clock_acceleration,
            "eps_abs": eps_abs,
            "control_dt": control_dt,
        }
        for k, w in pos.items():
            if not (np.isfinite(w) and w > 0):
                raise ControllerError(f"{self.name}: {k} must be positive and finite, got {w!r}")
        self.clock = _PathClock(trajectory)
        if reference is None:
            self.reference: Controller = NullSpaceController(
                robot,
                self.clock,
                gains=self.gains,
                model=model,
                coordinates=coordinates,
                control_dt=control_dt,
            )
        else:
            self.reference = reference(robot, self.clock)
            if not isinstance(self.reference, Controller) or self.reference.robot is not robot:
                raise ControllerError(
                    f"{self.name}: reference(robot, trajectory) must return a "
                    f"Controller on the same robot, got {self.reference!r}"
                )
        self.terms = TermEvaluator(robot, model, coordinates)
        self.w_t, self.w_s, self.w_v, self.w_n = (
            task_weight,
            schedule_weight,
            vibration_weight,
            joint_weight,
        )
        self.k_s, self.time_scaling, self.dt = schedule_gain, bool(time_scaling), control_dt
        self.s_dd_max = float(max_clock_acceleration)
        self.omega_max = 0.8 * np.pi / control_dt
        n_r, n_t = robot.n_r, robot.n_t
        self._nz = n_r + 1 + n_t
        self._A = np.zeros((n_t, self._nz))
        self._A[:, n_r + 1 :] = -np.eye(n_t)
        self._H = np.zeros((self._nz, self._nz))
        self._lo = np.concatenate([self.tau_min, [0.0], np.full(n_t, -_INF)])
        self._hi = np.concatenate([self.tau_max, [0.0], np.full(n_t, _INF)])
        self.eps_abs, self.max_iter = eps_abs, int(max_iter)
        self._qp: proxsuite.proxqp.dense.QP | None = None
        self.solve_time = 0.0  # [s], QP update + solve only

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, reference={self.reference.name!r}, "
            f"tau_max={self.tau_max.tolist()})"
        )

    def reset(self) -> None:
        """Clear logs, the reference's state, the path clock and the warm start."""
        super().reset()
        self.clock.reset()
        self.reference.reset()
        self.terms.reset()
        self._qp = None
        self.solve_time = 0.0

    def _new_qp(self) -> proxsuite.proxqp.dense.QP:
        qp = proxsuite.proxqp.dense.QP(self._nz, self.robot.n_t, 0, True)
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.verbose = False
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def compute(self, t: float, q: Array, v: Array) -> tuple[Array, Diagnostics]:
        """See :class:`~controllers.base.Controller`."""
        clk = self.clock
        clk.advance(t)
        tau_ref, ref_diag = self.reference.compute(t, q, v)
        T = self.terms(q, v)
        theta, chi, G_phi, _ = T.torque_maps()
        n_r, n_t = self.robot.n_r, self.robot.n_t
        x_d, dx_d, ddx_d = clk.derivatives()
        Mi = spd_solve(T.M_eff, np.eye(n_r))
        Gv = G_phi[self.terms.basis.omega < self.omega_max]
        H_tau = (self.w_n / float(np.sum(Mi * Mi))) * (Mi.T @ Mi)
        if Gv.size:
            H_tau += (self.w_v / max(float(np.sum(Gv * Gv)), 1e-300)) * (Gv.T @ Gv)
        th2 = float(np.sum(theta * theta))
        v0 = 1e-2 * (1.0 + float(np.max(np.abs(self.gains.K_d))))  # [m/s] floor of ||x_d'||
        w_clock = self.w_s * max(float(dx_d @ dx_d), v0 * v0) / th2
        H = self._H
        H[:n_r, :n_r] = H_tau
        H[n_r, n_r] = w_clock
        H[n_r + 1 :, n_r + 1 :] = (self.w_t / th2) * np.eye(n_t)
        s_dd_nom = self.k_s * (1.0 - clk.rate)
        g = np.concatenate([-H_tau @ tau_ref, [-w_clock * s_dd_nom], np.zeros(n_t)])
        self._A[:, :n_r] = theta
        self._A[:, n_r] = -dx_d
        b = ddx_d * clk.rate**2 + self._Kd * (dx_d * clk.rate - T.xd) + self._Kp * (x_d - T.x) - chi
        if self.time_scaling:
            self._lo[n_r] = max(-clk.rate / self.dt, -self.s_dd_max)
            self._hi[n_r] = min((1.0 - clk.rate) / self.dt, self.s_dd_max)
        t0 = time.perf_counter()
        if self._qp is None:
            self._qp = self._new_qp()
            self._qp.init(H, g, self._A, b, None, None, None, self._lo, self._hi)
        else:
            self._qp.update(H=H, g=g, A=self._A, b=b, l_box=self._lo, u_box=self._hi)
        self._qp.solve()
        dt = time.perf_counter() - t0
        self.solve_time += dt
        res = self._qp.results
        z = res.x
        if res.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED or not np.all(
            np.isfinite(z)
        ):
            self.warn_once(
                "qp",
                f"QP not solved at t = {t:.4g} s ({res.info.status}); using the clipped iterate",
            )
            if not np.all(np.isfinite(z)):
                z = np.concatenate([tau_ref, [0.0], np.zeros(n_t)])
                self._qp = None
        tau = np.clip(z[:n_r], self.tau_min, self.tau_max)
        clk.accel = float(np.clip(z[n_r], self._lo[n_r], self._hi[n_r]))
        tol = 1e-9 * (1.0 + np.abs(self.tau_max))
        active = int(np.count_nonzero((tau <= self.tau_min + tol) | (tau >= self.tau_max - tol)))
        extra = {
            **ref_diag.extra,
            "qp_us": 1e6 * dt,
            "qp_iter": float(res.info.iter),
            "task_error": float(np.linalg.norm(theta @ tau - dx_d * clk.accel - b)),
            "active_bounds": float(active),
            "path_lag": clk.lag,
            "path_rate": clk.rate,
        }
        return tau, Diagnostics(
            ref_diag.tau_eps,
            ref_diag.residual,
            ref_diag.rank_A,
            ref_diag.cond_theta_i,
            ref_diag.null_velocity,
            extra,
        )
