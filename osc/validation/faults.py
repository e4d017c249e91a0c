"""Fault injection for closed-loop runs: sensor noise and dropouts, model errors, pushes.

Nothing here touches the controller: faults act on what it is given (sensor readings, the
model it is built from) or on the simulated world (forces, surfaces), so that a fault
scenario tests the controller exactly as it runs without faults.

* :class:`SensorFaults` — a ``sensors`` callback for :func:`osc.validation.harness.run_closed_loop`:
  white Gaussian noise on the wrist F/T reading (σ per axis) and windows in which every
  reading is NaN (a dropout).
* :func:`with_mass_error` — a copy of a robot whose *pinocchio* model (what the controller
  believes) has its link masses and inertias, or only the F/T payload's, scaled by
  ``1 + error``; MuJoCo keeps simulating the true robot.
* :class:`Push` — an external force on a robot body for a time window (MuJoCo
  ``xfrc_applied``, world axes, at the body's centre of mass), from a scenario's hook;
  :func:`random_push` draws one (time, heading) from a seed, on :func:`push_body`.
* :func:`scale_environment` — the simulated world's friction and compliant surfaces' stiffness
  scaled after compilation (the controller and the scenario's predictions keep the nominal values).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from osc.validation.harness import Simulation

__all__ = ["PUSH_DURATION", "Push", "SensorFaults", "push_body", "random_push", "scale_environment", "with_com_error",
           "with_mass_error", "with_model_errors"]


class SensorFaults:
    """Noisy, dropping-out wrist F/T readings: ``sensors(sim) -> dict``.

    Args:
        force_std: σ of the white noise added to each force axis [N].
        torque_std: σ on each torque axis [N·m].
        dropouts: ``(start, duration)`` windows [s, simulation time] in which both readings
            are NaN.
        seed: of the noise generator (runs are reproducible): an int, or a sequence of ints
            (``numpy.random.default_rng``'s seed).
        inner: the reading to perturb, ``inner(sim) -> dict`` (another ``sensors`` callback; its other
            keys, e.g. ``"contact_wrench"``, pass through unchanged); default ``sim.read_sensors()``.
    """

    def __init__(self, force_std: float = 0.0, torque_std: float = 0.0,
                 dropouts: Sequence[tuple[float, float]] = (), seed: int | Sequence[int] = 0,
                 inner: Callable | None = None) -> None:
        for label, val in (("force_std", force_std), ("torque_std", torque_std)):
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{label} must be finite and >= 0, got {val!r}")
        self.force_std, self.torque_std = float(force_std), float(torque_std)
        self.dropouts = [(float(a), float(d)) for a, d in dropouts]
        self.rng = np.random.default_rng(seed)
        self.inner = inner
        self.dropped = 0  #: readings replaced by NaN so far

    def in_dropout(self, t: float) -> bool:
        return any(a <= t < a + d for a, d in self.dropouts)

    def __call__(self, sim) -> dict:
        reading = sim.read_sensors() if self.inner is None else self.inner(sim)
        if not reading or "ft_force" not in reading:
            return reading
        f, m = reading["ft_force"], reading["ft_torque"]
        if self.force_std:
            f = f + self.rng.normal(0.0, self.force_std, 3)
        if self.torque_std:
            m = m + self.rng.normal(0.0, self.torque_std, 3)
        if self.in_dropout(sim.time):
            self.dropped += 1
            f, m = np.full(3, np.nan), np.full(3, np.nan)
        return {**reading, "ft_force": f, "ft_torque": m}


def with_mass_error(robot, error: float, part: str = "links"):
    """A shallow copy of ``robot`` whose pinocchio model is wrong by a mass factor ``1 + error``.

    ``part="links"``: every body's mass and rotational inertia (same centres of mass),
    including the F/T payload (the estimator's too). ``part="payload"``: only the rigid
    payload beyond the F/T sensor (hand, fingers), in the model *and* in the wrench
    estimator's compensation. The URDF text is not changed, so MuJoCo models built from the
    copy still simulate the true robot — use the copy for the controller only.
    """
    if not (np.isfinite(error) and error > -1.0):
        raise ValueError(f"mass error must be finite and > -1 (a factor 1 + error > 0), got {error!r}")
    if part not in ("links", "payload"):
        raise ValueError(f"part must be 'links' or 'payload', got {part!r}")
    out = copy.copy(robot)
    model = pin.Model(robot.model)
    s = 1.0 + float(error)
    if part == "links":
        for i in range(1, model.njoints):
            Y = model.inertias[i]
            model.inertias[i] = pin.Inertia(s * Y.mass, Y.lever, s * Y.inertia)
    else:
        if robot.payload is None:
            raise ValueError(f"robot {robot.name!r} has no F/T payload to perturb")
        frame = model.frames[robot.frame_id(robot.ft_sensor_link)]
        p = robot.payload
        Y_p = frame.placement.act(pin.Inertia(p.mass, p.com, p.inertia))  # in the parent joint's frame
        j = frame.parentJoint
        # inertias are linear in their dynamic parameters (m, m c, I about the origin)
        pi = model.inertias[j].toDynamicParameters() + error * Y_p.toDynamicParameters()
        model.inertias[j] = pin.Inertia.FromDynamicParameters(pi)
    out.model = model
    if robot.payload is not None:
        out.payload = replace(robot.payload, mass=s * robot.payload.mass, inertia=s * robot.payload.inertia)
    return out


def with_com_error(robot, shift: float):
    """A shallow copy of ``robot`` whose pinocchio model has every body's centre of mass moved by ``shift``
    [m] along the body's own x axis (mass and rotational inertia about the centre of mass kept). As for
    :func:`with_mass_error`, MuJoCo models built from the copy still simulate the true robot."""
    if not np.isfinite(shift):
        raise ValueError(f"com error must be finite [m], got {shift!r}")
    out = copy.copy(robot)
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        Y = model.inertias[i]
        model.inertias[i] = pin.Inertia(Y.mass, Y.lever + np.array([float(shift), 0.0, 0.0]), Y.inertia)
    out.model = model
    return out


def with_model_errors(robot, mass: float = 0.0, payload: float = 0.0, com: float = 0.0):
    """``robot`` with its controller model wrong by a link mass factor ``1 + mass``, a payload mass factor
    ``1 + payload`` (robots with an F/T payload) and a centre-of-mass shift ``com`` [m] of every body
    (:func:`with_mass_error`, :func:`with_com_error`); ``robot`` itself when all are zero."""
    out = robot
    if mass:
        out = with_mass_error(out, mass, "links")
    if payload:
        out = with_mass_error(out, payload, "payload")
    if com:
        out = with_com_error(out, com)
    return out


@dataclass
class Push:
    """A constant force ``force`` [N] (world axes) on ``body``'s centre of mass during ``[start, start + duration)``.

    Call :meth:`apply` from the scenario's hook every tick; it adds or removes its own
    contribution to ``xfrc_applied`` (other users of it are left untouched).
    """

    body: str
    force: tuple[float, float, float]
    start: float
    duration: float

    def __post_init__(self) -> None:
        self._on = False
        self._f = np.asarray(self.force, dtype=float)

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration

    def apply(self, sim, t: float) -> None:
        on = self.active(t)
        if on != self._on:
            row = sim.data.body(self.body).xfrc_applied
            row[:3] += self._f if on else -self._f
            self._on = on


#: how long a :func:`random_push` pushes [s]
PUSH_DURATION = 0.1


def push_body(sim: Simulation) -> str:
    """The body a :func:`random_push` pushes: a floating-base robot's base (the body of MuJoCo's free joint: the
    pelvis of a humanoid, the trunk of a quadruped); a fixed-base robot's child body of its middle actuated
    joint (the Panda's ``panda_link4``: the elbow; a 1-DOF robot's only moving body).

    Args:
        sim: a :class:`~osc.validation.harness.Simulation`.

    Returns:
        The MuJoCo body name.
    """
    model, robot = sim.model, sim.robot
    joint = "root_joint" if robot.floating_base else robot.actuated_joints[(len(robot.actuated_joints) - 1) // 2]
    return model.body(int(model.jnt_bodyid[model.joint(joint).id])).name


def random_push(sim: Simulation, magnitude: float, run_duration: float, seed: int | Sequence[int],
                body: str | None = None, duration: float = PUSH_DURATION) -> Push:
    """A horizontal push of ``magnitude`` [N] in a random heading, starting at a random time drawn uniformly in
    ``[0.1, 0.8] · run_duration``, for ``duration`` [s], both drawn from ``seed`` (the same seed, the same push).

    Args:
        sim: the :class:`~osc.validation.harness.Simulation` (for :func:`push_body`).
        magnitude: the force's norm [N], >= 0.
        run_duration: the run's simulated time [s], > 0.
        seed: of the draw (``numpy.random.default_rng``'s seed).
        body: the pushed body; default :func:`push_body`.
        duration: how long it pushes [s].

    Returns:
        The :class:`Push` (call its ``apply`` from the scenario's hook).

    Raises:
        ValueError: ``magnitude`` negative or not finite, or ``run_duration`` not > 0.
    """
    if not (np.isfinite(magnitude) and magnitude >= 0):
        raise ValueError(f"push magnitude must be finite and >= 0 [N], got {magnitude!r}")
    if not (np.isfinite(run_duration) and run_duration > 0):
        raise ValueError(f"run duration must be finite and > 0 [s], got {run_duration!r}")
    rng = np.random.default_rng(seed)
    start = float(rng.uniform(0.1, 0.8)) * float(run_duration)
    heading = float(rng.uniform(0.0, 2.0 * np.pi))
    force = (float(magnitude) * np.cos(heading), float(magnitude) * np.sin(heading), 0.0)
    return Push(push_body(sim) if body is None else body, force, start, float(duration))


def scale_environment(sim: Simulation, friction: float = 1.0, stiffness: float = 1.0) -> list[str]:
    """Scale the simulated world in place: its friction by ``friction``, its compliant surfaces' stiffness by
    ``stiffness`` (1: unchanged, nothing touched). Only the simulation changes: the controller and the scenario's
    predictions keep the nominal values.

    ``friction`` scales the sliding, torsional and rolling friction of every geom (and contact pair) of the MuJoCo
    model, so that every contact's friction is scaled by it: MuJoCo combines two geoms' friction by their
    maximum (or takes the higher-priority geom's), so scaling the environment's geoms alone would not lower a
    contact's friction below the robot geom's. The robot's geoms touch only the environment. It also scales
    the scene-side Coulomb friction of :class:`robots.scene.CompliantSurface` (its ``friction``).
    ``stiffness`` scales each compliant surface's spring (MuJoCo's joint stiffness, and the surface's
    ``stiffness``); the plate mass picked for the nominal stiffness is kept.

    Args:
        sim: a :class:`~osc.validation.harness.Simulation`, before its run.
        friction: friction factor, > 0.
        stiffness: compliant-surface stiffness factor, > 0.

    Returns:
        The names of the factors (``"friction"``, ``"stiffness"``) that are not 1 but act on nothing in this
        scene: no floor and no frictional surface, no compliant surface.

    Raises:
        ValueError: a factor not finite or not > 0.
    """
    from robots.scene import CompliantSurface, Ground

    for label, value in (("friction", friction), ("stiffness", stiffness)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{label} factor must be finite and > 0, got {value!r}")
    model = sim.model
    surfaces = [s for s in sim.mj.scene if isinstance(s, CompliantSurface)]
    idle = []
    if friction != 1.0:
        model.geom_friction[:] *= friction
        if model.npair:
            model.pair_friction[:] *= friction
        for s in surfaces:
            s.friction *= friction
        if not any(isinstance(o, Ground) for o in sim.mj.scene) and not any(s.friction > 0 for s in surfaces):
            idle.append("friction")
    if stiffness != 1.0:
        for s in surfaces:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{s.name}_spring")
            model.jnt_stiffness[jid] *= stiffness
            s.stiffness *= stiffness
        if not surfaces:
            idle.append("stiffness")
    return idle
