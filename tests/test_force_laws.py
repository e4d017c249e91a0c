"""The force laws of ForceTask tick by tick, driven through a controller with chosen states and
wrench readings (no simulation); every expected number from the laws in tasks/force.py's docstring.

Mostly on slider1d: one prismatic joint along world x, so with ``d = x`` the tool's position along
``d`` is ``q``, its speed ``v``, ``J = 1`` and ``J̇ v = 0``: row 0 is ``q̈ = a`` with the law's
acceleration ``a``, and rows 1–3 pin λ to ``(f − ff) d − f_vec``, so ``λ·d = −ff`` (the force fed
forward) and the tangential part is the measured tangential force.
"""

import math

import numpy as np
import pytest

import osc
import robots
import tasks

DT = 1e-3
X = np.array([1.0, 0.0, 0.0])


class Rig:
    """A ForceTask along ``d`` in a controller; ``tick`` feeds one state and one wrench reading."""

    def __init__(self, robot="slider1d", direction=X, **kw):
        self.robot = robots.load(robot)
        self.d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self.task = tasks.ForceTask("tool", direction=self.d, **kw)
        self.ctrl = osc.Controller(self.robot, [self.task], dt=DT)

    def tick(self, x, v, f, tangential=(0.0, 0.0, 0.0)):
        """State ``q = x``, ``v`` (scalars on the slider) and a reading with force ``f`` along ``d`` plus
        ``tangential`` (made orthogonal to ``d``); ``f = nan`` is a dropout."""
        t = np.asarray(tangential, dtype=float)
        t = t - (t @ self.d) * self.d
        wrench = np.r_[f * self.d + t, 0.3, -0.2, 0.1]
        self.f_vec = wrench[:3]
        q, qd = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(v, dtype=float))
        _, self.res = self.ctrl.step(q, qd, {"wrench": wrench})
        assert self.res.solved, self.res.fallback
        return self.task

    # the rows of the last tick
    @property
    def a(self):
        return self.task.b[0]

    @property
    def lam_along_d(self):
        return self.d @ self.task.b[1:]

    def assert_lambda(self, f, ff):
        """λ = (f − ff) d − f_vec: −ff along d, the measured tangential force fed forward."""
        np.testing.assert_allclose(self.task.b[1:], (f - ff) * self.d - self.f_vec, atol=1e-12)
        assert self.lam_along_d == pytest.approx(-ff, abs=1e-12)


def _explicit(**kw):
    opts = {"f_d": 10.0, "kp": 0.5, "ki": 20.0, "damping": 50.0, "integral_limit": 50.0, "speed_limit": 0.1,
            "k_speed": 50.0, "search_distance": 0.1, "contact_threshold": 0.5}
    opts.update(kw)
    return Rig(**opts)


# ------------------------------------------------------------------------ explicit law
def test_explicit_law_rows():
    """F_cmd = f_d + K_P e + K_I ∫e, ∫e += e dt while touching, d·ẍ = −k_damp d·ẋ, λ·d = −F_cmd."""
    rig = _explicit(f_d=10.0, kp=0.5, ki=20.0, damping=50.0)
    task = rig.task
    integral = 0.0
    for k, (x, v, f) in enumerate([(0.0, 0.0, 6.0), (0.01, 0.01, 7.5), (0.02, -0.01, 12.0), (0.02, 0.0, 10.0)]):
        rig.tick(x, v, f, tangential=(0.0, 1.5, -2.0))
        integral += (10.0 - f) * DT
        cmd = 10.0 + 0.5 * (10.0 - f) + 20.0 * integral
        assert task.status == "contact"
        np.testing.assert_array_equal(task.A_qdd, [[1.0], [0.0], [0.0], [0.0]])
        assert task.integral == pytest.approx(integral, abs=1e-15)
        assert task.command == pytest.approx(cmd, abs=1e-12)
        assert task.force == f
        assert rig.a == pytest.approx(-50.0 * v, abs=1e-12)
        rig.assert_lambda(f, cmd)
        np.testing.assert_allclose(task.error, [10.0 - f])


def test_explicit_law_without_tangential_compensation():
    rig = _explicit(compensate_tangential=False)
    rig.tick(0.0, 0.0, 6.0, tangential=(0.0, 1.5, -2.0))
    cmd = 10.0 + 0.5 * 4.0 + 20.0 * 4.0 * DT
    np.testing.assert_allclose(rig.task.b[1:], -cmd * X, atol=1e-12)


