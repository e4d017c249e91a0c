"""The force laws of ForceTask tick by tick, driven through a controller with chosen states and
wrench readings (no simulation); every expected number from the laws in tasks/force.py's docstring.

Mostly on slider1d: one prismatic joint along world x, so with ``d = x`` the tool's position along
``d`` is ``q``, its speed ``v``, ``J = 1`` and ``J̇ v = 0``: row 0 is ``q̈ = a`` with the law's
acceleration ``a``, and rows 1–3 pin λ to ``−ff d − t_lp``: ``λ·d = −ff`` (the force fed forward)
and the tangential part is the measured tangential force, low-passed (``tangential_filter``).

Every tick of a :class:`Rig` is also compared, exactly, with the plain-Python oracle of the laws
(tests/oracles/force_law.py); the tests below check the behaviours with numbers worked out by hand.
"""

import math

import numpy as np
import pytest

import osc
import robots
import tasks
from oracles import force_law
from oracles.force_law import ForceLaw

DT = 1e-3
X = np.array([1.0, 0.0, 0.0])
#: the contact detection's low-pass gain a tick: f_lp += ALPHA (f − f_lp)
ALPHA = DT / (force_law.CONTACT_FILTER + DT)


class Rig:
    """A ForceTask along ``d`` in a controller; ``tick`` feeds one state and one wrench reading, and
    checks the task's rows and state against the oracle of the laws."""

    def __init__(self, robot="slider1d", direction=X, **kw):
        self.robot = robots.load(robot)
        self.d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self.task = tasks.ForceTask("tool", direction=self.d, **kw)
        self.ctrl = osc.Controller(self.robot, [self.task], dt=DT)
        self.law = ForceLaw(self.d, DT, **kw)
        self.f_vec, self.stale = None, 0

    def tick(self, x, v, f, tangential=(0.0, 0.0, 0.0)):
        """State ``q = x``, ``v`` (scalars on the slider) and a reading with force ``f`` along ``d`` plus
        ``tangential`` (made orthogonal to ``d``); ``f = nan`` is a dropout (a NaN reading), ``f = None``
        no reading at all (``sensors=None``): the last valid reading is used, ``stale`` counts up."""
        if f is None:
            sensors = None
            self.stale += 1
        else:
            t = np.asarray(tangential, dtype=float)
            t = t - (t @ self.d) * self.d
            wrench = np.r_[f * self.d + t, 0.3, -0.2, 0.1]
            sensors = {"wrench": wrench}
            if math.isfinite(f):
                self.f_vec, self.stale = wrench[:3], 0
            else:
                self.stale += 1
        q, qd = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(v, dtype=float))
        _, self.res = self.ctrl.step(q, qd, sensors)
        assert self.res.solved, self.res.fallback
        J = _jacobian(self)
        self.expected = self.law.tick(self.d @ (J @ q), self.d @ (J @ qd), self.f_vec, self.stale)
        self.check()
        return self.task

    def check(self):
        """The last tick's rows and state equal the oracle's."""
        task, e = self.task, self.expected
        np.testing.assert_allclose(task.A_qdd[0], self.d @ _jacobian(self), atol=1e-15)
        np.testing.assert_array_equal(task.A_qdd[1:], 0.0)
        assert task.b[0] == pytest.approx(e.a, rel=1e-12, abs=1e-12)  # J̇ v = 0 on both robots
        np.testing.assert_allclose(task.b[1:], e.lam, rtol=0, atol=1e-12)
        np.testing.assert_allclose(task.error, [e.error], rtol=0, atol=1e-12)
        assert (task.status, task.limited) == (e.status, e.limited)
        for name in ("integral", "command", "force", "f_ref"):
            assert getattr(task, name) == pytest.approx(getattr(e, name), rel=1e-12, abs=1e-13), name

    def reset(self):
        self.task.reset()
        self.law.reset()

    # the rows of the last tick
    @property
    def a(self):
        return self.task.b[0]

    @property
    def lam_along_d(self):
        return self.d @ self.task.b[1:]

    def assert_lambda(self, ff, tangential=None):
        """λ = −ff d − t: ``t`` the (filtered) tangential force fed forward, by default the last reading's
        (a constant tangential reading filters to itself)."""
        t = self.f_vec - (self.f_vec @ self.d) * self.d if tangential is None else np.asarray(tangential)
        np.testing.assert_allclose(self.task.b[1:], -ff * self.d - t, atol=1e-12)
        assert self.lam_along_d == pytest.approx(-ff, abs=1e-12)


def _jacobian(rig):
    """The tool's linear Jacobian: slider1d ẋ = (v, 0, 0); cartesian2d (q1 vertical, q2 along x) ẋ = (v2, 0, v1)."""
    return np.array([[1.0], [0.0], [0.0]]) if rig.robot.nv == 1 else np.array([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])


def _explicit(**kw):
    opts = {"f_d": 10.0, "kp": 0.5, "ki": 20.0, "damping": 50.0, "integral_limit": 50.0, "speed_limit": 0.1,
            "k_speed": 50.0, "search_distance": 0.1, "contact_threshold": 0.5}
    opts.update(kw)
    return Rig(**opts)


#: the PI law itself, without the contact transition: no ramp, the integrator not restricted to the band
PI = {"ramp_time": 0.0, "integral_band": 1.0}


