"""Closed-loop validation in MuJoCo: the controller drives the simulated robot.

Every control tick (1 kHz by default)::

    q, v  ← MuJoCo (joint encoders: exact qpos / qvel of the robot's joints)
    hook(t, controller)            (the scenario moves its references)
    τ     ← controller.step(q, v, sensors)
    MuJoCo: ctrl ← τ (or, with ``delay = d`` ticks of actuation delay, the τ of d ticks
            earlier), then ``substeps`` physics steps (zero-order hold)

and one row is logged: time, q, v, τ, q̈ planned, every task's error, the scenario's own
MuJoCo measurements at that instant (``record``), the normal force of every compliant
surface as MuJoCo's contacts measure it at that instant, the solver status and the
per-phase times, the fallback level of the tick (0 none, 1 relaxed QP, 2 safe hold) and
whether τ was clamped. :class:`Log` saves to a ``.npz`` that ``numpy.load`` reads.

Faults are injected from outside the controller: sensor noise and dropouts through the
``sensors`` callback (:mod:`osc.validation.faults`), actuation delay with ``delay``, pushes and
surface removal from the ``hook`` (it may touch ``sim.data`` / ``sim.model``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import mujoco
import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from collections.abc import Sequence

    import tasks
    from osc import Controller
    from robots import Robot

__all__ = ["force_tasks", "task_references", "Simulation", "Log", "run_closed_loop", "resting_start", "static_torque"]


class Simulation:
    """A MuJoCo model of ``robot`` (with ``scene``) stepped at ``dt / substeps``.

    Args:
        robot: a :class:`robots.Robot` (with a description to simulate).
        scene: scene objects (:mod:`robots.scene`: ground, compliant surfaces, obstacles); default none.
        dt: control period [s]; default 1 ms.
        substeps: physics steps per control tick (MuJoCo's timestep is ``dt / substeps``), ≥ 1; default 2.
        q0: initial configuration ``(nq,)``, pinocchio convention (a floating base first, quaternion
            ``(x, y, z, w)``); default ``robot.q_home``.
        v0: initial velocity ``(nv,)``, pinocchio convention (a floating base's linear velocity in the base
            frame); default zero (at rest).
        visual: with the robot's visual meshes (for rendering; they do not collide, the dynamics are the same).

    Raises:
        ValueError: when ``substeps`` is < 1, ``dt / substeps`` is not > 0, a scene object is invalid, or the
            robot has no description to simulate.
        KeyError: when a contact sphere's (or a scene object's) body is not a body of the MuJoCo model.
    """

    def __init__(self, robot: Robot, scene: Sequence = (), *, dt: float = 1e-3, substeps: int = 2,
                 q0: np.ndarray | None = None, v0: np.ndarray | None = None, visual: bool = False) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.robot = robot
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.mj = robot.build_mujoco(scene, timestep=self.dt / self.substeps, visual=visual)
        self.model = self.mj.model
        self.data = self.mj.make_data()
        self.surfaces = [s for s in self.mj.scene if hasattr(s, "normal_force")]
        self._friction_surfaces = [s for s in self.surfaces if getattr(s, "applies_friction", False)]
        self._xfrc_friction = np.zeros((self.model.nbody, 6))
        self.reset(q0, v0)

    def reset(self, q0: np.ndarray | None = None, v0: np.ndarray | None = None) -> None:
        """Start again from ``(q0, v0)``: MuJoCo's data reset (time 0, scene at rest), the robot's state set
        and, for a fixed base, the motors holding gravity and Coriolis (as brakes would) so that the first
        F/T reading is the one of an arm at rest.

        Args:
            q0: configuration ``(nq,)``, pinocchio convention; default ``robot.q_home``.
            v0: velocity ``(nv,)``, pinocchio convention; default zero.
        """
        mujoco.mj_resetData(self.model, self.data)
        self._xfrc_friction = np.zeros((self.model.nbody, 6))
        q0 = self.robot.q_home if q0 is None else np.asarray(q0, dtype=float)
        self.mj.set_state(self.data, q0, v0)
        if not self.robot.floating_base:
            # an arm starts held (as by its brakes): the actuators hold gravity and Coriolis, so that the
            # first F/T reading is the one of an arm at rest, not of an arm in free fall under zero torque
            mujoco.mj_forward(self.model, self.data)
            self.mj.set_torque(self.data, self.data.qfrc_bias[self.mj.dof_adr].copy())
            mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """MuJoCo's simulation time [s] (0 after :meth:`reset`)."""
        return float(self.data.time)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's ``(q, v)`` now, pinocchio convention (joint encoders: exact ``qpos`` / ``qvel``)."""
        return self.mj.get_state(self.data)

    def apply(self, tau: np.ndarray) -> None:
        """Hold ``tau`` for one control period, then bring every derived quantity (body poses,
        contacts, sensors) up to date with the new state (``mj_step`` leaves them one physics
        step behind).

        Args:
            tau: joint torques [N·m] or forces [N] ``(na,)``, in ``robot.actuated_joints`` order (MuJoCo
                clamps them to the effort limits).
        """
        self.mj.set_torque(self.data, tau)
        for _ in range(self.substeps):
            if self._friction_surfaces:
                self._apply_friction()
            mujoco.mj_step(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    def _apply_friction(self) -> None:
        """Scene-side Coulomb friction (see :class:`robots.scene.CompliantSurface`), replacing the
        previous step's contribution to ``xfrc_applied`` (other users of it are left untouched)."""
        d = self.data
        d.xfrc_applied -= self._xfrc_friction
        total = np.zeros((self.model.nbody, 6))
        for s in self._friction_surfaces:
            total += s.friction_wrenches(self.model, d)
        self._xfrc_friction = total
        d.xfrc_applied += total

    def read_sensors(self, contact_wrench: bool = False) -> dict:
        """What the robot's sensors report now: the raw wrist F/T reading (sensor frame) if the robot has
        one and, with ``contact_wrench``, the feet's total wrench (:meth:`contact_wrench`: what foot F/T
        sensors or force plates measure).

        Args:
            contact_wrench: add ``"contact_wrench"`` (default ``False``).

        Returns:
            ``{"ft_force": (3,) [N], "ft_torque": (3,) [N·m]}`` (sensor frame) for a robot with a wrist
            F/T sensor, and ``"contact_wrench"`` ``(6,)``; empty for neither.
        """
        out = {}
        if self.mj.ft_adr is not None:
            f, m = self.mj.read_ft(self.data)
            out = {"ft_force": f, "ft_torque": m}
        if contact_wrench:
            out["contact_wrench"] = self.contact_wrench()
        return out

    def foot_geoms(self) -> list[np.ndarray]:
        """MuJoCo geom ids of each foot's contact spheres (in ``robot.feet`` order)."""
        if getattr(self, "_foot_geoms", None) is None:
            robot, model = self.robot, self.model
            self._foot_geoms = [
                np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"contact_sphere_{k}")
                          for k, s in enumerate(robot.contact_spheres) if s.body == (foot.body or foot.frame)],
                         dtype=int)
                for foot in robot.feet]
        return self._foot_geoms

    def contact_wrench(self) -> np.ndarray:
        """The total wrench ``[f; n]`` the environment applies on the robot through its feet's contacts now
        (MuJoCo's contact forces, world axes, moment about the world origin)."""
        feet = {int(g) for ids in self.foot_geoms() for g in ids}
        d, m = self.data, self.model
        w, f6 = np.zeros(6), np.zeros(6)
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = int(con.geom1), int(con.geom2)
            if g1 not in feet and g2 not in feet:
                continue
            mujoco.mj_contactForce(m, d, i, f6)  # contact frame (rows: normal, tangents): geom1 on geom2
            frame = con.frame.reshape(3, 3).T
            sign = 1.0 if g2 in feet else -1.0
            f, tq = sign * (frame @ f6[:3]), sign * (frame @ f6[3:])
            w[:3] += f
            w[3:] += np.cross(con.pos, f) + tq
        return w

    def surface_forces(self) -> np.ndarray:
        """Normal force on each compliant surface [N], positive pushing into it (MuJoCo contacts)."""
        return np.array([s.normal_force(self.model, self.data) for s in self.surfaces])

    def body_position(self, name: str) -> np.ndarray:
        """World position [m] of MuJoCo body ``name`` (its frame origin) now.

        Args:
            name: a MuJoCo body name (a URDF link, an MJCF body, a scene object's body).

        Returns:
            A copy ``(3,)``.

        Raises:
            KeyError: when the model has no body ``name``.
        """
        return self.data.body(name).xpos.copy()


