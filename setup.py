"""Build flexpin's optional C++ extension ``flexpin._native`` (metadata lives in pyproject.toml).

The extension compiles against the headers that ship in the ``pin`` wheel (Pinocchio and
Boost, under ``cmeel.prefix``), ``cmeel-eigen`` and ``pybind11``. It is optional: if it
cannot be built (no C++ compiler), installation goes on and flexpin runs its pure
Python/NumPy paths, which compute the same numbers, more slowly.
"""

from __future__ import annotations

import sys
from pathlib import Path

from setuptools import Extension, setup


def _cmeel_prefix() -> Path | None:
    for entry in map(Path, sys.path):
        prefix = entry / "cmeel.prefix"
        if (prefix / "include" / "pinocchio").is_dir() and (prefix / "include" / "eigen3").is_dir():
            return prefix
    return None


def _extensions() -> list[Extension]:
    prefix = _cmeel_prefix()
    try:
        import pybind11
    except ImportError:
        pybind11 = None
    if prefix is None or pybind11 is None:
        print(
            "flexpin: pin/cmeel-eigen headers or pybind11 not found; "
            "building without the C++ extension (pure Python paths)",
            file=sys.stderr,
        )
        return []
    lib = prefix / "lib"
    return [
        Extension(
            "flexpin._native",
            ["flexpin/_native.cpp"],
            include_dirs=[
                str(prefix / "include"),
                str(prefix / "include" / "eigen3"),
                pybind11.get_include(),
            ],
            # the definitions Pinocchio's CMake target exports (boost::variant of 25 joints)
            define_macros=[
                ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
                ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
                ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
                ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
                ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
                ("NDEBUG", None),
            ],
            library_dirs=[str(lib)],
            libraries=["pinocchio_default"],
            runtime_library_dirs=[str(lib)],
            extra_compile_args=["-std=c++17", "-O3", "-g0", "-w"],
            language="c++",
            optional=True,
        )
    ]


setup(ext_modules=_extensions())
