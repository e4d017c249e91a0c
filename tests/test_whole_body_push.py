"""``g1-push`` and ``g1-wall-push``: closed-loop MuJoCo runs meet their numbers (slow), plus
the pieces they are computed from (fast)."""

import numpy as np
import pytest
from test_scenarios import _inside_the_limits_before_the_clamp, _near_today

from osc.validation import scenarios
from osc.validation.scenarios.whole_body_push import recover_time


def _check(result, bounds=None):
    assert result.passed, "\n" + result.table()
    _inside_the_limits_before_the_clamp(result)
    if bounds is not None:
        _near_today(result, bounds)
    return result


# ----------------------------------------------------------------- closed loop (slow)
@pytest.mark.slow
def test_g1_push_forward_defaults():
    # regression bounds (measured today, bound); specs base_height_dev 3 cm, foot_slip 3 mm, foot_lift 3 mm
    # (com_recover_time 1.08 s and max_torque_ratio 0.56 are within 3× of their specs)
    r = _check(scenarios.get("g1-push")(),
               {"base_height_dev": (8.86e-3, 2e-2), "foot_slip": (3.21e-4, 1e-3), "foot_lift": (7.6e-4, 2e-3)})
    assert r.params["direction"] == "x" and r.params["force"] == 100.0 and r.params["push_duration"] == 0.1
    assert r.metrics["com_recover_time"].measured < 1.5
    assert r.metrics["stays_standing"].measured == 1.0
    assert r.info["all_solved"]


@pytest.mark.slow
def test_g1_push_sideways_stiffer_com_no_momentum_task():
    # (foot_slip 1.4 mm and foot_lift 1.3 mm are within 3× of their specs, 3 mm)
    r = _check(scenarios.get("g1-push")({"direction": "y", "kp_com": "30", "w_momentum": "0"}),
               {"base_height_dev": (1.9e-3, 5e-3)})
    assert r.metrics["com_recover_time"].measured < 1.5


@pytest.mark.slow
def test_g1_wall_push_defaults():
    # regression bounds (measured today, bound); specs force_rms 1.5 N, foot_slip 1 mm (friction_ok 0.22 and
    # max_torque_ratio 0.33 are within 3× of their specs)
    r = _check(scenarios.get("g1-wall-push")(), {"force_rms": (5.7e-5, 1.5e-4), "foot_slip": (1.9e-4, 5e-4)})
    assert r.params["f_d"] == 30.0
    assert r.metrics["force_rms"].measured < 1.5
    assert r.metrics["foot_slip"].measured < 1e-3
    assert r.metrics["contact_lost_ticks"].measured == 0
    assert r.info["all_solved"]
    # the wall really carries the force, and the CoM moved forward to balance it
    f = r.log.surface_force[r.log.after(r.params["settle"]), 0]
    assert np.mean(f) == pytest.approx(30.0, abs=0.5)
    assert r.log.extra["com"][-1, 0] - r.log.extra["com"][0, 0] > 0.03


@pytest.mark.slow
def test_g1_wall_push_other_parameters():
    _check(scenarios.get("g1-wall-push")({"f_d": "20", "k_e": "10000", "cop_back": "0.5", "hand_x": "0.28",
                                           "wall_friction": "0.2"}),
           {"force_rms": (2.66e-5, 7e-5), "foot_slip": (1.27e-4, 4e-4), "max_torque_ratio": (0.242, 0.7)})


# ----------------------------------------------------------------- pieces (fast)
def test_recover_time_definition():
    t = np.arange(0.0, 1.0, 0.1)
    err = np.array([0, 9, 9, 1, 9, 1, 1, 1, 1, 1], dtype=float)
    assert recover_time(t, err, 0.15, 5.0) == pytest.approx(0.5 - 0.15)  # last violation at 0.4
    assert recover_time(t, np.ones(10), 0.15, 5.0) == 0.0
    err[-1] = 9.0
    assert recover_time(t, err, 0.15, 5.0) == float("inf")  # not recovered by the end


def test_wall_push_com_reference_from_statics():
    """The CoM reference's final x is the statics of the parameters in force:
    ``x_s + (1 − cop_back) f_d z_h / (m g)``, and the wall sits ``gap`` ahead of the hand."""
    sc = scenarios.get("g1-wall-push")
    p = sc.resolve({"f_d": "20", "cop_back": "0.5"})
    st = sc.setup(p, 0.1)
    c = st.context
    m = st.robot.mass
    assert c["delta"] == pytest.approx(20.0 * c["z_h"] / (m * 9.81))
    assert c["c_final"] == pytest.approx(c["x_s"] + 0.5 * c["delta"])
    assert c["z_h"] == pytest.approx(p["hand_z"], abs=2e-3)  # lowered into the floor by < 2 mm
    wall = st.sim.surfaces[0]
    assert wall.position[0] == pytest.approx(p["hand_x"] + p["gap"])
    assert wall.tool_radius == pytest.approx(0.02)  # the hand sphere, not the first (sole) sphere
