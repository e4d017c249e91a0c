"""`osc validate` command line: list, params, overrides, JSON, exit codes."""

import json

import pytest

from osc.cli import main


def test_list(capsys):
    assert main(["validate", "--list"]) == 0
    out = capsys.readouterr().out
    assert "panda-reach" in out and "hold" in out


def test_params_lists_defaults_and_units(capsys):
    assert main(["validate", "panda-reach", "--params"]) == 0
    out = capsys.readouterr().out
    assert "radius" in out and "0.1" in out and "1/s^2" in out


@pytest.mark.parametrize("args,msg", [
    (["validate", "nope"], "unknown scenario"),
    (["validate", "hold", "--set", "kpp=3"], "has no parameter 'kpp'"),
    (["validate", "hold", "--set", "kp=abc"], "expects a float"),
    (["validate", "hold", "--set", "robot=kuka"], "must be one of"),
    (["validate", "hold", "--set", "kp"], "key=value"),
])
def test_bad_input_exit_2(capsys, args, msg):
    assert main(args) == 2
    assert msg in capsys.readouterr().err


def test_json_and_plot(tmp_path, capsys):
    js, png, npz = tmp_path / "m.json", tmp_path / "p.png", tmp_path / "log.npz"
    code = main(["validate", "hold", "--duration", "0.3", "--set", "kp=20", "--json", str(js),
                 "--plot", str(png), "--log", str(npz), "--no-progress"])
    assert code == 0
    d = json.loads(js.read_text())
    assert d["scenario"] == "hold" and d["passed"] is True and d["params"]["kp"] == 20.0
    assert set(d["metrics"]["drift"]) >= {"measured", "expected", "tolerance", "pass"}
    assert png.stat().st_size > 1000
    import numpy as np

    z = np.load(npz)
    assert z["q"].shape == (300, 7) and "error/posture" in z.files


def test_failing_metric_exits_1(capsys):
    # a drift threshold nobody can meet: the command must fail, not print PASS
    assert main(["validate", "hold", "--duration", "0.2", "--set", "max_drift=-1", "--no-progress"]) == 1
    assert "FAIL" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.parametrize("script", ["examples/reach.py", "examples/wipe.py", "examples/stand.py"])
def test_examples_run(script):
    """The README's examples run as scripts (closed loop in MuJoCo) and print their summary."""
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, os.path.join(root, script)], capture_output=True, text=True,
                         env=env, timeout=300, cwd=root)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "µs" in out.stdout or "N" in out.stdout
