"""``osc sweep``: distributions, the plan, a sweep on a Dask LocalCluster, the reproduction of a sample by its
command, and the world knobs (:data:`osc.validation.scenarios.base.WORLD`) at their defaults."""

from __future__ import annotations

import json
import shlex

import numpy as np
import pytest

from osc import cli
from osc.validation import distributions, faults, scenarios, sweep
from osc.validation.scenarios import base, common

SCENARIO = "slider-stiffness"
DURATION = 1.0  # s (its metric window needs 0.5 s)


def _metrics(result) -> dict:
    return {k: m.as_dict() for k, m in result.metrics.items()}


def _run(name: str, overrides: dict | None = None, duration: float = DURATION):
    sc = scenarios.get(name)
    p = sc.resolve(overrides)
    return sc.run(p, sc.check_duration(p, duration))


# ----------------------------------------------------------------------------- distributions
@pytest.mark.parametrize("text, expected", [
    ("uniform(1)", "uniform(a,b)"),
    ("uniform(2,1)", "a > b"),
    ("normal(0,-1)", "σ < 0"),
    ("grid(0,1,2.5)", "whole number"),
    ("grid(0,1)", "grid(a,b,n)"),
    ("choice()", "choice(a,b,...)"),
    ("unifrom(1,2)", "unknown distribution 'unifrom'"),
    ("uniform(a,b)", "uniform(a,b)"),
])
def test_a_malformed_distribution_names_the_text_and_the_expected_form(text, expected):
    with pytest.raises(ValueError) as err:
        distributions.parse(text)
    assert repr(text) in str(err.value) or text in str(err.value)
    assert expected in str(err.value)


def test_distributions_parse():
    assert distributions.parse("uniform(0.5, 1.5)").args == (0.5, 1.5)
    assert distributions.parse("grid(0,1,3)").grid_values() == [0.0, 0.5, 1.0]
    assert distributions.parse("choice(proxsuite,osqp)").args == ("proxsuite", "osqp")
    assert distributions.parse("0.25") == distributions.Distribution("value", ("0.25",), "0.25")


@pytest.mark.parametrize("item, expected", [
    ("k_e_scale=uniform(1)", "'uniform(1)': expected uniform(a,b)"),
    ("k_e_scale=uniform(-1,1)", "parameter 'k_e_scale' must be > 0"),
    ("delay=normal(1,1)", "'delay' is an integer"),
    ("delay=uniform(0,1.5)", "parameter 'delay' expects an int"),
    ("nope=uniform(0,1)", "has no parameter 'nope'"),
    ("k_e_scale", "--set expects key=value"),
])
def test_bad_sweep_input_exits_2_naming_it(item, expected, capsys):
    assert cli.main(["sweep", SCENARIO, "--set", item, "--samples", "2"]) == cli.EXIT_BAD_INPUT
    assert expected in capsys.readouterr().err


