"""Closed-loop MuJoCo scenarios meet their numbers (defaults and another parameter set), and stay near
what they measure today (regression bounds about 2–3× today's values, much tighter than the specs)."""

import numpy as np
import pytest

from osc.validation import scenarios

pytestmark = pytest.mark.slow


def _check(result, bounds=None):
    assert result.passed, "\n" + result.table()
    _inside_the_limits_before_the_clamp(result)
    if bounds is not None:
        _near_today(result, bounds)
    return result


def _error(m) -> float:
    """What a metric's criterion bounds: the value (``le``), ``|measured − expected|`` (``abs``) or that over
    ``|expected|`` (``rel``)."""
    if m.mode == "le":
        return m.measured
    if m.mode == "rel":
        return abs(m.measured - m.expected) / abs(m.expected)
    return abs(m.measured - m.expected)


def _near_today(result, bounds: dict):
    """Regression bounds at about 2–3× what the run measures today (the spec thresholds are 10×–10⁶× looser, so
    an error that makes a result ten times worse would still pass them): ``{metric: (today, bound)}`` on the
    metric's error (:func:`_error`), ``today`` being the value measured when the bound was written (where it is
    ~0, the bound is today's value plus a small absolute margin)."""
    worse = [f"{k}: {_error(result.metrics[k]):.4g} > {bound:g} (measured {today:.3g} when the bound was set)"
             for k, (today, bound) in bounds.items() if not _error(result.metrics[k]) <= bound]
    assert not worse, "regression: " + "; ".join(worse) + "\n" + result.table()


def _inside_the_limits_before_the_clamp(result):
    """Every scenario's stack has a TorqueLimit: the QP's own τ respects it at every tick (the final clamp
    changed nothing), and no tick fell back."""
    log = result.log
    assert not log.clipped.any(), f"{int(log.clipped.sum())} ticks clipped"
    assert np.max(log.torque_ratio) <= 1.0 + 1e-6, np.max(log.torque_ratio)
    assert result.info["fallback_ticks"] == 0


def test_panda_reach_defaults():
    # (measured today, bound): specs 2e-3 m, 1e-2 rad, 1
    r = _check(scenarios.get("panda-reach")(),
               {"pos_rms": (1.85e-4, 5e-4), "rot_rms": (9.57e-5, 2.5e-4), "max_torque_ratio": (0.282, 0.8)})
    assert r.metrics["pos_rms"].measured < 2e-3
    assert r.metrics["rot_rms"].measured < 1e-2
    assert r.metrics["max_torque_ratio"].measured <= 1.0
    assert r.info["all_solved"]


def test_panda_reach_other_parameters_full_formulation():
    _check(scenarios.get("panda-reach")({"radius": "0.05", "frequency": "0.25", "kp": "400", "kd": "40",
                                          "formulation": "full", "start_y": "0.1"}, duration=3.0),
           {"pos_rms": (3.06e-5, 8e-5), "rot_rms": (1.08e-5, 3e-5), "max_torque_ratio": (0.262, 0.7)})


def test_panda_reach_fails_when_it_should():
    """A too-soft frame task cannot track the circle: the metric must say FAIL."""
    r = scenarios.get("panda-reach")({"kp": "1", "kd": "2"}, duration=2.0)
    assert not r.metrics["pos_rms"].passed


@pytest.mark.parametrize("robot,bounds", [
    # drift ~1e-16 m today: bounded by today's value plus 1e-9 m (spec 1e-3 m)
    ("panda", {"drift": (2.16e-16, 1.2e-9), "max_torque_ratio": (0.253, 0.7)}),
    ("ur5", {"drift": (8.89e-17, 1.2e-9), "max_torque_ratio": (0.179, 0.5)}),
])
def test_hold(robot, bounds):
    r = _check(scenarios.get("hold")({"robot": robot}), bounds)
    assert r.metrics["drift"].measured < 1e-3