def test_integral_saturates_at_the_anti_windup_limit():
    """A constant force error e = 3.3 N adds 3.3e-3 N·s a tick: the integral is min(k e dt, 0.2) and
    stops at the limit itself (not at the last step below it, 0.198); a reversed error unwinds it
    from the limit at once; the negative side saturates at −0.2."""
    rig = _explicit(integral_limit=0.2)
    task = rig.task
    step = (10.0 - 6.7) * DT
    for k in range(1, 151):
        rig.tick(0.0, 0.0, 6.7)
        assert task.integral == pytest.approx(min(k * step, 0.2), abs=1e-12), k
        assert task.command == pytest.approx(10.0 + 0.5 * 3.3 + 20.0 * task.integral, abs=1e-10)
    assert task.integral == 0.2
    assert task.command == pytest.approx(10.0 + 1.65 + 4.0, abs=1e-12)
    rig.assert_lambda(6.7, 15.65)
    rig.tick(0.0, 0.0, 12.0)  # e = −2: the integral leaves the limit on the first tick
    assert task.integral == pytest.approx(0.2 - 2.0 * DT, abs=1e-15)
    for _ in range(200):
        rig.tick(0.0, 0.0, 15.0)  # e = −5
        assert -0.2 <= task.integral <= 0.2
    assert task.integral == -0.2
    assert task.command == pytest.approx(10.0 - 2.5 - 4.0, abs=1e-12)


def test_integral_runs_only_while_touching_and_on_fresh_readings():
    """No integration below contact_threshold (searching) nor on a stale reading (a NaN wrench: the
    last valid reading is used, the integral is frozen); the threshold itself counts as touching."""
    rig = _explicit(contact_threshold=2.0, speed_limit=10.0)
    task = rig.task
    for _ in range(10):
        rig.tick(0.0, 0.0, 1.5)
        assert task.status == "searching" and task.integral == 0.0
        assert task.command == pytest.approx(10.0 + 0.5 * 8.5, abs=1e-12)  # K_I ∫e = 0
    rig.tick(0.0, 0.0, 2.0)
    assert task.status == "contact" and task.integral == pytest.approx(8.0 * DT, abs=1e-15)
    for _ in range(3):  # F/T dropouts: the reading of f = 2 rides through, the integral is frozen
        rig.tick(0.0, 0.0, math.nan)
        assert task.integral == pytest.approx(8.0 * DT, abs=1e-15)
        assert task.force == 2.0 and task.status == "contact"
        assert task.command == pytest.approx(10.0 + 0.5 * 8.0 + 20.0 * 8.0 * DT, abs=1e-12)
        assert rig.res.fallback is None or rig.res.fallback == ""
    rig.tick(0.0, 0.0, 3.0)  # fresh again
    assert task.integral == pytest.approx(8.0 * DT + 7.0 * DT, abs=1e-15)


def test_speed_limiter_engages_on_the_speed_two_ticks_ahead_and_releases_below_70_percent():
    """v_ahead = v + 2 dt max((v − v_prev)/dt, 0) > 0.9 v_max engages d·ẍ = k_speed (0.9 v_max − v),
    λ·d = −f (the measured force only), the integral frozen; released once v_ahead ≤ 0.7 v_max."""
    rig = _explicit(speed_limit=0.1, k_speed=50.0, damping=50.0)
    task = rig.task
    f = 5.0
    rig.tick(0.0, 0.08, f)  # first tick: no acceleration known, v_ahead = 0.08 ≤ 0.09
    assert rig.a == pytest.approx(-50.0 * 0.08, abs=1e-12)
    integral = 5.0 * DT
    assert task.integral == pytest.approx(integral, abs=1e-15)
    # 0.084 + 2 · 0.004 = 0.092 > 0.09 (a one-tick look-ahead, 0.088, would not engage)
    for v in (0.084, 0.08, 0.075, 0.0701):
        rig.tick(0.0, v, f)
        assert rig.a == pytest.approx(50.0 * (0.09 - v), abs=1e-10), v
        assert task.command == f
        rig.assert_lambda(f, f)
        assert task.integral == pytest.approx(integral, abs=1e-15)  # frozen
    rig.tick(0.0, 0.0699, f)  # released: the explicit law again, the integral resumes
    assert rig.a == pytest.approx(-50.0 * 0.0699, abs=1e-12)
    integral += 5.0 * DT
    assert task.integral == pytest.approx(integral, abs=1e-15)
    rig.assert_lambda(f, 10.0 + 2.5 + 20.0 * integral)
    rig.tick(0.0, 0.0895, f)  # from 0.0699: v_ahead = 0.0895 + 2 · 0.0196 = 0.1287 > 0.09, engaged again
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.0895), abs=1e-10)
    rig.tick(0.0, 0.0895, f)  # steady at 0.0895 > 0.07: still engaged (the release is at 70 %)
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.0895), abs=1e-10)


