"""Where flexpin finds data: the repository's ``urdf/`` and example-robot-data."""

from __future__ import annotations

import site
import sys
from pathlib import Path

from flexpin.exceptions import RobotFileError

__all__ = ["ERD_PREFIX", "example_robot_data_dir", "repository_root", "resolve_urdf_reference"]

#: Prefix of a robot-file ``urdf`` field that points into example-robot-data.
ERD_PREFIX = "example-robot-data:"


def repository_root() -> Path:
    """The source checkout holding ``urdf/`` (the parent of the ``flexpin`` package)."""
    return Path(__file__).resolve().parent.parent


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data wheel.

    The wheel ships only data, under ``<site-packages>/cmeel.prefix/share/
    example-robot-data/robots``; this searches every site-packages on ``sys.path``.

    Raises:
        RobotFileError: example-robot-data is not installed.
    """
    roots = list(sys.path)
    try:
        roots += [*site.getsitepackages(), site.getusersitepackages()]
    except AttributeError:  # pragma: no cover - virtualenv without site helpers
        pass
    for root in roots:
        cand = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if cand.is_dir():
            return cand
    raise RobotFileError(
        "example-robot-data is not installed (no cmeel.prefix/share/example-robot-data "
        "in site-packages); install it with: pip install example-robot-data"
    )


def resolve_urdf_reference(ref: str, base: Path) -> Path:
    """Resolve a robot file's ``urdf`` field.

    Args:
        ref: ``"example-robot-data:<path under robots/>"`` or a path relative to
            ``base`` (or absolute).
        base: Folder of the robot file.
    """
    if ref.startswith(ERD_PREFIX):
        return example_robot_data_dir() / ref[len(ERD_PREFIX) :].lstrip("/")
    p = Path(ref)
    return p if p.is_absolute() else base / p
