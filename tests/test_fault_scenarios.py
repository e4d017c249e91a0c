"""Fault scenarios in MuJoCo (osc/validation/scenarios/faults.py) meet their pass criteria."""

import pytest

from osc.validation import scenarios

pytestmark = pytest.mark.slow


def _check(result):
    assert result.passed, "\n" + result.table()
    return result


CASES = [
    ("fault-mass", {"part": "links", "error": "0.2"}),
    ("fault-mass", {"part": "links", "error": "-0.2"}),
    ("fault-mass", {"part": "payload", "error": "0.2"}),
    ("fault-mass", {"part": "payload", "error": "-0.2"}),
    ("fault-delay", {"delay": "1"}),
    ("fault-delay", {"delay": "2"}),
    ("fault-stiff", {}),
    ("fault-push", {}),
]


@pytest.mark.parametrize("name,overrides", CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(CASES)])
def test_fault_scenarios_pass(name, overrides):
    r = _check(scenarios.get(name)(overrides))
    assert r.metrics["max_torque_ratio"].measured <= 1.0


def test_contact_loss_stops_and_reports():
    r = _check(scenarios.get("fault-contact-loss")())
    assert r.metrics["no_contact_reported"].measured == 1.0
    assert r.metrics["travel"].measured <= 0.04


def test_sensor_dropout_does_not_trigger_the_hold():
    r = _check(scenarios.get("fault-sensor")())
    assert r.metrics["dropped_ticks"].measured == 50 and r.metrics["hold_ticks"].measured == 0


def test_a_dropout_longer_than_the_timeout_holds():
    """200 ms of NaN readings exceed the controller's wrench_timeout (0.1 s): it goes to the
    safe hold (and the scenario's hold_ticks criterion reports it)."""
    r = scenarios.get("fault-sensor")({"dropout": "0.2"})
    assert r.metrics["hold_ticks"].measured >= 90 and not r.metrics["hold_ticks"].passed


def test_stiff_environment_fails_when_it_should():
    """With the default motion damping (100 1/s) the approach is twice as fast and the impact
    on 1e5 N/m overshoots ≈ 95 %: the overshoot criterion must say FAIL."""
    r = scenarios.get("fault-stiff")({"force_damping": "100"})
    assert not r.metrics["overshoot"].passed
