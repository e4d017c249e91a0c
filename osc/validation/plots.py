"""PNG plots of a closed-loop log (matplotlib, no screen needed): one unit per panel, references beside the
measured signals where the scenario has them, the torque rate against the robot's limit, fallback ticks shaded."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_log"]


def _shade_fallbacks(ax, log) -> None:
    """Shade the ticks a fallback answered (relaxed QP light, safe hold darker)."""
    fb = getattr(log, "fallback", np.zeros(0))
    if not np.size(fb) or not np.any(fb):
        return
    dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1e-3
    for level, alpha in ((1, 0.15), (2, 0.35)):
        for k in np.flatnonzero(fb == level):
            ax.axvspan(log.t[k], log.t[k] + dt, color="tab:red", alpha=alpha, lw=0)


def plot_log(result, path: str) -> str:
    """Key signals of a :class:`~osc.validation.scenarios.ScenarioResult`: the frame tasks' position and
    orientation errors (m, rad) and the other tasks' errors, the surface force beside its reference ``f_d``,
    the joint torques (legend: joint names) and their rate against the robot's limit, the tick times; the
    ticks a fallback answered are shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = result.log
    kinds = getattr(log, "task_kinds", {}) or {}
    six = {n: e for n, e in log.task_errors.items()
           if kinds.get(n) == "FrameTask" and np.ndim(e) == 2 and e.shape[1] == 6}
    other = {n: e for n, e in log.task_errors.items() if n not in six and np.size(e)}
    panels = []
    if six:
        panels += ["position", "orientation"]
    if other:
        panels.append("errors")
    if log.surface_force.size and log.surface_force.shape[1]:
        panels.append("force")
    panels += ["tau", "rate", "time"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.3 * len(panels)), sharex=True)
    axes = np.atleast_1d(axes)
    names = list(getattr(log, "joint_names", []) or [])
    for ax, panel in zip(axes, panels):
        if panel in ("position", "orientation"):
            sl = slice(0, 3) if panel == "position" else slice(3, 6)
            for name, err in six.items():
                ax.semilogy(log.t, np.linalg.norm(err[:, sl], axis=1) + 1e-12, label=name)
            ax.set_ylabel("|position error| [m]" if panel == "position" else "|orientation error| [rad]")
            ax.legend(fontsize=7, loc="upper right")
        elif panel == "errors":
            for name, err in other.items():
                e = err if np.ndim(err) == 2 else err[:, None]
                ax.semilogy(log.t, np.linalg.norm(e, axis=1) + 1e-12, label=name)
            ax.set_ylabel("|task error| (its units)")
            ax.legend(fontsize=7, loc="upper right")
        elif panel == "force":
            for j in range(log.surface_force.shape[1]):
                ax.plot(log.t, log.surface_force[:, j], lw=0.8, label=f"f (surface {j})")
            f_d = result.params.get("f_d") if isinstance(result.params, dict) else None
            if f_d is not None:
                ax.axhline(float(f_d), color="k", ls="--", lw=0.8, label="f_d")
            ax.set_ylabel("normal force [N]")
            ax.legend(fontsize=7, loc="lower right")
        elif panel == "tau":
            lines = ax.plot(log.t, log.tau, lw=0.8)
            if names and len(names) == len(lines) and len(names) <= 12:
                ax.legend(lines, names, fontsize=6, loc="upper right", ncol=2)
            ax.set_ylabel("τ [N·m or N]")
        elif panel == "rate":
            dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1e-3
            rate = np.abs(np.diff(log.tau, axis=0)).max(axis=1) / dt if len(log.t) > 1 else np.zeros(0)
            ax.semilogy(log.t[1:], rate + 1e-9, lw=0.6, label="max |τ̇| over the joints")
            limit = getattr(log, "torque_rate_limit", None)
            if limit is not None:
                ax.axhline(limit, color="k", ls="--", lw=0.8, label="the robot's limit")
            ax.set_ylabel("|τ̇| [N·m/s]")
            ax.legend(fontsize=7, loc="upper right")
        else:
            ax.plot(log.t, log.t_total * 1e6, lw=0.5, label="tick")
            ax.plot(log.t, log.t_solve * 1e6, lw=0.5, label="solve")
            ax.set_ylabel("time [µs]")
            ax.legend(fontsize=7, loc="upper right")
        _shade_fallbacks(ax, log)
    axes[-1].set_xlabel("t [s]")
    status = "PASS" if result.passed else "FAIL"
    fig.suptitle(f"{result.scenario}: {status}  " + ", ".join(f"{k}={m.measured:.3g}" for k, m in result.metrics.items()),
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
