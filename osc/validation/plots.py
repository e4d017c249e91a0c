"""PNG plots of a closed-loop log (matplotlib, no screen needed), as a controls engineer prints them.

* one unit per panel: positions [m], orientation errors [rad], joint errors [rad], forces [N], torques, torque
  rate [N·m/s], tick times [µs];
* the reference beside the measured signal on the same axes (dashed: reference, solid: measured, one colour
  per axis): the tracked positions of the frame-like and CoM tasks (about the reference's value at the
  start, so millimetres show beside metres), each force task's ramped reference ``f_ref``
  beside the force it measured, and MuJoCo's surface force beside the scenario's ``f_d``;
* the joint torques with the joint names, their rate against the robot interface's limit;
* phases shaded in every panel (:func:`phases`): *approach* (before the first contact with a surface),
  *contact* (a surface carries force, references still), *motion* (a reference moves), *contact + motion*;
  and the ticks a fallback answered (red: light for the relaxed QP, dark for the safe hold).
"""

from __future__ import annotations

import numpy as np

__all__ = ["phases", "plot_log", "CONTACT_FORCE"]

#: a surface force above this [N] counts as contact for the phase shading
CONTACT_FORCE = 0.5
#: a reference moving faster than this [m/s] counts as motion
MOTION_SPEED = 1e-4
#: a still period shorter than this [s] between two motions counts as motion (a reference turning back)
MIN_STILL = 0.1
_PHASE_COLOURS = {"approach": "0.85", "contact": "tab:blue", "motion": "tab:green", "contact + motion": "tab:cyan"}
_AXES = "xyz"
_COLOURS = ("tab:red", "tab:green", "tab:blue")
#: the task kinds whose errors are joint angles [rad]
_JOINT_KINDS = ("PostureTask", "JointImpedanceTask")
#: the task kinds whose error rows 3–5 are an orientation error [rad]
_ORIENTATION_KINDS = {"FrameTask": slice(3, 6), "OrientationTask": slice(0, 3), "HybridTask": slice(2, 5)}


def phases(log) -> list[tuple[float, float, str]]:
    """``(t_start, t_end, label)`` runs of the log's phases: ``approach`` until a surface first carries more than
    :data:`CONTACT_FORCE`, then ``contact`` while one does, ``motion`` while a position reference moves faster
    than :data:`MOTION_SPEED`, ``contact + motion`` for both (a run with no surface has only ``motion`` and still
    periods, which are left unshaded).

    Args:
        log: a :class:`~osc.validation.harness.Log`.
    """
    n = len(log.t)
    if n < 2:
        return []
    dt = float(np.median(np.diff(log.t)))
    f = np.asarray(log.surface_force)
    surfaces = f.ndim == 2 and f.shape[1] > 0
    contact = np.any(f > CONTACT_FORCE, axis=1) if surfaces else np.zeros(n, bool)
    moving = np.zeros(n, bool)
    for ref in getattr(log, "references", {}).values():
        if np.ndim(ref) == 2 and ref.shape[1] == 3:
            speed = np.linalg.norm(np.gradient(np.nan_to_num(ref), dt, axis=0), axis=1)
            moving |= speed > MOTION_SPEED
    moving = _fill_gaps(moving, int(round(MIN_STILL / dt)))  # a reference turning back is still in motion
    first = int(np.argmax(contact)) if contact.any() else n
    labels = np.where(contact & moving, "contact + motion", np.where(contact, "contact",
                                                                     np.where(moving, "motion", "")))
    if surfaces:
        labels[:first] = "approach"
    out, start = [], 0
    for k in range(1, n + 1):
        if k == n or labels[k] != labels[start]:
            if labels[start]:
                out.append((float(log.t[start]), float(log.t[k - 1] + dt), str(labels[start])))
            start = k
    return out


def _fill_gaps(mask: np.ndarray, width: int) -> np.ndarray:
    """``mask`` with its runs of False shorter than ``width`` ticks between two True runs set True."""
    out = mask.copy()
    k, n = 0, len(mask)
    while k < n:
        if not mask[k]:
            j = k
            while j < n and not mask[j]:
                j += 1
            if 0 < k and j < n and j - k < width:
                out[k:j] = True
            k = j
        else:
            k += 1
    return out


def _shade(ax, log, runs) -> None:
    for t0, t1, label in runs:
        ax.axvspan(t0, t1, color=_PHASE_COLOURS[label], alpha=0.12, lw=0)
    fb = getattr(log, "fallback", np.zeros(0))
    if np.size(fb) and np.any(fb):
        dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1e-3
        for level, alpha in ((1, 0.15), (2, 0.35)):
            for k in np.flatnonzero(fb == level):
                ax.axvspan(log.t[k], log.t[k] + dt, color="tab:red", alpha=alpha, lw=0)


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right", **kw)


