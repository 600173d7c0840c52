"""The paper reproduction: the eq. (27) manoeuvre (and a quintic one) with every controller.

``reproduce`` runs each :class:`Case` on the full coupled plant from the paper's start
``q0 = [80, -145, 120, -60, -30] deg`` for 6 s at 1 kHz and measures a :class:`Row`:
peak tip deflection over 0–5 s (NOTES.md: a controller must not hide its deflection
in 4.5–5 s), residual over 5–6 s, tracking of the *real* end-effector (with the
deflection) against x_d, peak torques, peak joint speed and the controller's own
cost per step. A diverging run is a row with ``diverged_at`` set, its metrics taken
over the run up to the divergence.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controllers.base import Controller
from controllers.baselines import computed_torque, first_mode, joint_acceleration_damping
from controllers.closed_loop import run_closed_loop
from controllers.nullspace import NullSpaceController
from controllers.paper import PaperController
from controllers.planner import planned_controller
from controllers.terms import TermEvaluator
from controllers.trajectory import Quintic, TaskTrajectory, paper_bang_bang, shaped
from flexpin.exceptions import SimulationDivergedError
from flexpin.result import Result
from flexpin.robot import FlexibleRobot

__all__ = [
    "PAPER_Q0_DEG",
    "Case",
    "Row",
    "default_cases",
    "manoeuvres",
    "measure",
    "reproduce",
    "write_table",
]

Array = NDArray[np.float64]
PAPER_Q0_DEG = (80.0, -145.0, 120.0, -60.0, -30.0)
T_FINAL = 6.0
PEAK_WINDOW = (0.0, 5.0)
RESIDUAL_WINDOW = (5.0, 6.0)
Factory = Callable[[FlexibleRobot, TaskTrajectory, Array], Controller]


@dataclass(frozen=True)
class Case:
    """One controller configuration of the table.

    Attributes:
        name: Row label.
        make: ``make(robot, trajectory, q0) -> Controller``.
        shaping: ``None``, ``"ZV"`` or ``"ZVD"``: input-shape the reference first.
        note: One line on what it is.
        recommended: Marks the recommended variant.
        plant: ``plant(robot) -> FlexibleRobot``: simulate this plant instead of the
            nominal robot (e.g. with structural damping); ``None``: the nominal robot.
    """

    name: str
    make: Factory
    shaping: str | None = None
    note: str = ""
    recommended: bool = False
    plant: Callable[[FlexibleRobot], FlexibleRobot] | None = None


@dataclass(frozen=True)
class Row:
    """One line of ``table.json`` (exactly the keys of the controller issue)."""

    controller: str
    manoeuvre: str
    diverged_at: float | None
    peak_deflection_m: float | None
    residual_deflection_m: float | None
    tracking_rms_m: float | None
    tracking_max_m: float | None
    peak_torque_Nm: list[float | None]
    max_qdot: float | None
    us_per_step: float | None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (non-finite numbers become ``None``)."""
        return asdict(self)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(float(x)) else None


def rigid_tip(robot: FlexibleRobot, q_r: Array) -> Array:
    """Rigid end-effector position in the task axes at joint angles ``q_r`` [m]."""
    return TermEvaluator(robot).kinematics(np.asarray(q_r, float), np.zeros(robot.n_r))[0]


def manoeuvres(robot: FlexibleRobot, q0: Array) -> dict[str, TaskTrajectory]:
    """The eq. (27) bang-bang manoeuvre and a quintic over the same path and 4.5 s."""
    x0 = rigid_tip(robot, q0)
    bb = paper_bang_bang(x0)
    return {"bang-bang": bb, "quintic": Quintic(x0, bb.x_final, bb.t_end)}


def _paper(**kw: Any) -> Factory:
    return lambda robot, traj, q0: PaperController(robot, traj, **kw)


def _ns(**kw: Any) -> Factory:
    return lambda robot, traj, q0: NullSpaceController(robot, traj, **kw)


