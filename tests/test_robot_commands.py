"""Commands a real robot accepts: the torque-rate limit (QP rows, fallbacks, final clamp), the bounded
tick (iteration caps from a time budget), finite τ within τ_max whatever the input, and the per-tick
input checks (t, the base quaternion, an overflowing state, a missing F/T reading). Real models, real
ProxSuite; no timing is asserted (the caps are checked through iteration counts and statuses)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import osc
import robots
import tasks
from osc.solvers import ProxQPSolver


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


def _reach(panda, *extra, **kw):
    ee = tasks.FrameTask(panda.tool_frame, kp=400.0)
    ctrl = osc.Controller(panda, [ee, tasks.PostureTask(weight=1e-3), tasks.TorqueLimit(), *extra], **kw)
    return ctrl, ee


def _talos_stack(talos, **posture):
    from osc.validation.scenarios.whole_body import foot_contacts

    feet = foot_contacts(talos, mu=0.3, f_min=5.0, f_max=1000.0, kp=10.0)
    return [*feet, tasks.CoMTask(kp=10.0), tasks.PostureTask(kp=10.0, **posture)]


# ----------------------------------------------------------------------------- torque rate
def test_the_catalogue_knows_the_pandas_rate_and_the_default_uses_it(panda):
    assert np.all(panda.torque_rate_limit == 1000.0)
    ctrl, _ = _reach(panda, tasks.TorqueRateLimit())
    np.testing.assert_array_equal(ctrl.torque_rate, np.full(7, 1000.0))
    ctrl, _ = _reach(panda, tasks.TorqueRateLimit(rate=500.0, scale=0.5))
    np.testing.assert_array_equal(ctrl.torque_rate, np.full(7, 250.0))
    ctrl, _ = _reach(panda)  # no TorqueRateLimit: no rate limit
    assert np.all(np.isinf(ctrl.torque_rate))


def test_a_robot_without_a_known_rate_needs_one():
    ur5 = robots.load("ur5")
    assert ur5.torque_rate_limit is None
    with pytest.raises(ValueError, match="has no torque_rate_limit; give TorqueRateLimit\\(rate=…\\)"):
        osc.Controller(ur5, [tasks.PostureTask(), tasks.TorqueRateLimit()])
    with pytest.raises(ValueError, match="rate must be > 0"):
        osc.Controller(ur5, [tasks.PostureTask(), tasks.TorqueRateLimit(rate=0.0)])
    with pytest.raises(ValueError, match="scale must be in \\(0, 1\\]"):
        tasks.TorqueRateLimit(rate=10.0, scale=2.0)


def test_the_rate_rows_are_in_the_qp_not_a_clip_after_it(panda):
    """A reference jump asks for a torque step: the QP's own τ stays in τ_prev ± rate·dt (nothing clipped),
    where the same stack without the rows jumps by far more."""
    rate = 1000.0
    steps = {}
    for with_rate in (False, True):
        ctrl, ee = _reach(panda, *([tasks.TorqueRateLimit()] if with_rate else []))
        q, v = panda.q_home, np.zeros(7)
        tau0, _ = ctrl.step(q, v, t=0.0)
        pose = ee.reference.copy()
        pose.translation[0] += 0.05
        ee.set_reference(pose)
        tau1, res = ctrl.step(q, v, t=0.001)
        assert res.solved and not res.clipped, res
        steps[with_rate] = float(np.max(np.abs(tau1 - tau0)))
    assert steps[False] > 5.0  # the jump a rate-unlimited QP commands
    assert steps[True] <= rate * 1e-3 + 1e-6


def test_the_first_tick_has_no_rate_rows_and_reset_starts_again(panda):
    ctrl, _ = _reach(panda, tasks.TorqueRateLimit())
    q, v = panda.q_home, np.zeros(7)
    assert ctrl.tick.tau_prev is None
    tau, res = ctrl.step(q, v, t=0.0)  # gravity: tens of N·m from nothing, allowed at the first tick
    assert res.solved and np.max(np.abs(tau)) > 10.0
    np.testing.assert_array_equal(ctrl.tick.tau_prev, tau)
    ctrl.reset()
    assert ctrl.tick.tau_prev is None and ctrl.tick.last_t is None
    ctrl.step(q, v, t=0.0)  # t may start again after reset


def test_the_safe_hold_keeps_the_rate_and_says_so(panda):
    q = panda.q_home
    # a user constraint with NaN rows sends the tick to the hold; fast joints make the hold torque far
    # from the previous τ (damping), which the rate band must cut
    bad = _NaNRows()
    ctrl2, _ = _reach(panda, tasks.TorqueRateLimit(), bad)
    tau0, _ = ctrl2.step(q, np.zeros(7), t=0.0)
    bad.on = True
    tau1, res = ctrl2.step(q, np.full(7, 2.0), t=0.001)
    assert res.status == osc.Status.HOLD and "rate-limited" in res.fallback, res.fallback
    assert np.max(np.abs(tau1 - tau0)) <= 1.0 + 1e-9
    assert np.all(np.abs(tau1) <= ctrl2.tau_max)


class _NaNRows(tasks.Constraint):
    """A user constraint on q̈ whose rows turn NaN on demand."""

    def __init__(self):
        super().__init__("nan_rows")
        self.dim = 1
        self.on = False

    def bind(self, robot, dt):
        self.A_qdd = np.zeros((1, robot.nv))
        self.A_qdd[0, 0] = 1.0
        self.lower, self.upper = np.full(1, -1e3), np.full(1, 1e3)

    def compute(self, rd):
        self.lower[0] = np.nan if self.on else -1e3


def test_the_relaxed_qp_keeps_the_rate_rows_hard(panda):
    """Conflicting hard tasks go to the relaxed QP; the rate rows are not relaxable."""
    ee = tasks.FrameTask(panda.tool_frame, kp=400.0, hard=True)
    post = tasks.PostureTask(kp=400.0, hard=True)
    ctrl = osc.Controller(panda, [ee, post, tasks.TorqueLimit(), tasks.TorqueRateLimit()])
    q, v = panda.q_home, np.zeros(7)
    tau0, _ = ctrl.step(q, v, t=0.0)
    pose = ee.reference.copy()
    pose.translation[2] -= 0.1
    ee.set_reference(pose)
    q_ref = panda.q_home.copy()
    q_ref[1] += 0.3
    post.set_reference(q_ref)
    tau1, res = ctrl.step(q, v, t=0.001)
    assert res.status == osc.Status.RELAXED, res
    assert not res.clipped and np.max(np.abs(tau1 - tau0)) <= 1.0 + 1e-5


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=7, max_size=7), st.floats(0.0, 0.2))
def test_every_returned_torque_keeps_the_rate(vel, jump):
    """Random velocities and reference jumps: each returned τ is finite, within ±τ_max and within 1 N·m
    (1000 N·m/s · 1 ms) of the previous one, whatever path (solved, relaxed, hold) produced it."""
    panda = robots.load("panda")
    ctrl, ee = _reach(panda, tasks.TorqueRateLimit())
    q = panda.q_home
    prev, _ = ctrl.step(q, np.zeros(7), t=0.0)
    pose = ee.reference.copy()
    pose.translation[1] += jump
    ee.set_reference(pose)
    for k in range(1, 4):
        tau, _res = ctrl.step(q, np.asarray(vel) * k, t=0.001 * k)
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= ctrl.tau_max)
        assert np.max(np.abs(tau - prev)) <= 1.0 + 1e-6
        prev = tau


# ----------------------------------------------------------------------------- bounded tick
def test_a_time_limit_caps_proxsuites_iterations(panda):
    ctrl, _ = _reach(panda, formulation="full")
    ctrl.step(panda.q_home, np.zeros(7))
    qp = ctrl.qp()
    free = ProxQPSolver(warm_start=False)
    sol = free.solve(*qp)
    assert sol.solved and free.sec_per_iter > 0
    # an infeasible version of it (a bound row l > u): the uncapped solve runs to its iteration cap …
    H, g, A, b, C, l, u = (np.array(x) for x in qp)
    l, u = l.copy(), u.copy()
    l[0], u[0] = 1e3, -1e3
    capped = ProxQPSolver(warm_start=False)
    capped.solve(H, g, A, b, C, np.abs(l), np.abs(l) + 1.0)  # one feasible solve: the time of an iteration
    per_iter = capped.sec_per_iter
    s_inf = ProxQPSolver(warm_start=False).solve(H, g, A, b, C, l, u)
    s_cap = capped.solve(H, g, A, b, C, l, u, time_limit=30 * per_iter)
    assert not s_inf.solved and not s_cap.solved
    assert s_cap.iterations <= 30 < s_inf.iterations, (s_cap.iterations, s_inf.iterations)
    # no time for a single iteration: refused at once
    s_none = capped.solve(H, g, A, b, C, l, u, time_limit=0.0)
    assert not s_none.solved and s_none.status == "TIME_BUDGET_EXCEEDED" and s_none.iterations == 0


def test_an_infeasible_whole_body_tick_ends_in_the_hold_not_in_seconds_of_iterations(talos):
    """Talos, a hard posture under TorqueLimit(scale=0.2): infeasible. Every tick answers (relaxed or hold)
    with finite torques within the limits, and the iteration caps keep each solve short (the uncapped
    retry used to run max_iter × max_iter_in ≈ 2e5 inner iterations)."""
    ctrl = osc.Controller(talos, [*_talos_stack(talos, hard=True), tasks.TorqueLimit(scale=0.2)])
    for k in range(3):
        tau, res = ctrl.step(talos.q_home, np.zeros(talos.nv), t=1e-3 * k)
        assert res.status in (osc.Status.RELAXED, osc.Status.HOLD)
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= ctrl.tau_max + 1e-12)
        assert res.iterations < 2000, res.iterations


def test_time_budget_is_checked(panda):
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="time_budget must be finite and > 0"):
            _reach(panda, time_budget=bad)


# ----------------------------------------------------------------------------- inputs of a tick
@pytest.mark.parametrize("t", [np.nan, np.inf, -np.inf])
def test_a_non_finite_time_is_refused(panda, t):
    ctrl, _ = _reach(panda)
    with pytest.raises(ValueError, match="t must be finite"):
        ctrl.step(panda.q_home, np.zeros(7), t=t)


def test_time_must_not_go_back(panda):
    ctrl, _ = _reach(panda)
    ctrl.step(panda.q_home, np.zeros(7), t=1.0)
    ctrl.step(panda.q_home, np.zeros(7), t=1.0)  # the same time again: allowed
    with pytest.raises(ValueError, match=r"t must not decrease: got t=0.5 after t=1"):
        ctrl.step(panda.q_home, np.zeros(7), t=0.5)
    ctrl.reset()
    ctrl.step(panda.q_home, np.zeros(7), t=0.5)


def test_a_nan_time_does_not_reach_the_contact_ramps(talos):
    """Before the check, t = nan turned every contact's activation to 0 (a loaded foot to 6e-8 N)."""
    ctrl = osc.Controller(talos, [*_talos_stack(talos), tasks.TorqueLimit()])
    _, res = ctrl.step(talos.q_home, np.zeros(talos.nv), t=0.0)
    loaded = sum(c.normal_force(res.lam[c.lam_slice]) for c in ctrl.contacts)
    with pytest.raises(ValueError, match="t must be finite"):
        ctrl.step(talos.q_home, np.zeros(talos.nv), t=np.nan)
    _, res = ctrl.step(talos.q_home, np.zeros(talos.nv), t=0.001)
    assert sum(c.normal_force(res.lam[c.lam_slice]) for c in ctrl.contacts) == pytest.approx(loaded, rel=1e-3)