def test_speed_limiter_stays_off_below_90_percent_at_a_steady_speed():
    rig = _explicit(speed_limit=0.1)
    for _ in range(5):
        rig.tick(0.0, 0.0895, 5.0)
        assert rig.a == pytest.approx(-50.0 * 0.0895, abs=1e-12)


def test_contact_search_stops_after_search_distance():
    """Without contact the search starts where the force was last lost; past search_distance of
    travel along d the task stops: status "no_contact", the stop position held with
    d·ẍ = 100 (x_stop − x) − 20 v, only the measured force fed forward (none without contact)."""
    rig = _explicit(search_distance=0.1, speed_limit=10.0, contact_threshold=0.5)
    task = rig.task
    for x in (0.0, 0.05, -0.02, 0.099):  # backwards travel does not count
        rig.tick(x, 0.1, 0.0)
        assert task.status == "searching"
        assert rig.a == pytest.approx(-50.0 * 0.1, abs=1e-12)
        rig.assert_lambda(0.0, 10.0 + 0.5 * 10.0)  # searching: f_d + K_P e, no integral
    rig.tick(0.1005, 0.2, 0.0)  # 0.1005 m travelled: stop
    assert task.status == "no_contact" and task.integral == 0.0
    assert rig.a == pytest.approx(-20.0 * 0.2, abs=1e-12)
    rig.assert_lambda(0.0, 0.0)
    rig.tick(0.12, 0.3, 0.0)
    assert task.status == "no_contact"
    assert rig.a == pytest.approx(100.0 * (0.1005 - 0.12) - 20.0 * 0.3, abs=1e-12)
    rig.assert_lambda(0.0, 0.0)
    rig.tick(0.11, -0.1, 5.0)  # a force felt later does not restart the law: λ is the measured force
    assert task.status == "no_contact"
    assert rig.a == pytest.approx(100.0 * (0.1005 - 0.11) + 20.0 * 0.1, abs=1e-12)
    rig.assert_lambda(5.0, 5.0)
    assert task.integral == 0.0


def test_contact_search_restarts_where_contact_was_lost():
    rig = _explicit(search_distance=0.1, speed_limit=10.0)
    task = rig.task
    for x in (0.0, 0.08):
        rig.tick(x, 0.0, 0.0)
    rig.tick(0.08, 0.0, 5.0)  # touched
    assert task.status == "contact"
    for x in (0.08, 0.17, 0.1799):  # 0.0999 m from where the contact was lost (0.1799 from the start)
        rig.tick(x, 0.0, 0.0)
        assert task.status == "searching"
    rig.tick(0.1805, 0.0, 0.0)
    assert task.status == "no_contact"


def test_command_is_the_force_fed_forward_after_the_search_stops():
    """``command`` is λ·d's opposite at every tick, also once the search stopped (it used to keep the
    last searching tick's f_d + K_P e)."""
    rig = _explicit(search_distance=0.1, speed_limit=10.0)
    for x in (0.0, 0.1005, 0.12):
        rig.tick(x, 0.0, 0.0)
    assert rig.task.status == "no_contact"
    rig.assert_lambda(0.0, 0.0)
    assert rig.task.command == -rig.lam_along_d == 0.0
    rig.tick(0.11, 0.0, 5.0)
    assert rig.task.command == -rig.lam_along_d == 5.0


def test_reset_clears_the_law_state():
    """reset(): integral, status, command, force, the limiter (its latch and the previous speed) and
    the search start."""
    rig = _explicit(integral_limit=0.2, speed_limit=0.1, search_distance=0.1)
    task = rig.task
    for _ in range(100):
        rig.tick(0.0, 0.0, 5.0)
    assert task.integral == 0.2
    rig.tick(0.0, 0.0, 0.0)
    rig.tick(0.101, 0.0, 0.0)
    assert task.status == "no_contact"
    task.reset()
    assert (task.integral, task.status, task.command, task.force) == (0.0, "contact", 0.0, 0.0)
    rig.tick(0.2, 0.0, 0.0)  # the search starts again here
    assert task.status == "searching"
    rig.tick(0.29, 0.0, 0.0)
    assert task.status == "searching"
    rig.tick(0.3005, 0.0, 0.0)
    assert task.status == "no_contact"
    # the limiter's latch: engaged at 0.08 (0.084 before), off after the reset at the same 0.08
    task.reset()
    rig.tick(0.0, 0.08, 5.0)
    rig.tick(0.0, 0.084, 5.0)
    rig.tick(0.0, 0.08, 5.0)
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.08), abs=1e-10)  # limited
    task.reset()
    rig.tick(0.0, 0.08, 5.0)
    assert rig.a == pytest.approx(-50.0 * 0.08, abs=1e-12)
    # the previous speed: 0 → 0.085 would engage (v_ahead 0.255); after a reset the first tick has no
    # acceleration, v_ahead = 0.085 ≤ 0.09
    task.reset()
    rig.tick(0.0, 0.0, 5.0)
    task.reset()
    rig.tick(0.0, 0.085, 5.0)
    assert rig.a == pytest.approx(-50.0 * 0.085, abs=1e-12)
    assert task.integral == pytest.approx(5.0 * DT, abs=1e-15)


