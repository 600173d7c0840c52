"""The examples run (short, headless mode)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_paper_5r_example_runs(capsys: pytest.CaptureFixture[str]) -> None:
    assert _load("paper_5r").main(short=True) == 0
    out = capsys.readouterr().out
    assert "planned orientation + modal damping (recommended): peak tip deflection" in out