def plot_log(result, path: str) -> str:
    """Plot the key signals of a :class:`~osc.validation.scenarios.ScenarioResult` (see the module docstring).

    Args:
        result: the scenario's result (its log, parameters and metrics; the title lists the metrics).
        path: the image file (its extension chooses the format, e.g. ``.png``, ``.pdf``, ``.svg``).

    Returns:
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = result.log
    kinds = getattr(log, "task_kinds", {}) or {}
    refs = getattr(log, "references", {}) or {}
    measured = getattr(log, "measured", {}) or {}
    positions = [n for n, r in refs.items() if np.ndim(r) == 2 and r.shape[1] == 3 and n in measured][:3]
    forces = [n for n, r in refs.items() if np.ndim(r) == 1 and n in measured]
    orient = {n: e[:, _ORIENTATION_KINDS[kinds[n]]] for n, e in log.task_errors.items()
              if kinds.get(n) in _ORIENTATION_KINDS and np.ndim(e) == 2 and e.shape[1] >= 3}
    joints = {n: e for n, e in log.task_errors.items() if kinds.get(n) in _JOINT_KINDS and np.size(e)}
    surfaces = log.surface_force.size and log.surface_force.shape[1]
    panels = [("position", n) for n in positions]
    panels += [("orientation", None)] if orient else []
    panels += [("joints", None)] if joints else []
    panels += [("force", None)] if surfaces or forces else []
    panels += [("tau", None), ("rate", None), ("time", None)]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.2 * len(panels)), sharex=True)
    axes = np.atleast_1d(axes)
    names = list(getattr(log, "joint_names", []) or [])
    runs = phases(log)
    for ax, (panel, task) in zip(axes, panels):
        if panel == "position":  # about the reference's start, so a 3 cm sway shows beside a 0.7 m height
            start = refs[task][0]
            for i in range(3):
                ax.plot(log.t, measured[task][:, i] - start[i], color=_COLOURS[i], lw=0.9, label=f"{_AXES[i]}")
                ax.plot(log.t, refs[task][:, i] - start[i], color=_COLOURS[i], lw=0.9, ls="--",
                        label=f"{_AXES[i]} reference")
            ax.set_ylabel(f"{task}\nposition − start [m]", fontsize=8)
            _legend(ax, ncol=3)
        elif panel == "orientation":
            for name, err in orient.items():
                ax.semilogy(log.t, np.linalg.norm(err, axis=1) + 1e-12, lw=0.9, label=name)
            ax.set_ylabel("|orientation error| [rad]", fontsize=8)
            _legend(ax)
        elif panel == "joints":
            for name, err in joints.items():
                ax.semilogy(log.t, np.linalg.norm(err, axis=1) + 1e-12, lw=0.9, label=name)
            ax.set_ylabel("|joint error| [rad]", fontsize=8)
            _legend(ax)
        elif panel == "force":
            for j in range(log.surface_force.shape[1] if surfaces else 0):
                ax.plot(log.t, log.surface_force[:, j], lw=0.9, label=f"f, surface {j} (MuJoCo)")
            f_d = result.params.get("f_d") if isinstance(result.params, dict) else None
            if f_d is not None and surfaces:
                ax.axhline(float(f_d), color="k", ls="--", lw=0.8, label="f_d")
            for name in forces:
                line, = ax.plot(log.t, measured[name], lw=0.7, alpha=0.8, label=f"{name} (its reading)")
                ax.plot(log.t, refs[name], color=line.get_color(), ls=":", lw=1.0, label=f"{name} f_ref")
            ax.set_ylabel("force [N]", fontsize=8)
            _legend(ax)
        elif panel == "tau":
            lines = ax.plot(log.t, log.tau, lw=0.8)
            if names and len(names) == len(lines) and len(names) <= 12:
                ax.legend(lines, names, fontsize=6, loc="upper right", ncol=2)
            ax.set_ylabel("τ [N·m or N]", fontsize=8)
        elif panel == "rate":
            dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1e-3
            rate = np.abs(np.diff(log.tau, axis=0)).max(axis=1) / dt if len(log.t) > 1 else np.zeros(0)
            ax.semilogy(log.t[1:], rate + 1e-9, lw=0.6, label="max |τ̇| over the joints")
            limit = getattr(log, "torque_rate_limit", None)
            if limit is not None:
                ax.axhline(limit, color="k", ls="--", lw=0.8, label="the robot's limit")
            ax.set_ylabel("|τ̇| [N·m/s]", fontsize=8)
            _legend(ax)
        else:
            ax.plot(log.t, log.t_total * 1e6, lw=0.5, label="tick")
            ax.plot(log.t, log.t_solve * 1e6, lw=0.5, label="solve")
            ax.set_ylabel("time [µs]", fontsize=8)
            _legend(ax)
        _shade(ax, log, runs)
    for label in dict.fromkeys(lbl for _, _, lbl in runs):  # the phases' names, once, above the first panel
        t0 = next(t for t, _, lbl in runs if lbl == label)
        axes[0].annotate(label, (t0, 1.0), xycoords=("data", "axes fraction"), fontsize=7, va="bottom",
                         color="0.3")
    axes[-1].set_xlabel("t [s]")
    status = "PASS" if result.passed else "FAIL"
    fig.suptitle(f"{result.scenario}: {status}  " + ", ".join(f"{k}={m.measured:.3g}" for k, m in result.metrics.items()),
                 fontsize=8, wrap=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
