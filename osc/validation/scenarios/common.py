"""Helpers shared by scenarios: the run parameters and what they build, the tool's start pose,
the explicit force law's parameters, what to record from MuJoCo and how to summarise it."""

from __future__ import annotations

from contextlib import contextmanager

import mujoco
import numpy as np
import pinocchio as pin

from osc.controller import Controller
from osc.validation.harness import Simulation
from osc.validation.metrics import RELAXED, clipped_ticks, fallback_ticks

from .base import NONNEGATIVE, POSITIVE, Bounds, Param

__all__ = [
    "AVERAGE",
    "DT",
    "DOWN",
    "SUBSTEPS",
    "body_velocity",
    "explicit_force_options",
    "explicit_force_params",
    "make_controller",
    "make_simulation",
    "orientation_errors",
    "reference_hook",
    "run_params",
    "solver_names",
    "timing_info",
    "tool_down_start",
    "tool_recorder",
]

# --------------------------------------------------------------------------- run parameters
DT = Param(1e-3, "s", "control period", bounds=Bounds(0.0, 0.1, low_open=True))
SUBSTEPS = Param(2, "", "MuJoCo steps per control tick", bounds=Bounds.at_least(1))
AVERAGE = Param(0.5, "s", "steady-state window: the last `average` seconds of the run", bounds=POSITIVE)


def solver_names() -> tuple:
    """The ``solver`` parameter's values: ``proxsuite`` and the installed qpsolvers backends."""
    import qpsolvers

    return ("proxsuite", *sorted(qpsolvers.available_solvers))


def run_params() -> dict:
    """``formulation``, ``solver``, ``dt``, ``substeps``: how the controller's QP is built and solved
    and how the loop is stepped (see :func:`make_controller`, :func:`make_simulation`)."""
    return {
        "formulation": Param("reduced", "", "QP formulation", ("reduced", "full")),
        "solver": Param("proxsuite", "", "proxsuite or a qpsolvers backend name", solver_names),
        "dt": DT,
        "substeps": SUBSTEPS,
    }


def contact_switching_solver(p: dict):
    """The solver of a scenario whose contacts switch (a foot lifts and lands): ProxSuite's default
    infeasibility test (1e-4) reports a false "primal infeasible" on the QP of a touch-down tick (the landing
    contact's rows appear; DAQP, quadprog and Clarabel solve the same QP to 1e-13), and its cold retry then
    runs into the tick's time budget — a relaxed fallback on one run, a solve on the next, depending on the
    machine's load. These QPs are feasible by construction: a tiny threshold, ``ProxQPSolver(eps_infeasible=
    1e-10)``. ``None`` (the scenario's ``solver`` by name) for the other backends."""
    from osc import ProxQPSolver

    return ProxQPSolver(eps_infeasible=1e-10) if p.get("solver", "proxsuite") == "proxsuite" else None


def make_controller(robot, stack, p: dict, *, rate_limit: bool = True, solver: object | None = None) -> Controller:
    """The controller of ``stack`` at the period ``p["dt"]``, with ``p``'s ``formulation`` and
    ``solver`` where the scenario has them (else the controller's defaults). A robot whose interface
    limits the torque rate (``robot.torque_rate_limit``: the Panda) gets a
    :class:`~tasks.TorqueRateLimit` in its stack unless it has one or ``rate_limit`` is false (the
    peers' stacks, kept as the peers run them). ``solver``: a solver object to use instead of the one
    ``p["solver"]`` names (a :class:`~osc.ProxQPSolver` with other settings)."""
    import tasks

    from osc.validation.faults import with_model_errors

    kw = {k: p[k] for k in ("formulation", "solver") if k in p}
    if solver is not None:  # a configured solver object for the scenario's ``solver`` name
        kw["solver"] = solver
    stack = list(stack)
    if rate_limit and getattr(robot, "torque_rate_limit", None) is not None and \
            not any(isinstance(t, tasks.TorqueRateLimit) for t in stack):
        stack.append(tasks.TorqueRateLimit())
    # the model errors of the run (MODEL_ERRORS): the controller's model only, MuJoCo simulates the true robot
    believed = with_model_errors(robot, p.get("mass_error", 0.0),
                                 p.get("payload_error", 0.0) if robot.payload is not None else 0.0,
                                 p.get("com_error", 0.0))
    observer, com_filter = p.get("observer", 0.0), p.get("com_filter", 0.0)
    return Controller(believed, stack, dt=p["dt"], disturbance_observer=observer or None,
                      com_offset_filter=com_filter or None, **kw)


#: whether the simulations built now carry the robots' visual meshes (a video is being recorded)
_VISUAL = [False]


@contextmanager
def visual_simulations():
    """Within it, :func:`make_simulation` builds MuJoCo models with the robots' visual meshes (for a video)."""
    _VISUAL[0] = True
    try:
        yield
    finally:
        _VISUAL[0] = False


def make_simulation(robot, scene, p: dict, q0=None) -> Simulation:
    """MuJoCo's ``robot`` in ``scene`` stepped at ``p["dt"]`` (with ``p["substeps"]`` physics steps
    per tick where the scenario has it, else the harness's default), from ``q0`` at rest, in the world of
    ``p``'s ``friction_scale`` and ``k_e_scale`` (:data:`.base.WORLD`,
    :func:`osc.validation.faults.scale_environment`; the factors that act on nothing in this scene are kept
    in the simulation's ``idle_knobs``)."""
    from osc.validation.faults import scale_environment

    kw = {"substeps": p["substeps"]} if "substeps" in p else {}
    sim = Simulation(robot, scene, dt=p["dt"], q0=q0, visual=_VISUAL[0], **kw)
    friction, stiffness = p.get("friction_scale", 1.0), p.get("k_e_scale", 1.0)  # (no scenario's former names)
    if friction != 1.0 or stiffness != 1.0:
        names = {"friction": "friction_scale", "stiffness": "k_e_scale"}
        sim.idle_knobs = [names[k] for k in scale_environment(sim, friction, stiffness)]
    return sim


