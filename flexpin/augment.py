r"""Build the augmented Pinocchio tree that carries the beams exactly.

For every flexible link the rigid model's body is replaced by

* a rigid residual rod (plus the sections' rotary inertia and whatever the inertial
  policy keeps from the URDF) on the link's own joint;
* ``n_modes`` point masses on prismatic joints along the bending direction(s) (the
  :mod:`~flexpin.modal_bodies`), whose coordinates are ``zeta = T^{-1} eta``;
* for each place along the beam that carries something with mass (the child joint,
  a payload), an *attachment chain* of joints ``PY, [PZ], RZ, [RY]`` whose
  coordinates are the deflection and slope there, :math:`w(s) = \Phi(s)\eta`,
  :math:`w'(s) = \Phi'(s)\eta`.

The augmented coordinates are a constant linear image of the paper's
:math:`\Theta = [q_r; q_f]`: ``y = S @ theta``. Since ``S`` is constant, the
augmented tree's Lagrangian pulled back through ``S`` is the coupled model's:
:math:`M(\Theta) = S^T M_y(S\Theta) S`, :math:`h = S^T h_y`, exactly.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from flexpin.exceptions import FlexpinWarning, UrdfError
from flexpin.geometry import BeamGeometry, inertia_from_parameters

__all__ = ["Augmented", "BeamFrame", "build_augmented"]

_UNBOUNDED = {
    "JointModelRUBX": pin.JointModelRX,
    "JointModelRUBY": pin.JointModelRY,
    "JointModelRUBZ": pin.JointModelRZ,
}
_ON_AXIS_TOL = 1e-6


@dataclass(frozen=True)
class BeamFrame:
    """A massless frame that rides on a flexible link at arc length ``s``.

    Attributes:
        name: Frame name (from the URDF).
        beam: Index of the beam in the robot's beam list.
        s: Arc length along the beam [m].
        frame_id: Id of the frame in the augmented model (rigidly placed at the
            undeformed point; flexpin adds the deflection).
        joint_id: Augmented-model id of the flexible link's joint.
    """

    name: str
    beam: int
    s: float
    frame_id: int
    joint_id: int


@dataclass(frozen=True)
class Augmented:
    """The augmented tree and its map from the paper's coordinates.

    Attributes:
        model: The augmented ``pin.Model`` (owned by flexpin; never the caller's).
        S: ``(n_y, n)`` constant map ``y = S @ theta``.
        square: ``True`` when ``S`` is invertible (no attachment chains): then
            ``pin.aba`` on ``model`` gives the coupled forward dynamics directly.
        link_joints: Augmented joint id of each beam's link.
        beam_frames: Frames that ride on a flexible link, by name.
    """

    model: pin.Model
    S: NDArray[np.float64]
    square: bool
    link_joints: tuple[int, ...]
    beam_frames: dict[str, BeamFrame]


def _copy_joint(model: pin.Model, j: int) -> pin.JointModel:
    jm = model.joints[j]
    short = jm.shortname()
    if short in _UNBOUNDED:  # continuous joint: an angle coordinate instead of (cos, sin)
        return _UNBOUNDED[short]()
    if short == "JointModelRevoluteUnboundedUnaligned":
        return pin.JointModelRevoluteUnaligned(np.array(jm.extract().axis))
    if jm.nq != 1 or jm.nv != 1:
        raise UrdfError(
            f"model '{model.name}': joint '{model.names[j]}' ({short}, nq={jm.nq}, "
            f"nv={jm.nv}) is not supported: flexpin needs revolute, continuous or "
            f"prismatic joints (no floating, planar or spherical joints)"
        )
    return jm


def build_augmented(
    model: pin.Model, beams: tuple[BeamGeometry, ...], frozen: bool = False
) -> Augmented:
    """Build the augmented model for the rigid ``model`` with flexible ``beams``.

    Args:
        model: Rigid Pinocchio model; every joint must be 1-dof.
        beams: Resolved beam tags, at most one per link.
        frozen: Build the *rigid-equivalent* model instead: the same bodies with every
            beam undeformed (point masses fixed on the link, children at the
            undeformed tip); ``S`` is then the selection of ``q_r``.

    Returns:
        The :class:`Augmented` tree and the coordinate map ``S``.
    """
    n_r = model.nv
    n = n_r + sum(g.beam.n_f for g in beams)
    aug = pin.Model()
    aug.name = model.name
    aug.gravity = model.gravity
    flex = {g.joint_id: b for b, g in enumerate(beams)}
    offsets = np.cumsum([0] + [g.beam.n_f for g in beams])
    jmap: dict[int, int] = {0: 0}
    # where the children of an original joint go: (aug joint, placement correction)
    att_of: dict[tuple[int, float], tuple[int, pin.SE3]] = {}
    rows: list[tuple[int, NDArray[np.float64]]] = []  # (aug v-index, row of S)

    def add(parent: int, jm: pin.JointModel, placement: pin.SE3, name: str) -> int:
        return aug.addJoint(parent, jm, placement, name)

    def row(cols: slice | int, values: NDArray[np.float64] | float) -> NDArray[np.float64]:
        r = np.zeros(n)
        r[cols] = values
        return r

    for j in range(1, model.njoints):
        parent = model.parents[j]
        key = (
            (
                parent,
                round(model.jointPlacements[j].translation @ beams[flex[parent]].R_LB[:, 0], 9),
            )
            if parent in flex
            else None
        )
        if key is not None and key in att_of:
            aug_parent, correction = att_of[key]
        else:
            aug_parent, correction = jmap[parent], pin.SE3.Identity()
        jm = _copy_joint(model, j)
        iq, iv = model.idx_qs[j], model.idx_vs[j]
        jid = aug.addJoint(
            aug_parent,
            jm,
            correction * model.jointPlacements[j],
            model.names[j],
            model.effortLimit[iv : iv + 1],
            model.velocityLimit[iv : iv + 1],
            model.lowerPositionLimit[iq : iq + 1] if model.nqs[j] == 1 else np.array([-1e10]),
            model.upperPositionLimit[iq : iq + 1] if model.nqs[j] == 1 else np.array([1e10]),
        )
        jmap[j] = jid
        rows.append((aug.idx_vs[jid], row(iv, 1.0)))
        if j not in flex:
            aug.appendBodyToJoint(jid, model.inertias[j], pin.SE3.Identity())
            continue
        b = flex[j]
        g = beams[b]
        _add_beam_bodies(aug, jid, g, int(offsets[b]), n_r, rows, row, frozen)
        if frozen:
            continue
        for att in g.attachments:
            att_of[(j, round(att.s, 9))] = _add_attachment(
                aug, jid, g, att.s, int(offsets[b]), n_r, rows, row
            )

    S = np.zeros((aug.nv, n))
    for iv, r in rows:
        S[iv] = r
    beam_frames = _add_frames(model, aug, jmap, flex, beams, att_of)
    link_joints = tuple(jmap[g.joint_id] for g in beams)
    square = aug.nv == n
    if square and abs(np.linalg.det(S)) < 1e-12:
        raise AssertionError("augmented map S is singular")  # construction bug, not input
    return Augmented(aug, S, square, link_joints, beam_frames)


def _add_beam_bodies(aug, jid, g: BeamGeometry, off, n_r, rows, row, frozen=False) -> None:  # type: ignore[no-untyped-def]
    beam, bodies, R = g.beam, g.bodies, g.R_LB
    rot = beam.rho * g.length if beam.rotary_inertia else 0.0
    sec = beam.section
    I_B = np.diag(
        [
            rot * (sec.I_y + sec.I_z),
            bodies.residual_inertia + rot * sec.I_y,
            bodies.residual_inertia + rot * sec.I_z,
        ]
    )
    residual = pin.Inertia(bodies.residual_mass, R[:, 0] * bodies.residual_com, R @ I_B @ R.T)
    params = residual.toDynamicParameters()
    if beam.urdf_inertial == "keep":
        params = params + g.own_inertia.toDynamicParameters()
    elif beam.urdf_inertial == "subtract":
        params = (
            params + g.own_inertia.toDynamicParameters() - g.rigid_inertia.toDynamicParameters()
        )
    aug.appendBodyToJoint(jid, inertia_from_parameters(params), pin.SE3.Identity())
    n = beam.n_modes
    point = lambda m: pin.Inertia(float(m), np.zeros(3), np.zeros((3, 3)))  # noqa: E731
    for k in range(n):
        place = pin.SE3(R, R[:, 0] * bodies.positions[k])
        if frozen:
            aug.appendBodyToJoint(jid, point(bodies.masses[k]), place)
            continue
        ky = aug.addJoint(jid, pin.JointModelPY(), place, f"{beam.link}.body{k + 1}.y")
        rows.append((aug.idx_vs[ky], row(slice(n_r + off, n_r + off + n), bodies.T_inv[k])))
        last = ky
        if beam.planes == 2:
            kz = aug.addJoint(
                ky, pin.JointModelPZ(), pin.SE3.Identity(), f"{beam.link}.body{k + 1}.z"
            )
            rows.append(
                (aug.idx_vs[kz], row(slice(n_r + off + n, n_r + off + 2 * n), bodies.T_inv[k]))
            )
            aug.appendBodyToJoint(ky, pin.Inertia.Zero(), pin.SE3.Identity())
            last = kz
        aug.appendBodyToJoint(last, point(bodies.masses[k]), pin.SE3.Identity())


def _add_attachment(aug, jid, g: BeamGeometry, s, off, n_r, rows, row):  # type: ignore[no-untyped-def]
    beam, R, n = g.beam, g.R_LB, g.beam.n_modes
    phi = g.modes.phi(s)[:, 0]
    dphi = g.modes.dphi(s)[:, 0]
    p1 = slice(n_r + off, n_r + off + n)
    p2 = slice(n_r + off + n, n_r + off + 2 * n)
    chain = [(pin.JointModelPY(), "py", p1, phi)]
    if beam.planes == 2:
        chain.append((pin.JointModelPZ(), "pz", p2, phi))
    chain.append((pin.JointModelRZ(), "rz", p1, dphi))
    if beam.planes == 2:
        chain.append((pin.JointModelRY(), "ry", p2, -dphi))
    place = pin.SE3(R, R[:, 0] * s)
    parent = jid
    for k, (jm, tag, cols, vals) in enumerate(chain):
        parent = aug.addJoint(
            parent, jm, place if k == 0 else pin.SE3.Identity(), f"{beam.link}.at{s:.6g}.{tag}"
        )
        aug.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        rows.append((aug.idx_vs[parent], row(cols, vals)))
    return parent, place.inverse()


def _add_frames(model, aug, jmap, flex, beams, att_of) -> dict[str, BeamFrame]:  # type: ignore[no-untyped-def]
    fmap = {0: 0}
    beam_frames: dict[str, BeamFrame] = {}
    for i in range(1, len(model.frames)):
        f = model.frames[i]
        j = f.parentJoint
        parent, placement, append = jmap[j], f.placement, False
        if j in flex:
            g = beams[flex[j]]
            axis = g.R_LB[:, 0]
            p = f.placement.translation
            s = float(axis @ p)
            key = (j, round(min(max(s, 0.0), g.length), 9))
            massive = f.inertia.mass > 0.0
            on_axis = np.linalg.norm(p - s * axis) <= _ON_AXIS_TOL
            if key in att_of and on_axis:
                parent, corr = att_of[key]
                placement, append = corr * f.placement, massive
            elif s <= _ON_AXIS_TOL and on_axis:
                append = massive  # at the clamped root: rigid
            elif on_axis and s <= g.length + _ON_AXIS_TOL:
                append = massive  # (frozen model only) else: flexpin adds the deflection
            else:
                warnings.warn(
                    f"frame '{f.name}' on flexible link '{g.link}' is "
                    f"{np.linalg.norm(p - s * axis):.3g} m off the beam axis; it is kept "
                    f"rigidly attached to the beam root (it does not follow the bending)",
                    FlexpinWarning,
                    stacklevel=5,
                )
                append = massive
        # buildReducedModel can leave a frame as its own parent: fall back to the universe
        prev = fmap.get(f.parentFrame, 0) if f.parentFrame < i else 0
        new = pin.Frame(f.name, parent, prev, placement, f.type, f.inertia)
        fmap[i] = aug.addFrame(new, append)
        if j in flex and parent == jmap[j] and not append:
            g = beams[flex[j]]
            s = float(g.R_LB[:, 0] @ f.placement.translation)
            if (
                s > _ON_AXIS_TOL
                and np.linalg.norm(f.placement.translation - s * g.R_LB[:, 0]) <= _ON_AXIS_TOL
            ):
                beam_frames[f.name] = BeamFrame(f.name, flex[j], min(s, g.length), fmap[i], jmap[j])
    return beam_frames
