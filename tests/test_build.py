"""The build: the compiled core is the controller's only implementation, so a source install without a
C++ compiler must stop at configure time with a message that says what to install."""

import os
import shutil
import subprocess
from importlib.metadata import version

import pytest

import osc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_the_core_is_built_and_versions_agree():
    assert osc._core.Tick is not None
    assert osc.__version__ == version("qposc")


@pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake on PATH")
def test_no_compiler_is_a_clear_configure_error(tmp_path):
    env = dict(os.environ, CXX=str(tmp_path / "no-such-compiler"))
    out = subprocess.run(["cmake", "-S", ROOT, "-B", str(tmp_path / "build")], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode != 0
    assert "no C++ compiler found" in out.stderr and "install a compiler" in " ".join(out.stderr.split())
