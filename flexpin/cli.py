"""The ``flexpin`` command. Thin: parses arguments, calls the library, prints.

Every command has ``--help``; most have ``--json`` for machine-readable output. Bad
input prints ``flexpin: error: <message>`` on stderr, without a traceback, and exits
with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from flexpin.exceptions import FlexpinError

__all__ = ["main"]


class ProgressBar:
    """A stderr progress bar that appears only once a run has lasted a second.

    Args:
        enabled: ``True`` forces it, ``False`` disables it, ``None`` shows it when
            stderr is a terminal.
        label: Text before the bar.
    """

    def __init__(self, enabled: bool | None, label: str = "simulating") -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.label = label
        self.t0 = time.perf_counter()
        self.shown = False

    def __call__(self, fraction: float) -> None:
        """Update with the completed ``fraction`` (0..1)."""
        if not self.enabled or time.perf_counter() - self.t0 < 1.0:
            return
        self.shown = True
        n = int(30 * fraction)
        sys.stderr.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {100 * fraction:5.1f}%")
        sys.stderr.flush()

    def close(self) -> None:
        """End the bar's line if it was drawn."""
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _print(obj: Any, as_json: bool, text: Callable[[], str]) -> None:
    print(json.dumps(obj, indent=2) if as_json else text())


def _cmd_modes(a: argparse.Namespace) -> int:
    from flexpin.spec import load_robot

    robot = load_robot(a.robot)
    q = np.zeros(robot.n_r) if a.q is None else np.deg2rad(_floats(a.q, robot.n_r, "--q"))
    w = robot.frequencies(q)
    beams: list[dict[str, Any]] = []
    for g in robot.beams:
        modes = [
            {
                "plane": "yz"[k // g.beam.n_modes],
                "mode": k % g.beam.n_modes + 1,
                "rad_s": float(x),
                "hz": float(x / (2 * math.pi)),
            }
            for k, x in enumerate(g.frequencies)
        ]
        beams.append(
            {
                "link": g.link,
                "length_m": g.length,
                "n_modes": g.beam.n_modes,
                "planes": g.beam.planes,
                "clamped_free": modes,
            }
        )

    def lst(x: np.ndarray) -> list[dict[str, float]]:
        return [{"rad_s": float(v), "hz": float(v / (2 * math.pi))} for v in x]

    arm: dict[str, Any] = {
        "q_deg": np.rad2deg(q).tolist(),
        "locked_joints": lst(w["locked"]),
        "free_joints": lst(w["free"]),
    }
    out = {
        "robot": robot.name,
        "n_r": robot.n_r,
        "n_f": robot.n_f,
        "beams": beams,
        "arm": arm,
    }

    def text() -> str:
        lines = [f"robot {robot.name}: n_r = {robot.n_r}, n_f = {robot.n_f}"]
        for b in beams:
            lines.append(f"beam on {b['link']} (L = {b['length_m']:.6g} m), clamped-free:")
            lines += [
                f"  plane {m['plane']} mode {m['mode']}: {m['rad_s']:12.4f} rad/s "
                f"{m['hz']:10.4f} Hz"
                for m in b["clamped_free"]
            ]
        lines.append(f"whole arm at q = {np.round(np.rad2deg(q), 3).tolist()} deg:")
        for key, label in (("locked_joints", "joints locked"), ("free_joints", "joints free")):
            lines.append(
                f"  {label}: "
                + ", ".join(f"{m['rad_s']:.4f} rad/s ({m['hz']:.4f} Hz)" for m in arm[key])
            )
        return "\n".join(lines)

    _print(out, a.json, text)
    return 0


def _floats(vals: Sequence[str], n: int, flag: str) -> np.ndarray:
    try:
        x = np.array([float(v) for v in vals])
    except ValueError:
        raise FlexpinError(f"{flag}: expected {n} numbers, got {' '.join(vals)!r}") from None
    if x.shape != (n,) or not np.all(np.isfinite(x)):
        raise FlexpinError(
            f"{flag}: expected {n} finite numbers (one per joint), "
            f"got {len(vals)}: {' '.join(vals)}"
        )
    return x


def _cmd_simulate(a: argparse.Namespace) -> int:
    from flexpin.inputs import MotionTable, TorqueTable
    from flexpin.simulate import simulate, simulate_prescribed
    from flexpin.spec import load_robot

    robot = load_robot(a.robot)
    bar = ProgressBar(a.progress)
    t0 = time.perf_counter()
    try:
        if a.motion_csv:
            motion = MotionTable.from_csv(a.motion_csv, robot.n_r)
            t_final = motion.t_end - motion.t[0] if a.t_final is None else a.t_final
            if a.q0 is not None:
                raise FlexpinError(
                    "--q0 conflicts with --motion-csv (the motion's first row is the start)"
                )
            res = simulate_prescribed(
                robot, _shifted(motion), t_final, dt=a.dt, record_dt=a.record_dt, progress=bar
            )
        else:
            if a.q0 is None:
                raise FlexpinError("--q0 is required with --torque-csv or --zero-torque")
            q0 = np.deg2rad(_floats(a.q0, robot.n_r, "--q0"))
            v0 = None if a.dq0 is None else np.deg2rad(_floats(a.dq0, robot.n_r, "--dq0"))
            table = TorqueTable.from_csv(a.torque_csv, robot.n_r) if a.torque_csv else None
            if a.t_final is None:
                raise FlexpinError("--t-final is required with --torque-csv or --zero-torque")
            if table is not None and a.t_final > table.t_end + 1e-12:
                raise FlexpinError(
                    f"--t-final {a.t_final} s is beyond the last row of '{a.torque_csv}' "
                    f"(t = {table.t_end} s); extend the table"
                )
            res = simulate(
                robot, q0, v0, a.t_final, table, dt=a.dt, record_dt=a.record_dt, progress=bar
            )
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    res = res.replace_meta(robot_file=str(a.robot), wall_time_s=wall)
    path = res.save(a.out) if a.out else None
    summary = {**res.summary(), "out": str(path) if path else None, "wall_time_s": wall}
    _print(
        summary,
        a.json,
        lambda: (
            f"{res.meta['mode']} run of {robot.name}: {res.t[-1]:.6g} s, "
            f"{res.n_samples} samples, "
            f"max |tip deflection| = {summary['max_tip_deflection_m']:.6g} m, "
            f"wall time {wall:.3g} s" + (f", saved {path}" if path else "")
        ),
    )
    return 0


def _shifted(motion: Any) -> Any:
    t0 = float(motion.t[0])
    return motion if t0 == 0.0 else (lambda t: motion(t + t0))


def _cmd_links(a: argparse.Namespace) -> int:
    from flexpin.inspect import as_json, describe_links, format_links

    links = describe_links(a.urdf)
    _print(as_json(links), a.json, lambda: format_links(links))
    return 0


def _cmd_bench(a: argparse.Namespace) -> int:
    from flexpin.bench import format_table, run_benchmarks

    rows = run_benchmarks(quick=a.quick)
    _print([r.as_dict() for r in rows], a.json, lambda: format_table(rows))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexpin`` command."""
    p = argparse.ArgumentParser(
        prog="flexpin", description="Flexible redundant robots on Pinocchio."
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    m = sub.add_parser(
        "modes",
        help="natural frequencies of the beams and of the arm",
        description="Clamped-free frequencies of each flexible link and of the whole arm "
        "linearised at a configuration (joints locked and free).",
    )
    m.add_argument("robot", help="robot file (.toml)")
    m.add_argument("--q", nargs="+", metavar="DEG", help="configuration [deg] (default: zeros)")
    m.add_argument("--json", action="store_true", help="machine-readable output")
    m.set_defaults(func=_cmd_modes)

    s = sub.add_parser(
        "simulate",
        help="integrate the coupled dynamics (torque or prescribed motion)",
        description="Integrate the coupled rigid-flexible dynamics under a torque table, "
        "zero torque, or a prescribed joint motion.",
    )
    s.add_argument("robot", help="robot file (.toml)")
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--torque-csv", metavar="F.csv", help="columns t,tau1..tauN [s, N m]; linear interpolation"
    )
    src.add_argument(
        "--motion-csv", metavar="F.csv", help="columns t,q1..qN [s, rad]; cubic spline"
    )
    src.add_argument("--zero-torque", action="store_true", help="free motion (no torque)")
    s.add_argument("--q0", nargs="+", metavar="DEG", help="initial joint angles [deg]")
    s.add_argument(
        "--dq0", nargs="+", metavar="DEG/S", help="initial joint rates [deg/s] (default 0)"
    )
    s.add_argument(
        "--t-final", type=float, metavar="T", help="duration [s] (motion: default its span)"
    )
    s.add_argument(
        "--dt", type=float, help="RK4 step [s] (default: 0.2 / highest arm frequency, <= 1 ms)"
    )
    s.add_argument(
        "--record-dt", type=float, default=1e-3, help="sampling of the result [s] (default 1e-3)"
    )
    s.add_argument("--out", metavar="R.npz", help="write the result here")
    s.add_argument("--json", action="store_true", help="machine-readable summary")
    s.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr for runs over 1 s (default: when stderr is a terminal)",
    )
    s.set_defaults(func=_cmd_simulate)

    lk = sub.add_parser(
        "links",
        help="list a URDF's links and what a beam tag on each would infer",
        description="Links of a URDF with their mass, moving joint, and the beam length and axis "
        "flexpin would infer for a tag (parsed with yourdfpy after the DTD/entity check).",
    )
    lk.add_argument("urdf", help="URDF file")
    lk.add_argument("--json", action="store_true", help="machine-readable output")
    lk.set_defaults(func=_cmd_links)

    b = sub.add_parser(
        "bench",
        help="time the dynamics next to pin.aba",
        description="Microseconds per dynamics evaluation and RK4 step, next to pin.aba "
        "on the rigid robot, and their growth with links and modes.",
    )
    b.add_argument("--quick", action="store_true", help="fewer repetitions (smoke test)")
    b.add_argument("--json", action="store_true", help="machine-readable output")
    b.set_defaults(func=_cmd_bench)

    # commands implemented in optional modules (controllers, viewer) register themselves
    import importlib

    for module in ("flexpin.paper_cli", "flexpin.viz.cli"):
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:  # that command is not part of this build
            if e.name is None or not module.startswith(e.name):
                raise
            continue
        mod.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``flexpin`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except FlexpinError as e:
        print(f"flexpin: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flexpin: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