@pytest.mark.parametrize("scale", [2.0, 0.5, 1.01, 1e160])
def test_a_base_quaternion_that_is_not_unit_is_refused(talos, scale):
    ctrl = osc.Controller(talos, [*_talos_stack(talos), tasks.TorqueLimit()])
    q = talos.q_home.copy()
    q[3:7] *= scale
    with pytest.raises(ValueError, match=r"q\[3:7\], the base orientation quaternion .* must be a unit quaternion"):
        ctrl.step(q, np.zeros(talos.nv))
    q[3:7] = talos.q_home[3:7] * (1 + 1e-4)  # within the tolerance: accepted
    _, res = ctrl.step(q, np.zeros(talos.nv))
    assert res.solved


@pytest.mark.parametrize("v_entry", [1e155, -1e200])
def test_a_state_that_overflows_the_dynamics_is_refused_and_named(panda, v_entry):
    ctrl, _ = _reach(panda)
    v = np.zeros(7)
    v[3] = v_entry
    with pytest.raises(ValueError, match=r"state overflows the dynamics .*v\[3\]="):
        ctrl.step(panda.q_home, v)


def test_absurd_but_finite_velocities_get_finite_torques_within_limits(panda):
    ctrl, _ = _reach(panda)
    for k, v in enumerate((np.full(7, 1e6), np.full(7, -1e8), np.full(7, 1e12))):
        tau, res = ctrl.step(panda.q_home, v, t=1e-3 * k)
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= ctrl.tau_max), (tau, res)


