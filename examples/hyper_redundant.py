r"""A hyper-redundant planar arm: ten revolute joints, two flexible links.

The robot (``urdf/planar_10r.toml``) is the paper's arm with ten links instead of
five: links 1–9 are the paper's steel-like links (1 m, A = 4.5e-4 m^2,
rho = 8000 kg/m^3), link 10 its aluminium link (A = 2.25e-4 m^2). Two links bend in
the plane: link 5, an *intermediate* beam that carries links 6–10 at its tip, and
link 10, the terminal beam whose tip is the end-effector. With a planar task
(n_t = 2) the arm has 8 redundant degrees of freedom.

This example loads the robot, prints its natural frequencies and imposes an
open-loop joint motion (a smooth rest-to-rest swing of every joint) to show the
vibration it excites (flexpin.simulate.simulate_prescribed).

Run: ``python examples/hyper_redundant.py`` (``--short`` or ``FLEXPIN_SHORT=1`` for
the headless short mode of the test suite).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexpin.result import Result
from flexpin.robot import FlexibleRobot
from flexpin.simulate import simulate_prescribed
from flexpin.spec import load_robot
from flexpin.urdf_gen import PlanarChain, planar_chain_urdf

Array = NDArray[np.float64]

ROOT = Path(__file__).resolve().parent.parent
ROBOT_FILE = ROOT / "urdf" / "planar_10r.toml"
URDF_FILE = ROOT / "urdf" / "planar_10r.urdf"

#: The chain of ``urdf/planar_10r.urdf`` (regenerate with ``--write-urdf``).
PLANAR_10R = PlanarChain(
    "planar_10r",
    lengths=(1.0,) * 10,
    areas=(0.00045,) * 9 + (0.000225,),
    densities=(8000.0,) * 9 + (2700.0,),
)

#: Start pose [rad]: a loose zig-zag, away from singularities.
Q0_DEG = np.array([20.0, -15.0, 10.0, -10.0, 15.0, -20.0, 10.0, -10.0, 15.0, 10.0])
#: Rest-to-rest swing of each joint [rad] over the manoeuvre.
SWING_DEG = np.array([10.0, -5.0, 5.0, -5.0, 5.0, 5.0, -5.0, 5.0, -5.0, 5.0])


def rest_to_rest(
    q0: Array, dq: Array, duration: float
) -> Callable[[float], tuple[Array, Array, Array]]:
    r"""Quintic rest-to-rest motion ``q(t) = q0 + dq s(t/T)``, held after ``T``.

    .. math:: s(u) = 10u^3 - 15u^4 + 6u^5,\quad s(0) = 0,\ s(1) = 1,

    with zero velocity and acceleration at both ends.

    Args:
        q0: ``(n_r,)`` start [rad].
        dq: ``(n_r,)`` displacement [rad].
        duration: ``T`` [s].

    Returns:
        ``motion(t) -> (q, dq/dt, d2q/dt2)``, each ``(n_r,)``.
    """

    def motion(t: float) -> tuple[Array, Array, Array]:
        u = min(max(t / duration, 0.0), 1.0)
        s = u**3 * (10 - 15 * u + 6 * u * u)
        ds = 30 * u * u * (1 - u) ** 2 / duration
        dds = 60 * u * (1 - u) * (1 - 2 * u) / duration**2
        return q0 + dq * s, dq * ds, dq * dds

    return motion


def print_frequencies(robot: FlexibleRobot, q_r: Array) -> None:
    """Print the clamped-free and whole-arm natural frequencies at ``q_r`` [Hz]."""
    w = robot.frequencies(q_r)
    print(robot)
    for g in robot.beams:
        hz = ", ".join(f"{x / (2 * math.pi):.3f}" for x in g.frequencies)
        print(f"  {g.link}: L = {g.length:.4g} m, clamped-free {hz} Hz")
    for key in ("locked", "free"):
        hz = ", ".join(f"{x / (2 * math.pi):.3f}" for x in w[key])
        print(f"  whole arm, joints {key}: {hz} Hz")


def open_loop(robot: FlexibleRobot, duration: float, t_final: float) -> Result:
    """Impose the rest-to-rest swing and integrate the beams' response."""
    q0 = np.deg2rad(Q0_DEG)
    motion = rest_to_rest(q0, np.deg2rad(SWING_DEG), duration)
    return simulate_prescribed(robot, motion, t_final, record_dt=1e-2)


def main(short: bool = False) -> dict[str, float]:
    """Run the example; returns the headline numbers.

    Args:
        short: Headless short run for the test suite (the first 0.3 s of the 3 s
            manoeuvre instead of 5 s).

    Returns:
        ``peak_tip_deflection_m`` per tip label, and ``peak_ee_error_m`` (distance
        between the deflected and the rigid end-effector).
    """
    robot = load_robot(ROBOT_FILE)
    print_frequencies(robot, np.deg2rad(Q0_DEG))
    duration, t_final = 3.0, (0.3 if short else 5.0)
    res = open_loop(robot, duration, t_final)
    peaks = {
        f"peak_tip_deflection_m[{label}]": float(np.max(np.abs(res.tip_deflection[:, k])))
        for k, label in enumerate(res.tip_labels)
    }
    peaks["peak_ee_error_m"] = float(np.max(np.linalg.norm(res.ee - res.ee_rigid, axis=1)))
    print(f"open-loop swing over {duration:g} s, simulated {res.t[-1]:g} s:")
    for key, value in peaks.items():
        print(f"  {key} = {value:.4g}")

    # ------------------------------------------------------------------------------
    # CONTROLLER COMPARISON — to be added by the main session once controllers/
    # exists (the same manoeuvre as an end-effector task, tracked by each controller
    # on this 8-fold redundant arm, peak deflections side by side). Nothing here
    # controls the arm yet: the run above is open loop.
    # ------------------------------------------------------------------------------
    return peaks


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--short", action="store_true", help="short headless run (tests)")
    ap.add_argument("--write-urdf", action="store_true", help=f"regenerate {URDF_FILE.name}")
    a = ap.parse_args()
    if a.write_urdf:
        URDF_FILE.write_text(planar_chain_urdf(PLANAR_10R), encoding="utf-8")
        print(f"wrote {URDF_FILE}")
    else:
        main(short=a.short or os.environ.get("FLEXPIN_SHORT", "") not in ("", "0"))
