"""A plain-Python oracle of ForceTask's force laws (``src/qposc_core/tasks/force.cpp``), written from the
laws stated in ``tasks/force.py``'s docstring. Tests only: the library has the compiled law alone.

One :class:`ForceLaw` per task; :meth:`ForceLaw.tick` takes what the law reads at a tick — the tool's
position ``s = d·x`` and speed ``d·ẋ`` along the push direction ``d``, the wrench's force ``f_vec``
(robot on environment, world axes; the last valid reading on a dropout) and the reading's age
``stale`` (0: fresh) — and returns the law's acceleration ``a`` along ``d`` (row 0 is
``d·(J q̈) = a − d·J̇v``), the λ the rows 1–3 pin (environment on robot) and the law's state.

The explicit law (``law="explicit"``), in the order of a tick:

* after the search stopped (``"no_contact"``): hold, ``a = 100 d·(x_stop − x) − 20 d·ẋ``, ``ff = f``;
* contact detection: ``f_lp ← f`` at the first tick, then ``f_lp += dt/(T_c + dt) (f − f_lp)``
  (``T_c`` = :data:`CONTACT_FILTER`); contact begins when ``f_lp ≥ contact_threshold`` and ends at the
  10th consecutive tick with ``f_lp < 0.5 contact_threshold`` (``touching``);
* the search: it starts where the contact was lost (or at the first tick); past ``search_distance``
  of travel along ``d`` without touching the task stops: ``a = −20 d·ẋ``, ``ff = f``, integral 0;
* runaway protection while not touching: ``v_ahead = d·ẋ + 2 dt max((d·ẋ − v_prev)/dt, 0)``
  (no acceleration at the first tick), engaged above ``0.9 v_max``, released at ``≤ 0.7 v_max`` or
  once touching: ``a = k_speed (0.9 v_max − d·ẋ)``, ``ff = f`` (``"limited"``);
* not touching: integral 0, the ramp (and the settling time below) cleared;
* the ramp: at the first touching tick ``f_ref = clamp(f, 0, f_d)``, ramping iff ``ramp_time > 0``
  and ``f_ref < f_d``; each later tick while ramping ``f_ref ← min(f_d, f_ref + |f_d| dt/ramp_time)``;
  ``f_r = f_ref`` while touching and ramping, else ``f_d``; ``e = f_r − f``;
* ``reached`` latches once ``f ≥ f_d`` while touching, or once ``ramp_time`` has passed (summed
  ``dt``) touching off the ramp; the integral adds ``e dt`` only while touching, on a fresh reading,
  off the ramp and (reached or ``|e| ≤ integral_band |f_d|``); clamped to ``±integral_limit``;
* ``ff = max(0, f_r + K_P e + K_I ∫)``, ``a = −damping d·ẋ``; while searching (not touching, not
  limited) the push is scaled by a level rising ``dt/ramp_time`` a tick from 0 to 1 (1 with
  ``ramp_time = 0``), back to 0 while limited or touching.

The environment-model laws: ``a = (f̈_d + k_vf (ḟ_d − ḟ) + k_pf (f_d − f)) / k_e`` with
``ḟ = k_e d·ẋ`` or ``(f − f_prev)/dt`` (0 at the first tick); ``ff = f`` (fe) or ``f_d`` (fd).

λ (every law): ``−ff d − t_lp`` with the tangential force ``f_t = f_vec − (d·f_vec) d`` low-passed,
``t_lp ← f_t`` at the first tick (or with ``tangential_filter = 0``), else
``t_lp += dt/(T + dt) (f_t − t_lp)``; ``−ff d`` without the tangential compensation.
The row error is ``f_d − f``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the explicit law's constants (tasks/force.py; src/qposc_core/tasks/force.hpp)
HOLD_STIFFNESS = 100.0   # [1/s²]
HOLD_DAMPING = 20.0      # [1/s]
SPEED_MARGIN = 0.9       # the regulator aims at 90 % of speed_limit, engages above it
SPEED_RELEASE = 0.7      # and lets go at 70 %
CONTACT_FILTER = 0.003   # [s] the contact detection's low-pass (src/qposc_core/tasks/force.hpp kContactFilter)
CONTACT_RELEASE = 0.5    # contact ends below 50 % of contact_threshold …
RELEASE_TICKS = 10       # … for this many consecutive ticks

DEFAULTS = dict(f_d=10.0, fdot_d=0.0, fddot_d=0.0, law="explicit", kp=0.5, ki=20.0, damping=50.0,
                integral_limit=50.0, speed_limit=0.1, k_speed=50.0, search_distance=0.1, contact_threshold=0.5,
                k_e=None, kpf=400.0, kvf=30.0, derivative="velocity", compensate_tangential=True,
                tangential_filter=0.02, ramp_time=0.2, integral_band=0.2)


@dataclass
class Tick:
    """One tick of the law: the acceleration along d, the λ rows, and the task's reported state."""

    a: float
    lam: np.ndarray
    error: float
    command: float
    force: float
    status: str
    integral: float
    limited: bool
    f_ref: float