@dataclass
class Log:
    """Per-tick record of a closed-loop run (arrays with one row per tick).

    Made by :func:`run_closed_loop`; :meth:`save` / :meth:`load` write and read it as a ``.npz``.

    Args:
        t: controller time of each tick [s].
        q: configurations (ticks × nq), pinocchio convention (a floating base first, quaternion
            ``(x, y, z, w)``), read before the tick's torque is applied.
        v: velocities (ticks × nv), pinocchio convention.
        tau: the torques the controller returned [N·m or N] (ticks × na).
        qdd: the accelerations the QP planned (ticks × nv; zero for a hold).
        task_errors: each task's error (reference − measured) by task name (ticks × the task's error size).
        surface_force: normal force on each compliant surface [N], positive when the robot pushes into it
            (ticks × surfaces; MuJoCo's contacts).
        solved: the tick's QP was solved (no fallback).
        iterations: the solver's iterations.
        t_model: time of the pinocchio pass (with the input checks) [s].
        t_assembly: time of the task rows and QP assembly [s].
        t_solve: time of the solver [s].
        t_total: time of the whole tick [s].
        extra: the scenario's own per-tick values (``record``), by name.
        fallback: fallback level of each tick: 0 none, 1 relaxed QP, 2 safe hold.
        clipped: τ was clamped to the torque limits by more than the controller's ``residual_tol``.
        torque_ratio: ``max_k |τ_k| / τ_max,k`` [-] of the controller's torque before its clamp.
        joint_names: the actuated joints' names (τ's columns).
        torque_rate_limit: the robot interface's torque-rate limit [N·m/s or N/s] (the smallest over the
            joints), or ``None``.
        task_kinds: each task's class name, by task name.
        references: each task's reference at each tick, by task name (:func:`task_references`): a position
            [m] (ticks × 3) for frame-like and CoM tasks, a force [N] (ticks,) for force tasks.
        measured: the quantity each of those tasks tracks, at each tick, in the same units (the controller's
            view: its kinematics and its force reading), so plots show the reference beside the measured signal.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    qdd: np.ndarray
    task_errors: dict[str, np.ndarray]
    surface_force: np.ndarray
    solved: np.ndarray
    iterations: np.ndarray
    t_model: np.ndarray
    t_assembly: np.ndarray
    t_solve: np.ndarray
    t_total: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    #: fallback level of each tick: 0 none, 1 relaxed QP, 2 safe hold (see osc.safety)
    fallback: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    #: τ was clamped to the torque limits by more than the controller's residual_tol
    clipped: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    #: max_k |τ_k| / τ_max,k of the controller's torque before its clamp (``StepResult.torque_ratio``)
    torque_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the actuated joints' names (τ's columns) and the robot interface's torque-rate limit (or None), for plots
    joint_names: list = field(default_factory=list)
    torque_rate_limit: float | None = None
    #: each task's class name (what its error holds: a FrameTask's is [position (m); orientation (rad)])
    task_kinds: dict = field(default_factory=dict)
    #: each task's position [m] or force [N] reference per tick, by task name (see task_references)
    references: dict[str, np.ndarray] = field(default_factory=dict)
    measured: dict[str, np.ndarray] = field(default_factory=dict)

    def save(self, path: str) -> None:
        """Write a ``.npz``; task errors are stored as ``error/<task name>``, extras as ``extra/<name>``,
        references and the tracked quantities as ``reference/<task name>`` and ``measured/<task name>``.

        ``joint_names``, ``torque_rate_limit`` and ``task_kinds`` are not stored.

        Args:
            path: the file to write (numpy adds ``.npz`` if it lacks it).
        """
        arrays = {k: getattr(self, k) for k in (
            "t", "q", "v", "tau", "qdd", "surface_force", "solved", "iterations",
            "t_model", "t_assembly", "t_solve", "t_total", "fallback", "clipped", "torque_ratio")}
        arrays.update({f"error/{k}": v for k, v in self.task_errors.items()})
        arrays.update({f"extra/{k}": v for k, v in self.extra.items()})
        arrays.update({f"reference/{k}": v for k, v in self.references.items()})
        arrays.update({f"measured/{k}": v for k, v in self.measured.items()})
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str) -> "Log":
        """Read a log :meth:`save` wrote.

        Args:
            path: the ``.npz`` file.

        Returns:
            The log (``joint_names``, ``torque_rate_limit`` and ``task_kinds`` at their defaults).

        Raises:
            FileNotFoundError: when there is no such file.
        """
        z = np.load(path)
        base = {k: z[k] for k in z.files if "/" not in k}
        errors = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("error/")}
        extra = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("extra/")}
        refs = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("reference/")}
        measured = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith("measured/")}
        return cls(task_errors=errors, extra=extra, references=refs, measured=measured, **base)

    def after(self, t0: float) -> np.ndarray:
        """Boolean mask of the ticks at or after time ``t0`` [s].

        Args:
            t0: the window's start [s] (controller time, as ``t``).
        """
        return self.t >= t0 - 1e-12

    def between(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of the ticks from ``t0`` to ``t1`` [s], both included.

        Args:
            t0: the window's start [s].
            t1: the window's end [s].
        """
        return (self.t >= t0 - 1e-12) & (self.t <= t1 + 1e-12)

    def last(self, seconds: float) -> np.ndarray:
        """Boolean mask of the ticks of the last ``seconds`` [s] of the run (a steady-state window).

        Args:
            seconds: the window's length [s], up to the last tick (included).
        """
        return self.t >= self.t[-1] - seconds


