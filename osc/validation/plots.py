"""PNG plots of a closed-loop log (matplotlib, no screen needed)."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_log"]


def plot_log(result, path: str) -> str:
    """Key signals of a :class:`~osc.validation.scenarios.ScenarioResult`: task errors, torques, forces, times."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = result.log
    panels = ["errors", "tau"]
    if log.surface_force.size and log.surface_force.shape[1]:
        panels.append("force")
    panels.append("time")
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.6 * len(panels)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, panel in zip(axes, panels):
        if panel == "errors":
            for name, err in log.task_errors.items():
                ax.semilogy(log.t, np.linalg.norm(err, axis=1) + 1e-12, label=name)
            ax.set_ylabel("|task error|")
            ax.legend(fontsize=7, loc="upper right")
        elif panel == "tau":
            ax.plot(log.t, log.tau, lw=0.8)
            ax.set_ylabel("τ [N·m or N]")
        elif panel == "force":
            ax.plot(log.t, log.surface_force, lw=0.8)
            ax.set_ylabel("surface force [N]")
        else:
            ax.plot(log.t, log.t_total * 1e6, lw=0.5, label="tick")
            ax.plot(log.t, log.t_solve * 1e6, lw=0.5, label="solve")
            ax.set_ylabel("time [µs]")
            ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    status = "PASS" if result.passed else "FAIL"
    fig.suptitle(f"{result.scenario}: {status}  " + ", ".join(f"{k}={m.measured:.3g}" for k, m in result.metrics.items()),
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