def _lp(f_lp, f):
    return f_lp + ALPHA * (f - f_lp)


# ------------------------------------------------------------------------ explicit law
def test_explicit_law_rows():
    """F_cmd = f_d + K_P e + K_I ∫e, ∫e += e dt while touching, d·ẍ = −k_damp d·ẋ, λ·d = −F_cmd."""
    rig = _explicit(f_d=10.0, kp=0.5, ki=20.0, damping=50.0, **PI)
    task = rig.task
    integral = 0.0
    for x, v, f in [(0.0, 0.0, 6.0), (0.01, 0.01, 7.5), (0.02, -0.01, 12.0), (0.02, 0.0, 10.0)]:
        rig.tick(x, v, f, tangential=(0.0, 1.5, -2.0))
        integral += (10.0 - f) * DT
        cmd = 10.0 + 0.5 * (10.0 - f) + 20.0 * integral
        assert task.status == "contact"
        np.testing.assert_array_equal(task.A_qdd, [[1.0], [0.0], [0.0], [0.0]])
        assert task.integral == pytest.approx(integral, abs=1e-15)
        assert task.command == pytest.approx(cmd, abs=1e-12)
        assert task.force == f
        assert rig.a == pytest.approx(-50.0 * v, abs=1e-12)
        rig.assert_lambda(cmd, tangential=(0.0, 1.5, -2.0))
        np.testing.assert_allclose(task.error, [10.0 - f])


def test_explicit_law_without_tangential_compensation():
    """λ = −ff d only; at the first contact the command is the force felt (the ramp's start)."""
    rig = _explicit(compensate_tangential=False)
    rig.tick(0.0, 0.0, 6.0, tangential=(0.0, 1.5, -2.0))
    assert rig.task.command == 6.0
    np.testing.assert_allclose(rig.task.b[1:], -6.0 * X, atol=1e-12)
    rig.tick(0.0, 0.0, 6.0, tangential=(0.0, -1.0, 3.0))
    cmd = 6.05 + 0.5 * 0.05  # f_ref = 6 + |f_d| dt / ramp_time
    np.testing.assert_allclose(rig.task.b[1:], -cmd * X, atol=1e-12)


def test_integral_saturates_at_the_anti_windup_limit():
    """A constant force error e = 3.3 N adds 3.3e-3 N·s a tick: the integral is min(k e dt, 0.2) and
    stops at the limit itself (not at the last step below it, 0.198); a reversed error unwinds it
    from the limit at once; the negative side saturates at −0.2."""
    rig = _explicit(integral_limit=0.2, **PI)
    task = rig.task
    step = (10.0 - 6.7) * DT
    for k in range(1, 151):
        rig.tick(0.0, 0.0, 6.7)
        assert task.integral == pytest.approx(min(k * step, 0.2), abs=1e-12), k
        assert task.command == pytest.approx(10.0 + 0.5 * 3.3 + 20.0 * task.integral, abs=1e-10)
    assert task.integral == 0.2
    assert task.command == pytest.approx(10.0 + 1.65 + 4.0, abs=1e-12)
    rig.assert_lambda(15.65)
    rig.tick(0.0, 0.0, 12.0)  # e = −2: the integral leaves the limit on the first tick
    assert task.integral == pytest.approx(0.2 - 2.0 * DT, abs=1e-15)
    for _ in range(200):
        rig.tick(0.0, 0.0, 15.0)  # e = −5
        assert -0.2 <= task.integral <= 0.2
    assert task.integral == -0.2
    assert task.command == pytest.approx(10.0 - 2.5 - 4.0, abs=1e-12)


def test_integral_runs_only_while_touching_and_on_fresh_readings():
    """No integration without contact (searching: the integral stays 0) nor on a stale reading (a NaN
    wrench or no reading at all: the last valid reading is used, the integral is frozen); a first
    reading at the threshold itself counts as touching."""
    rig = _explicit(contact_threshold=2.0, speed_limit=10.0, **PI)
    task = rig.task
    for _ in range(10):
        rig.tick(0.0, 0.0, 1.5)
        assert task.status == "searching" and task.integral == 0.0
        assert task.command == pytest.approx(10.0 + 0.5 * 8.5, abs=1e-12)  # K_I ∫e = 0
    assert _lp(1.5, 4.0) >= 2.0
    rig.tick(0.0, 0.0, 4.0)
    assert task.status == "contact" and task.integral == pytest.approx(6.0 * DT, abs=1e-15)
    for f in (math.nan, math.nan, None):  # F/T dropouts: the reading of f = 4 rides through, the integral is frozen
        rig.tick(0.0, 0.0, f)
        assert task.integral == pytest.approx(6.0 * DT, abs=1e-15)
        assert task.force == 4.0 and task.status == "contact"
        assert task.command == pytest.approx(10.0 + 0.5 * 6.0 + 20.0 * 6.0 * DT, abs=1e-12)
        assert rig.res.fallback is None or rig.res.fallback == ""
    assert rig.ctrl.rd.wrench_stale == 3
    rig.tick(0.0, 0.0, 3.0)  # fresh again
    assert task.integral == pytest.approx(6.0 * DT + 7.0 * DT, abs=1e-15)
    at_threshold = _explicit(contact_threshold=2.0, **PI)
    at_threshold.tick(0.0, 0.0, 2.0)
    assert at_threshold.task.status == "contact"
    assert at_threshold.task.integral == pytest.approx(8.0 * DT, abs=1e-15)