def task_references(controller: Controller) -> dict[str, tuple[np.ndarray | float, np.ndarray | float]]:
    """Each task's current reference and the quantity it tracks, by task name, for logs, plots and frames.

    ``(reference, measured)``: a world position [m] for the tasks that track one (``FrameTask``,
    ``PositionTask``: their reference's translation; ``HybridTask``, ``ImpedanceTask``, ``StiffnessTask``:
    their position reference, a ``HybridTask``'s along its free axes only; measured: the frame's origin from the
    controller's last pinocchio pass), the centre of mass [m] for a ``CoMTask`` (``c_ref`` and ``rd.com``), and a force [N] for a ``ForceTask`` and a
    ``HybridTask``'s force task (under ``"<task name>:force"``): ``f_ref``, the law's ramped reference
    along the push direction, and the force it measured along it. Other tasks have none.

    Args:
        controller: the :class:`osc.Controller` whose tasks are read (after a tick: the measured values are
            that tick's).
    """
    import pinocchio as pin

    import tasks

    rd = controller.rd
    out: dict[str, tuple] = {}
    for task in controller.tasks:
        if isinstance(task, tasks.CoMTask):
            out[task.name] = (np.array(task.c_ref, dtype=float), np.array(rd.com(), dtype=float))
        elif isinstance(task, (tasks.FrameTask, tasks.PositionTask, tasks.HybridTask, tasks.ImpedanceTask)):
            ref = task.reference
            ref = np.array(ref.translation if isinstance(ref, pin.SE3) else ref, dtype=float)
            pos = np.array(rd.frame_placement(task.frame_id).translation)
            if isinstance(task, tasks.HybridTask):  # no position reference along the force axis: the measured one
                d = np.asarray(task.force.direction, dtype=float)
                ref -= d * float(d @ (ref - pos))
            out[task.name] = (ref, pos)
    for name, force in force_tasks(controller):
        out[name] = (float(force.f_ref), float(force.force))
    return out