class ForceLaw:
    """The law's state and parameters; the keywords are ForceTask's (same defaults)."""

    def __init__(self, direction, dt: float, **params) -> None:
        unknown = set(params) - set(DEFAULTS)
        if unknown:
            raise TypeError(f"unknown ForceTask parameters: {sorted(unknown)}")
        self.p = {**DEFAULTS, **params}
        d = np.asarray(direction, dtype=float)
        self.d = d / np.linalg.norm(d)
        self.dt = float(dt)
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.status = "contact"
        self.limited = False
        self.search_start = None
        self.hold = None
        self.f_prev = None
        self.vel_prev = None
        self.f_lp = None
        self.in_contact = False
        self.below_ticks = 0
        self.settle_time = 0.0
        self.search_level = 0.0
        self.f_ref = 0.0
        self.has_f_ref = self.ramping = self.reached = False
        self.tangential = None
        self.command = self.force = 0.0

    # --------------------------------------------------------------------------- a tick
    def tick(self, s: float, vel: float, f_vec, stale: int = 0) -> Tick:
        p, d, dt = self.p, self.d, self.dt
        f_vec = np.asarray(f_vec, dtype=float)
        f = float(d @ f_vec)
        self.force = f
        if p["law"] == "explicit":
            a, ff = self._explicit(s, vel, f, stale)
        else:
            if p["derivative"] == "velocity":
                fdot = p["k_e"] * vel
            else:
                fdot = (f - self.f_prev) / dt if self.f_prev is not None else 0.0
            self.f_prev = f
            a = (p["fddot_d"] + p["kvf"] * (p["fdot_d"] - fdot) + p["kpf"] * (p["f_d"] - f)) / p["k_e"]
            ff = f if p["law"] == "fe" else p["f_d"]
            self.command = ff
        if p["compensate_tangential"]:
            ft = f_vec - f * d
            T = p["tangential_filter"]
            if self.tangential is None or T <= 0.0:
                self.tangential = ft.copy()
            else:
                self.tangential = self.tangential + (dt / (T + dt)) * (ft - self.tangential)
            lam = -ff * d - self.tangential
        else:
            lam = -ff * d
        return Tick(a=a, lam=lam, error=p["f_d"] - f, command=self.command, force=f, status=self.status,
                    integral=self.integral, limited=self.limited, f_ref=self.f_ref)

    def _explicit(self, s, vel, f, stale):
        p, dt = self.p, self.dt
        f_d = p["f_d"]
        if self.status == "no_contact":
            self.command = f
            return HOLD_STIFFNESS * (self.hold - s) - HOLD_DAMPING * vel, f
        # contact detection: low-pass, hysteresis, release delay
        thr = p["contact_threshold"]
        self.f_lp = f if self.f_lp is None else self.f_lp + (dt / (CONTACT_FILTER + dt)) * (f - self.f_lp)
        if self.f_lp >= thr:
            self.in_contact = True
            self.below_ticks = 0
        elif self.in_contact and self.f_lp < CONTACT_RELEASE * thr:
            self.below_ticks += 1
            if self.below_ticks >= RELEASE_TICKS:
                self.in_contact = False
        else:
            self.below_ticks = 0
        touching = self.in_contact
        # the search
        if touching:
            self.search_start = None
        elif self.search_start is None:
            self.search_start = s
        travelled = s - self.search_start if self.search_start is not None else 0.0
        if not touching and travelled > p["search_distance"]:
            self.status = "no_contact"
            self.hold = s
            self.integral = 0.0
            self.command = f
            return -HOLD_DAMPING * vel, f
        # runaway protection, only while no force is felt
        v_max = p["speed_limit"]
        acc = (vel - self.vel_prev) / dt if self.vel_prev is not None else 0.0
        self.vel_prev = vel
        v_ahead = vel + 2.0 * dt * max(acc, 0.0)
        if touching:
            self.limited = False
        elif self.limited:
            self.limited = v_ahead > SPEED_RELEASE * v_max
        else:
            self.limited = v_ahead > SPEED_MARGIN * v_max
        if not touching:
            self.integral = 0.0
            self.has_f_ref = self.ramping = self.reached = False
            self.settle_time = 0.0
        self.status = "limited" if self.limited else "contact" if touching else "searching"
        if self.limited or touching:
            self.search_level = 0.0
        if self.limited:
            self.command = f
            return p["k_speed"] * (SPEED_MARGIN * v_max - vel), f
        # the ramp of the reference from the force felt at the first contact
        if touching and not self.has_f_ref:
            self.f_ref = min(max(f, 0.0), f_d)
            self.has_f_ref = True
            self.ramping = p["ramp_time"] > 0.0 and self.f_ref < f_d
        elif self.ramping:
            self.f_ref = min(f_d, self.f_ref + abs(f_d) * dt / p["ramp_time"])
            self.ramping = self.f_ref < f_d
        f_r = self.f_ref if touching and self.ramping else f_d
        e = f_r - f
        if touching and f >= f_d:
            self.reached = True
        if touching and not self.ramping and not self.reached:  # the band holds for ramp_time after the ramp
            self.settle_time += dt
            if self.settle_time >= p["ramp_time"]:
                self.reached = True
        if touching and stale == 0 and not self.ramping and (self.reached or abs(e) <= p["integral_band"] * abs(f_d)):
            self.integral += e * dt
        lim = p["integral_limit"]
        self.integral = min(max(self.integral, -lim), lim)
        ff = max(0.0, f_r + p["kp"] * e + p["ki"] * self.integral)
        if not touching:  # the search push rises from 0 over ramp_time
            rt = p["ramp_time"]
            self.search_level = min(1.0, self.search_level + dt / rt) if rt > 0.0 else 1.0
            ff *= self.search_level
        self.command = ff
        return -p["damping"] * vel, ff
