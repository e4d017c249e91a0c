"""`osc` command line: list, params, overrides, JSON, version, and the exit codes
(0 pass, 1 a metric failed, 2 bad input refused before the run, 3 internal error)."""

import json
from importlib import metadata

import pytest

from osc.cli import main
from osc.validation.scenarios.base import Metric, Scenario, ScenarioResult


def test_list(capsys):
    assert main(["validate", "--list"]) == 0
    out = capsys.readouterr().out
    assert "panda-reach" in out and "hold" in out


def test_params_lists_defaults_and_units(capsys):
    assert main(["validate", "panda-reach", "--params"]) == 0
    out = capsys.readouterr().out
    assert "radius" in out and "0.1" in out and "1/s^2" in out


def _row(out: str, name: str) -> list[str]:
    return next(line.split() for line in out.splitlines() if line.split()[:1] == [name])


def test_params_lists_the_accepted_ranges_and_the_shortest_duration(capsys):
    assert main(["validate", "panda-reach", "--params"]) == 0
    out = capsys.readouterr().out
    assert "accepted" in out.splitlines()[0]
    assert _row(out, "kp")[3:5] == [">", "0"]
    assert _row(out, "kd")[3:5] == [">=", "0"]
    assert _row(out, "start_x")[3] == "any"
    assert _row(out, "dt")[3:6] == ["in", "(0,", "0.1]"]
    assert _row(out, "substeps")[2:4] == [">=", "1"]  # no unit
    assert _row(out, "formulation")[2] == "choice" and "(one of reduced, full)" in out
    assert _row(out, "--duration")[3:5] == [">=", "1.01"]  # settle 1 s + 10 ticks


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"osc (qposc) {metadata.version('qposc')}"


def test_version_falls_back_to_the_package(monkeypatch):
    import osc
    from osc import cli

    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", missing)
    assert cli._version() == osc.__version__


def test_help_documents_the_exit_codes(capsys):
    for argv in (["--help"], ["validate", "--help"], ["bench", "--help"]):
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert "exit codes:" in out and "2  bad input" in out and "3  internal error" in out


# ----------------------------------------------------------------------------- 2: bad input, before the run
@pytest.fixture
def no_run(monkeypatch):
    """Scenario.run and the bench's run_bench fail the test if called: bad input must be refused first."""
    calls = []

    def run(*args, **kwargs):
        calls.append(args)
        raise AssertionError("the run started")

    monkeypatch.setattr(Scenario, "run", run)
    import osc.bench.tick

    monkeypatch.setattr(osc.bench.tick, "run_bench", run)
    return calls


def _one_line_exit_2(capsys, argv, msg, no_run):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert not no_run