# --------------------------------------------------------------------------- the tool
#: a tool z axis pointing down (world −z); also the task frame of the Panda's table scenarios
DOWN = np.diag([1.0, -1.0, -1.0])


def tool_down_start(robot, x: float, y: float, z: float) -> tuple[pin.SE3, np.ndarray]:
    """The tool placement at ``(x, y, z)`` [m] pointing down (:data:`DOWN`) and the posture that
    reaches it (inverse kinematics, :func:`robots.ik.solve_posture`)."""
    from robots.ik import solve_posture

    pose = pin.SE3(DOWN, np.array([x, y, z], dtype=float))
    return pose, solve_posture(robot, robot.tool_frame, pose)


def explicit_force_params(**defaults) -> dict:
    """The explicit force law's parameters, named after the :class:`~tasks.ForceTask` attributes
    they set (the force task is ``HybridTask.force``): ``force_kp`` → ``force.kp``,
    ``force_ki`` → ``force.ki``, ``force_damping`` → ``force.damping``, and ``speed_limit``,
    ``search_distance``, ``contact_threshold``, ``compensate_tangential``; ``defaults`` overrides their
    defaults."""
    p = {
        "force_kp": Param(0.5, "", "explicit force law K_P (ForceTask.kp)", bounds=NONNEGATIVE),
        "force_ki": Param(20.0, "1/s", "explicit force law K_I (ForceTask.ki)", bounds=NONNEGATIVE),
        "force_damping": Param(100.0, "1/s", "damping of the motion along the force axis (ForceTask.damping)",
                               bounds=NONNEGATIVE),
        "speed_limit": Param(0.1, "m/s", "runaway protection: max speed along the push", bounds=POSITIVE),
        "search_distance": Param(0.1, "m", "travel without contact before stopping", bounds=POSITIVE),
        "contact_threshold": Param(0.5, "N", "force that counts as contact (ForceTask.contact_threshold)",
                                   bounds=NONNEGATIVE),
        "compensate_tangential": Param(True, "", "feed the measured tangential (friction) force forward"),
        "tare": Param(0.05, "s", "time constant of the tare of the F/T reading at the start of the search "
                      "(ForceTask.tare_filter; 0: none)", bounds=NONNEGATIVE),
    }
    for k, v in defaults.items():
        p[k] = p[k].with_default(v)
    return p


def explicit_force_options(p: dict) -> dict:
    """``HybridTask(force_options=…)`` of the explicit law from :func:`explicit_force_params`."""
    return {"law": "explicit", "kp": p["force_kp"], "ki": p["force_ki"], "damping": p["force_damping"],
            "speed_limit": p["speed_limit"], "search_distance": p["search_distance"],
            "contact_threshold": p["contact_threshold"], "compensate_tangential": bool(p["compensate_tangential"]), "tare_filter": p["tare"]}


# --------------------------------------------------------------------------- references and records
def reference_hook(reference, duration: float, dt: float, apply):
    """Tabulate ``reference(t) -> (p, v, a)`` for every tick once (the planner's job, not the
    controller's) and return ``(hook, P)``: ``hook(t, ctrl)`` calls ``apply(p, v, a)`` with the
    tick's row; ``P`` holds the positions, for the metrics (:func:`osc.validation.metrics.reference_at`)."""
    n = int(round(duration / dt)) + 1
    P, V, A = (np.array(x) for x in zip(*(reference(k * dt) for k in range(n))))
    last = n - 1

    def hook(t, _ctrl):
        k = int(t / dt + 0.5)
        if k > last:
            k = last
        apply(P[k], V[k], A[k])

    return hook, P


def body_velocity(sim, body: str) -> np.ndarray:
    """Linear velocity [m/s] of ``body``'s origin, world axes (MuJoCo)."""
    out = np.zeros(6)
    mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_BODY, sim.model.body(body).id, out, 0)
    return out[3:].copy()


def tool_recorder(body: str, *, velocity: bool = False):
    """``record`` callback logging MuJoCo's own position (``tool_pos``, m) and rotation
    (``tool_rot``, flattened 3×3) of ``body`` each tick, and with ``velocity`` its linear
    velocity (``tool_vel``, m/s, world axes)."""

    def record(sim, _res):
        b = sim.data.body(body)
        out = {"tool_pos": b.xpos.copy(), "tool_rot": b.xmat.copy()}
        if velocity:
            out["tool_vel"] = body_velocity(sim, body)
        return out

    return record


def orientation_errors(rot_log: np.ndarray, R_ref: np.ndarray) -> np.ndarray:
    """Rotation-vector errors ``log₃(R_ref Rᵀ)`` [rad] for each logged (flattened 3×3) rotation."""
    return np.array([pin.log3(R_ref @ r.reshape(3, 3).T) for r in rot_log])


def timing_info(log, ctrl) -> dict:
    """Per-tick controller times from a closed-loop log [µs], the QP size and the ticks on a
    fallback or with a clamped torque (information only)."""
    t = log.t_total * 1e6
    return {
        "tick_median_us": float(np.median(t)),
        "tick_p99_us": float(np.percentile(t, 99)),
        "solve_median_us": float(np.median(log.t_solve * 1e6)),
        "qp_size": ctrl.qp_size,
        "all_solved": bool(np.all(log.solved)),
        "fallback_ticks": fallback_ticks(log, RELAXED),  # relaxed QP or safe hold (osc.safety)
        "clipped_ticks": clipped_ticks(log),  # τ clamped to the limits (see max_torque_ratio)
    }