def test_speed_limiter_engages_on_the_speed_two_ticks_ahead_and_releases_below_70_percent():
    """No force felt: v_ahead = v + 2 dt max((v − v_prev)/dt, 0) > 0.9 v_max engages d·ẍ = k_speed (0.9 v_max
    − v), λ·d = −f (the measured force only: none), status "limited"; released once v_ahead ≤ 0.7 v_max."""
    rig = _explicit(speed_limit=0.1, k_speed=50.0, damping=50.0)
    task = rig.task
    rig.tick(0.0, 0.08, 0.0)  # first tick: no acceleration known, v_ahead = 0.08 ≤ 0.09
    assert rig.a == pytest.approx(-50.0 * 0.08, abs=1e-12)
    assert task.status == "searching" and not task.limited
    # 0.084 + 2 · 0.004 = 0.092 > 0.09 (a one-tick look-ahead, 0.088, would not engage)
    for v in (0.084, 0.08, 0.075, 0.0701):
        rig.tick(0.0, v, 0.0)
        assert rig.a == pytest.approx(50.0 * (0.09 - v), abs=1e-10), v
        assert task.status == "limited" and task.limited
        assert task.command == 0.0
        rig.assert_lambda(0.0)
        assert task.integral == 0.0
    rig.tick(0.0, 0.0699, 0.0)  # released: the explicit law again (searching)
    assert rig.a == pytest.approx(-50.0 * 0.0699, abs=1e-12)
    assert task.status == "searching" and not task.limited
    rig.tick(0.0, 0.0895, 0.0)  # from 0.0699: v_ahead = 0.0895 + 2 · 0.0196 = 0.1287 > 0.09, engaged again
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.0895), abs=1e-10)
    rig.tick(0.0, 0.0895, 0.0)  # steady at 0.0895 > 0.07: still engaged (the release is at 70 %)
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.0895), abs=1e-10)
    assert task.status == "limited"


def test_speed_limiter_releases_as_soon_as_a_force_is_felt():
    """A force felt releases the limiter at once, at any speed (latched in contact it would drive the tool
    into the surface at 0.9 v_max): status "limited" → "contact", the force law with motion damping; it
    acts again only once the contact is lost."""
    rig = _explicit(speed_limit=0.1, k_speed=50.0, damping=50.0)
    task = rig.task
    rig.tick(0.0, 0.08, 0.0)
    rig.tick(0.0, 0.084, 0.0)
    assert task.status == "limited"
    assert _lp(0.0, 5.0) >= 0.5
    rig.tick(0.0, 0.084, 5.0)  # still 0.084 > 0.07 m/s: only the force releases it
    assert task.status == "contact" and not task.limited
    assert rig.a == pytest.approx(-50.0 * 0.084, abs=1e-12)
    assert task.command == 5.0  # the ramp starts at the force felt
    for v in (0.2, 0.5, 0.5):  # fast, touching: no limiter
        rig.tick(0.0, v, 5.0)
        assert task.status == "contact" and not task.limited
        assert rig.a == pytest.approx(-50.0 * v, abs=1e-12)
    # the force lost: the contact ends after the release delay, then the limiter catches the speed again
    statuses = []
    for _ in range(40):
        rig.tick(0.0, 0.5, 0.0)
        statuses.append(task.status)
    assert statuses[0] == "contact" and statuses[-1] == "limited"
    assert set(statuses) == {"contact", "limited"}
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.5), abs=1e-12)


def test_speed_limiter_stays_off_below_90_percent_at_a_steady_speed():
    rig = _explicit(speed_limit=0.1)
    for _ in range(5):
        rig.tick(0.0, 0.0895, 0.0)
        assert rig.a == pytest.approx(-50.0 * 0.0895, abs=1e-12)
        assert rig.task.status == "searching"


def test_the_search_push_rises_over_ramp_time():
    """While searching the push f_d + K_P e rises from 0 by dt/ramp_time a tick (stepped, it would
    accelerate the tool at once); it starts from 0 again after the limiter acted."""
    rig = _explicit(ramp_time=0.2, speed_limit=10.0)
    task = rig.task
    for k in range(1, 6):
        rig.tick(0.0, 0.0, 0.0)
        assert task.status == "searching"
        assert task.command == pytest.approx(15.0 * k * DT / 0.2, abs=1e-12)
    task.speed_limit = rig.law.p["speed_limit"] = 0.1
    rig.tick(0.0, 0.2, 0.0)
    assert task.status == "limited" and task.command == 0.0
    rig.tick(0.0, 0.0, 0.0)
    assert task.status == "searching"
    assert task.command == pytest.approx(15.0 * DT / 0.2, abs=1e-12)
    for _ in range(300):
        rig.tick(0.0, 0.0, 0.0)
    assert task.command == 15.0  # the whole push once ramp_time has passed


