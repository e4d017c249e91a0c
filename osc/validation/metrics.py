"""Scenario metrics that several scenarios compute, each written once, from a closed-loop log
(:class:`~osc.validation.harness.Log`).

The functions return plain numbers (the measured value) unless their name is the metric's:
:func:`max_torque_ratio`, :func:`steady_force_metrics` and :func:`runaway_metrics` return
:class:`~osc.validation.scenarios.base.Metric` objects with their one pass criterion, the
same in every scenario that reports them. Masks are boolean arrays over the log's ticks
(``log.after(t)``, ``log.between(t0, t1)``, ``log.last(seconds)``); ``None`` means every tick.

Values that cannot be measured (an empty window, a robot the floor never carried) are
``nan`` or ``inf``, never a number that passes: a :class:`Metric` with a non-finite
measurement fails.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from robots import Robot
    from tasks import ForceTask

    from .harness import Log
    from .scenarios.base import Metric

__all__ = [
    "RELAXED",
    "HOLD",
    "rms",
    "torque_ratio",
    "max_torque_ratio",
    "torque_rate",
    "overshoot_tolerance",
    "force_peak_metrics",
    "max_torque_rate",
    "clipped_ticks",
    "fallback_ticks",
    "contact_lost_ticks",
    "lost_after_first_contact",
    "steady_force_metrics",
    "runaway_metrics",
    "reference_at",
    "tick_at",
    "drift",
    "rise",
    "slip",
    "supported_from",
    "supported_tick",
    "foot_slip",
    "friction_ratio",
    "non_foot_contact_ticks",
]

#: ``log.fallback`` levels (:mod:`osc.safety`): 1 the relaxed QP, 2 the safe hold
RELAXED, HOLD = 1, 2

#: share of the robot's weight the floor must carry before the contact metrics start
SUPPORTED = 0.95
GRAVITY = 9.81  # [m/s²], as the scenarios' robots' weight m g


def _ticks(values: np.ndarray, mask) -> np.ndarray:
    return values if mask is None else values[mask]


# --------------------------------------------------------------------------- generic
def rms(x: np.ndarray) -> float:
    """Root mean square over the ticks (rows) of the Euclidean norm of each row [unit of ``x``];
    ``nan`` for no rows. A 1-D ``x`` is one scalar per tick.

    Args:
        x: the logged values, one row per tick (ticks, or ticks × anything).
    """
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(x.reshape(len(x), -1) ** 2, axis=1))))


def drift(x: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Largest distance of a logged position (rows of ``x``: a vector or a scalar per tick) from
    its value at the first tick of ``mask`` [unit of ``x``, m for positions]; ``inf`` for no ticks.

    Args:
        x: the logged positions, one row per tick.
        mask: boolean mask over the ticks (the rows of ``x``); ``None``: every tick.
    """
    x = _ticks(np.asarray(x, dtype=float), mask)
    if len(x) == 0:
        return float("inf")
    d = x - x[0]
    return float(np.max(np.abs(d) if d.ndim == 1 else np.linalg.norm(d.reshape(len(d), -1), axis=1)))


def rise(z: np.ndarray) -> float:
    """Largest rise of a logged height (or of any of several, ``z``: ticks × k) above its value at
    the first tick [m]; ``inf`` for no ticks.

    Args:
        z: the logged heights [m], one row per tick (ticks, or ticks × k).
    """
    z = np.asarray(z, dtype=float)
    return float(np.max(z - z[0])) if len(z) else float("inf")


def reference_at(table: np.ndarray, log: Log, dt: float, lag: int = 0) -> np.ndarray:
    """Rows of a per-tick reference table (row ``k`` for ``t = k dt``, as
    :func:`~osc.validation.scenarios.common.reference_hook` tabulates it) at each logged tick,
    ``lag`` ticks earlier (clamped to the table): the reference the controller was given.

    Args:
        table: the reference, one row per control tick from ``t = 0``.
        log: the closed-loop log (its ``t``).
        dt: the control period [s] the table was made with.
        lag: how many ticks earlier to read (≥ 0; default 0: the tick's own row).

    Returns:
        One row of ``table`` per logged tick.
    """
    k = np.clip(np.round(log.t / dt).astype(int) - lag, 0, len(table) - 1)
    return table[k]


def tick_at(log: Log, t: float, dt: float) -> int:
    """Index of the logged tick at time ``t`` [s]; ``ValueError`` if the run ended before it.

    Args:
        log: the closed-loop log.
        t: the time [s] (from the run's start, as ``log.t``).
        dt: the control period [s].

    Returns:
        ``round(t / dt)``.

    Raises:
        ValueError: when the run ended before ``t``.
    """
    k = round(t / dt)
    if k >= len(log.t):
        raise ValueError(f"the run is too short for the metric at t = {t} s: use a duration > {t} s")
    return k


