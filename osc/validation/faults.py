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
  ``xfrc_applied``, world axes, at the body's centre of mass), from a scenario's hook.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

__all__ = ["Push", "SensorFaults", "with_com_error", "with_mass_error", "with_model_errors"]


class SensorFaults:
    """Noisy, dropping-out wrist F/T readings: ``sensors(sim) -> dict``.

    Args:
        force_std: σ of the white noise added to each force axis [N].
        torque_std: σ on each torque axis [N·m].
        dropouts: ``(start, duration)`` windows [s, simulation time] in which both readings
            are NaN.
        seed: of the noise generator (runs are reproducible).
    """

    def __init__(self, force_std: float = 0.0, torque_std: float = 0.0, dropouts=(), seed: int = 0) -> None:
        for label, val in (("force_std", force_std), ("torque_std", torque_std)):
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{label} must be finite and >= 0, got {val!r}")
        self.force_std, self.torque_std = float(force_std), float(torque_std)
        self.dropouts = [(float(a), float(d)) for a, d in dropouts]
        self.rng = np.random.default_rng(seed)
        self.dropped = 0  #: readings replaced by NaN so far

    def in_dropout(self, t: float) -> bool:
        return any(a <= t < a + d for a, d in self.dropouts)

    def __call__(self, sim) -> dict:
        reading = sim.read_sensors()
        if not reading:
            return reading
        f, m = reading["ft_force"], reading["ft_torque"]
        if self.force_std:
            f = f + self.rng.normal(0.0, self.force_std, 3)
        if self.torque_std:
            m = m + self.rng.normal(0.0, self.torque_std, 3)
        if self.in_dropout(sim.time):
            self.dropped += 1
            f, m = np.full(3, np.nan), np.full(3, np.nan)
        return {"ft_force": f, "ft_torque": m}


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