@pytest.mark.parametrize("args,msg", [
    (["validate"], "give a scenario NAME or --list"),
    (["validate", "nope"], "unknown scenario 'nope'"),
    (["validate", "hold", "--set", "kpp=3"], "has no parameter 'kpp'"),
    (["validate", "hold", "--set", "kp=abc"], "parameter 'kp' expects a float > 0 [1/s^2], got 'abc'"),
    (["validate", "hold", "--set", "robot=kuka"], "parameter 'robot' must be one of panda, ur5, got 'kuka'"),
    (["validate", "hold", "--set", "kp"], "key=value"),
    (["validate", "hold", "--bogus"], "unrecognized arguments: --bogus"),
    (["validate", "hold", "--duration", "abc"], "argument --duration: invalid float value"),
    # values out of their declared range
    (["validate", "panda-wipe", "--set", "kp=-5"], "parameter 'kp' must be > 0 [1/s^2], got '-5'"),
    (["validate", "panda-wipe", "--set", "radius=-1"], "parameter 'radius' must be > 0 [m], got '-1'"),
    (["validate", "panda-wipe", "--set", "radius=0"], "parameter 'radius' must be > 0 [m], got '0'"),
    (["validate", "panda-wipe", "--set", "friction=-0.1"], "parameter 'friction' must be >= 0, got '-0.1'"),
    (["validate", "panda-wipe", "--set", "kp=inf"], "parameter 'kp' must be a finite number > 0 [1/s^2], got 'inf'"),
    (["validate", "hold", "--set", "max_drift=-1"], "parameter 'max_drift' must be > 0 [m], got '-1'"),
    (["validate", "hold", "--set", "dt=0.5"], "parameter 'dt' must be in (0, 0.1] [s], got '0.5'"),
    (["validate", "hold", "--set", "substeps=0"], "parameter 'substeps' must be >= 1, got '0'"),
    (["validate", "hold", "--set", "substeps=1.5"], "parameter 'substeps' expects an int >= 1, got '1.5'"),
    (["validate", "slider-force", "--set", "k_pf=0"], "parameter 'kpf' must be > 0 [1/s^2], got '0'"),  # former name
    (["validate", "g1-wall-push", "--set", "cop_back=1.5"], "parameter 'cop_back' must be in [0, 1], got '1.5'"),
    (["validate", "fault-mass", "--set", "error=-1"], "parameter 'error' must be > -1, got '-1'"),
    (["validate", "panda-reach", "--set", "solver=nope"], "parameter 'solver' must be one of proxsuite"),
    # durations
    (["validate", "panda-wipe", "--duration", "-1"], "--duration must be a finite number > 0 [s], got -1.0"),
    (["validate", "panda-wipe", "--duration", "0"], "--duration must be a finite number > 0 [s]"),
    (["validate", "panda-wipe", "--duration", "nan"], "--duration must be a finite number > 0 [s]"),
    (["validate", "panda-wipe", "--duration", "0.2"],
     ("--duration 0.2 s is too short for scenario 'panda-wipe': with the parameters in force its metric windows "
      "need at least 2.01 s")),
    (["validate", "panda-wipe", "--set", "settle=3", "--duration", "3"], "need at least 3.01 s"),  # params in force
    (["validate", "s1", "--duration", "2"], "need at least 2.001 s"),  # the error at t = 2 s
    (["validate", "fault-push", "--set", "t_push=2", "--duration", "2.4"], "need at least 2.5 s"),
    (["validate", "panda-impedance", "--duration", "5.9"], "need at least 6 s"),
])
def test_bad_input_exit_2(capsys, no_run, args, msg):
    _one_line_exit_2(capsys, args, msg, no_run)


@pytest.mark.parametrize("option", ["--json", "--plot", "--log"])
def test_unwritable_output_exit_2(capsys, no_run, tmp_path, option):
    name = {"--json": "m.json", "--plot": "p.png", "--log": "l.npz"}[option]
    base = ["validate", "hold", "--duration", "0.1"]
    _one_line_exit_2(capsys, base + [option, str(tmp_path / "missing" / name)], "does not exist", no_run)
    _one_line_exit_2(capsys, base + [option, str(tmp_path)], "is a directory", no_run)
    (tmp_path / "file").write_text("")
    _one_line_exit_2(capsys, base + [option, str(tmp_path / "file" / name)], "is not a directory", no_run)


def test_output_directory_without_write_permission_exit_2(capsys, no_run, tmp_path, monkeypatch):
    import tempfile

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)  # (root ignores chmod: the write probe fails instead)
    _one_line_exit_2(capsys, ["validate", "hold", "--json", str(tmp_path / "m.json")],
                     "cannot be written (Permission denied)", no_run)
    assert list(tmp_path.iterdir()) == []


def test_output_checks_refuse_unknown_plot_formats_and_one_file_twice(capsys, no_run, tmp_path):
    _one_line_exit_2(capsys, ["validate", "hold", "--plot", str(tmp_path / "p.xyz")], "cannot write .xyz plots",
                     no_run)
    same = str(tmp_path / "out")  # --log appends .npz, as numpy does
    _one_line_exit_2(capsys, ["validate", "hold", "--json", same + ".npz", "--log", same],
                     "--json and --log name the same file", no_run)
    assert list(tmp_path.iterdir()) == []  # the write probes left nothing