def force_tasks(controller: Controller) -> list[tuple[str, tasks.ForceTask]]:
    """The controller's force tasks by name: each ``ForceTask``, and each ``HybridTask``'s force task (under
    ``"<hybrid task name>:force"``).

    Args:
        controller: the :class:`osc.Controller` whose tasks are read.
    """
    import tasks

    out = []
    for task in controller.tasks:
        if isinstance(task, tasks.HybridTask):
            out.append((f"{task.name}:force", task.force))
        elif isinstance(task, tasks.ForceTask):
            out.append((task.name, task))
    return out


def run_closed_loop(
    sim: Simulation,
    controller: Controller,
    duration: float,
    *,
    hook: Callable[[float, object], None] | None = None,
    sensors: Callable[[Simulation], object] | None = None,
    record: Callable[[Simulation, object], dict] | None = None,
    progress: bool = False,
    delay: int = 0,
) -> Log:
    """Run ``controller`` on ``sim`` for ``duration`` seconds; return the :class:`Log`.

    The controller's time starts at 0, or goes on from its last tick when it has run before (a phased run).

    Args:
        sim: the simulation, from its current state (it is not reset).
        controller: the controller (:class:`osc.Controller`) of ``sim.robot``.
        duration: the run's length [s], > 0: ``round(duration / sim.dt)`` ticks.
        hook: ``hook(t, controller)`` before each tick (move references, switch tasks).
        sensors: ``sensors(sim)`` → the ``sensors`` argument of ``controller.step``; default:
            ``sim.read_sensors()`` (the wrist F/T reading) when the robot has a sensor and a
            task uses the measured wrench (``controller.needs_wrench``).
        record: ``record(sim, result)`` → dict of extra per-tick values to log.
        progress: show a progress bar on stderr (tqdm).
        delay: actuation delay [ticks]: the motors receive the τ computed ``delay`` ticks
            earlier (during the first ``delay`` ticks, the first τ). ``log.tau`` is what the
            controller returned at each tick.

    Returns:
        The per-tick log.

    Raises:
        ValueError: when ``duration`` is not > 0 or ``delay`` is not a whole number ≥ 0 (and whatever
            ``controller.step`` refuses: a non-finite state).
    """
    if not duration > 0:
        raise ValueError(f"duration must be > 0 [s], got {duration!r}")
    if int(delay) != delay or delay < 0:
        raise ValueError(f"delay must be a whole number of ticks >= 0, got {delay!r}")
    delay = int(delay)
    robot = sim.robot
    n = int(round(duration / sim.dt))
    task_names = [t.name for t in controller.tasks]
    log = Log(
        t=np.zeros(n), q=np.zeros((n, robot.nq)), v=np.zeros((n, robot.nv)),
        tau=np.zeros((n, robot.na)), qdd=np.zeros((n, robot.nv)),
        task_errors={},
        surface_force=np.zeros((n, len(sim.surfaces))), solved=np.zeros(n, dtype=bool),
        iterations=np.zeros(n, dtype=int), t_model=np.zeros(n), t_assembly=np.zeros(n),
        t_solve=np.zeros(n), t_total=np.zeros(n),
        fallback=np.zeros(n, dtype=int), clipped=np.zeros(n, dtype=bool), torque_ratio=np.zeros(n),
        joint_names=list(robot.actuated_joints),
        task_kinds={t.name: type(t).__name__ for t in controller.tasks},
        torque_rate_limit=(None if getattr(robot, "torque_rate_limit", None) is None
                           else float(np.min(robot.torque_rate_limit))),
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, file=sys.stderr, unit="tick", leave=False, mininterval=0.25)
    if sensors is None and sim.mj.ft_adr is not None and getattr(controller, "needs_wrench", False):
        sensors = Simulation.read_sensors
    # the controller's time: from 0, or on from its last tick when it has run before (a phased run)
    tick = getattr(controller, "tick", None)
    t0 = tick.next_t if tick is not None and tick.last_t is not None else 0.0
    t_start = sim.time
    for k in range(n):
        t = t0 + (sim.time - t_start)
        q, v = sim.state()
        if hook is not None:
            hook(t, controller)
        tau, res = controller.step(q, v, sensors(sim) if sensors is not None else None, t=t)
        log.t[k] = t
        log.q[k] = q
        log.v[k] = v
        log.tau[k] = tau
        log.qdd[k] = res.qdd
        if k == 0:  # an error's size is the task's own (not always its number of rows)
            for name in task_names:
                log.task_errors[name] = np.zeros((n,) + np.shape(res.task_errors[name]))
        for name in task_names:
            log.task_errors[name][k] = res.task_errors[name]
        for name, (ref, measured) in task_references(controller).items():
            if name not in log.references:
                log.references[name] = np.full((n,) + np.shape(ref), np.nan)
                log.measured[name] = np.full((n,) + np.shape(ref), np.nan)
            log.references[name][k] = ref
            log.measured[name][k] = measured
        log.solved[k] = res.solved
        log.iterations[k] = res.iterations
        log.t_model[k] = res.t_model
        log.t_assembly[k] = res.t_assembly
        log.t_solve[k] = res.t_solve
        log.t_total[k] = res.t_total
        fb = getattr(res, "fallback", None)
        log.fallback[k] = 0 if fb is None else (1 if fb.startswith("relaxed") else 2)
        log.clipped[k] = bool(getattr(res, "clipped", False))
        log.torque_ratio[k] = getattr(res, "torque_ratio", np.nan)
        if record is not None:  # MuJoCo's own measurements at the same instant as q, v
            for key, value in record(sim, res).items():
                if key not in log.extra:
                    log.extra[key] = np.zeros((n,) + np.shape(value))
                log.extra[key][k] = value
        if sim.surfaces:  # contact forces at this instant (under the previous tick's τ)
            log.surface_force[k] = sim.surface_forces()
        if delay:
            sim.apply(log.tau[k - delay] if k >= delay else log.tau[0])
        else:
            sim.apply(tau)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return log


