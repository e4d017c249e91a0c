"""The peers' S1 and S2 as closed-loop MuJoCo scenarios (``osc validate s1|s2``)."""

import numpy as np
import pytest
from test_scenarios import _inside_the_limits_before_the_clamp, _near_today

from osc.validation.scenarios import get, names
from osc.validation.scenarios.peer_scenarios import s2_force_reference, s2_posture_reference


def test_registered_with_peer_definitions():
    assert {"s1", "s2"} <= set(names())
    s1, s2 = get("s1"), get("s2")
    assert s1.params["radius"].default == 0.05 and s1.params["kp"].default == 100.0
    assert s2.params["mu"].default == 0.5 and s2.params["f_max"].default == 200.0
    assert s2_force_reference(0.25) == pytest.approx([0.0, 0.0, 15.0])
    q, v, a = s2_posture_reference(0.5, np.zeros(7))
    assert q[2] == pytest.approx(0.3) and v[2] == pytest.approx(0.0, abs=1e-12) and a[2] == pytest.approx(-0.3 * np.pi**2)


def test_qp_sizes_match_the_peers():
    # TSID: S1 7 variables, 0 equalities, 7 inequalities; S2 10 variables, 3 equalities (12 inequalities,
    # ours 13: the friction pyramid's 4 facets, f_min, f_max and 7 torque rows)
    for name, size in (("s1", (7, 0, 7)), ("s2", (10, 3, 13))):
        st = get(name).setup(get(name).resolve(), 0.01)
        q = st.controller.qp_size
        assert (q["variables"], q["equalities"], q["inequalities"]) == size


@pytest.mark.slow
def test_s1_closed_loop_tracks_like_the_peers():
    res = get("s1")()
    assert res.passed, res.table()
    # the peers (pinocchio's own dynamics as the simulator) report ≈ 5e-5 m at t = 2 s
    assert res.metrics["pos_err_at_2s"].measured < 2e-4
    _inside_the_limits_before_the_clamp(res)
    # regression bounds (measured today, bound); specs 1e-3 m, 5e-3 rad, 1e-3 m, 1
    _near_today(res, {"pos_err_at_2s": (4.81e-5, 1.5e-4), "rot_err_at_2s": (1.82e-5, 5e-5),
                      "pos_err_rms_1to2s": (8.8e-5, 2.5e-4), "max_torque_ratio": (0.274, 0.7)})


@pytest.mark.slow
def test_s2_closed_loop_force_on_the_table():
    res = get("s2")()
    assert res.passed, res.table()
    assert res.metrics["force_rms_err"].measured < 0.5
    _inside_the_limits_before_the_clamp(res)
    # regression bounds (measured today, bound); specs 0.5 N, 0.5 N, 1e-3 m, 5e-3 rad, 1 (force_rms_err,
    # 0.224 N, is within 3× of its spec)
    _near_today(res, {"force_err_at_2s": (0.118, 0.3), "pos_err_at_2s": (1.07e-4, 3e-4),
                      "rot_err_at_2s": (2.59e-4, 7e-4), "max_torque_ratio": (0.226, 0.6)})