def test_a_missing_ft_reading_counts_as_a_dropout(panda):
    """sensors=None after valid readings: the force task rides through on the last reading for
    wrench_timeout, then the controller holds (as for NaN readings)."""
    force = tasks.ForceTask(panda.tool_frame)
    ctrl = osc.Controller(panda, [force, tasks.PostureTask(), tasks.TorqueLimit()], wrench_timeout=0.005)
    q, v = panda.q_home, np.zeros(7)
    reading = {"ft_force": np.zeros(3), "ft_torque": np.zeros(3)}
    ctrl.step(q, v, reading)
    statuses = []
    for _ in range(8):
        _, res = ctrl.step(q, v, None)
        statuses.append(res.status)
    assert statuses[:5] == [osc.Status.SOLVED] * 5
    assert statuses[-1] == osc.Status.HOLD and ctrl.rd.wrench_stale == 8
    _, res = ctrl.step(q, v, reading)  # a reading again: back to the task
    assert res.status == osc.Status.SOLVED and ctrl.rd.wrench_stale == 0


def test_a_robot_name_instead_of_a_robot_is_named():
    with pytest.raises(TypeError, match=r"Controller robot must be a robots.Robot or a pinocchio.Model, got str "
                                        r"'panda' \(robots.load\('panda'\)"):
        osc.Controller("panda", [tasks.PostureTask()])