# --------------------------------------------------------------------------- torques and fallbacks
def torque_ratio(log: Log, mask: np.ndarray | None = None) -> float:
    """Largest ``max_k |τ_k| / τ_max,k`` [-] over the ticks of ``mask`` of the controller's torque
    *before* its clamp to the torque limits (``log.torque_ratio``, from ``StepResult.torque_ratio``):
    above 1 when the QP's torque broke a limit, even though the clamped ``log.tau`` never does.
    ``nan`` (a failing value) if a tick did not report it or there are no ticks.

    Args:
        log: the closed-loop log.
        mask: boolean mask over the log's ticks (``log.after(t)``, ``log.between(t0, t1)``,
            ``log.last(s)``); ``None``: every tick.
    """
    r = _ticks(np.asarray(log.torque_ratio, dtype=float), mask)
    return float(np.max(r)) if r.size else float("nan")


#: the torque ratio a saturated torque-limit row reaches within the QP's tolerance (measured: 1 + 6e-9)
TORQUE_RATIO_TOL = 1e-6


def max_torque_ratio(log: Log, mask: np.ndarray | None = None) -> Metric:
    """Metric ``max_torque_ratio``: :func:`torque_ratio` over the run (or ``mask``), pass if ≤ 1 (+ the
    tolerance :data:`TORQUE_RATIO_TOL` of a saturated limit row).

    Args:
        log: the closed-loop log.
        mask: boolean mask over the log's ticks (``log.after(t)``, ``log.between(t0, t1)``,
            ``log.last(s)``); ``None``: every tick.
    """
    from .scenarios.base import Metric

    return Metric(torque_ratio(log, mask), 1.0 + TORQUE_RATIO_TOL, 0.0, "le", "")


def torque_rate(log: Log, mask: np.ndarray | None = None, period: float | None = None) -> float:
    """Largest ``|τ_k − τ_{k−1}| / Δt`` over the joints and consecutive ticks [N·m/s or N/s] of the
    commanded torques (``log.tau``; with ``mask``, the pairs whose later tick is in it); ``nan`` for
    fewer than two ticks. ``period``: the robot interface's own period, when it checks the rate on
    each of its commands: a tick longer than it counts as ``period`` (the interface sees the step at once).

    Args:
        log: the closed-loop log.
        mask: boolean mask over the log's ticks: the pairs whose later tick is in it count; ``None``: every
            pair.
        period: the robot interface's period [s] (e.g. 1e-3 for the Panda's 1 kHz); ``None``: the ticks'
            own spacing.
    """
    tau = np.asarray(log.tau, dtype=float)
    t = np.asarray(log.t, dtype=float)
    if len(tau) < 2:
        return float("nan")
    dt = np.diff(t)
    if period is not None:
        dt = np.minimum(dt, period)
    rate = np.abs(np.diff(tau, axis=0)).max(axis=1) / dt
    if mask is not None:
        rate = rate[np.asarray(mask, dtype=bool)[1:]]
    return float(rate.max()) if rate.size else float("nan")


def max_torque_rate(log: Log, limit: float, mask: np.ndarray | None = None, period: float | None = None) -> Metric:
    """Metric ``max_torque_rate``: :func:`torque_rate` over the run, pass if ≤ ``limit`` (the robot
    interface's torque-rate limit, e.g. the Panda's 1000 N·m/s, checked every ``period``).

    Args:
        log: the closed-loop log.
        limit: the torque-rate limit [N·m/s or N/s].
        mask: as :func:`torque_rate`'s; ``None``: every pair of ticks.
        period: the robot interface's period [s], as :func:`torque_rate`'s.
    """
    from .scenarios.base import Metric

    # (a tick at the limit is |Δτ| = rate·dt to the last bit: the bound allows the rounding of the division)
    return Metric(torque_rate(log, mask, period), float(limit) * (1.0 + 1e-9), 0.0, "le", "N·m/s")


def overshoot_tolerance(f_d: float) -> float:
    """The force peak allowed above ``f_d`` from the first contact on [N]: max(2 N, 20 % of ``f_d``).

    Args:
        f_d: the desired normal force [N] (positive pushing into the surface).
    """
    return max(2.0, 0.2 * abs(f_d))


