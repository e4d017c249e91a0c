"""Closed-loop MuJoCo scenarios meet their numbers (defaults and another parameter set)."""

import pytest

from osc.validation import scenarios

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


# ----------------------------------------------------------------- interaction (issue 3)
CASES = [
    ("slider-stiffness", {}),
    ("slider-stiffness", {"k_e": "20000", "k_p": "500", "x_d": "0.12"}),
    ("cartesian2d-slope", {}),
    ("cartesian2d-slope", {"mode": "hybrid"}),
    ("cartesian2d-slope", {"mode": "hybrid", "force_law": "fd", "angle": "30", "f_d1": "3"}),
    ("slider-force", {"law": "fe"}),
    ("slider-force", {"law": "fd"}),
    ("slider-force", {"law": "fd", "k_e": "5000", "f_dist": "2", "k_pf": "900", "k_vf": "40"}),
    ("slider-force", {"law": "fe", "derivative": "force", "m": "2", "k_pf": "225", "k_vf": "12"}),
    ("panda-impedance", {}),
    ("panda-impedance", {"inertia_shaping": "1"}),
    ("panda-impedance", {"stiffness": "300", "zeta": "0.5", "force": "5"}),
    ("panda-wipe", {}),
    ("panda-wipe", {"radius": "0.05", "f_d": "15", "k_e": "10000", "friction": "0.4"}),
    ("panda-wipe", {"friction": "0"}),
    ("panda-push-free", {}),
    ("panda-push-free", {"f_d": "30", "speed_limit": "0.05"}),
    ("panda-force-pi", {}),
    ("panda-force-pi", {"f_d": "20", "k_e": "10000"}),
]


@pytest.mark.parametrize("name,overrides", CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(CASES)])
def test_interaction_scenarios_meet_their_predictions(name, overrides):
    _check(scenarios.get(name)(overrides))


def test_slider_force_predictions_follow_the_parameters():
    """The expected values are computed from the parameters in force (here: the seed's formulas)."""
    sc = scenarios.get("slider-force")
    e_fe, wn_fe, z_fe = sc.predictions(sc.resolve({"law": "fe", "k_e": "1000", "f_dist": "1", "k_pf": "400", "m": "1"}))
    e_fd, wn_fd, _ = sc.predictions(sc.resolve({"law": "fd", "k_e": "1000", "f_dist": "1", "k_pf": "400", "m": "1"}))
    assert e_fe == pytest.approx(2.5) and wn_fe == pytest.approx(20.0)
    assert e_fd == pytest.approx(1.0 / 1.4) and wn_fd == pytest.approx(1400 ** 0.5)
    assert e_fd < e_fe  # seed 000: the f_d-feedforward law is better for stiff environments