# ----------------------------------------------------------------------------- force control on any arm
@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "ur5", "xarm7"])
@pytest.mark.parametrize("f_d", ["5", "10", "30"])
def test_force_control_presses_without_a_peak_on_every_arm(robot, f_d):
    """The ForceTask's default options on three arms of different effective mass: from the first contact on
    the force stays under f_d + max(2 N, 20 %), and settles (MuJoCo's table force)."""
    from osc.validation import scenarios

    result = scenarios.get("arm-press")({"robot": robot, "f_d": f_d})
    assert result.passed, "\n" + result.table()
    assert result.metrics["max_force"].measured > float(f_d)  # it did press


@pytest.mark.slow
def test_the_limiter_reports_itself_and_lets_go_on_force():
    """With lighter motion damping (20 1/s) the xArm7's search runs into the speed limiter (status "limited"); it
    lets go as soon as a force is felt — never "limited" while pushing on the table (it used to stay
    latched there and drive the tool into it at the limit speed: 130 N)."""
    from osc.validation import scenarios

    sc = scenarios.get("arm-press")
    st = sc.setup(sc.resolve({"robot": "xarm7", "force_damping": "20"}), 1.5)
    task = st.context["task"].force
    seen = []

    def record(sim, _res):
        seen.append((task.status, task.force))
        return {}

    log = st.run(1.5, record=record)
    statuses = [s for s, _ in seen]
    assert "limited" in statuses and statuses[-1] == "contact"
    # (the contact detection low-passes the force over 3 ms: at the impact it lags the reading by ~1 N)
    assert all(s != "limited" for s, f in seen if f >= 4 * task.contact_threshold)
    # no runaway (115–130 N before): the impact at the limit speed peaks at 11.6 N, and the force settles
    assert float(log.surface_force[:, 0].max()) < 10.0 + 2.0
    assert abs(float(log.surface_force[-200:, 0].mean()) - 10.0) < 0.05