def static_torque(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Joint torques holding ``robot`` at rest at ``q`` on all its feet: the minimum-norm feet
    wrenches ``λ`` balancing the base rows (``J_uᵀ λ = g_u``), then ``τ = (g − J_cᵀ λ)_a``.

    Args:
        robot: a floating-base robot with feet (a surface foot carries a 6-D wrench, a point foot a force;
            world axes at the foot frame, environment on robot).
        q: the configuration ``(nq,)``, pinocchio convention.

    Returns:
        The torques [N·m or N] ``(na,)``, in ``robot.actuated_joints`` order.
    """
    m = robot.model
    d = m.createData()
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    g = pin.computeGeneralizedGravity(m, d, q)
    J = np.vstack([pin.getFrameJacobian(m, d, robot.frame_id(f.frame), pin.LOCAL_WORLD_ALIGNED)[:6 if f.kind == "surface" else 3]
                   for f in robot.feet])
    nu = robot.nv_base
    lam = np.linalg.lstsq(J[:, :nu].T, g[:nu], rcond=None)[0]
    return (g - J.T @ lam)[nu:]


def resting_start(sim: Simulation, q: np.ndarray | None = None) -> np.ndarray:
    """A floating-base robot's start at rest on MuJoCo's floor: ``q`` (default ``robot.q_home``) lowered
    into MuJoCo's soft floor until the floor carries the robot's weight under the static torques
    (:func:`static_torque`), so a run starts at rest in equilibrium instead of dropping onto
    zero-penetration contacts (bisection on the base height, to 1 µm). ``sim`` is reset to it.

    Args:
        sim: the simulation of a floating-base robot with feet, on a :class:`robots.Ground` floor; reset
            to the start it returns.
        q: the standing configuration ``(nq,)``, pinocchio convention, feet just touching the floor;
            default ``robot.q_home``.

    Returns:
        The start configuration (``q`` with its base height ``q[2]`` lowered).

    Raises:
        RuntimeError: when the floor does not carry the robot's weight even 5 mm deep.
    """
    robot, mj, d = sim.robot, sim.mj, sim.data
    q = (robot.q_home if q is None else np.asarray(q, dtype=float)).copy()
    tau = static_torque(robot, q)
    weight = robot.mass * 9.81

    def floor_force(delta: float) -> float:
        qq = q.copy()
        qq[2] -= delta
        mj.set_state(d, qq)
        mj.set_torque(d, tau)
        mujoco.mj_forward(sim.model, d)
        return float(sim.contact_wrench()[2])  # the floor's force on the feet

    lo, hi = 0.0, 5e-3
    if floor_force(hi) < weight:
        raise RuntimeError(f"{robot.name}: the floor does not carry the weight even 5 mm deep")
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if floor_force(mid) < weight else (lo, mid)
    q[2] -= hi
    sim.reset(q)
    return q