def force_peak_metrics(force: np.ndarray, f_d: float, f_max: float | None = None) -> dict[str, Metric]:
    """Metrics ``max_force`` (the largest measured force [N] of the run: before the first contact it is
    zero, so it is the peak from the first contact on) ≤ ``f_d`` + :func:`overshoot_tolerance` (and
    ≤ ``f_max`` when given), and ``overshoot`` = max_force − ``f_d`` ≤ the tolerance (``nan``, failing,
    if the surface was never touched).

    Args:
        force: a surface's normal force [N], one value per tick, positive when the robot pushes into it
            (e.g. ``log.surface_force[:, 0]``).
        f_d: the desired normal force [N].
        f_max: a hard bound on the force [N] (e.g. a task's ``f_max``), or ``None``.

    Returns:
        ``{"max_force": …, "overshoot": …}``.
    """
    from .scenarios.base import Metric

    f = np.asarray(force, dtype=float)
    peak = float(np.max(f)) if f.size else float("nan")
    tol = overshoot_tolerance(f_d)
    bound = f_d + tol if f_max is None else min(f_d + tol, float(f_max))
    touched = bool(f.size and np.any(f > 0.0))
    return {
        "max_force": Metric(peak, bound, 0.0, "le", "N"),
        "overshoot": Metric(peak - f_d if touched else float("nan"), tol, 0.0, "le", "N"),
    }


def clipped_ticks(log: Log, mask: np.ndarray | None = None) -> int:
    """Ticks [count] whose torque the controller clamped to the limits by more than its ``residual_tol``.

    Args:
        log: the closed-loop log.
        mask: boolean mask over the log's ticks (``log.after(t)``, ``log.between(t0, t1)``,
            ``log.last(s)``); ``None``: every tick.
    """
    return int(np.sum(_ticks(np.asarray(log.clipped, dtype=bool), mask)))


def fallback_ticks(log: Log, level: int = RELAXED, mask: np.ndarray | None = None) -> int:
    """Ticks [count] on a fallback of at least ``level``: :data:`RELAXED` (the relaxed QP or the safe
    hold) or :data:`HOLD` (the safe hold only).

    Args:
        log: the closed-loop log.
        level: the lowest fallback level counted: :data:`RELAXED` (1, default) or :data:`HOLD` (2).
        mask: boolean mask over the log's ticks (``log.after(t)``, ``log.between(t0, t1)``,
            ``log.last(s)``); ``None``: every tick.
    """
    return int(np.sum(_ticks(np.asarray(log.fallback), mask) >= level))


# --------------------------------------------------------------------------- contact forces
def contact_lost_ticks(force: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Ticks [count, as a float] of ``mask`` at which a surface's normal force ``force`` [N] (one
    value per tick, e.g. ``log.surface_force[:, 0]``) is not positive: no contact.

    Args:
        force: the normal force [N], one value per tick, positive when the robot pushes into the surface.
        mask: boolean mask over the ticks; ``None``: every tick.
    """
    return float(np.sum(_ticks(np.asarray(force), mask) <= 0.0))


def lost_after_first_contact(force: np.ndarray) -> float:
    """Ticks [count, as a float] without contact force after the first tick with one (every tick
    if the surface is never touched).

    Args:
        force: a surface's normal force [N], one value per tick, positive when the robot pushes into it.
    """
    force = np.asarray(force)
    touched = np.flatnonzero(force > 0.0)
    return contact_lost_ticks(force[touched[0]:]) if touched.size else float(len(force))


def steady_force_metrics(log: Log, f_d: float, average: float, oscillation_tol: float) -> dict[str, Metric]:
    """Metrics ``e_ss`` and ``oscillation`` [N] of the first surface's normal force over the last
    ``average`` seconds: ``|f_d − mean f|`` within 1 % of ``f_d``, and half its peak-to-peak
    within ``oscillation_tol · f_d`` (no sustained oscillation).

    Args:
        log: the closed-loop log (``log.surface_force[:, 0]``: the first surface's normal force [N]).
        f_d: the desired normal force [N] (positive pushing into the surface).
        average: the steady-state window, the run's last seconds [s].
        oscillation_tol: the allowed half peak-to-peak as a fraction of ``f_d`` [-].

    Returns:
        ``{"e_ss": …, "oscillation": …}``.
    """
    from .scenarios.base import Metric

    f = log.surface_force[log.last(average), 0]
    return {
        "e_ss": Metric(abs(f_d - float(np.mean(f))), 0.0, 0.01 * f_d, "abs", "N"),
        "oscillation": Metric(0.5 * float(np.max(f) - np.min(f)), 0.0, oscillation_tol * f_d, "abs", "N"),
    }


def runaway_metrics(log: Log, task: ForceTask, speed_limit: float,
                    mask: np.ndarray | None = None) -> dict[str, Metric]:
    """A force task's runaway protection with nothing to push against (the recorder's ``tool_vel``,
    the task pushing along world −z): ``max_speed`` [m/s] along the push over ``mask`` ≤
    ``speed_limit``; ``no_contact_reported`` = 1 (the task's status is ``"no_contact"`` at the
    end); ``final_speed`` [m/s] at the last tick below 1 mm/s (it stopped).

    Args:
        log: the closed-loop log, with the recorder's ``extra["tool_vel"]`` (ticks × 3, world axes [m/s]).
        task: the force task, after the run (its ``status``).
        speed_limit: the largest speed allowed along the push [m/s].
        mask: boolean mask over the log's ticks for ``max_speed``; ``None``: every tick.

    Returns:
        ``{"max_speed": …, "no_contact_reported": …, "final_speed": …}``.
    """
    from .scenarios.base import Metric

    v_push = -log.extra["tool_vel"][:, 2]
    return {
        "max_speed": Metric(float(np.max(_ticks(v_push, mask))), speed_limit, 0.0, "le", "m/s"),
        "no_contact_reported": Metric(1.0 if task.status == "no_contact" else 0.0, 1.0, 0.0, "abs", ""),
        "final_speed": Metric(float(abs(v_push[-1])), 0.0, 1e-3, "abs", "m/s"),
    }


# --------------------------------------------------------------------------- standing robots
def slip(feet_pos: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Largest horizontal displacement [m] of any foot from its position at the first tick of
    ``mask`` (pass the recorder's ``feet_slide``: sinking into MuJoCo's soft floor and a sphere
    foot's rolling are not slip).

    Args:
        feet_pos: the feet's positions [m] (ticks × feet × 3, world axes).
        mask: boolean mask over the ticks; ``None``: every tick.
    """
    P = feet_pos if mask is None else feet_pos[mask]
    return float(np.max(np.linalg.norm(P[..., :2] - P[0, :, :2], axis=-1)))