def test_contact_search_stops_after_search_distance():
    """Without contact the search starts where the force was last lost; past search_distance of
    travel along d the task stops: status "no_contact", the stop position held with
    d·ẍ = 100 (x_stop − x) − 20 v, only the measured force fed forward (none without contact)."""
    rig = _explicit(search_distance=0.1, speed_limit=10.0, contact_threshold=0.5, ramp_time=0.0)
    task = rig.task
    for x in (0.0, 0.05, -0.02, 0.099):  # backwards travel does not count
        rig.tick(x, 0.1, 0.0)
        assert task.status == "searching"
        assert rig.a == pytest.approx(-50.0 * 0.1, abs=1e-12)
        rig.assert_lambda(10.0 + 0.5 * 10.0)  # searching: f_d + K_P e, no integral
    rig.tick(0.1005, 0.2, 0.0)  # 0.1005 m travelled: stop
    assert task.status == "no_contact" and task.integral == 0.0
    assert rig.a == pytest.approx(-20.0 * 0.2, abs=1e-12)
    rig.assert_lambda(0.0)
    rig.tick(0.12, 0.3, 0.0)
    assert task.status == "no_contact"
    assert rig.a == pytest.approx(100.0 * (0.1005 - 0.12) - 20.0 * 0.3, abs=1e-12)
    rig.assert_lambda(0.0)
    rig.tick(0.11, -0.1, 5.0)  # a force felt later does not restart the law: λ is the measured force
    assert task.status == "no_contact"
    assert rig.a == pytest.approx(100.0 * (0.1005 - 0.11) + 20.0 * 0.1, abs=1e-12)
    rig.assert_lambda(5.0)
    assert task.integral == 0.0


def _release_tick(f_lp, threshold, forces):
    """The index of the tick (of ``forces``) at which a contact with low-passed force ``f_lp`` ends:
    the 10th consecutive one with f_lp < 0.5 threshold (None: kept)."""
    below = 0
    for k, f in enumerate(forces):
        f_lp = _lp(f_lp, f)
        if f_lp >= threshold or f_lp >= 0.5 * threshold:
            below = 0
        else:
            below += 1
            if below == 10:
                return k
    return None


def test_contact_search_restarts_where_contact_was_lost():
    """The contact is lost (after the release delay) at x = 0.08; the search restarts there: it stops 0.1 m
    further, 0.1799 m from the first search start."""
    rig = _explicit(search_distance=0.1, speed_limit=10.0)
    task = rig.task
    for x in (0.0, 0.08):
        rig.tick(x, 0.0, 0.0)
    rig.tick(0.08, 0.0, 5.0)  # touched
    assert task.status == "contact"
    lost = _release_tick(_lp(0.0, 5.0), 0.5, [0.0] * 100)
    for k in range(lost + 1):
        rig.tick(0.08, 0.0, 0.0)
        assert task.status == ("searching" if k == lost else "contact"), k
    for x in (0.17, 0.1799):  # 0.0999 m from where the contact was lost (0.1799 from the start)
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
    rig.assert_lambda(0.0)
    assert rig.task.command == -rig.lam_along_d == 0.0
    rig.tick(0.11, 0.0, 5.0)
    assert rig.task.command == -rig.lam_along_d == 5.0


def test_reset_clears_the_law_state():
    """reset(): integral, status, command, force, the limiter (its latch and the previous speed), the
    search start, the contact detection (its low-pass and hold), the ramp, the latch of f_d reached
    and the tangential filter."""
    rig = _explicit(integral_limit=0.2, speed_limit=0.1, search_distance=0.1, **PI)
    task = rig.task
    for _ in range(100):
        rig.tick(0.0, 0.0, 5.0)
    assert task.integral == 0.2
    while task.status == "contact":  # the contact ends after the release delay
        rig.tick(0.0, 0.0, 0.0)
    rig.tick(0.101, 0.0, 0.0)
    assert task.status == "no_contact"
    rig.reset()
    assert (task.integral, task.status, task.command, task.force, task.limited, task.f_ref) == \
        (0.0, "contact", 0.0, 0.0, False, 0.0)
    rig.tick(0.2, 0.0, 0.0)  # the search starts again here
    assert task.status == "searching"
    rig.tick(0.29, 0.0, 0.0)
    assert task.status == "searching"
    rig.tick(0.3005, 0.0, 0.0)
    assert task.status == "no_contact"
    # the limiter's latch: engaged at 0.08 (0.084 before), off after the reset at the same 0.08
    rig.reset()
    rig.tick(0.0, 0.08, 0.0)
    rig.tick(0.0, 0.084, 0.0)
    rig.tick(0.0, 0.08, 0.0)
    assert rig.a == pytest.approx(50.0 * (0.09 - 0.08), abs=1e-10)  # limited
    rig.reset()
    rig.tick(0.0, 0.08, 0.0)
    assert rig.a == pytest.approx(-50.0 * 0.08, abs=1e-12)
    # the previous speed: 0 → 0.085 would engage (v_ahead 0.255); after a reset the first tick has no
    # acceleration, v_ahead = 0.085 ≤ 0.09
    rig.reset()
    rig.tick(0.0, 0.0, 0.0)
    rig.reset()
    rig.tick(0.0, 0.085, 0.0)
    assert rig.a == pytest.approx(-50.0 * 0.085, abs=1e-12) and task.status == "searching"
    # the contact detection: in contact, a zero reading right after a reset is no contact (no release delay)
    rig.reset()
    rig.tick(0.0, 0.0, 5.0)
    rig.reset()
    rig.tick(0.0, 0.0, 0.0)
    assert task.status == "searching"
    # the ramp: restarted from the force felt after the reset
    ramp = _explicit()
    for _ in range(50):
        ramp.tick(0.0, 0.0, 5.0)
    assert ramp.task.f_ref == pytest.approx(5.0 + 49 * 0.05, abs=1e-12)
    ramp.reset()
    ramp.tick(0.0, 0.0, 5.0)
    assert ramp.task.f_ref == 5.0 and ramp.task.command == 5.0
    # f_d reached: the integrator is restricted to the band again after a reset
    band = _explicit(ramp_time=0.05, integral_band=0.2)
    band.tick(0.0, 0.0, 12.0)  # f ≥ f_d at once: no ramp, reached
    band.tick(0.0, 0.0, 5.0)   # e = 5, outside the band (2 N), integrated: f_d was reached
    assert band.task.integral == pytest.approx(-2.0 * DT + 5.0 * DT, abs=1e-15)
    band.reset()
    band.tick(0.0, 0.0, 12.0)
    band.reset()
    band.tick(0.0, 0.0, 5.0)  # a new ramp, 5 N at 200 N/s: 25 ticks, then ramp_time (50 ticks) of the band
    for _ in range(40):
        band.tick(0.0, 0.0, 5.0)
    assert band.task.f_ref == 10.0 and band.task.integral == 0.0  # off the ramp, outside the band, not reached
    # the tangential filter: the first reading after a reset is fed forward raw
    tang = _explicit()
    tang.tick(0.0, 0.0, 5.0, tangential=(0.0, 2.0, 0.0))
    tang.tick(0.0, 0.0, 5.0, tangential=(0.0, -4.0, 1.0))
    assert tang.task.b[2] != pytest.approx(4.0, abs=1e-3)  # filtered: not the raw reading
    tang.reset()
    tang.tick(0.0, 0.0, 5.0, tangential=(0.0, -4.0, 1.0))
    tang.assert_lambda(5.0, tangential=(0.0, -4.0, 1.0))


