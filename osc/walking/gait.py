"""A walk's references and contact phases, and the hook that hands them to the whole-body controller.

:class:`WalkingPattern` turns a footstep plan (:mod:`osc.walking.footsteps`) into, at every time ``t``:

* the **ZMP plan**: held under the CoM at the start, then, in each double-support phase, moved linearly
  from the centroid of the feet that carried the last swing to the centroid of those that carry the next
  (for a biped: from one foot's centre to the other's) — over the phase less its last ``t_unload`` seconds,
  in which it is held there — and to the centroid of all feet after the last step;
* the **CoM reference** ``(c, ċ, c̈)`` that realises it (the linear inverted pendulum's bounded solution,
  :func:`osc.walking.lipm.com_from_zmp`; CoM height constant);
* each foot's **placement reference**: where it stands, or, in its swing, a trajectory from its lift-off
  placement to its target: horizontal position and yaw along a quintic smoothstep, height along
  ``h · 64 s³ (1 − s)³`` — zero velocity and acceleration at lift-off and touch-down, so the foot lands at
  zero speed relative to the ground;
* the **contact phases**: a landed foot's contact force bound ramps up from zero to the robot's weight
  twice as fast as the ZMP moves onto it (``activate`` over ``(t_double − t_unload) / 2``), and a foot about to lift
  is ramped down to zero over the last ``t_unload`` seconds before its lift-off (``deactivate``), when the
  ZMP has left it and it carries almost nothing: the feet's force bounds always add up to more than the
  weight the plan puts on them (a ramp down from the full weight while the other foot's ramps up from zero
  would not), and no contact force jumps;
* the **base yaw**: the mean of the feet's yaw references;
* each foot's **load share** (:meth:`WalkingPattern.load_shares`): the part of the robot's weight the plan
  puts on it, moving with the ZMP from the old support to the new one; with the CoM plan it gives each
  contact's force reference ``w_i m (c̈ + g)``, so the force regularisation splits the horizontal force
  between the feet as their normal loads (a regulariser towards zero splits it evenly, and a foot that has
  just landed, carrying little, is pushed to its friction limit).

:class:`Walker` is the ``hook(t, controller)`` of a closed loop that writes these into the tasks (a
``CoMTask``, one ``FrameTask`` per sole or ``PositionTask`` per point foot, the contacts, an optional base
``OrientationTask``) and fires the contact switches on time. A swing starts where the foot stands: at the
start of its unloading, the foot's reference is moved by its measured offset from the plan, an offset that
fades out over the swing. The whole-body QP stays the controller; this layer only produces references.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .footsteps import Placement, Step
from .lipm import com_from_zmp, zmp_plan

if TYPE_CHECKING:
    import tasks

__all__ = ["WalkingPattern", "Walker", "smoothstep5", "swing_height"]


def smoothstep5(s):
    """``σ = 10s³ − 15s⁴ + 6s⁵`` of ``s`` (clipped to [0, 1]) with ``dσ/ds``, ``d²σ/ds²``: floats for a
    number, arrays for an array (clipped, the derivatives vanish outside [0, 1])."""
    x = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    out = x**3 * (10 - 15 * x + 6 * x * x), 30 * x * x * (1 - x) ** 2, 60 * x * (1 - x) * (1 - 2 * x)
    return tuple(float(v) for v in out) if np.ndim(s) == 0 else out


def swing_height(s):
    """``b = 64 s³ (1 − s)³`` (peak 1 at ``s = ½``; zero outside [0, 1]) with ``db/ds``, ``d²b/ds²``: zero
    velocity and acceleration at lift-off and touch-down (a profile with a nonzero acceleration there would
    step the foot's acceleration reference, hence the torques and the stance foot's force, at the switch).
    Floats for a number, arrays for an array."""
    x = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    u = 1.0 - x
    out = 64 * x**3 * u**3, 192 * x * x * u * u * (u - x), 384 * x * u * (u * u - 3 * x * u + x * x)
    return tuple(float(v) for v in out) if np.ndim(s) == 0 else out


@dataclass
class _Swing:
    t0: float
    t1: float
    start: np.ndarray  # (x, y, z, yaw)
    end: np.ndarray


def _support_knots(feet0: list[Placement], steps: list[Step], *, zmp0: np.ndarray, t_double: float,
                   t_unload: float, zmp_offsets: list[tuple[float, float]] | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[list[_Swing]], list[np.ndarray]]:
    """The support of a footstep plan, as knots of piecewise-linear profiles (the ZMP and the load shares
    move together, :class:`WalkingPattern`), and each foot's swings.

    Before each step's lift-off the double support's ``t_double − t_unload`` first seconds move the ZMP from
    where it was to the centroid of the stance feet's ZMP points and the load onto them (evenly); the last
    ``t_unload`` seconds hold both while the lifting feet unload. After the last touch-down the same move goes
    to all feet. ``zmp0`` is the ZMP at t = 0, where the load is even.

    Args:
        feet0: every foot's placement at the start, ``(x, y, z, yaw)``.
        steps: the footstep plan (:mod:`osc.walking.footsteps`).
        zmp0: the ZMP at the start [m] (world x, y).
        t_double: each double support's duration [s].
        t_unload: its last part, in which the lifting feet unload [s].
        zmp_offsets: each foot's ZMP point in its own frame ``(x, y)`` [m] (default its origin).

    Returns:
        ``(knots_t, zmp_knots, share_knots, swings, final_placements)``: the knots' times [s] (k), the ZMP
        there [m] (k × 2), each foot's load share there (k × feet), one list of swings per foot, and where each
        foot ends ``(x, y, z, yaw)``.

    Raises:
        ValueError: when a step moves a foot that does not exist.
    """
    nf = len(feet0)
    offsets = zmp_offsets or [(0.0, 0.0)] * nf
    placements = [np.array(f, dtype=float) for f in feet0]
    swings: list[list[_Swing]] = [[] for _ in range(nf)]

    def zmp_point(i: int) -> np.ndarray:
        pl = placements[i]
        c, s = math.cos(pl[3]), math.sin(pl[3])
        ox, oy = offsets[i]
        return pl[:2] + np.array([c * ox - s * oy, s * ox + c * oy])

    even = np.full(nf, 1.0 / nf)
    knots_t, knots_p, shares = [0.0], [np.asarray(zmp0, dtype=float)[:2].copy()], [even]

    def move_to(t_from: float, t_to: float, feet: list[int]) -> None:
        w = np.zeros(nf)
        w[feet] = 1.0 / len(feet)
        knots_t.extend([t_from, t_to])
        knots_p.extend([knots_p[-1], np.mean([zmp_point(i) for i in feet], axis=0)])
        shares.extend([shares[-1], w])

    for step in steps:
        for i, target in zip(step.feet, step.targets):
            if i < 0 or i >= nf:
                raise ValueError(f"a step moves foot {i}, but there are {nf} feet")
            swings[i].append(_Swing(step.t_lift, step.t_land, placements[i].copy(), np.array(target, float)))
        move_to(step.t_lift - t_double, step.t_lift - t_unload, [i for i in range(nf) if i not in step.feet])
        for i, target in zip(step.feet, step.targets):
            placements[i] = np.array(target, dtype=float)
    last = steps[-1].t_land
    move_to(last, last + t_double - t_unload, list(range(nf)))
    return np.array(knots_t), np.array(knots_p), np.array(shares), swings, placements


@dataclass
class WalkingPattern:
    """References and contact phases of a walk (see the module docstring).

    Args:
        feet0: every foot's placement at the start, ``(x, y, z, yaw)`` [m, m, m, rad] (the robot's feet order).
        steps: the footstep plan (:func:`~osc.walking.footsteps.plan_walk`, :func:`~osc.walking.footsteps.plan_trot`).
        com0: the CoM at the start [m] (world); its height is kept.
        dt: the sampling period of the CoM plan [s] (the control period).
        height: the swing's apex above the lift-off height [m].
        t_double: the double-support duration [s]; default: the gap between the plan's first two steps.
        t_unload: the last part of each double support [s] in which the lifting foot is unloaded (the ZMP is
            already on the others); default ``t_double / 4``.
        t_settle: time at rest after the last step [s].
        zmp_offsets: each foot's ZMP point in its own frame ``(x, y)`` [m] (default the foot frame's origin).
    """

    feet0: list[Placement]
    steps: list[Step]
    com0: np.ndarray
    dt: float = 1e-3
    height: float = 0.05
    t_double: float | None = None
    t_unload: float | None = None
    t_settle: float = 1.0
    zmp_offsets: list[tuple[float, float]] | None = None
    swings: list[list[_Swing]] = field(init=False)

    def __post_init__(self) -> None:
        if not self.steps:
            raise ValueError("a walking pattern needs at least one step")
        if not (math.isfinite(self.height) and self.height >= 0):
            raise ValueError(f"the swing height must be finite and >= 0 [m], got {self.height!r}")
        nf = len(self.feet0)
        self.com0 = np.asarray(self.com0, dtype=float)
        if self.t_double is None:  # the plan's own: the gap between two steps
            self.t_double = self.steps[1].t_lift - self.steps[0].t_land if len(self.steps) > 1 else 0.2
        if not (math.isfinite(self.t_double) and 0 <= self.t_double <= self.steps[0].t_lift):
            raise ValueError(f"t_double must be finite, >= 0 and at most the first lift-off time, got {self.t_double!r}")
        if self.t_unload is None:
            self.t_unload = 0.25 * self.t_double
        if not (math.isfinite(self.t_unload) and 0 <= self.t_unload < self.t_double or self.t_double == 0):
            raise ValueError(f"t_unload must be finite, >= 0 and below t_double ({self.t_double}), got {self.t_unload!r}")
        knots_t, knots_p, shares, self.swings, placements = _support_knots(
            self.feet0, self.steps, zmp0=self.com0[:2], t_double=self.t_double, t_unload=self.t_unload,
            zmp_offsets=self.zmp_offsets)
        last = self.steps[-1].t_land
        self.duration = last + self.t_double + self.t_settle
        self.final_placements = placements
        self.times = np.arange(int(round(self.duration / self.dt)) + 1) * self.dt
        self.zmp = zmp_plan(self.times, knots_t, knots_p)
        self.z_c = float(self.com0[2] - np.mean([f[2] for f in self.feet0]))
        self.c, self.cd, self.cdd, self.dcm = com_from_zmp(self.zmp, self.dt, self.z_c, self.com0[:2])
        # every reference on the time grid, once: a tick's hook then only reads rows (µs, not a Python loop)
        n = len(self.times)
        self._feet = np.stack([self._tabulate_foot(i) for i in range(nf)])
        self._swing = np.stack([self._tabulate_swing_share(i) for i in range(nf)])
        self._loads = np.column_stack([np.interp(self.times, knots_t, shares[:, i]) for i in range(nf)])
        self._base = self._feet[:, :, 9:12].mean(axis=0)
        self._com = np.column_stack([self.c, np.full(n, self.com0[2]), self.cd, np.zeros(n), self.cdd, np.zeros(n)])

    def _k(self, t: float) -> int:
        return int(min(max(round(t / self.dt), 0), len(self.times) - 1))

    def com(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The CoM reference at ``t`` [s]: position [m], velocity [m/s], acceleration [m/s²] (world)."""
        row = self._com[self._k(t)]
        return row[0:3], row[3:6], row[6:9]

    def swinging(self, foot: int, t: float) -> bool:
        """Whether ``foot`` is in a swing at ``t``."""
        return any(s.t0 <= t < s.t1 for s in self.swings[foot])

    def foot(self, foot: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
        """Foot ``foot``'s reference at ``t`` (the plan's sample nearest to it, one per ``dt``): position,
        velocity, acceleration (world) and yaw, yaw rate, yaw acceleration."""
        row = self._feet[foot, self._k(t)]
        return row[0:3], row[3:6], row[6:9], float(row[9]), float(row[10]), float(row[11])

    def _tabulate_foot(self, foot: int) -> np.ndarray:
        """Foot ``foot``'s reference on the time grid (n × 12: position, velocity, acceleration, yaw, its rate
        and acceleration): where it stands, and along each swing the profiles of the module docstring."""
        t = self.times
        out = np.zeros((len(t), 12))
        out[:, 0:3] = self.feet0[foot][:3]
        out[:, 9] = self.feet0[foot][3]
        for s in self.swings[foot]:
            out[t >= s.t1, 0:3], out[t >= s.t1, 9] = s.end[:3], s.end[3]
            on = (t >= s.t0) & (t < s.t1)
            if not np.any(on):
                continue
            T = s.t1 - s.t0
            u = (t[on] - s.t0) / T
            sig, dsig, ddsig = smoothstep5(u)
            b, db, ddb = swing_height(u)
            delta = s.end - s.start
            out[on, 0:3] = s.start[:3] + np.outer(sig, delta[:3])
            out[on, 3:6] = np.outer(dsig / T, delta[:3])
            out[on, 6:9] = np.outer(ddsig / T**2, delta[:3])
            out[on, 2] += self.height * b
            out[on, 5] += self.height * db / T
            out[on, 8] += self.height * ddb / T**2
            out[on, 9] = s.start[3] + sig * delta[3]
            out[on, 10] = dsig / T * delta[3]
            out[on, 11] = ddsig / T**2 * delta[3]
        return out

    def load_shares(self, t: float) -> np.ndarray:
        """Each foot's share of the load at ``t`` (they add up to 1): even over the feet that carry a swing,
        moved linearly to the next support over each double support, as the ZMP is."""
        return self._loads[self._k(t)]

    def swing_share(self, foot: int, t: float) -> float:
        """How much ``foot`` is swinging at ``t``, in [0, 1]: 1 in its swing, 0 in stance, and a quintic
        smoothstep between them over the unloading before the lift-off and the contact's ramp after the
        touch-down (what a foot task's weight follows, so that no task appears or vanishes in one tick)."""
        return float(self._swing[foot, self._k(t)])

    def _tabulate_swing_share(self, foot: int) -> np.ndarray:
        """:meth:`swing_share` on the time grid."""
        t = self.times
        t_act = 0.5 * (self.t_double - self.t_unload)
        share = np.zeros(len(t))
        for s in self.swings[foot]:
            unload = (t >= s.t0 - self.t_unload) & (t < s.t0)
            share[unload] = smoothstep5((t[unload] - (s.t0 - self.t_unload)) / self.t_unload)[0] \
                if self.t_unload > 0 else 1.0
            share[(t >= s.t0) & (t < s.t1)] = 1.0
            land = (t >= s.t1) & (t < s.t1 + t_act)
            share[land] = 1.0 - smoothstep5((t[land] - s.t1) / t_act)[0]
        return share

    def base_yaw(self, t: float) -> tuple[float, float, float]:
        """The base's yaw reference at ``t`` [rad] with its rate and acceleration: the mean of the feet's yaw
        references."""
        yaw = self._base[self._k(t)]
        return float(yaw[0]), float(yaw[1]), float(yaw[2])

    def stance_windows(self, foot: int) -> list[tuple[float, float]]:
        """The intervals [s] in which ``foot`` carries load with its contact fully on (between the end of the
        ramp after a touch-down and the start of the unloading before the next lift-off)."""
        out, t = [], 0.0
        for s in self.swings[foot]:
            out.append((t, s.t0 - self.t_unload))
            t = s.t1 + 0.5 * (self.t_double - self.t_unload)
        out.append((t, self.duration))
        return [(a, b) for a, b in out if b > a]

    def events(self) -> list[tuple[float, str, int, float]]:
        """The contact switches in time order: ``(t, "deactivate" | "activate", foot, ramp duration)``."""
        out = []
        for i, swings in enumerate(self.swings):
            for s in swings:
                out += [(s.t0 - self.t_unload, "deactivate", i, self.t_unload),
                        (s.t1, "activate", i, 0.5 * (self.t_double - self.t_unload))]
        return sorted(out)


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Walker:
    """The closed loop's ``hook(t, controller)`` that makes the controller walk a :class:`WalkingPattern`.

    Every tick it sets the ``CoMTask``'s reference, each foot ``FrameTask``'s placement (level, yawed;
    velocity and acceleration feed-forward), the base ``OrientationTask``'s yaw (its start roll and pitch
    kept), and ramps the contacts down before each lift-off and up after each touch-down. A foot task's
    weight is ``swing_weight`` while its foot swings and ``stance_weight`` while it stands (its reference
    is then the contact's own placement, so it adds nothing the contact does not already ask), and moves
    smoothly between the two over the contact ramps (:meth:`WalkingPattern.swing_share`).

    Args:
        pattern: the walk.
        com: the ``CoMTask``.
        feet: one ``FrameTask`` per foot (the robot's feet order), or a ``PositionTask`` for a point foot.
        contacts: one contact per foot (same order).
        weight: the robot's weight [N]: the force bound a contact ramps up to after a touch-down.
        base: the base ``OrientationTask`` (or ``None``).
        forces: one ``ContactForceTask`` per foot (or ``None``): their force references become each foot's
            load share of ``m (c̈ + g)`` (moments zero).
        swing_weight: a foot task's weight in swing.
        stance_weight: its weight in stance.
    """

    def __init__(self, pattern: WalkingPattern, com: tasks.CoMTask, feet: list[tasks.FrameTask | tasks.PositionTask],
                 contacts: list[tasks.PointContact], weight: float, base: tasks.OrientationTask | None = None,
                 swing_weight: float = 10.0, stance_weight: float = 1e-3,
                 forces: list[tasks.ContactForceTask] | None = None) -> None:
        if not (len(feet) == len(contacts) == len(pattern.feet0)):
            raise ValueError(f"one foot task and one contact per foot: {len(pattern.feet0)} feet, {len(feet)} "
                             f"tasks, {len(contacts)} contacts")
        self.pattern, self.com, self.feet, self.contacts, self.base = pattern, com, feet, contacts, base
        self.weight, self.swing_weight, self.stance_weight = float(weight), swing_weight, stance_weight
        if forces is not None and len(forces) != len(contacts):
            raise ValueError(f"one force task per foot: {len(contacts)} feet, {len(forces)} force tasks")
        self.forces = forces
        self._force_refs = [np.zeros(f.contact.dim) for f in forces] if forces is not None else []
        self._weights = [None] * len(feet)
        from tasks import PositionTask

        self._oriented = [not isinstance(t, PositionTask) for t in feet]  # a point foot: position only
        self._yaws = [None] * len(feet)
        self._base_yaw = None
        self._events = pattern.events()
        self._next = 0
        self._base_R0 = None
        # each foot's lift-off offset: (measured − planned position at the unloading's start, swing start, end)
        self._lift_offset: list[tuple[np.ndarray, float, float] | None] = [None] * len(feet)

    def _start_swing(self, i: int, t: float, ramp: float, controller: object) -> None:
        """Foot ``i`` starts unloading at ``t`` for a lift-off ``ramp`` seconds later: its reference is moved by
        where the foot stands against the plan (a stance foot drifts by millimetres: a sphere rolls, a sole
        slides), so that the unloading foot's rising task weight pulls it nowhere; the offset fades out over
        the swing (a quintic smoothstep: zero velocity and acceleration at both ends)."""
        rd = getattr(controller, "rd", None)
        swing = next((s for s in self.pattern.swings[i] if abs(s.t0 - (t + ramp)) < 1e-6), None)
        if rd is None or swing is None or controller.tick.last_t is None:
            return
        measured = np.array(rd.frame_placement(self.feet[i].frame_id).translation, dtype=float)
        self._lift_offset[i] = (measured - self.pattern.foot(i, t)[0], swing.t0, swing.t1)

    def __call__(self, t: float, controller: object) -> None:
        p = self.pattern
        while self._next < len(self._events) and self._events[self._next][0] <= t + 1e-9:
            _, kind, i, ramp = self._events[self._next]
            if kind == "deactivate":
                self.contacts[i].deactivate(t, ramp)
                self._start_swing(i, t, ramp, controller)
            else:
                contact = self.contacts[i]
                if hasattr(contact, "sole_x"):  # the landed sole's CoP bounds along its new heading
                    yaw = p.foot(i, t)[3]
                    contact.sole_x = [math.cos(yaw), math.sin(yaw), 0.0]
                contact.activate(t, ramp, force=min(self.weight, contact.f_max))
            self._next += 1
        c, cd, cdd = p.com(t)
        self.com.set_reference(c, cd, cdd)
        k = p._k(t)
        if self.forces is not None:  # the plan's force on each foot: its load share of m (c̈ + g)
            total = self.weight / 9.81 * (cdd + np.array([0.0, 0.0, 9.81]))
            for w, task, ref in zip(p._loads[k], self.forces, self._force_refs):
                ref[:3] = w * total
                task.set_reference(ref)
        for i, task in enumerate(self.feet):
            row = p._feet[i, k]
            weight = self.stance_weight + p._swing[i, k] * (self.swing_weight - self.stance_weight)
            if weight != self._weights[i]:
                task.weight = self._weights[i] = weight
            yaw = (row[9], row[10], row[11])
            if self._oriented[i] and yaw != self._yaws[i]:  # (the rotation's checks cost more than the rest: only when it turns)
                task.set_orientation_reference(_yaw_rotation(yaw[0]), [0.0, 0.0, yaw[1]], [0.0, 0.0, yaw[2]])
                self._yaws[i] = yaw
            pos, vel, acc = row[0:3], row[3:6], row[6:9]
            lift = self._lift_offset[i]
            if lift is not None:  # the swing starts where the foot is, and reaches the plan at touch-down
                e, t0, t1 = lift
                if t >= t1:
                    self._lift_offset[i] = None
                else:
                    T = t1 - t0
                    s, ds, dds = smoothstep5((t - t0) / T)
                    pos, vel, acc = pos + (1.0 - s) * e, vel - ds / T * e, acc - dds / T**2 * e
            task.set_position_reference(pos, vel, acc)
        if self.base is not None:
            if self._base_R0 is None:  # the base's start orientation without its yaw
                R = np.asarray(self.base.reference.rotation)
                self._base_R0 = _yaw_rotation(-math.atan2(R[1, 0], R[0, 0])) @ R
            yaw = p.base_yaw(t)
            if yaw != self._base_yaw:
                self.base.set_orientation_reference(_yaw_rotation(yaw[0]) @ self._base_R0, [0.0, 0.0, yaw[1]],
                                                    [0.0, 0.0, yaw[2]])
                self._base_yaw = yaw