def default_cases() -> list[Case]:
    """Every controller of the table, in order (see README for what each shows)."""
    er = {"coordinates": "equivalent-rigid"}
    return [
        Case(
            "paper case 1",
            _paper(case=1),
            note="eq. (9)-(14) as written: decoupled model, tau_eps = 0",
        ),
        Case("paper case 2", _paper(case=2), note="eq. (26) as written, rank-aware least squares"),
        Case(
            "paper case 1 + null-space damping",
            _paper(case=1, self_motion_damping=20.0, posture_stiffness=25.0),
            note="dynamically consistent damping of the self-motion",
        ),
        Case(
            "paper case 2 + DLS + null-space damping",
            _paper(case=2, solver="dls", self_motion_damping=20.0, posture_stiffness=25.0),
            note="damped least squares for tau_eps",
        ),
        Case(
            "paper case 2, exact coupled model",
            _paper(case=2, model="exact", self_motion_damping=20.0, posture_stiffness=25.0),
            note="vartheta, chi, mu from the full coupled model (1)",
        ),
        Case(
            "paper case 1, equivalent-rigid",
            _paper(case=1, self_motion_damping=20.0, posture_stiffness=25.0, **er),
            note="the paper's law on the equivalent-rigid state, null-space damping",
        ),
        Case(
            "paper case 2 (damping), equivalent-rigid",
            _paper(
                case=2,
                vibration="damping",
                xi_d=0.2,
                self_motion_damping=20.0,
                posture_stiffness=25.0,
                **er,
            ),
            note="tau_eps injects modal damping only",
        ),
        Case(
            "paper case 2 (damping), equivalent-rigid, auto split",
            _paper(
                case=2,
                vibration="damping",
                xi_d=0.2,
                self_motion_damping=20.0,
                posture_stiffness=25.0,
                split="auto",
                **er,
            ),
            note="best-conditioned task block (Ghosal)",
        ),
        Case(
            "full null space, eq. (22) imposed",
            _ns(vibration="paper", **er),
            note="whole null space forced to cancel both modes (rank-deficient)",
        ),
        Case(
            "full null space, modal damping",
            _ns(vibration="modal", **er),
            note="task, then modal damping, then self-motion damping; equivalent-rigid",
        ),
        Case(
            "planned orientation + modal damping",
            lambda r, t, q: planned_controller(r, t, q, posture_stiffness=25.0, xi_d=0.4),
            recommended=True,
            note="the beam's orientation planned along the path (LP), tracked with the task; "
            "modal damping; self-motion damped",
        ),
        Case(
            "computed torque",
            lambda r, t, q: computed_torque(r, t),
            note="dynamically consistent, rigid model, joint coordinates",
        ),
        Case(
            "computed torque, equivalent-rigid",
            lambda r, t, q: computed_torque(r, t, coordinates="equivalent-rigid"),
            note="no vibration term",
        ),
        Case(
            "joint-accel. null-space damping (Bian/Gao)",
            lambda r, t, q: joint_acceleration_damping(r, t),
            note="kinematic pseudo-inverse, rigid inverse dynamics",
        ),
        Case(
            "joint-accel. null-space damping, equivalent-rigid",
            lambda r, t, q: joint_acceleration_damping(r, t, coordinates="equivalent-rigid"),
            note="",
        ),
        Case(
            "computed torque + ZV shaping",
            lambda r, t, q: computed_torque(r, t, coordinates="equivalent-rigid"),
            shaping="ZV",
            note="shaped at the first free-joint mode",
        ),
        Case(
            "computed torque + ZVD shaping",
            lambda r, t, q: computed_torque(r, t, coordinates="equivalent-rigid"),
            shaping="ZVD",
            note="shaped at the first free-joint mode",
        ),
    ]


def measure(
    result: Result,
    desired: TaskTrajectory,
    axes: Sequence[int],
    diverged_at: float | None,
    us_per_step: float | None,
) -> dict[str, Any]:
    """Metrics of one run (see the module docstring); times in s, lengths in m."""
    t = result.t
    x_d = desired.sample(t)[0]
    err = np.linalg.norm(result.ee[:, list(axes)] - x_d, axis=1)
    return {
        "diverged_at": diverged_at,
        "peak_deflection_m": _num(result.max_tip_deflection(*PEAK_WINDOW)),
        "residual_deflection_m": None
        if t[-1] < RESIDUAL_WINDOW[0]
        else _num(result.max_tip_deflection(*RESIDUAL_WINDOW)),
        "tracking_rms_m": _num(float(np.sqrt(np.mean(err**2)))),
        "tracking_max_m": _num(float(err.max())),
        "peak_torque_Nm": [_num(x) for x in np.abs(result.tau).max(axis=0)],
        "max_qdot": _num(float(np.linalg.norm(result.dq_r, axis=1).max())),
        "us_per_step": us_per_step,
    }


def run_case(
    robot: FlexibleRobot,
    case: Case,
    manoeuvre: str,
    desired: TaskTrajectory,
    q0: Array,
    t_final: float = T_FINAL,
    control_dt: float = 1e-3,
) -> tuple[Row, Result]:
    """Run one case on one manoeuvre; never raises on divergence (it is a row)."""
    ref = desired
    if case.shaping:
        ref = shaped(desired, case.shaping, first_mode(robot, q0, "free"))
    ctrl = case.make(robot, ref, q0)
    plant = robot if case.plant is None else case.plant(robot)
    diverged = None
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        try:
            res = run_closed_loop(plant, ctrl, q0, t_final, control_dt=control_dt)
        except SimulationDivergedError as e:
            diverged = float(e.t)
            res = e.result
    us = res.meta.get("controller_us_per_step")
    m = measure(res, desired, robot.task_axes, diverged, _num(us) if us is not None else None)
    return Row(controller=case.name, manoeuvre=manoeuvre, **m), res


def all_cases() -> list[Case]:
    """:func:`default_cases` followed by the rows beyond the paper (:mod:`controllers.beyond`)."""
    from controllers.beyond import beyond_cases

    return default_cases() + beyond_cases()