@pytest.mark.parametrize("args,msg", [
    (["bench"], "give a scenario NAME"),
    (["bench", "nope"], "unknown scenario 'nope'"),
    (["bench", "hold", "--ticks", "0"], "--ticks must be an integer >= 1, got 0"),
    (["bench", "hold", "--warmup", "-1"], "--warmup must be an integer >= 0, got -1"),
    (["bench", "hold", "--repeat", "0"], "--repeat must be an integer >= 1, got 0"),
    (["bench", "hold", "--ticks", "1.5"], "argument --ticks: invalid int value"),
    (["bench", "hold", "--set", "kp=-1"], "parameter 'kp' must be > 0 [1/s^2], got '-1'"),
    (["bench", "hold", "--set", "substeps=0"], "parameter 'substeps' must be >= 1"),
    (["bench", "hold", "--solvers", "--eps", "0"], "--eps must be a finite number > 0, got 0.0"),
    (["bench", "hold", "--solvers", "--plot", "x.png"], "--plot would be ignored"),
    (["bench", "hold", "--core", "100000"], "--core 100000 is not a core this process may run on"),
    (["bench", "--scaling", "--set", "kp=1"], "--scaling sweeps its own robots and stacks: --set would be ignored"),
    (["bench", "hold", "--json", "/nonexistent-osc-dir/r.json"], "does not exist"),
    (["bench", "hold", "--plot", "/nonexistent-osc-dir/h.png"], "does not exist"),
    (["bench", "hold", "--compare", "/nonexistent-osc-dir/base.json"], "cannot be read (No such file or directory)"),
])
def test_bench_bad_input_exit_2(capsys, no_run, args, msg):
    _one_line_exit_2(capsys, args, msg, no_run)


def test_bench_compare_file_checked_before_the_run(capsys, no_run, tmp_path):
    bad = tmp_path / "base.json"
    bad.write_text(json.dumps({"foo": 1}))
    _one_line_exit_2(capsys, ["bench", "hold", "--compare", str(bad)], "not an `osc bench --json` result", no_run)
    bad.write_text("{not json")
    _one_line_exit_2(capsys, ["bench", "hold", "--compare", str(bad)], "--compare", no_run)


# ----------------------------------------------------------------------------- 0, 1, 3 without a closed loop
class _Log:
    def save(self, path):
        with open(path, "wb") as f:
            f.write(b"npz")


def _fake_run(measured: float):
    def run(self, params, duration, progress=False):
        return ScenarioResult(self.name, dict(params), {"drift": Metric(measured, 0.0, 1e-3, "abs", "m")}, _Log(),
                              {})
    return run


@pytest.mark.parametrize("measured,code,verdict", [(1e-4, 0, "PASS"), (1.0, 1, "FAIL"), (float("nan"), 1, "FAIL")])
def test_exit_code_follows_the_metrics(capsys, monkeypatch, tmp_path, measured, code, verdict):
    monkeypatch.setattr(Scenario, "run", _fake_run(measured))
    js = tmp_path / "m.json"
    assert main(["validate", "hold", "--no-progress", "--json", str(js), "--log", str(tmp_path / "log")]) == code
    out = capsys.readouterr().out
    assert f"=> {verdict}" in out
    assert json.loads(js.read_text())["passed"] is (code == 0)
    assert (tmp_path / "log.npz").exists() and "log written to " + str(tmp_path / "log.npz") in out


def test_internal_error_exit_3_with_traceback(capsys, monkeypatch):
    def boom(self, params, duration, progress=False):
        raise RuntimeError("boom in the closed loop")

    monkeypatch.setattr(Scenario, "run", boom)
    assert main(["validate", "hold", "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: boom in the closed loop" in err
    last = err.rstrip().splitlines()[-1]
    assert last == "osc validate: internal error: the run raised an unexpected exception (traceback above)"


def test_internal_error_of_a_bad_looking_exception_is_still_3(capsys, monkeypatch):
    """A ValueError raised inside the run is a bug of ours, not bad input: 3, not 2."""
    def bad(self, params, duration, progress=False):
        raise ValueError("not enough values to unpack")

    monkeypatch.setattr(Scenario, "run", bad)
    assert main(["validate", "hold", "--no-progress"]) == 3
    assert "ValueError: not enough values to unpack" in capsys.readouterr().err


def test_bench_internal_error_exit_3(capsys, monkeypatch):
    import osc.bench.tick

    def boom(args):
        raise KeyError("lost")

    monkeypatch.setattr(osc.bench.tick, "run_bench", boom)
    assert main(["bench", "hold", "--ticks", "5", "--no-pin"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "osc bench: internal error" in err


# ----------------------------------------------------------------------------- closed loop
@pytest.mark.slow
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


@pytest.mark.slow
def test_failing_metric_exits_1(capsys):
    # a run as long as the steady-state window (0.5 s) averages the transient: x_ss and f_ss must FAIL
    assert main(["validate", "slider-stiffness", "--duration", "0.5", "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "x_ss" in out and "=> FAIL" in out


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