def test_a_refused_tick_leaves_the_law_alone_and_a_new_run_keeps_it():
    """A time that goes back or is not finite is refused (ValueError) before the law runs: its state is the
    last tick's; ``ctrl.reset()`` starts a new run (t from 0 again), the task keeping its state."""
    rig = _explicit(**PI)
    for _ in range(3):
        rig.tick(0.0, 0.0, 6.0)
    integral, command = rig.task.integral, rig.task.command
    sensors = {"wrench": np.r_[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
    for t in (0.0, math.nan, math.inf):  # the last tick was at 2 dt
        with pytest.raises(ValueError):
            rig.ctrl.step(np.zeros(1), np.zeros(1), sensors, t=t)
        assert (rig.task.integral, rig.task.command) == (integral, command)
    rig.ctrl.reset()
    rig.ctrl.step(np.zeros(1), np.zeros(1), sensors, t=0.0)
    rig.f_vec = sensors["wrench"][:3]
    rig.expected = rig.law.tick(0.0, 0.0, rig.f_vec)
    rig.check()
    assert rig.task.integral == pytest.approx(integral + 8.0 * DT, abs=1e-15)


# ------------------------------------------------------------------ the contact transition
def test_the_reference_ramps_from_the_first_felt_force_to_f_d_in_ramp_time():
    """At the first contact f_ref = the force felt, then + |f_d| dt / ramp_time a tick up to f_d: the command
    starts at the force felt (not at f_d + K_P e: no step at contact) and rises by (1 + K_P) |f_d| dt /
    ramp_time a tick at a constant force; f_ref does not follow the force once the ramp started."""
    rig = _explicit(ramp_time=0.2, f_d=10.0, kp=0.5)
    task = rig.task
    for _ in range(3):
        rig.tick(0.0, 0.0, 0.0)
    assert task.status == "searching" and task.f_ref == 0.0
    rig.tick(0.0, 0.0, 4.0)
    assert task.status == "contact"
    assert task.f_ref == 4.0 and task.command == 4.0  # the ramp's start: e = 0
    commands = [task.command]
    k = 0
    while task.f_ref < 10.0:
        k += 1
        rig.tick(0.0, 0.0, 4.0)
        assert task.f_ref == pytest.approx(min(10.0, 4.0 + k * 0.05), abs=1e-9)
        commands.append(task.command)
        assert task.integral == 0.0  # not on the ramp
        assert k <= 121
    assert k in (120, 121)  # 6 N at 50 N/s: 0.12 s
    assert task.f_ref == 10.0
    assert task.command == pytest.approx(10.0 + 0.5 * 6.0, abs=1e-12)  # the ramp is over: f_r = f_d
    steps = np.diff(commands)
    assert np.all(steps > 0) and steps.max() <= 1.5 * 0.05 + 1e-9
    # a step instead (ramp_time = 0): f_d + K_P e at once, integrated (nothing to restrict it to the band)
    step = _explicit(ramp_time=0.0, f_d=10.0, kp=0.5)
    step.tick(0.0, 0.0, 4.0)
    assert step.task.command == pytest.approx(10.0 + 0.5 * 6.0 + 20.0 * 6.0 * DT, abs=1e-12)
    # the force varies during the ramp: the reference does not follow it
    vary = _explicit(ramp_time=0.2)
    for k, f in enumerate((3.0, 9.0, 1.0, 7.0)):
        vary.tick(0.0, 0.0, f)
        assert vary.task.f_ref == pytest.approx(3.0 + k * 0.05, abs=1e-12)
        assert vary.task.command == pytest.approx(vary.task.f_ref + 0.5 * (vary.task.f_ref - f), abs=1e-12)
    # a first force above f_d: no ramp, f_r = f_d (f_ref clamped to f_d)
    above = _explicit(ramp_time=0.2)
    above.tick(0.0, 0.0, 14.0)
    assert above.task.f_ref == 10.0
    assert above.task.command == pytest.approx(10.0 - 0.5 * 4.0 - 20.0 * 4.0 * DT, abs=1e-12)


def test_conditional_integration():
    """The integrator does not run on the ramp; off it, before the force first reached f_d (and for at most
    ramp_time after the ramp), only within integral_band |f_d| of the reference; once f_d was reached,
    always."""
    rig = _explicit(ramp_time=0.2, integral_band=0.2, f_d=10.0, ki=20.0)
    task = rig.task
    rig.tick(0.0, 0.0, 0.0)
    for _ in range(125):  # from 4 N: the ramp takes 120 ticks
        rig.tick(0.0, 0.0, 4.0)
        assert task.status == "contact"
    assert task.f_ref == 10.0
    assert task.integral == 0.0  # e = 6 > 2: outside the band
    rig.tick(0.0, 0.0, 8.5)  # e = 1.5 ≤ 2: integrated
    assert task.integral == pytest.approx(1.5 * DT, abs=1e-15)
    rig.tick(0.0, 0.0, 4.0)
    assert task.integral == pytest.approx(1.5 * DT, abs=1e-15)  # outside again
    rig.tick(0.0, 0.0, 10.5)  # f ≥ f_d: reached
    assert task.integral == pytest.approx(1.0 * DT, abs=1e-15)
    rig.tick(0.0, 0.0, 4.0)  # reached: outside the band, integrated
    assert task.integral == pytest.approx(7.0 * DT, abs=1e-15)
    # a force held below the band by a model error: integrated once ramp_time has passed after the ramp
    held = _explicit(ramp_time=0.05, integral_band=0.2)
    held.tick(0.0, 0.0, 4.0)
    ticks = 0
    while held.task.integral == 0.0:
        held.tick(0.0, 0.0, 4.0)
        ticks += 1
        assert ticks < 200
    assert 28 + 49 <= ticks <= 32 + 51  # the ramp (30 ticks) then ramp_time (50 ticks)
    assert held.task.integral == pytest.approx(6.0 * DT, abs=1e-15)


def test_the_command_never_pulls():
    """ff = max(0, f_r + K_P e + K_I ∫e): a force well above f_d commands no force (λ·d = 0), not a pull;
    the integrator keeps running (anti-windup clamped)."""
    rig = _explicit(kp=2.0, integral_limit=0.2, **PI)
    task = rig.task
    rig.tick(0.0, 0.0, 16.0)  # 10 − 12 − 0.12 < 0
    assert task.command == 0.0
    assert rig.lam_along_d == 0.0
    assert task.integral == pytest.approx(-6.0 * DT, abs=1e-15)
    for _ in range(50):
        rig.tick(0.0, 0.0, 40.0)
        assert task.command == 0.0 and rig.lam_along_d == 0.0
    assert task.integral == -0.2
    rig.tick(0.0, 0.0, 10.0)  # e = 0: f_d + K_I ∫e = 10 − 4 = 6
    assert task.command == pytest.approx(6.0, abs=1e-12)
    rig.tick(0.0, 0.0, 13.0)  # 10 − 6 − 4.006 < 0
    assert task.command == 0.0


def test_contact_detection_hysteresis():
    """The force is low-passed; contact begins at f_lp ≥ contact_threshold and ends only after 10
    consecutive ticks with f_lp < 0.5 contact_threshold: a single spike does not start the contact law,
    a noisy reading around the threshold does not switch the law back and forth."""
    thr = 0.5
    # a single tick of more than twice the threshold: filtered below it, still searching
    rig = _explicit(contact_threshold=thr, speed_limit=10.0)
    for _ in range(5):
        rig.tick(0.0, 0.0, 0.1)
    assert _lp(0.1, 1.2) < thr
    rig.tick(0.0, 0.0, 1.2)
    assert rig.task.status == "searching" and rig.task.f_ref == 0.0
    rig.tick(0.0, 0.0, 0.1)
    assert rig.task.status == "searching"
    # a reading alternating between 0.2 and 0.8 N (across the threshold and below half of it at every
    # tick): the contact begins at most once and is never lost
    noisy = _explicit(contact_threshold=thr, speed_limit=10.0)
    statuses = []
    for k in range(200):
        noisy.tick(0.0, 0.0, 0.8 if k % 2 else 0.2)
        statuses.append(noisy.task.status)
    changes = sum(a != b for a, b in zip(statuses, statuses[1:]))
    assert changes == 1 and statuses[-1] == "contact"
    # in contact, then the same noise: kept, the ramp carries on
    held = _explicit(contact_threshold=thr, ramp_time=0.5)
    for _ in range(5):
        held.tick(0.0, 0.0, 2.0)
    f_ref = held.task.f_ref
    for k in range(100):
        held.tick(0.0, 0.0, 0.8 if k % 2 else 0.2)
        assert held.task.status == "contact"
        assert held.task.f_ref > f_ref
        f_ref = held.task.f_ref
    # the release: at the 10th consecutive tick below half the threshold, not before
    forces = [0.0] * 40
    f_lp, lows = 2.0, []
    for f in forces:
        f_lp = _lp(f_lp, f)
        lows.append(f_lp < 0.5 * thr)
    end = _release_tick(2.0, thr, forces)
    assert sum(lows[: end + 1]) == 10 and all(lows[end - 9: end + 1])
    lost = _explicit(contact_threshold=thr)
    lost.tick(0.0, 0.0, 2.0)
    for k, f in enumerate(forces[: end + 1]):
        lost.tick(0.0, 0.0, f)
        assert lost.task.status == ("searching" if k == end else "contact"), k
    # consecutive: a rise above half the threshold (still below it) restarts the count
    forces = [0.0] * 12 + [0.45] * 10 + [0.0] * 30
    f_lp, lows = 2.0, []
    for f in forces:
        f_lp = _lp(f_lp, f)
        lows.append(f_lp < 0.5 * thr)
    cumulative = int(np.flatnonzero(np.cumsum(lows) == 10)[0])  # where a count of all the low ticks would end it
    end = _release_tick(2.0, thr, forces)
    assert 12 <= cumulative < end
    dip = _explicit(contact_threshold=thr)
    dip.tick(0.0, 0.0, 2.0)
    for k, f in enumerate(forces[: end + 1]):
        dip.tick(0.0, 0.0, f)
        assert dip.task.status == ("searching" if k == end else "contact"), k


# ------------------------------------------------------------------ the tangential feedforward
def test_the_tangential_force_is_fed_forward_low_passed():
    """λ's tangential part is −t_lp: t_lp = f_t at the first tick, then t_lp += dt/(T + dt) (f_t − t_lp)
    with f_t = f_vec − (d·f_vec) d, T = tangential_filter; T = 0 feeds the raw reading."""
    rng = np.random.default_rng(3)
    readings = [rng.normal(scale=2.0, size=3) * [0.0, 1.0, 1.0] for _ in range(30)]
    forces = rng.uniform(3.0, 12.0, size=30)
    for T in (0.02, 0.005, 0.0):
        rig = _explicit(tangential_filter=T)
        t_lp = None
        for f, t in zip(forces, readings):
            rig.tick(0.0, 0.0, f, tangential=t)
            t_lp = t if t_lp is None or T == 0.0 else t_lp + DT / (T + DT) * (t - t_lp)
            rig.assert_lambda(rig.task.command, tangential=t_lp)
    # a step of the tangential force: 1 − (T/(T + dt))^k of it after k ticks (≈ 1 − 1/e after T)
    rig = _explicit(tangential_filter=0.02)
    rig.tick(0.0, 0.0, 5.0, tangential=(0.0, 0.0, 0.0))
    for k in range(1, 21):
        rig.tick(0.0, 0.0, 5.0, tangential=(0.0, 3.0, 0.0))
        assert -rig.task.b[2] == pytest.approx(3.0 * (1.0 - (0.02 / 0.021) ** k), abs=1e-12)
    assert -rig.task.b[2] == pytest.approx(3.0 * (1.0 - math.exp(-1.0)), rel=0.02)


def test_the_tangential_filter_ignores_the_force_along_d():
    """A changing normal force leaves the tangential feedforward where it is (only f_t is filtered)."""
    d = np.array([1.0, 0.0, 0.0])
    rig = _explicit(direction=d, tangential_filter=0.02)
    for f in (5.0, 9.0, 2.0, 11.0):
        rig.tick(0.0, 0.0, f, tangential=(0.0, 1.5, -2.0))
        np.testing.assert_allclose(rig.task.b[2:], [-1.5, 2.0], atol=1e-12)


# ------------------------------------------------------------------ environment-model laws
ROBOT_DIRECTIONS = [("slider1d", X), ("cartesian2d", np.array([1.0, 0.0, 1.0]) / math.sqrt(2))]


def _speed_along(rig, v):
    """d·ẋ: slider1d ẋ = (v, 0, 0); cartesian2d (q1 vertical, q2 along x) ẋ = (v2, 0, v1)."""
    return rig.d @ (_jacobian(rig) @ np.atleast_1d(v))


@pytest.mark.parametrize("robot,direction", ROBOT_DIRECTIONS, ids=["slider1d", "cartesian2d"])
@pytest.mark.parametrize("law", ["fe", "fd"])
def test_environment_model_laws_velocity_derivative(robot, direction, law):
    """d·ẍ = (f̈_d + k_vf (ḟ_d − ḟ) + k_pf (f_d − f)) / k_e with ḟ = k_e d·ẋ; λ·d = −f (fe) or −f_d (fd), the
    tangential force fed forward through its low-pass."""
    k_e, kpf, kvf = 5000.0, 400.0, 30.0
    rig = Rig(robot, direction, law=law, k_e=k_e, kpf=kpf, kvf=kvf, derivative="velocity")
    rig.task.set_force_reference(10.0, 2.0, 50.0)
    rig.law.p.update(f_d=10.0, fdot_d=2.0, fddot_d=50.0)
    n = rig.robot.nv
    rng = np.random.default_rng(0)
    t_lp = None
    for _ in range(4):
        x, v, f = rng.uniform(-0.2, 0.2, n), rng.normal(scale=0.05, size=n), rng.uniform(0.0, 20.0)
        rig.tick(x, v, f, tangential=rng.normal(size=3))
        fdot = k_e * _speed_along(rig, v)
        a = (50.0 + kvf * (2.0 - fdot) + kpf * (10.0 - f)) / k_e
        assert rig.a == pytest.approx(a, abs=1e-12)  # J̇ v = 0 on both robots
        ff = f if law == "fe" else 10.0
        t = rig.f_vec - (rig.f_vec @ rig.d) * rig.d
        t_lp = t if t_lp is None else t_lp + DT / (0.02 + DT) * (t - t_lp)
        rig.assert_lambda(ff, tangential=t_lp)
        assert rig.task.command == pytest.approx(ff, abs=1e-12) and rig.task.status == "contact"
        np.testing.assert_allclose(rig.task.A_qdd[0], rig.d @ _jacobian(rig), atol=1e-15)


@pytest.mark.parametrize("law", ["fe", "fd"])
def test_environment_model_laws_force_derivative(law):
    """derivative="force": ḟ = (f − f_prev)/dt, 0 on the first tick, after a reset() and on a stale
    reading (the held value differences to 0); the speed does not enter."""
    k_e, kpf, kvf = 5000.0, 400.0, 30.0
    rig = Rig(law=law, k_e=k_e, kpf=kpf, kvf=kvf, derivative="force")
    rig.task.set_force_reference(10.0, 2.0, 50.0)
    rig.law.p.update(f_d=10.0, fdot_d=2.0, fddot_d=50.0)

    def expected(f, fdot):
        return (50.0 + kvf * (2.0 - fdot) + kpf * (10.0 - f)) / k_e

    rig.tick(0.0, 0.3, 8.0)
    assert rig.a == pytest.approx(expected(8.0, 0.0), abs=1e-12)
    rig.tick(0.0, 0.3, 8.3)
    assert rig.a == pytest.approx(expected(8.3, 0.3 / DT), rel=1e-9)
    rig.tick(0.0, -0.3, 7.9)
    assert rig.a == pytest.approx(expected(7.9, -0.4 / DT), rel=1e-9)
    rig.assert_lambda(7.9 if law == "fe" else 10.0)
    rig.tick(0.0, 0.3, math.nan)  # stale: f = 7.9 held
    assert rig.a == pytest.approx(expected(7.9, 0.0), abs=1e-12)
    rig.reset()
    rig.tick(0.0, 0.3, 9.0)
    assert rig.a == pytest.approx(expected(9.0, 0.0), abs=1e-12)


# ------------------------------------------------------------------ against the oracle
_SETTABLE = ("kp", "ki", "ramp_time", "integral_band", "contact_threshold", "tangential_filter", "speed_limit",
             "integral_limit")


@pytest.mark.parametrize("seed", range(8))
def test_random_runs_match_the_oracle(seed):
    """Random parameters, and runs of random segments — free motion (no force), slow or fast, noise around
    the contact threshold, pushing around f_d — with dropouts and missing readings, parameters changed
    and the law reset at random ticks: every tick's rows and state equal the oracle's (the Rig checks them)."""
    rng = np.random.default_rng(100 + seed)

    def params():
        return dict(f_d=float(rng.uniform(2.0, 15.0)), kp=float(rng.uniform(0.0, 2.0)), ki=float(rng.uniform(0.0, 30.0)),
                    ramp_time=float(rng.choice([0.0, 0.004, 0.03])), integral_band=float(rng.uniform(0.0, 1.0)),
                    contact_threshold=float(rng.uniform(0.3, 2.0)), integral_limit=float(rng.uniform(0.005, 0.05)),
                    speed_limit=float(rng.uniform(0.05, 0.3)), search_distance=float(rng.uniform(0.01, 0.05)),
                    tangential_filter=float(rng.choice([0.0, 0.003, 0.02])))

    rig = _explicit(**params())
    x, seen, k = 0.0, set(), 0
    for _ in range(30):
        mode, length = int(rng.integers(4)), int(rng.integers(5, 60))
        speed = float(rng.choice([0.02, 0.1, 0.4]))
        for _ in range(length):
            p = rig.law.p
            v = float(rng.normal(loc=speed, scale=0.3 * speed))
            x += DT * v
            f = [lambda: 0.0, lambda: float(rng.uniform(0.2, 1.8)) * p["contact_threshold"],
                 lambda: float(rng.uniform(0.5, 2.5)) * p["f_d"], lambda: float(rng.uniform(0.0, 0.4))][mode]()
            if k > 0 and rng.random() < 0.04:
                f = None if rng.random() < 0.5 else math.nan
            rig.tick(x, v, f, tangential=rng.normal(size=3))
            seen.add(rig.task.status)
            k += 1
            if rng.random() < 0.02:
                name = str(rng.choice(_SETTABLE))
                value = params()[name]
                setattr(rig.task, name, value)
                rig.law.p[name] = value
            if rng.random() < 0.005 or (rig.task.status == "no_contact" and rng.random() < 0.05):
                rig.reset()
    assert {"contact", "searching"} <= seen, seen