def supported_from(foot_force: np.ndarray, weight: float, fraction: float = SUPPORTED) -> int:
    """First tick at which MuJoCo's floor carries ``fraction`` of the robot's weight [N]
    (``len`` of the log if it never does).

    The models start at zero penetration, so MuJoCo's soft contacts need a few milliseconds to
    build up the weight; contact metrics (friction, slip) start there.

    Args:
        foot_force: each foot's contact force on the robot [N] (ticks × feet × 3, world axes; z up: the
            floor carrying the robot).
        weight: the robot's weight ``m g`` [N].
        fraction: the share of the weight that counts as carried [-]; default ``SUPPORTED`` (0.95).
    """
    total = foot_force[:, :, 2].sum(axis=1)
    ok = np.flatnonzero(total >= fraction * weight)
    return int(ok[0]) if ok.size else len(total)


def supported_tick(log: Log, robot: Robot) -> int:
    """:func:`supported_from` of a log (the contact recorder's ``foot_force``) and ``robot``'s weight.

    Args:
        log: the closed-loop log, with the contact recorder's ``extra["foot_force"]``.
        robot: the robot (its mass; g = 9.81 m/s²).
    """
    return supported_from(log.extra["foot_force"], robot.mass * GRAVITY)


def foot_slip(log: Log, robot: Robot, feet: list[int] | None = None) -> float:
    """Largest horizontal slide [m] of the feet (all, or the indices ``feet``; the contact
    recorder's ``feet_slide``) from the first tick at which the floor carries the weight
    (:func:`supported_from`) to the end; ``inf`` if it never does.

    Args:
        log: the closed-loop log, with the contact recorder's ``extra["feet_slide"]`` and ``"foot_force"``.
        robot: the robot (its mass).
        feet: indices of the feet to measure (in ``robot.feet`` order); ``None``: all of them.
    """
    k0 = supported_tick(log, robot)
    if k0 >= len(log.t):
        return float("inf")
    slide = log.extra["feet_slide"][k0:]
    return slip(slide if feet is None else slide[:, feet])


def friction_ratio(log: Log, robot: Robot) -> float:
    """Largest ``‖f_t‖ / f_n`` [-] of any single robot–floor contact point (the contact recorder's
    ``friction_ratio``) from the first tick at which the floor carries the weight to the end;
    ``inf`` if it never does.

    Args:
        log: the closed-loop log, with the contact recorder's ``extra["friction_ratio"]`` and
            ``"foot_force"``.
        robot: the robot (its mass).
    """
    k0 = supported_tick(log, robot)
    return float(np.max(log.extra["friction_ratio"][k0:], initial=np.inf if k0 >= len(log.t) else 0.0))


def non_foot_contact_ticks(log: Log) -> float:
    """Ticks [count, as a float] at which a robot geom other than a foot's touches the floor
    (``non_foot_contacts`` of :func:`~osc.validation.scenarios.whole_body.floor_recorder`).

    Args:
        log: the closed-loop log, with the floor recorder's ``extra["non_foot_contacts"]``.
    """
    return float(np.sum(log.extra["non_foot_contacts"] > 0))
