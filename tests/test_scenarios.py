"""Closed-loop MuJoCo scenarios meet their numbers (defaults and another parameter set)."""

import pytest

from osc import scenarios

pytestmark = pytest.mark.slow


def _check(result):
    assert result.passed, "\n" + result.table()
    return result


def test_panda_reach_defaults():
    r = _check(scenarios.get("panda-reach")())
    assert r.metrics["pos_rms"].measured < 2e-3
    assert r.metrics["rot_rms"].measured < 1e-2
    assert r.metrics["max_torque_ratio"].measured <= 1.0
    assert r.info["all_solved"]


def test_panda_reach_other_parameters_full_formulation():
    _check(scenarios.get("panda-reach")({"radius": "0.05", "frequency": "0.25", "kp": "400", "kd": "40",
                                          "formulation": "full", "start_y": "0.1"}, duration=3.0))


def test_panda_reach_fails_when_it_should():
    """A too-soft frame task cannot track the circle: the metric must say FAIL."""
    r = scenarios.get("panda-reach")({"kp": "1", "kd": "2"}, duration=2.0)
    assert not r.metrics["pos_rms"].passed


@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_hold(robot):
    r = _check(scenarios.get("hold")({"robot": robot}))
    assert r.metrics["drift"].measured < 1e-3
