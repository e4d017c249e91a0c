"""``go2-lift-leg``: the trajectory helpers (fast) and the closed-loop MuJoCo scenario (slow)."""

import itertools

import numpy as np
import pytest
from test_scenarios import _inside_the_limits_before_the_clamp, _near_today

from osc.validation import scenarios
from osc.validation.scenarios.go2_lift_leg import (
    _edge_distances,
    com_target,
    lift_profile,
    schedule,
    smoothstep5,
)


def _fd_check(f, T, s_values, h=1e-6):
    """Analytic time derivatives of ``f(s, T)`` against central differences in t = s T."""
    for s in s_values:
        _, dy, ddy = f(s, T)
        yp, dyp, _ = f(s + h / T, T)
        ym, dym, _ = f(s - h / T, T)
        assert dy == pytest.approx((yp - ym) / (2 * h), rel=1e-5, abs=1e-6)
        assert ddy == pytest.approx((dyp - dym) / (2 * h), rel=1e-5, abs=1e-5)


@pytest.mark.parametrize("T", [0.5, 1.0, 2.0])
def test_lift_profile_lands_at_rest(T):
    assert lift_profile(0.5, T)[0] == pytest.approx(1.0)
    for s in (0.0, 1.0, -0.1, 1.1):  # ends and outside: on the ground, zero velocity and acceleration
        assert lift_profile(s, T) == (0.0, 0.0, 0.0)
    for s in (1e-9, 1 - 1e-9):  # continuous at the ends (C²): all three tend to zero
        assert np.allclose(lift_profile(s, T), 0.0, atol=1e-5)
    _fd_check(lift_profile, T, np.linspace(0.05, 0.95, 11))
    b = np.array([lift_profile(s, T)[0] for s in np.linspace(0, 1, 201)])
    assert b.max() == pytest.approx(1.0) and b.min() >= 0.0


@pytest.mark.parametrize("T", [0.5, 1.0])
def test_smoothstep5_is_c2(T):
    assert smoothstep5(0.0, T) == (0.0, 0.0, 0.0) and smoothstep5(1.0, T) == (1.0, 0.0, 0.0)
    for s in (1e-9, 1 - 1e-9):
        assert np.allclose(smoothstep5(s, T), (round(s), 0.0, 0.0), atol=1e-5)
    _fd_check(smoothstep5, T, np.linspace(0.05, 0.95, 11))


def test_com_target_keeps_the_margin():
    tri = np.array([[0.17, -0.16], [-0.21, 0.16], [-0.21, -0.16]])  # go2 without FL
    c0 = np.array([0.0, 0.0, 0.31])
    for margin in (0.02, 0.05, 0.07):
        c = com_target(c0, tri, margin)
        assert c[2] == c0[2]
        assert _edge_distances(c[:2], tri).min() == pytest.approx(margin, abs=1e-9)
        g = tri.mean(axis=0)  # on the segment c0 → centroid
        u, w = c[:2] - c0[:2], g - c0[:2]
        assert u[0] * w[1] - u[1] * w[0] == pytest.approx(0.0, abs=1e-12)
    g = com_target(c0, tri, 1.0)  # more than the centroid has: the centroid
    assert np.allclose(g[:2], tri.mean(axis=0))
    inside = np.array([-0.1, -0.08, 0.3])  # already deep enough inside: no shift
    assert np.allclose(com_target(inside, tri, 0.01), inside)


def test_schedule_fits_the_default_duration():
    sc = scenarios.get("go2-lift-leg")
    T = schedule(sc.resolve({}))
    order = ["shift", "unload", "swing", "load", "back", "end"]
    assert all(T[a] < T[b] for a, b in itertools.pairwise(order))
    assert T["end"] <= sc.default_duration


# ------------------------------------------------------------------ closed loop (MuJoCo)
def _check(result, bounds=None):
    assert result.passed, "\n" + result.table()
    assert result.info["all_solved"] and result.info["fallback_ticks"] == 0
    _inside_the_limits_before_the_clamp(result)
    if bounds is not None:
        _near_today(result, bounds)
    return result


@pytest.mark.slow
def test_go2_lift_leg_defaults():
    # regression bounds (measured today, bound); specs: force_jump 5 N, lift_height ±5 mm, no_fall 3 cm,
    # foot_slip 1 mm, touchdown_error 5 mm (max_torque_ratio, 0.357, is within 3× of its spec)
    r = _check(scenarios.get("go2-lift-leg")(),
               {"force_jump": (0.997, 2.5), "lift_height": (1.0e-3, 2.5e-3), "no_fall": (3.64e-3, 1e-2),
                "foot_slip": (1.35e-4, 4e-4), "touchdown_error": (1.93e-5, 5e-5)})
    m = r.metrics
    assert m["force_jump"].measured < 5.0
    assert m["lift_height"].measured >= 0.045
    assert m["foot_slip"].measured < 1e-3
    assert m["max_torque_ratio"].measured <= 1.0
    # the lifted foot really carried no load in the air (MuJoCo's force), and carries it again
    F = r.log.extra["foot_force"][:, 0, 2]
    T = schedule(r.params)
    air = (r.log.t > T["swing"]) & (r.log.t < T["swing"] + 0.8 * r.params["t_swing"])
    assert np.all(F[air] < 0.05)
    assert F[-1] > 20.0


@pytest.mark.slow
def test_go2_lift_leg_rear_leg_higher_full_formulation():
    _check(scenarios.get("go2-lift-leg")({"leg": "RR", "height": "0.07", "t_swing": "1.2",
                                          "formulation": "full"}, duration=4.2),
           {"force_jump": (1.3, 3), "lift_height": (9.6e-4, 2.5e-3), "no_fall": (3.0e-3, 8e-3),
            "foot_slip": (1.04e-4, 3e-4), "touchdown_error": (1.84e-5, 5e-5)})


@pytest.mark.slow
def test_go2_lift_leg_abrupt_release_is_caught():
    """Dropping the contact in one tick (no force ramp) must show in force_jump."""
    r = scenarios.get("go2-lift-leg")({"t_unload": "0.001"})
    assert not r.metrics["force_jump"].passed, "\n" + r.table()