# ----------------------------------------------------------------- interaction (issue 3)
# (name, overrides, regression bounds {metric: (measured today, bound)}; rel metrics: relative deviation from the
# prediction, floored at 1e-4; values ~0: today's plus a small absolute margin)
CASES = [
    ("slider-stiffness", {}, {"x_ss": (2.65e-6, 1e-4), "f_ss": (6.09e-6, 1e-4)}),                    # spec 1 %
    ("slider-stiffness", {"k_e": "20000", "k_p": "500", "x_d": "0.12"}, {"x_ss": (4.26e-7, 1e-4), "f_ss": (2.2e-6, 1e-4)}),
    ("cartesian2d-slope", {}, {"v_final": (1.98e-4, 5e-4), "f_ss": (7.44e-5, 2e-4)}),              # spec 0.01, 1 %
    ("cartesian2d-slope", {"mode": "hybrid"}, {"v_final": (3.76e-4, 1e-3), "f_ss": (7.75e-11, 1e-4)}),
    ("cartesian2d-slope", {"mode": "hybrid", "force_law": "fd", "angle": "30", "f_d1": "3"},
     {"v_final": (3.75e-4, 1e-3), "f_ss": (6.89e-10, 1e-4)}),
    # specs: e_ss 2 %, omega_n 5 %, zeta 5 %
    ("slider-force", {"law": "fe"}, {"e_ss": (1.7e-6, 1e-4), "omega_n": (3.04e-3, 8e-3), "zeta": (1.25e-2, 4e-2)}),
    ("slider-force", {"law": "fd"}, {"e_ss": (3.85e-6, 1e-4), "omega_n": (4.66e-4, 1.2e-3), "zeta": (5.81e-3, 1.5e-2)}),
    ("slider-force", {"law": "fd", "k_e": "5000", "f_dist": "2", "k_pf": "900", "k_vf": "40"},
     {"e_ss": (5.07e-9, 1e-4), "omega_n": (1.81e-3, 5e-3), "zeta": (7.9e-3, 2e-2)}),
    ("slider-force", {"law": "fe", "derivative": "force", "m": "2", "k_pf": "225", "k_vf": "12"},
     {"e_ss": (4.37e-5, 1.2e-4), "omega_n": (4.78e-3, 1.2e-2), "zeta": (9.4e-3, 2.5e-2)}),
    # specs: stiffness 2 %, zeta 10 %, omega_n 5 %
    ("panda-impedance", {},
     {"stiffness_x": (1.99e-3, 5e-3), "zeta_x": (9.98e-3, 2.5e-2), "stiffness_y": (7.23e-5, 2e-4),
      "zeta_y": (5.76e-3, 1.5e-2), "stiffness_z": (5.56e-4, 1.5e-3), "zeta_z": (6.84e-3, 2e-2)}),
    ("panda-impedance", {"inertia_shaping": "1"},
     {"stiffness_x": (8.19e-5, 2.5e-4), "zeta_x": (1.98e-3, 5e-3), "omega_n_x": (4.59e-3, 1.2e-2),
      "stiffness_y": (2.14e-5, 1e-4), "zeta_y": (2.57e-3, 7e-3), "omega_n_y": (5.33e-3, 1.5e-2),
      "stiffness_z": (4.71e-5, 1.2e-4), "zeta_z": (2.51e-3, 7e-3), "omega_n_z": (5.07e-3, 1.5e-2)}),
    ("panda-impedance", {"stiffness": "300", "zeta": "0.5", "force": "5"},
     {"stiffness_x": (1.72e-3, 5e-3), "zeta_x": (7.18e-3, 2e-2), "stiffness_y": (1.3e-4, 4e-4),
      "zeta_y": (5.38e-4, 1.5e-3), "stiffness_z": (1.16e-3, 3e-3), "zeta_z": (3.85e-3, 1e-2)}),
    # specs: force_rms 0.5 N, track_rms 2e-3 m, max_torque_ratio 1
    ("panda-wipe", {}, {"force_rms": (9.76e-3, 2.5e-2), "track_rms": (2.58e-4, 7e-4), "max_torque_ratio": (0.348, 0.9)}),
    ("panda-wipe", {"radius": "0.05", "f_d": "15", "k_e": "10000", "friction": "0.4"},
     {"force_rms": (2.94e-2, 8e-2), "track_rms": (6.17e-4, 1.5e-3), "max_torque_ratio": (0.354, 0.9)}),
    ("panda-wipe", {"friction": "0"}, {"force_rms": (3.61e-3, 1e-2), "track_rms": (7.2e-5, 2e-4),
                                      "max_torque_ratio": (0.348, 0.9)}),
    # spec final_speed 1e-3 m/s (max_speed ≤ the speed limit is the design point: the spec is the bound)
    ("panda-push-free", {}, {"final_speed": (2.32e-12, 1.2e-6)}),
    ("panda-push-free", {"f_d": "30", "speed_limit": "0.05"}, {"final_speed": (1.82e-8, 5e-8)}),
    # specs 0.1 N, 0.2 N; ~1e-8 N today: + 1e-6 N
    ("panda-force-pi", {}, {"e_ss": (4.59e-5, 1.5e-4), "oscillation": (9.62e-9, 1.2e-6)}),
    ("panda-force-pi", {"f_d": "20", "k_e": "10000"}, {"e_ss": (8.59e-5, 2.5e-4), "oscillation": (1.01e-8, 1.2e-6)}),
]


@pytest.mark.parametrize("name,overrides,bounds", CASES, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(CASES)])
def test_interaction_scenarios_meet_their_predictions(name, overrides, bounds):
    _check(scenarios.get(name)(overrides), bounds)


def test_the_regression_bounds_catch_what_the_specs_let_through():
    """Planted errors: a frame task 4× softer (kp 25 instead of 100) tracks 4× worse, the wipe's force
    integral gain 10× too small (2 instead of 20) makes the force error 5× larger; both still pass their
    specs, neither passes the regression bounds above."""
    reach = scenarios.get("panda-reach")({"kp": "25", "kd": "10"})
    assert reach.passed
    with pytest.raises(AssertionError, match="regression: pos_rms"):
        _near_today(reach, {"pos_rms": (1.85e-4, 5e-4)})
    wipe = scenarios.get("panda-wipe")({"force_ki": "2"})
    assert wipe.passed
    with pytest.raises(AssertionError, match="regression: force_rms"):
        _near_today(wipe, next(b for n, o, b in CASES if n == "panda-wipe" and not o))


def test_slider_force_predictions_follow_the_parameters():
    """The expected values are computed from the parameters in force (here: the seed's formulas)."""
    sc = scenarios.get("slider-force")
    e_fe, wn_fe, z_fe = sc.predictions(sc.resolve({"law": "fe", "k_e": "1000", "f_dist": "1", "k_pf": "400", "m": "1"}))
    e_fd, wn_fd, _ = sc.predictions(sc.resolve({"law": "fd", "k_e": "1000", "f_dist": "1", "k_pf": "400", "m": "1"}))
    assert e_fe == pytest.approx(2.5) and wn_fe == pytest.approx(20.0)
    assert e_fd == pytest.approx(1.0 / 1.4) and wn_fd == pytest.approx(1400 ** 0.5)
    assert e_fd < e_fe  # seed 000: the f_d-feedforward law is better for stiff environments
