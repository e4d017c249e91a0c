"""The walking layer against independent checks: the pendulum's CoM satisfies ``c̈ = ω² (c − p)`` and its own
finite differences, ends at rest over the last ZMP; footstep plans land where the path says; swings start and
end at rest; load shares add up to one; the contact ramps never ask more of the feet than their bounds give;
and (slow) the G1 and Talos walk in MuJoCo with every metric of their scenarios passing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from osc.walking import WalkingPattern, com_from_zmp, omega, plan_trot, plan_walk, smoothstep5, swing_height, zmp_plan

FEET = [(0.0, 0.1, 0.0, 0.0), (0.0, -0.1, 0.0, 0.0)]


def test_com_satisfies_the_pendulum_and_its_own_derivatives():
    dt, z = 1e-3, 0.7
    t = np.arange(4000) * dt
    p = zmp_plan(t, [0.0, 1.0, 1.2, 2.0, 2.2], [[0, 0], [0, 0], [0.05, 0.1], [0.05, 0.1], [0.1, -0.1]])
    c, cd, cdd, xi = com_from_zmp(p, dt, z, c0=[0.0, 0.0])
    w = omega(z)
    hold = 1001  # the plan holds the ZMP up to t = 1 s: com_from_zmp moves that hold to start at rest
    np.testing.assert_allclose(cdd[hold:], w * w * (c - p)[hold:], atol=1e-12)
    assert np.max(np.linalg.norm(cdd[:hold] / (w * w) - (c - p)[:hold], axis=1)) < 0.01
    np.testing.assert_allclose(xi, c + cd / w, atol=1e-12)  # the DCM
    np.testing.assert_allclose(np.gradient(c, dt, axis=0)[5:-5], cd[5:-5], atol=1e-5)  # (the ZMP held per sample)
    np.testing.assert_allclose(np.gradient(cd, dt, axis=0)[5:-5], cdd[5:-5], atol=1e-2)  # (7e-3 at the ZMP kinks)
    np.testing.assert_allclose(c[-1], p[-1], atol=1e-4)  # at rest over the last ZMP
    np.testing.assert_allclose(c[0], [0.0, 0.0], atol=1e-12)  # starts at c0 ...
    np.testing.assert_allclose(cd[0], [0.0, 0.0], atol=1e-9)  # ... at rest
    # continuous acceleration: no force steps (a 1 cm step of the ZMP would step c̈ by ω² · 1 cm = 0.14 m/s²)
    assert np.max(np.abs(np.diff(cdd, axis=0))) < 0.02


def test_pendulum_errors_name_the_value():
    with pytest.raises(ValueError, match="z_c must be finite and > 0"):
        omega(-1.0)
    with pytest.raises(ValueError, match="n × 2"):
        com_from_zmp(np.zeros(5), 1e-3, 0.7)
    with pytest.raises(ValueError, match="dt must be finite"):
        com_from_zmp(np.zeros((5, 2)), 0.0, 0.7)


def test_straight_walk_lands_side_by_side_at_the_distance():
    steps = plan_walk(FEET, distance=0.5, step_length=0.1, t_start=1.0, t_single=0.6, t_double=0.2)
    assert len(steps) == 6  # five advances of 0.1 m and one to bring the feet together
    assert [s.feet for s in steps] == [(1,), (0,), (1,), (0,), (1,), (0,)]
    last = {s.feet[0]: s.targets[0] for s in steps}
    assert last[0][0] == pytest.approx(0.5) and last[1][0] == pytest.approx(0.5)
    assert last[0][1] == pytest.approx(0.1) and last[1][1] == pytest.approx(-0.1)
    prev = {0: FEET[0], 1: FEET[1]}
    for s in steps:  # each foot moves at most twice the middle's advance
        i = s.feet[0]
        assert s.targets[0][0] - prev[i][0] <= 0.2 + 1e-12
        prev[i] = s.targets[0]
        assert s.t_land - s.t_lift == pytest.approx(0.6)
    assert all(b.t_lift - a.t_land == pytest.approx(0.2) for a, b in zip(steps, steps[1:]))


def test_turning_walk_ends_on_the_heading_and_leads_with_the_outer_foot():
    steps = plan_walk(FEET, distance=1.0, step_length=0.1, turn=math.pi / 2)
    assert steps[0].feet == (1,)  # turning left: the right foot first
    yaw = {s.feet[0]: s.targets[0][3] for s in steps}
    assert yaw[0] == pytest.approx(math.pi / 2) and yaw[1] == pytest.approx(math.pi / 2)
    end = np.mean([[s.targets[0][0], s.targets[0][1]] for s in steps[-2:]], axis=0)
    # an arc of length 1 m turning 90°: radius 2/π, chord from (0, 0) to (R, R)
    R = 2 / math.pi
    np.testing.assert_allclose(end, [R, R], atol=0.02)
    with pytest.raises(ValueError, match="step_length must be finite and > 0"):
        plan_walk(FEET, distance=1.0, step_length=0.0)
    with pytest.raises(ValueError, match="two feet"):
        plan_walk(FEET * 2, distance=1.0)


def test_trot_moves_diagonal_pairs():
    feet = [(0.2, 0.15, 0.02, 0.0), (0.2, -0.15, 0.02, 0.0), (-0.2, 0.15, 0.02, 0.0), (-0.2, -0.15, 0.02, 0.0)]
    steps = plan_trot(feet, distance=0.3, step_length=0.1)
    assert [s.feet for s in steps[:2]] == [(0, 3), (1, 2)]
    assert len(steps) == 4


def test_profiles_start_and_end_at_rest():
    for f in (smoothstep5, swing_height):
        for s in (0.0, 1.0):
            _, d, dd = f(s)
            assert d == 0.0 and dd == 0.0
    assert swing_height(0.5)[0] == pytest.approx(1.0)
    h = 1e-6  # the derivatives are the functions' own
    for s in (0.2, 0.6, 0.9):
        for f in (smoothstep5, swing_height):
            assert (f(s + h)[0] - f(s - h)[0]) / (2 * h) == pytest.approx(f(s)[1], rel=1e-5, abs=1e-7)


@pytest.fixture(scope="module")
def pattern():
    steps = plan_walk(FEET, distance=0.3, step_length=0.1, t_start=1.0, t_single=0.6, t_double=0.2)
    return WalkingPattern(FEET, steps, np.array([0.0, 0.0, 0.7]), height=0.05)


def test_swings_leave_and_land_at_rest_at_their_targets(pattern):
    for i, swings in enumerate(pattern.swings):
        for s in swings:
            for t, where in ((s.t0, s.start), (s.t1 - 1e-12, s.end)):
                pos, vel, acc, yaw, _, _ = pattern.foot(i, t)
                np.testing.assert_allclose(pos, where[:3], atol=1e-9)
                np.testing.assert_allclose(vel, 0.0, atol=1e-6)
                np.testing.assert_allclose(acc, 0.0, atol=1e-3)
            mid = pattern.foot(i, 0.5 * (s.t0 + s.t1))[0]
            assert mid[2] == pytest.approx(s.start[2] + 0.05)


def test_load_shares_follow_the_support_and_the_ramps_cover_them(pattern):
    for t in np.arange(0.0, pattern.duration, 0.01):
        w = pattern.load_shares(t)
        assert w.sum() == pytest.approx(1.0) and np.all(w >= -1e-12)
        for i in range(2):
            if pattern.swinging(i, t):
                assert w[i] == pytest.approx(0.0, abs=1e-12)
    # a landed foot's force bound rises twice as fast as its share: at every instant of its ramp the bound
    # (share of the ramp elapsed) is at least the load share the plan puts on it
    t_act = 0.5 * (pattern.t_double - pattern.t_unload)
    for t_ev, kind, foot, ramp in pattern.events():
        if kind != "activate":
            continue
        assert ramp == pytest.approx(t_act)
        for t in np.linspace(t_ev, t_ev + ramp, 20):
            assert min(1.0, (t - t_ev) / ramp) >= pattern.load_shares(t)[foot] - 1e-9
    for t_ev, kind, foot, ramp in pattern.events():  # a foot is unloaded only once the ZMP has left it
        if kind == "deactivate":
            assert pattern.load_shares(t_ev + 1e-9)[foot] == pytest.approx(0.0, abs=1e-6)


def test_pattern_refuses_bad_input():
    steps = plan_walk(FEET, distance=0.2, step_length=0.1)
    with pytest.raises(ValueError, match="at least one step"):
        WalkingPattern(FEET, [], np.zeros(3))
    with pytest.raises(ValueError, match="swing height"):
        WalkingPattern(FEET, steps, np.array([0.0, 0.0, 0.7]), height=-1.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["g1-walk", "talos-walk", "go2-trot"])
def test_walk_scenarios_pass(name):
    from osc.validation import scenarios

    result = scenarios.get(name)()
    assert result.passed, result.table()


@pytest.mark.slow
def test_trot_qps_are_solved_to_their_optimum_through_the_contact_switches():
    """Every third QP of a trot's first three steps, ProxSuite's answer (warm-started, or the active-set guess)
    against DAQP's (an exact active-set solver) on the same matrices: the same contact forces, landing ramps
    included, within 0.5 N (the force regularisation is weak: its flat directions move a force by ~0.1 N for 1e-7
    of the cost). Warm-started ProxSuite once held the landing feet at ``f_min`` through their activation ramp —
    its residuals passed — and its answer jumped to the optimum, 30 N away, at the ramp's end."""
    import qpsolvers

    from osc.validation import scenarios

    sc = scenarios.get("go2-trot")
    p = sc.resolve()
    st = sc.setup(p, sc.check_duration(p))
    ctrl, inner = st.controller, st.record
    worst = [0.0, None]

    def record(sim, res):
        k = int(round(sim.time / p["dt"]))
        if k >= 1000 and k % 3 == 0:  # (from the first unloading on)
            H, g, A, b, C, l, u = (np.array(m) for m in ctrl.qp())
            G, h = np.vstack([C, -C]), np.concatenate([u, -l])
            keep = np.isfinite(h)
            x = qpsolvers.solve_qp(H, g, G[keep], h[keep], A, b, solver="daqp")
            lam = np.asarray(res.lam)
            err = float(np.max(np.abs(x[-lam.size:] - lam)))
            if err > worst[0]:
                worst[:] = [err, round(sim.time, 3)]
        return inner(sim, res)

    st.record = record
    st.run(2.3)
    assert worst[0] < 0.5, f"ProxSuite's contact forces {worst[0]:.3g} N from the optimum at t = {worst[1]} s"


@pytest.mark.slow
def test_the_walk_example_walks_without_a_fallback():
    """``examples/walk.py`` (the public API, ≤ 40 lines) walks the G1 its 60 cm in MuJoCo, every tick solved by
    the QP itself."""
    import os
    import re
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    script = os.path.join(root, "examples", "walk.py")
    assert sum(1 for _ in open(script, encoding="utf-8")) <= 40
    out = subprocess.run([sys.executable, script], capture_output=True, text=True, timeout=300, cwd=root,
                         env=dict(os.environ, PYTHONPATH=root, MPLBACKEND="Agg"))
    assert out.returncode == 0, out.stderr[-2000:]
    moved, plan, fallbacks = re.search(r"moved ([-\d.]+) m forward \(plan ([-\d.]+) m\).* (\d+) fallback ticks",
                                       out.stdout).groups()
    assert float(moved) >= 0.95 * float(plan) and int(fallbacks) == 0, out.stdout
