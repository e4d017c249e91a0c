"""Build of the optional compiled tick ``osc._core`` (C++: pinocchio + ProxSuite + Eigen, header-only).

Everything else is in pyproject.toml. The extension is optional: if it cannot be built (no C++
compiler), ``pip install`` still succeeds and :mod:`osc.core` reports that the controller uses
its Python path (the same QP, slower).

The headers come from the build requirements (``pin``, ``proxsuite``, ``cmeel-eigen``, which
install them under ``cmeel.prefix/include``). The extension shares no object with the Python
pinocchio: it rebuilds the robot model from its parameters (:func:`osc.core.kinematics`), so
a different pinocchio at run time is fine.
"""

import os
import sys

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension
from setuptools import setup


def _cmeel_include() -> str:
    for entry in sys.path:
        inc = os.path.join(entry, "cmeel.prefix", "include")
        if os.path.isdir(os.path.join(inc, "pinocchio")) and os.path.isdir(os.path.join(inc, "eigen3")):
            return inc
    raise RuntimeError("pinocchio / Eigen headers not found (cmeel.prefix/include): install pin and cmeel-eigen")


ParallelCompile("QPOSC_BUILD_JOBS", default=2).install()

try:
    inc = _cmeel_include()
    ext = [
        Pybind11Extension(
            "osc._core",
            ["src/qposc_core/kinematics.cpp", "src/qposc_core/tick.cpp", "src/qposc_core/bindings.cpp"],
            include_dirs=[inc, os.path.join(inc, "eigen3"), "src/qposc_core"],
            define_macros=[
                ("NDEBUG", None),
                # what pinocchio's CMake export sets for its users (joint variant sizes)
                ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
                ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
                ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
                ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
            ],
            # no -march=native: the wheel must run on any x86-64, and SSE2-only Eigen code keeps the
            # QP bit-reproducible (see osc/_proxsuite.py)
            extra_compile_args=["-O3", "-Wno-deprecated-declarations"],
            cxx_std=17,
            optional=True,
        )
    ]
except RuntimeError as exc:  # headers missing: build the pure-Python package
    print(f"qposc: not building the compiled tick: {exc}", file=sys.stderr)
    ext = []

setup(ext_modules=ext)