# ------------------------------------------------------------------ environment-model laws
ROBOT_DIRECTIONS = [("slider1d", X), ("cartesian2d", np.array([1.0, 0.0, 1.0]) / math.sqrt(2))]


def _speed_along(rig, v):
    """d·ẋ: slider1d ẋ = (v, 0, 0); cartesian2d (q1 vertical, q2 along x) ẋ = (v2, 0, v1)."""
    v = np.atleast_1d(v)
    xdot = np.array([v[0], 0, 0]) if v.size == 1 else np.array([v[1], 0.0, v[0]])
    return rig.d @ xdot


@pytest.mark.parametrize("robot,direction", ROBOT_DIRECTIONS, ids=["slider1d", "cartesian2d"])
@pytest.mark.parametrize("law", ["fe", "fd"])
def test_environment_model_laws_velocity_derivative(robot, direction, law):
    """d·ẍ = (f̈_d + k_vf (ḟ_d − ḟ) + k_pf (f_d − f)) / k_e with ḟ = k_e d·ẋ; λ·d = −f (fe) or −f_d (fd)."""
    k_e, kpf, kvf = 5000.0, 400.0, 30.0
    rig = Rig(robot, direction, law=law, k_e=k_e, kpf=kpf, kvf=kvf, derivative="velocity")
    rig.task.set_force_reference(10.0, 2.0, 50.0)
    n = rig.robot.nv
    rng = np.random.default_rng(0)
    for _ in range(4):
        x, v, f = rng.uniform(-0.2, 0.2, n), rng.normal(scale=0.05, size=n), rng.uniform(0.0, 20.0)
        rig.tick(x, v, f, tangential=rng.normal(size=3))
        fdot = k_e * _speed_along(rig, v)
        a = (50.0 + kvf * (2.0 - fdot) + kpf * (10.0 - f)) / k_e
        assert rig.a == pytest.approx(a, abs=1e-12)  # J̇ v = 0 on both robots
        ff = f if law == "fe" else 10.0
        rig.assert_lambda(f, ff)
        assert rig.task.command == pytest.approx(ff, abs=1e-12) and rig.task.status == "contact"
        np.testing.assert_allclose(rig.task.A_qdd[0], rig.d @ _jacobian(rig), atol=1e-15)


def _jacobian(rig):
    return np.array([[1.0], [0.0], [0.0]]) if rig.robot.nv == 1 else np.array([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])


@pytest.mark.parametrize("law", ["fe", "fd"])
def test_environment_model_laws_force_derivative(law):
    """derivative="force": ḟ = (f − f_prev)/dt, 0 on the first tick, after a reset() and on a stale
    reading (the held value differences to 0); the speed does not enter."""
    k_e, kpf, kvf = 5000.0, 400.0, 30.0
    rig = Rig(law=law, k_e=k_e, kpf=kpf, kvf=kvf, derivative="force")
    rig.task.set_force_reference(10.0, 2.0, 50.0)

    def expected(f, fdot):
        return (50.0 + kvf * (2.0 - fdot) + kpf * (10.0 - f)) / k_e

    rig.tick(0.0, 0.3, 8.0)
    assert rig.a == pytest.approx(expected(8.0, 0.0), abs=1e-12)
    rig.tick(0.0, 0.3, 8.3)
    assert rig.a == pytest.approx(expected(8.3, 0.3 / DT), rel=1e-9)
    rig.tick(0.0, -0.3, 7.9)
    assert rig.a == pytest.approx(expected(7.9, -0.4 / DT), rel=1e-9)
    rig.assert_lambda(7.9, 7.9 if law == "fe" else 10.0)
    rig.tick(0.0, 0.3, math.nan)  # stale: f = 7.9 held
    assert rig.a == pytest.approx(expected(7.9, 0.0), abs=1e-12)
    rig.task.reset()
    rig.tick(0.0, 0.3, 9.0)
    assert rig.a == pytest.approx(expected(9.0, 0.0), abs=1e-12)
