"""How the per-tick time grows with the degrees of freedom and the number of tasks and contacts.

Every point is an :func:`osc.bench.tick.bench_scenario` run (states from the stack's own MuJoCo
closed loop, replayed back to back on one pinned core). Three sweeps, all built from what the
registries hold when it runs, so new robots and scenarios join without editing this file:

``dof``
    every robot of :func:`robots.available`: a fixed-base robot gets the generic S1-like stack
    (:class:`GenericStack`: a pose task on its tool frame tracking a 5 cm circle, posture,
    torque limits); a floating-base robot (``nv > na``) is timed with a registered scenario made
    for it (``s3`` for ``talos``, else the first scenario named ``<robot>-…``) and is skipped, with
    a message, when there is none.
``tasks``
    the Panda with 1…6 pose tasks (tool frame first, then the link frames from the wrist inwards).
``contacts``
    the Panda's S1-like stack with 0…4 point contacts on link frames (3 force variables, a
    friction pyramid and normal bounds each, regularised to zero by a
    :class:`~tasks.ContactForceTask`; not rigid, as nothing in the scene touches them, so λ ≈ 0).

Plus the peers' scenarios ``s1``, ``s2``, ``s3`` where registered.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ..validation.scenarios.base import Metric, Param, Scenario, Setup

__all__ = ["GenericStack", "format_scaling", "plot_scaling", "run_scaling", "scaling_plan"]


def _link_frames(robot, exclude: str) -> list[str]:
    """One body frame per moving joint, from the tool inwards (not the tool, not fixed to the world)."""
    import pinocchio as pin

    model = robot.model
    seen, out = set(), []
    for f in reversed(list(model.frames)):
        if f.type != pin.FrameType.BODY or f.name == exclude or f.parentJoint == 0:
            continue
        if f.parentJoint in seen:
            continue
        seen.add(f.parentJoint)
        out.append(f.name)
    return out


class GenericStack(Scenario):
    """A synthetic stack for timing sweeps (not registered as a validation scenario)."""

    name = "generic-stack"
    description = "pose tasks + point contacts + posture + torque limits on any fixed-base robot"
    default_duration = 2.1
    params: ClassVar[dict] = {
        "robot": Param("panda", "", "robot name (robots.available())"),
        "n_frames": Param(1, "", "pose tasks: the tool frame, then link frames"),
        "n_contacts": Param(0, "", "point contacts on link frames (force-regularised, not rigid)"),
        "radius": Param(0.05, "m", "circle radius of the tool reference"),
        "dt": Param(1e-3, "s", "control period"),
        "substeps": Param(2, "", "MuJoCo steps per control tick"),
    }

    def setup(self, p: dict, duration: float) -> Setup:
        import pinocchio as pin

        import robots
        import tasks
        from osc.validation.scenarios.common import (
            make_controller,
            make_simulation,
            reference_hook,
        )
        from osc.validation.scenarios.panda_reach import circle_reference

        robot = robots.load(p["robot"])
        if robot.nv != robot.na:
            raise ValueError(f"GenericStack needs a fixed-base robot; {robot.name!r} has nv={robot.nv}, na={robot.na}")
        q0 = robot.q_home.copy()
        links = _link_frames(robot, robot.tool_frame)
        frames = [robot.tool_frame] + links
        if p["n_frames"] < 1 or p["n_frames"] > len(frames):
            raise ValueError(f"n_frames must be in 1..{len(frames)} for {robot.name}")
        if p["n_contacts"] < 0 or p["n_contacts"] > len(links):
            raise ValueError(f"n_contacts must be in 0..{len(links)} for {robot.name}")
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q0)
        stack = []
        frame_tasks = []
        for i, fr in enumerate(frames[: p["n_frames"]]):
            t = tasks.FrameTask(fr, kp=100.0, kd=20.0, weight=1.0 if i == 0 else 0.1, name=f"frame{i}:{fr}")
            stack.append(t)
            frame_tasks.append((t, data.oMf[robot.frame_id(fr)].copy()))
        for i, fr in enumerate(links[: p["n_contacts"]]):
            c = tasks.PointContact(fr, mu=0.5, f_max=100.0, rigid=False, name=f"contact{i}:{fr}")
            stack += [c, tasks.ContactForceTask(c, weight=1e-3, name=f"force{i}:{fr}")]
        stack += [tasks.PostureTask(kp=10.0, weight=1e-3, reference=q0), tasks.TorqueLimit()]
        ctrl = make_controller(robot, stack, p)
        for t, pose in frame_tasks:
            t.set_reference(pose)
        tool, start = frame_tasks[0]
        p0 = start.translation.copy()
        hook, _ = reference_hook(lambda t: circle_reference(t, p0, p["radius"], math.pi), duration, p["dt"],
                                 tool.set_position_reference)
        sim = make_simulation(robot, [robots.Ground()], p, q0=q0)
        return Setup(robot, ctrl, sim, hook, None)

    def evaluate(self, st: Setup, log, p: dict) -> dict:
        return {"all_solved": Metric(float(np.all(log.solved)), 1.0, 0.0, "abs", "")}


def _scenario_for(robot_name: str, registered: list[str]) -> str | None:
    if robot_name == "talos" and "s3" in registered:
        return "s3"
    for n in registered:
        if n == robot_name or n.startswith(robot_name + "-"):
            return n
    return None


def scaling_plan() -> tuple[list[dict], list[str]]:
    """The points to time and the messages for what is skipped (from the registries in force)."""
    import robots

    from ..validation.scenarios import names

    registered = names()
    plan, skipped = [], []
    for rname in robots.available():
        try:
            robot = robots.load(rname)
        except Exception as exc:  # noqa: BLE001 - a robot that cannot load here is reported, not fatal
            skipped.append(f"dof: robot {rname!r} does not load ({type(exc).__name__}: {exc})")
            continue
        if robot.nv == robot.na:
            plan.append({"sweep": "dof", "label": f"{rname} (generic S1-like)", "scenario": None,
                         "overrides": {"robot": rname}})
            continue
        sc = _scenario_for(rname, registered)
        if sc is None:
            skipped.append(f"dof: floating-base robot {rname!r} has no registered scenario "
                           f"(expected 's3' for talos or '{rname}-…'); skipped")
        else:
            plan.append({"sweep": "dof", "label": f"{rname} ({sc})", "scenario": sc, "overrides": {}})
    for k in range(1, 7):
        plan.append({"sweep": "tasks", "label": f"panda {k} pose task(s)", "scenario": None,
                     "overrides": {"robot": "panda", "n_frames": k}})
    for k in range(5):
        plan.append({"sweep": "contacts", "label": f"panda {k} contact(s)", "scenario": None,
                     "overrides": {"robot": "panda", "n_contacts": k}})
    for sc in ("s1", "s2", "s3"):
        if sc in registered:
            plan.append({"sweep": "peers", "label": sc, "scenario": sc, "overrides": {}})
        else:
            skipped.append(f"peers: scenario {sc!r} is not registered (S3 needs the floating-base talos "
                           "and a CoM task); skipped")
    return plan, skipped


def run_scaling(ticks: int = 1000, warmup: int = 100, pin_core: bool | int = True, repeat: int = 1,
                plan: list[dict] | None = None) -> dict:
    from ..validation import scenarios
    from .tick import SCHEMA, bench_scenario, machine_info

    skipped: list[str] = []
    if plan is None:
        plan, skipped = scaling_plan()
    rows = []
    registry = scenarios.base._REGISTRY
    added = GenericStack.name not in registry
    registry.setdefault(GenericStack.name, GenericStack)  # bench_scenario looks scenarios up by name
    try:
        for point in plan:
            name = point["scenario"] or GenericStack.name
            try:
                r = bench_scenario(name, ticks=ticks, warmup=warmup, overrides=point["overrides"],
                                   pin_core=pin_core, repeat=repeat, metrics=False)
            except Exception as exc:  # noqa: BLE001 - one failing point must not hide the others
                skipped.append(f"{point['sweep']}: {point['label']} failed ({type(exc).__name__}: {exc})")
                continue
            rows.append({
                "sweep": point["sweep"], "label": point["label"], "scenario": name,
                "overrides": point["overrides"], "robot": r["robot"], "stack": r["stack"], "qp_size": r["qp_size"],
                "tick_us": r["tick_us"], "solve_us": r["solve_us"], "assembly_us": r["assembly_us"],
                "model_us": r["model_us"], "iterations": r["iterations"],
            })
    finally:
        if added:
            registry.pop(GenericStack.name, None)
    return {"schema": SCHEMA, "kind": "scaling", "ticks": ticks, "warmup": warmup, "rows": rows,
            "skipped": skipped, "machine": machine_info()}


def format_scaling(res: dict) -> str:
    lines = [f"scaling: {res['ticks']} timed ticks per point (states from each stack's own MuJoCo closed loop)",
             (f"{'sweep':<9} {'stack':<28} {'nv':>3} {'tasks':>5} {'cont':>4} {'var':>4} {'eq':>3} {'in':>4} "
              f"{'median':>8} {'p99':>8} {'model':>7} {'assem':>7} {'solve':>7}")]
    for r in res["rows"]:
        q = r["qp_size"]
        lines.append(f"{r['sweep']:<9} {r['label']:<28} {r['robot']['nv']:>3} {r['stack']['tasks']:>5} "
                     f"{r['stack']['contacts']:>4} {q['variables']:>4} {q['equalities']:>3} {q['inequalities']:>4} "
                     f"{r['tick_us']['median']:8.1f} {r['tick_us']['p99']:8.1f} {r['model_us']['median']:7.1f} "
                     f"{r['assembly_us']['median']:7.1f} {r['solve_us']['median']:7.1f}")
    lines.append("µs per tick (median, p99 of the full tick; medians of model update, assembly, solve)")
    for s in res["skipped"]:
        lines.append("skipped: " + s)
    return "\n".join(lines)


def plot_scaling(res: dict, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweeps = (("dof", "degrees of freedom nv", lambda r: r["robot"]["nv"]),
              ("tasks", "number of pose tasks", lambda r: r["stack"]["tasks"] - 1),
              ("contacts", "number of point contacts", lambda r: r["stack"]["contacts"]))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (sweep, xlabel, xf) in zip(axes, sweeps):
        rows = sorted([r for r in res["rows"] if r["sweep"] == sweep], key=xf)
        if sweep == "dof":
            rows += [r for r in res["rows"] if r["sweep"] == "peers"]
        if not rows:
            ax.set_title(f"{sweep}: no data")
            continue
        x = [xf(r) for r in rows]
        for key, label in (("tick_us", "full tick"), ("solve_us", "QP solve"), ("assembly_us", "assembly"),
                           ("model_us", "model update")):
            ax.plot(x, [r[key]["median"] for r in rows], "o-" if sweep != "dof" else "o", label=label)
        ax.plot(x, [r["tick_us"]["p99"] for r in rows], "k+", label="full tick p99")
        if sweep == "dof":
            for xi, r in zip(x, rows):
                ax.annotate(r["label"].split(" ")[0], (xi, r["tick_us"]["median"]), fontsize=7)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("µs per tick (median)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
