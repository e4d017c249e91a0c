"""Helpers shared by scenarios: what to record from MuJoCo and how to summarise it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["tool_recorder", "orientation_errors", "timing_info", "reference_hook"]


def reference_hook(reference, duration: float, dt: float, apply):
    """Tabulate ``reference(t) -> (p, v, a)`` for every tick once (the planner's job, not the
    controller's) and return ``(hook, P)``: ``hook(t, ctrl)`` calls ``apply(p, v, a)`` with the
    tick's row; ``P`` holds the positions, for the metrics."""
    n = int(round(duration / dt)) + 1
    P, V, A = (np.array(x) for x in zip(*(reference(k * dt) for k in range(n))))
    last = n - 1

    def hook(t, _ctrl):
        k = int(t / dt + 0.5)
        if k > last:
            k = last
        apply(P[k], V[k], A[k])

    return hook, P


def tool_recorder(body: str):
    """``record`` callback logging MuJoCo's own position and rotation of ``body`` each tick."""

    def record(sim, _res):
        b = sim.data.body(body)
        return {"tool_pos": b.xpos.copy(), "tool_rot": b.xmat.copy()}

    return record


def orientation_errors(rot_log: np.ndarray, R_ref: np.ndarray) -> np.ndarray:
    """Rotation-vector errors ``log₃(R_ref Rᵀ)`` [rad] for each logged (flattened 3×3) rotation."""
    return np.array([pin.log3(R_ref @ r.reshape(3, 3).T) for r in rot_log])


def timing_info(log, ctrl) -> dict:
    """Per-tick controller times from a closed-loop log [µs] and the QP size (information only)."""
    t = log.t_total * 1e6
    return {
        "tick_median_us": float(np.median(t)),
        "tick_p99_us": float(np.percentile(t, 99)),
        "solve_median_us": float(np.median(log.t_solve * 1e6)),
        "qp_size": ctrl.qp_size,
        "all_solved": bool(np.all(log.solved)),
        "fallback_ticks": int(np.sum(log.fallback > 0)),  # relaxed QP or safe hold (osc.safety)
    }
