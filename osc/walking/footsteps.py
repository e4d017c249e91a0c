"""Footstep plans: where each foot lands and when, for a biped's walk and a quadruped's trot.

A plan is a list of :class:`Step`: a group of feet (one foot for a biped, a diagonal pair for a trot) that
leaves the ground at ``t_lift`` and lands at ``t_land`` at new placements ``(x, y, z, yaw)`` on flat ground.
Between steps every foot is on the ground (a double-support phase of ``t_double`` seconds).

The walk follows a path of constant curvature: the feet's middle advances ``step_length`` per step along
the heading ``θ``, which turns by ``turn / n`` per step, plus ``lateral`` per step sideways (to the
heading's left); each foot lands at its own offset from that middle (``±width/2`` to the side for a biped,
the four hip offsets for a quadruped), rotated by the heading. The last step brings the feet side by side
again, so the robot ends standing on all its feet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Step", "plan_walk", "plan_trot", "Placement"]

#: a foot placement on flat ground: ``(x, y, z, yaw)`` [m, m, m, rad]
Placement = tuple[float, float, float, float]


@dataclass(frozen=True)
class Step:
    """One step: the feet ``feet`` (indices into the robot's feet) swing from ``t_lift`` to ``t_land`` [s]
    and land at ``targets`` (one :data:`Placement` per foot, world frame).

    Args:
        feet: the swinging feet (indices in ``robot.feet`` order).
        targets: where each of them lands, ``(x, y, z, yaw)`` [m, m, m, rad].
        t_lift: lift-off time [s] (the end of the double-support phase before it).
        t_land: touch-down time [s].
    """

    feet: tuple[int, ...]
    targets: tuple[Placement, ...]
    t_lift: float
    t_land: float


def _yaw_of(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _check(name: str, value: float, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0):
        raise ValueError(f"{name} must be finite{' and > 0' if positive else ''}, got {value!r}")
    return value


def _plan(feet0: list[Placement], groups: list[tuple[int, ...]], *, distance: float, step_length: float,
          turn: float, lateral: float, t_start: float, t_single: float, t_double: float) -> list[Step]:
    """The common planner: ``groups`` alternate; the path's middle advances ``step_length`` per step."""
    _check("distance", distance)
    step_length = _check("step_length", step_length, positive=True)
    _check("turn", turn), _check("lateral", lateral)
    for name, v in (("t_start", t_start), ("t_single", t_single), ("t_double", t_double)):
        if not (math.isfinite(v) and v >= 0) or (name == "t_single" and v <= 0):
            raise ValueError(f"{name} must be finite and {'> 0' if name == 't_single' else '>= 0'} [s], got {v!r}")
    P = np.array([f[:2] for f in feet0], dtype=float)
    middle = P.mean(axis=0)
    yaw0 = float(np.mean([f[3] for f in feet0]))
    offsets = (_rot(-yaw0) @ (P - middle).T).T  # each foot's place about the middle, in the heading frame
    z = [f[2] for f in feet0]
    n = max(1, int(math.ceil(abs(distance) / step_length - 1e-9)))  # steps of the middle
    advance = distance / n
    d_yaw = turn / n
    steps: list[Step] = []
    t = t_start
    heading, centre = yaw0, middle.copy()
    for k in range(n + len(groups) - 1):
        moving = k < n
        if moving:  # the path's middle after this step (arc: the chord along the mid-heading)
            mid = heading + 0.5 * d_yaw
            centre = centre + _rot(mid) @ np.array([advance, lateral])
            heading = heading + d_yaw
        group = groups[k % len(groups)]
        targets = []
        for i in group:
            xy = centre + _rot(heading) @ offsets[i]
            targets.append((float(xy[0]), float(xy[1]), float(z[i]), float(heading)))
        t_lift = t + t_double
        steps.append(Step(tuple(group), tuple(targets), t_lift, t_lift + t_single))
        t = t_lift + t_single
    return steps


def plan_walk(feet0: list[Placement], *, distance: float, step_length: float = 0.15, turn: float = 0.0,
              lateral: float = 0.0, t_start: float = 0.5, t_single: float = 0.6, t_double: float = 0.2,
              first: int | None = None) -> list[Step]:
    """A biped's steps: the two feet alternate, one swinging at a time.

    Args:
        feet0: the two feet's placements at the start ``(x, y, z, yaw)`` (left, right: the robot's feet order).
        distance: how far the feet's middle goes along the path [m] (negative: backwards).
        step_length: the largest advance of the middle per step [m] (> 0): the walk takes
            ``ceil(|distance| / step_length)`` steps of equal length, plus one to bring the feet together.
        turn: the heading's change over the walk [rad] (positive: to the left).
        lateral: the middle's sideways displacement per step [m] (positive: to the heading's left).
        t_start: the time of the first double-support phase's start [s].
        t_single: the swing's duration (single support) [s], > 0.
        t_double: each double-support phase's duration [s], ≥ 0 (the contact ramps run in it).
        first: the foot that steps first (an index into ``feet0``); default: the one on the turn's (or
            the sideways motion's) outer side, else the right foot (index 1).

    Returns:
        The steps, in time order.

    Raises:
        ValueError: when a value is not finite, ``step_length`` or ``t_single`` is not > 0, or ``feet0`` does
            not hold two placements.
    """
    if len(feet0) != 2:
        raise ValueError(f"plan_walk expects the placements of two feet, got {len(feet0)}")
    if first is None:  # lead with the outer foot: the inner one would cross it on the first step
        first = 0 if (turn < 0 or lateral > 0) else 1
    if first not in (0, 1):
        raise ValueError(f"first must be 0 or 1 (a foot index), got {first!r}")
    groups = [(first,), (1 - first,)]
    return _plan(feet0, groups, distance=distance, step_length=step_length, turn=turn, lateral=lateral,
                 t_start=t_start, t_single=t_single, t_double=t_double)


def plan_trot(feet0: list[Placement], *, distance: float, step_length: float = 0.08, turn: float = 0.0,
              lateral: float = 0.0, t_start: float = 0.5, t_single: float = 0.3, t_double: float = 0.1,
              diagonals: tuple[tuple[int, int], tuple[int, int]] = ((0, 3), (1, 2))) -> list[Step]:
    """A quadruped's trot: the diagonal pairs alternate (front-left with rear-right, front-right with
    rear-left in the ``FL, FR, RL, RR`` order).

    Args:
        feet0: the four feet's placements at the start ``(x, y, z, yaw)``.
        distance: how far the feet's middle goes [m].
        step_length: the largest advance of the middle per step [m] (> 0).
        turn: the heading's change over the trot [rad].
        lateral: sideways displacement per step [m].
        t_start: the first double-support phase's start [s].
        t_single: each pair's swing [s], > 0.
        t_double: each four-feet phase [s], ≥ 0.
        diagonals: the two pairs of feet indices that swing together.

    Returns:
        The steps, in time order.

    Raises:
        ValueError: when a value is not finite, ``step_length`` or ``t_single`` is not > 0, or ``feet0`` does
            not hold four placements.
    """
    if len(feet0) != 4:
        raise ValueError(f"plan_trot expects the placements of four feet, got {len(feet0)}")
    return _plan(feet0, [tuple(diagonals[0]), tuple(diagonals[1])], distance=distance, step_length=step_length,
                 turn=turn, lateral=lateral, t_start=t_start, t_single=t_single, t_double=t_double)