def test_workers_and_scheduler_exclude_each_other(capsys):
    assert cli.main(["sweep", SCENARIO, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == cli.EXIT_BAD_INPUT
    assert "--scheduler" in capsys.readouterr().err


def test_plan_is_reproducible_typed_and_checked():
    dists = {"mass_error": distributions.parse("uniform(-0.1,0.1)"), "delay": distributions.parse("uniform(0,2)"),
             "k_p": distributions.parse("grid(50,100,2)")}  # k_p: stiffness's former name
    a = sweep.plan(SCENARIO, dists, 3, seed=4, duration=DURATION)
    b = sweep.plan(SCENARIO, dists, 3, seed=4, duration=DURATION)
    assert a == b and len(a) == 6
    assert {s["params"]["stiffness"] for s in a} == {50.0, 100.0}
    assert all(type(s["params"]["delay"]) is int and 0 <= s["params"]["delay"] <= 2 for s in a)
    assert len({s["params"]["seed"] for s in a}) == 6  # each sample its own world seed
    assert sweep.plan(SCENARIO, dists, 3, seed=5, duration=DURATION) != a
    with pytest.raises(ValueError, match="too short"):
        sweep.plan(SCENARIO, dists, 1, seed=0, duration=0.1)


def test_wilson_interval():
    lo, hi = sweep.wilson(17, 20)
    assert lo == pytest.approx(0.6396, abs=1e-3) and hi == pytest.approx(0.9476, abs=1e-3)
    assert sweep.wilson(0, 0) == (0.0, 1.0)
    assert sweep.wilson(5, 5)[1] == 1.0


def test_command_round_trips_floats():
    x = 0.1 + 0.2  # 0.30000000000000004
    cmd = sweep.command(SCENARIO, {"mass_error": x, "delay": 1, "seed": 3}, 1.5)
    assert cmd == f"osc validate {SCENARIO} --set mass_error={x!r} --set delay=1 --set seed=3 --duration 1.5"
    assert scenarios.get(SCENARIO).resolve({"mass_error": cmd.split()[4].split("=")[1]})["mass_error"] == x


# ----------------------------------------------------------------------------- a sweep on Dask
@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A 4-sample sweep of slider-stiffness on a 2-worker LocalCluster, through the CLI."""
    out = tmp_path_factory.mktemp("sweep") / "sweep.json"
    rc = cli.main(["sweep", SCENARIO, "--set", "mass_error=uniform(-0.1,0.1)", "--set", "k_e_scale=uniform(0.8,1.2)",
                   "--set", "delay=choice(0,1)", "--samples", "4", "--seed", "3", "--workers", "2",
                   "--duration", str(DURATION), "--json", str(out), "--plot", str(out.with_suffix(".png")),
                   "--no-progress"])
    assert rc == cli.EXIT_PASSED
    return json.loads(out.read_text()), out


def test_a_sweep_on_a_local_cluster(swept):
    doc, out = swept
    assert doc["schema"] == sweep.SCHEMA and doc["scenario"] == SCENARIO and doc["seed"] == 3
    assert doc["distributions"] == {"mass_error": "uniform(-0.1,0.1)", "k_e_scale": "uniform(0.8,1.2)",
                                    "delay": "choice(0,1)"}
    assert [s["index"] for s in doc["samples"]] == [0, 1, 2, 3] and not doc["interrupted"]
    passed = sum(s["passed"] for s in doc["samples"])
    assert doc["pass_rate"] == passed / 4
    assert doc["pass_rate_ci"] == list(sweep.wilson(passed, 4))
    for s in doc["samples"]:
        assert set(s) >= {"params", "metrics", "passed", "command"} and "error" not in s
        assert s["command"].startswith(f"osc validate {SCENARIO} ") and s["command"].endswith("--duration 1.0")
    assert out.with_suffix(".png").stat().st_size > 0
    # the plan is the sweep's: same seed, same draws
    assert [s["params"] for s in doc["samples"]] == [s["params"] for s in sweep.plan(
        SCENARIO, {k: distributions.parse(v) for k, v in doc["distributions"].items()}, 4, 3, DURATION)]


def test_a_sample_is_reproduced_by_its_command(swept, tmp_path):
    doc, _ = swept
    sample = doc["samples"][1]
    argv = shlex.split(sample["command"])[1:]
    sets = dict(a.split("=", 1) for a in argv[argv.index(SCENARIO) + 1:] if "=" in a)
    duration = float(argv[argv.index("--duration") + 1])
    assert _metrics(_run(SCENARIO, sets, duration)) == sample["metrics"]  # bit for bit, through the scenario API
    out = tmp_path / "one.json"
    cli.main(argv + ["--json", str(out), "--no-progress"])
    assert json.loads(out.read_text())["metrics"] == sample["metrics"]  # and through osc validate


# ----------------------------------------------------------------------------- the world knobs
def test_every_scenario_has_the_world_knobs_unless_it_has_its_own():
    for name in scenarios.names():
        params = scenarios.get(name).params
        for key, knob in base.WORLD.items():
            taken = key in params and params[key] is not knob
            assert key in params or any(key in p.aliases for p in params.values()), (name, key)
            if taken:
                assert name == "fault-sensor" and key == "seed"  # its own noise seed, the same meaning
    assert scenarios.get("fault-push").resolve({"push": 5.0})["force"] == 5.0  # its former name, not the knob


@pytest.mark.parametrize("name", ["slider-stiffness", "fault-sensor", "hold"])
def test_default_world_knobs_change_nothing(name, monkeypatch):
    before = _metrics(_run(name, duration=scenarios.get(name).min_duration(scenarios.get(name).resolve()) + 0.05))

    def untouched(*a, **k):
        raise AssertionError("a world knob acted at its default")

    monkeypatch.setattr(faults, "scale_environment", untouched)
    monkeypatch.setattr(faults, "random_push", untouched)
    if name != "fault-sensor":  # (its own noise is a SensorFaults)
        monkeypatch.setattr(faults, "SensorFaults", untouched)
    sc = scenarios.get(name)
    d = sc.min_duration(sc.resolve()) + 0.05
    explicit = {k: v.default for k, v in base.WORLD.items() if k in sc.params}
    assert _metrics(_run(name, explicit, d)) == before
    assert _metrics(_run(name, {}, d)) == before


def test_world_knobs_act_on_the_world_only():
    nominal = _run(SCENARIO)
    stiffer = _run(SCENARIO, {"k_e_scale": 2.0})
    k_e = scenarios.get(SCENARIO).params["k_e"].default
    assert stiffer.metrics["f_ss"].expected == nominal.metrics["f_ss"].expected  # the prediction: nominal k_e
    kp, xd, xe = 100.0, 0.15, 0.1
    assert stiffer.metrics["f_ss"].measured == pytest.approx(kp * 2 * k_e * (xd - xe) / (kp + 2 * k_e), rel=0.01)
    pushed = _run(SCENARIO, {"push": 5.0, "seed": 1})
    assert not np.array_equal(pushed.log.v, nominal.log.v)
    assert _metrics(_run(SCENARIO, {"push": 5.0, "seed": 1})) == _metrics(pushed)  # the seed makes it reproducible
    idle = _run("hold", {"k_e_scale": 2.0, "ft_noise": 0.5}, 0.05)
    assert idle.info["idle_knobs"] == ["k_e_scale", "ft_noise"]


def test_scale_environment_scales_friction_and_stiffness():
    import robots

    robot = robots.load("slider1d")
    p = {"dt": 1e-3, "friction_scale": 0.5, "k_e_scale": 3.0}
    wall = robots.wall(0.1, stiffness=1000.0, friction=0.4)
    nominal = common.make_simulation(robot, [robots.wall(0.1, stiffness=1000.0, friction=0.4)], {"dt": 1e-3})
    sim = common.make_simulation(robot, [wall], p)
    assert np.array_equal(sim.model.geom_friction, 0.5 * nominal.model.geom_friction)
    assert np.array_equal(sim.model.jnt_stiffness, 3.0 * nominal.model.jnt_stiffness)
    assert wall.friction == 0.2 and wall.stiffness == 3000.0 and sim.idle_knobs == []
    with pytest.raises(ValueError, match="friction factor"):
        faults.scale_environment(sim, friction=0.0)


def test_random_push_is_drawn_from_its_seed():
    import robots

    sim = common.make_simulation(robots.load("panda"), [], {"dt": 1e-3})
    a, b = faults.random_push(sim, 10.0, 2.0, [7, 1]), faults.random_push(sim, 10.0, 2.0, [7, 1])
    assert a.body == "panda_link4" and a.force == b.force and a.start == b.start
    assert 0.2 <= a.start <= 1.6 and np.hypot(*a.force[:2]) == pytest.approx(10.0) and a.force[2] == 0.0
    assert faults.random_push(sim, 10.0, 2.0, [8, 1]).start != a.start
