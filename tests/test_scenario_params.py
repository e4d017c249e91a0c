"""Scenario parameters: every one declares what it accepts, the defaults are inside, values from
``--set`` and from Python are checked alike, and each scenario knows its shortest meaningful duration.
No closed loop here (fast)."""

import math

import numpy as np
import pytest

from osc.validation import scenarios
from osc.validation.scenarios.base import ANY, FRACTION, NONNEGATIVE, POSITIVE, Bounds, Param

NAMES = scenarios.names()


@pytest.mark.parametrize("name", NAMES)
def test_every_parameter_declares_what_it_accepts(name):
    sc = scenarios.get(name)
    for key, p in sc.params.items():
        kind = type(p.default)
        assert kind in (bool, int, float, str), (key, kind)
        if kind in (int, float) and p.allowed() is None:
            assert isinstance(p.bounds, Bounds), f"{name}: {key} declares no range"
        if kind is str and p.allowed() is None:
            assert key == "body", f"{name}: {key} is free text"  # a MuJoCo body name: checked by the model
        assert p.check(key, p.default) == p.default  # the default is accepted


@pytest.mark.parametrize("name", NAMES)
def test_the_default_duration_is_long_enough(name):
    sc = scenarios.get(name)
    p = sc.resolve()
    assert 0 < sc.min_duration(p) <= sc.default_duration
    assert sc.check_duration(p) == sc.default_duration


def test_bounds_ends_and_words():
    assert str(POSITIVE) == "> 0" and 0.0 not in POSITIVE and 1e-300 in POSITIVE
    assert str(NONNEGATIVE) == ">= 0" and 0.0 in NONNEGATIVE and -1e-300 not in NONNEGATIVE
    assert str(FRACTION) == "in [0, 1]" and 0.0 in FRACTION and 1.0 in FRACTION and 1.0 + 1e-12 not in FRACTION
    b = Bounds(0.0, 0.1, low_open=True)
    assert str(b) == "in (0, 0.1]" and 0.0 not in b and 0.1 in b
    assert str(Bounds(high=5, high_open=True)) == "< 5" and 5 not in Bounds(high=5, high_open=True)
    assert str(ANY) == "any" and -1e300 in ANY
    assert str(Bounds.above(-1.0)) == "> -1" and str(Bounds.at_least(1)) == ">= 1"
    with pytest.raises(ValueError):
        Bounds(1.0, 0.0)


@pytest.mark.parametrize("override,msg", [
    ({"kp": -5}, "parameter 'kp' must be > 0 [1/s^2], got -5"),
    ({"kp": 0.0}, "parameter 'kp' must be > 0"),
    ({"kp": math.nan}, "parameter 'kp' must be a finite number > 0"),
    ({"kp": math.inf}, "parameter 'kp' must be a finite number > 0"),
    ({"kp": True}, "parameter 'kp' expects a float > 0"),
    ({"kp": None}, "parameter 'kp' expects a float > 0"),
    ({"kp": [1.0]}, "parameter 'kp' expects a float > 0"),
    ({"substeps": 0}, "parameter 'substeps' must be >= 1, got 0"),
    ({"substeps": 2.5}, "parameter 'substeps' expects an int >= 1, got 2.5"),
    ({"dt": 1.0}, "parameter 'dt' must be in (0, 0.1] [s], got 1.0"),
    ({"robot": "kuka"}, "parameter 'robot' must be one of panda, ur5, got 'kuka'"),
    ({"robot": 3}, "parameter 'robot' expects a str"),
])
def test_python_values_are_checked_like_set_strings(override, msg):
    with pytest.raises(ValueError) as exc:
        scenarios.get("hold").resolve(override)
    assert msg in str(exc.value)


def test_python_values_are_converted_to_the_parameter_type():
    p = scenarios.get("hold").resolve({"kp": 20, "substeps": 3.0, "dt": np.float32(5e-4)})
    assert p["kp"] == 20.0 and type(p["kp"]) is float
    assert p["substeps"] == 3 and type(p["substeps"]) is int
    assert type(p["dt"]) is float and p["dt"] == pytest.approx(5e-4)
    q = scenarios.get("panda-impedance").resolve({"inertia_shaping": 1, "zeta": np.float64(0.5)})
    assert q["inertia_shaping"] is True and q["damping_ratio"] == 0.5
    with pytest.raises(ValueError, match="'inertia_shaping' expects a bool"):
        scenarios.get("panda-impedance").resolve({"inertia_shaping": 2})
    with pytest.raises(ValueError, match="'delay' must be one of 0, 1, 2, got 3"):
        scenarios.get("fault-delay").resolve({"delay": 3})


