"""Fault scenarios in MuJoCo (osc/validation/scenarios/faults.py) meet their pass criteria, and stay near
what they measure today (regression bounds about 2–3× today's values, much tighter than the criteria)."""

import pytest
from test_scenarios import _inside_the_limits_before_the_clamp, _near_today

from osc.validation import scenarios

pytestmark = pytest.mark.slow


def _check(result, bounds=None):
    assert result.passed, "\n" + result.table()
    _inside_the_limits_before_the_clamp(result)
    if bounds is not None:
        _near_today(result, bounds)
    return result


# (name, overrides, regression bounds {metric: (measured today, bound)}; the force task's tare at the start of
# its search — a bias estimated over its first 0.1 s — sets the 2e-2 N / 5e-5 N floors); specs: f_ss 0.1 N, pos_err 1e-2 m,
# e_ss 0.1 N, oscillation 0.2 N (~1e-7 N today: + 1e-6 N), force_dev 1 N, force_final 1 %, pos_final 5e-4 m,
# max_torque_ratio 1 (pos_err of the link-mass errors, ~4–6 mm, and pos_dev are within 3× of their specs)
CASES = [
    ("fault-mass", {"part": "links", "error": "0.2"}, {"f_ss": (1.88e-2, 5e-2), "max_torque_ratio": (0.287, 0.8)}),
    ("fault-mass", {"part": "links", "error": "-0.2"}, {"f_ss": (1.81e-2, 5e-2), "max_torque_ratio": (0.289, 0.8)}),
    ("fault-mass", {"part": "payload", "error": "0.2"},
     {"f_ss": (1.79e-2, 5e-2), "pos_err": (1.46e-4, 4e-4), "max_torque_ratio": (0.284, 0.8)}),
    ("fault-mass", {"part": "payload", "error": "-0.2"},
     {"f_ss": (2.25e-2, 6e-2), "pos_err": (1.6e-4, 5e-4), "max_torque_ratio": (0.291, 0.8)}),
    ("fault-delay", {"delay": "1"},
     {"e_ss": (4.6e-5, 1.5e-4), "oscillation": (8.96e-8, 1.2e-6), "max_torque_ratio": (0.292, 0.8)}),
    ("fault-delay", {"delay": "2"},
     {"e_ss": (4.61e-5, 1.5e-4), "oscillation": (1.49e-7, 1.2e-6), "max_torque_ratio": (0.304, 0.8)}),
    # (overshoot 0.38 today: its criterion 0.5 is the bound)
    ("fault-stiff", {}, {"e_ss": (4.18e-5, 1.5e-4), "oscillation": (3.5e-8, 1.2e-6), "max_torque_ratio": (0.323, 0.9)}),
    ("fault-push", {}, {"force_dev": (9.25e-2, 0.25), "force_final": (2.07e-6, 1e-4), "pos_final": (2.27e-6, 6e-6),
                        "max_torque_ratio": (0.291, 0.8)}),
]


@pytest.mark.parametrize("name,overrides,bounds", CASES, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(CASES)])
def test_fault_scenarios_pass(name, overrides, bounds):
    r = _check(scenarios.get(name)(overrides), bounds)
    assert r.metrics["max_torque_ratio"].measured <= 1.0


def test_contact_loss_stops_and_reports():
    # specs: force_before 2 %, max_speed 0.1 m/s, final_speed 1e-3 m/s (travel 31 mm: its criterion 40 mm is the bound)
    r = _check(scenarios.get("fault-contact-loss")(),
               {"force_before": (4.94e-3, 1.5e-2), "max_speed": (3.32e-2, 8e-2), "final_speed": (9.1e-6, 2.5e-5),
                "max_torque_ratio": (0.309, 0.8)})
    assert r.metrics["no_contact_reported"].measured == 1.0
    assert r.metrics["travel"].measured <= 0.04


def test_sensor_dropout_does_not_trigger_the_hold():
    # specs: e_mean 0.2 N, force_std 0.25 N, dropout_dev 1 N
    r = _check(scenarios.get("fault-sensor")(),
               {"e_mean": (6.74e-2, 0.15), "force_std": (7.15e-2, 0.18), "dropout_dev": (0.199, 0.5),
                "max_torque_ratio": (0.292, 0.8)})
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