_WORK: dict[str, Any] = {}


def _work(i: int, manoeuvre: str) -> tuple[Row, Result, float]:
    w = _WORK
    t0 = time.perf_counter()
    row, res = run_case(
        w["robot"],
        w["cases"][i],
        manoeuvre,
        w["mans"][manoeuvre],
        w["q0"],
        w["t_final"],
        w["control_dt"],
    )
    return row, res, time.perf_counter() - t0


def reproduce(
    robot: FlexibleRobot,
    q0_deg: Sequence[float] = PAPER_Q0_DEG,
    *,
    cases: Sequence[Case] | None = None,
    t_final: float = T_FINAL,
    control_dt: float = 1e-3,
    jobs: int = 1,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[Row], dict[tuple[str, str], Result]]:
    """Run every case on every manoeuvre.

    Args:
        robot: The paper arm (plant and, unless a case says otherwise, model).
        q0_deg: Start configuration [deg].
        cases: Rows to run (default :func:`default_cases`).
        t_final: Duration [s].
        control_dt: Control period [s].
        jobs: Worker processes (``fork``); > 1 makes ``us_per_step`` noisier.
        progress: Called with a line per finished run.

    Returns:
        The rows, and the results by ``(controller, manoeuvre)``.
    """
    q0 = np.deg2rad(np.asarray(q0_deg, dtype=float))
    cases = list(cases or default_cases())
    mans = manoeuvres(robot, q0)
    tasks = [(i, name) for i in range(len(cases)) for name in mans]
    _WORK.update(robot=robot, cases=cases, mans=mans, q0=q0, t_final=t_final, control_dt=control_dt)
    out: dict[tuple[int, str], tuple[Row, Result]] = {}

    def done(i: int, name: str, row: Row, res: Result, wall: float) -> None:
        out[(i, name)] = (row, res)
        if progress:
            progress(
                f"{cases[i].name:55s} {name:9s} {wall:5.1f} s  "
                + (
                    f"diverged at {row.diverged_at:.3f} s"
                    if row.diverged_at is not None
                    else f"peak {1e3 * (row.peak_deflection_m or 0):.4f} mm"
                )
            )

    if jobs <= 1:
        for i, name in tasks:
            row, res, wall = _work(i, name)
            done(i, name, row, res, wall)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork")) as ex:
            futs = {ex.submit(_work, i, name): (i, name) for i, name in tasks}
            for f in as_completed(futs):
                i, name = futs[f]
                row, res, wall = f.result()
                done(i, name, row, res, wall)
    rows = [out[k][0] for k in tasks]
    results = {(cases[i].name, name): out[(i, name)][1] for i, name in tasks}
    return rows, results


def _fmt(x: float | None, scale: float, digits: int = 3) -> str:
    return "—" if x is None else f"{x * scale:.{digits}g}"


def write_table(
    rows: Sequence[Row],
    out_dir: Path,
    cases: Sequence[Case] | None = None,
    caption: str | None = None,
) -> None:
    """Write ``table.md`` and ``table.json`` to ``out_dir`` (``caption``: default the paper's)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "table.json").write_text(json.dumps([r.as_dict() for r in rows], indent=1) + "\n")
    rec = {c.name for c in (cases or default_cases()) if c.recommended}
    lines = [
        "| controller | manoeuvre | diverged at [s] | peak defl. 0-5 s [mm] | residual 5-6 s [µm] "
        "| tracking RMS [mm] | tracking max [mm] | peak torque [N m] | max ‖q̇‖ [rad/s] | µs/step |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        name = f"**{r.controller}**" if r.controller in rec else r.controller
        tau = max((x for x in r.peak_torque_Nm if x is not None), default=None)
        lines.append(
            f"| {name} | {r.manoeuvre} | {'' if r.diverged_at is None else f'{r.diverged_at:.3f}'} "
            f"| {_fmt(r.peak_deflection_m, 1e3, 4)} | {_fmt(r.residual_deflection_m, 1e6)} "
            f"| {_fmt(r.tracking_rms_m, 1e3)} | {_fmt(r.tracking_max_m, 1e3)} | {_fmt(tau, 1.0)} "
            f"| {_fmt(r.max_qdot, 1.0)} | {_fmt(r.us_per_step, 1.0)} |"
        )
    caption = caption or (
        "Paper arm (urdf/planar_5r.toml), q0 = [80, -145, 120, -60, -30] deg, 6 s at 1 kHz "
        "(zero-order hold) on the full coupled plant. Peak tip deflection over 0–5 s (not "
        "0–4.5 s, so that no controller can hide its deflection after the profile ends), residual "
        "over 5–6 s; tracking is the real end-effector (with deflection) against x_d over 0–6 s; "
        "for diverged runs the metrics cover the run up to the divergence. Bold: recommended."
    )
    (out_dir / "table.md").write_text(caption + "\n\n" + "\n".join(lines) + "\n")