def test_the_range_is_checked_at_its_ends():
    sc = scenarios.get("g1-wall-push")
    assert sc.resolve({"cop_back": "0"})["cop_back"] == 0.0 and sc.resolve({"cop_back": "1"})["cop_back"] == 1.0
    with pytest.raises(ValueError, match=r"'cop_back' must be in \[0, 1\], got '1.0001'"):
        sc.resolve({"cop_back": "1.0001"})
    imp = scenarios.get("panda-impedance")
    with pytest.raises(ValueError, match=r"'hold' must be > 0.3 \[s\]"):
        imp.resolve({"hold": 0.3})
    assert imp.resolve({"hold": 0.31})["hold"] == 0.31


def test_choices_may_be_known_at_run_time_only():
    import qpsolvers

    p = scenarios.get("panda-reach").params["solver"]
    assert p.allowed() == ("proxsuite", *sorted(qpsolvers.available_solvers))
    assert scenarios.get("panda-reach").resolve({"solver": p.allowed()[-1]})["solver"] == p.allowed()[-1]
    with pytest.raises(ValueError, match="'solver' must be one of proxsuite"):
        scenarios.get("panda-reach").resolve({"solver": "nope"})


def test_param_accepted_words():
    assert Param(1.0, bounds=POSITIVE).accepted() == "> 0"
    assert Param(True).accepted() == "true/false"
    assert Param("a", choices=("a", "b")).accepted() == "one of a, b"
    assert Param(1.0).accepted() == "any"  # nothing declared: only finiteness is checked
    assert Param(1.0).check("x", -1e9) == -1e9


@pytest.mark.parametrize("name,overrides,expected", [
    ("hold", {}, 0.01),  # no window: 10 ticks
    ("hold", {"dt": "0.01"}, 0.1),
    ("panda-reach", {"settle": "2.5"}, 2.51),  # settle + 10 ticks
    ("slider-stiffness", {"average": "0.8"}, 0.8),  # the steady-state window
    ("fault-mass", {}, 1.5),  # settle 1 + average 0.5
    ("slider-force", {"fit_window": "1"}, 1.5),  # the step-response window, then the average
    ("panda-impedance", {"pause": "1", "hold": "1"}, 6.0),  # three pushes of pause + hold
    ("panda-impedance", {"hold": "0.5"}, 3.3),  # 2 (0.5 + 0.5) + 0.5 + fit_window 0.8
    ("panda-push-free", {"search_distance": "0.2", "speed_limit": "0.05"}, 4.0),
    ("fault-contact-loss", {"t_loss": "2"}, 2.3),
    ("fault-sensor", {"t_dropout": "2", "dropout": "0.2"}, 2.3),
    ("fault-push", {}, 1.5),
    ("g1-push", {"recover_max": "2"}, 2.6),
    ("g1-wall-push", {"t_ramp": "2", "ramp": "1"}, 3.01),
    ("go2-lift-leg", {"t_swing": "1.5"}, 4.47),
    ("s1", {}, 2.001),
    ("s2", {"settle": "2.5"}, 2.51),
    ("s3", {"dt": "0.002"}, 2.002),
    ("talos-stand", {"settle": "0"}, 0.01),
])
def test_min_duration_follows_the_metric_windows(name, overrides, expected):
    sc = scenarios.get(name)
    p = sc.resolve(overrides)
    assert sc.min_duration(p) == pytest.approx(expected)
    assert sc.check_duration(p, expected) == pytest.approx(expected)
    with pytest.raises(ValueError, match=f"too short for scenario '{name}'.*at least {expected:.6g} s"):
        sc.check_duration(p, expected - 1e-3)


@pytest.mark.parametrize("duration", [0, -1.0, math.nan, math.inf, "abc", None])
def test_check_duration_refuses_what_is_not_a_duration(duration):
    sc = scenarios.get("hold")
    if duration is None:
        assert sc.check_duration(sc.resolve(), duration) == sc.default_duration
        return
    with pytest.raises(ValueError, match="duration"):
        sc.check_duration(sc.resolve(), duration)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hold", "slider-stiffness", "slider-force", "panda-force-pi", "panda-reach"])
def test_a_run_of_the_minimum_duration_has_finite_metrics(name):
    """At min_duration every metric window holds ticks: no NaN (pass or fail, a number)."""
    sc = scenarios.get(name)
    p = sc.resolve()
    r = sc.run(p, sc.min_duration(p))
    for key, m in r.metrics.items():
        assert math.isfinite(m.measured), (key, m)