def test_a_re_layout_mid_run_keeps_the_rate_band_and_the_clock(panda):
    """hard ↔ soft rebuilds the compiled tick: τ_prev, the last t and the last velocity must carry over
    (else the band would lapse for a tick and t could go back)."""
    ctrl, ee = _reach(panda, tasks.TorqueRateLimit())
    q = panda.q_home
    tau0, _ = ctrl.step(q, np.zeros(7), t=1.0)
    ee.hard = True  # re-layout
    np.testing.assert_array_equal(ctrl.tick.tau_prev, tau0)
    assert ctrl.tick.last_t == 1.0
    with pytest.raises(ValueError, match="t must not decrease"):
        ctrl.step(q, np.zeros(7), t=0.5)
    pose = ee.reference.copy()
    pose.translation[0] += 0.05
    ee.set_reference(pose)
    tau1, res = ctrl.step(q, np.zeros(7), t=1.001)
    assert np.max(np.abs(tau1 - tau0)) <= 1.0 + 1e-6, res


def test_a_frictionless_contact_is_accepted_unless_rigid():
    c = tasks.PointContact("panda_hand_tcp", mu=0.0, rigid=False)
    assert c.mu == 0.0
    with pytest.raises(ValueError, match="friction coefficient mu of a rigid contact must be"):
        tasks.PointContact("panda_hand_tcp", mu=0.0)
    with pytest.raises(ValueError, match="mu must be"):
        tasks.PointContact("panda_hand_tcp", mu=-0.1, rigid=False)


def test_run_closed_loop_twice_goes_on_with_the_controllers_clock(panda):
    """A phased run (two run_closed_loop calls on one controller) continues the controller's time."""
    from osc.validation.harness import Simulation, run_closed_loop

    ctrl, _ = _reach(panda, tasks.TorqueRateLimit())
    sim = Simulation(panda, [])
    first = run_closed_loop(sim, ctrl, 0.01)
    second = run_closed_loop(sim, ctrl, 0.01)
    assert second.t[0] == pytest.approx(first.t[-1] + 1e-3)


def test_a_controller_slower_than_the_interface_gets_the_interfaces_band(panda):
    """libfranka checks the rate on each 1 kHz command: a 500 Hz controller may change τ by 1 N·m a tick
    (not 2), and the metric counts such a tick as 1 ms."""
    from types import SimpleNamespace

    from osc.validation.metrics import torque_rate

    assert panda.torque_rate_period == 1e-3
    ctrl, _ = _reach(panda, tasks.TorqueRateLimit(), dt=2e-3)
    np.testing.assert_allclose(ctrl.torque_rate * 2e-3, np.ones(7))
    log = SimpleNamespace(t=np.array([0.0, 2e-3]), tau=np.array([np.zeros(7), np.full(7, 2.0)]))
    assert torque_rate(log) == pytest.approx(1000.0)
    assert torque_rate(log, period=1e-3) == pytest.approx(2000.0)


def test_a_caller_reusing_its_state_buffers_gets_the_same_torques(panda):
    """The wrist-wrench compensation estimates q̈ from the previous tick's v: the controller keeps its own
    copy, so a caller that writes each new state into the same arrays gets what a caller passing new arrays
    gets, bit for bit."""
    def make():
        ft = tasks.ForceTask(panda.tool_frame)
        return osc.Controller(panda, [ft, tasks.PostureTask(), tasks.TorqueLimit()])

    a, b = make(), make()
    rng = np.random.default_rng(3)
    q_buf, v_buf = panda.q_home.copy(), np.zeros(7)
    reading = {"ft_force": np.array([0.1, -0.2, -6.0]), "ft_torque": np.zeros(3)}
    for k in range(5):
        q = panda.q_home + 0.01 * rng.standard_normal(7)
        v = 0.3 * rng.standard_normal(7)
        q_buf[:], v_buf[:] = q, v
        tau_a, _ = a.step(q_buf, v_buf, reading, t=1e-3 * k)
        tau_b, _ = b.step(q.copy(), v.copy(), reading, t=1e-3 * k)
        np.testing.assert_array_equal(tau_a, tau_b)
