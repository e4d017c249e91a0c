"""Every setter and settable attribute of every task and contact class reaches the next tick.

The parameters of the library's tasks live in the compiled core; the Python classes write through
to it. For each setter (a ``set_*`` / ``activate`` / ``deactivate`` / ``configure`` method, a property
with a setter, a settable :class:`tasks.base.Param`) the torque of a controller whose parameter is
changed between two ticks equals, to 1e-9, the torque of a fresh controller built with the new value
from the start, at the same states and sensors (and so does the QP of that tick) — and differs from
the torque of a controller that keeps the old value. Where the change moves the QP's active set or
re-lays the QP out, the two solvers start from different points: there the torques agree within the
solver's tolerance at the tick of the change and to 1e-9 at the next one.

The setters are enumerated from the classes, so a parameter added later without a case here makes
:func:`test_every_setter_has_a_case` fail; attributes that are set at construction only are listed
explicitly and must refuse an assignment with ``AttributeError``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from tasks.base import Param

DT = 1e-3

CLASSES = [tasks.FrameTask, tasks.PositionTask, tasks.OrientationTask, tasks.PostureTask, tasks.CoMTask,
           tasks.MomentumTask, tasks.ForceTask, tasks.ContactForceTask, tasks.HybridTask, tasks.ImpedanceTask,
           tasks.StiffnessTask, tasks.JointImpedanceTask, tasks.PointContact, tasks.SurfaceContact,
           tasks.JointPositionLimit, tasks.JointVelocityLimit, tasks.TorqueLimit]

#: public methods that change a parameter (each needs a case)
SETTER_METHOD_PREFIXES = ("set_",)
SETTER_METHODS = {"configure", "activate", "deactivate"}
#: public methods that are not parameter setters
OTHER_METHODS = {
    "bind", "compute",                       # called by the controller
    "reset",                                 # ForceTask: clears the law's state (integrator, search), no parameter
    "jacobian", "items", "activation", "motion_active", "contact_drift", "contact_point", "cone_rows",
    "normal_force",                          # contacts: queries
}

#: attributes set at construction only, or read-only state and rows: assigning one must raise AttributeError
_ROWS_READ_ONLY = {"A_qdd", "A_tau", "A_lam", "lam_blocks", "b", "lower", "upper", "error", "dim"}
_TASK = _ROWS_READ_ONLY | {"name"}  # the name is fixed once the task belongs to a controller
_FRAME = _TASK | {"frame", "frame_id", "kp", "kd", "reference", "reference_velocity", "reference_acceleration"}
_FORCE = _TASK | {"frame", "contact", "contacts", "direction", "d", "status", "f_d", "fdot_d", "fddot_d",
                  "command", "force", "limited", "f_ref", "bias"}
_IMPEDANCE = _TASK | {"frame", "contacts", "uses_wrench", "D", "k", "shaping", "reference", "frame_id"}
_CONTACT = {"name", "dim", "frame", "frame_id", "lam_slice", "last_lambda", "normal", "basis", "radius", "pinned",
            "facets", "rigid", "ramp_force", "normal_row_index"}
CONSTRUCTION_ONLY = {
    tasks.FrameTask: _FRAME,
    tasks.PositionTask: _FRAME,
    tasks.OrientationTask: _FRAME,
    tasks.PostureTask: _TASK | {"kp", "kd", "q_ref", "v_ref", "a_ref"},
    tasks.CoMTask: _TASK | {"axes", "kp", "kd", "c_ref", "v_ref", "a_ref"},
    tasks.MomentumTask: _TASK | {"components", "h_ref", "dh_ref"},
    tasks.ForceTask: _FORCE,
    tasks.ContactForceTask: _TASK | {"contact", "scale", "reference"},
    tasks.HybridTask: _TASK | {"frame", "force", "contacts", "R", "force_axis", "free_axes", "hold_orientation",
                               "n_motion", "kp", "kd", "orientation_kp", "orientation_kd", "status", "reference",
                               "orientation_reference", "frame_id"},
    tasks.ImpedanceTask: _IMPEDANCE,
    tasks.StiffnessTask: _IMPEDANCE,
    tasks.JointImpedanceTask: _TASK | {"stiffness", "damping", "q_ref", "v_ref", "a_ref"},
    tasks.PointContact: _CONTACT,
    tasks.SurfaceContact: _CONTACT | {"half_length", "half_width"},
    tasks.JointPositionLimit: _TASK | {"margin", "q_min", "q_max"},
    tasks.JointVelocityLimit: _TASK | {"scale", "v_max"},
    tasks.TorqueLimit: _TASK | {"scale", "tau_max"},
}
#: class-level declarations of the user-task interface (tasks.base): the compiled object decides for a library task
INTERFACE_FLAGS = {"constant_jacobian", "relaxable", "tau_identity", "uses_wrench"}


# ----------------------------------------------------------------------------- enumeration
def _static(cls, name):
    for klass in cls.__mro__:
        if name in vars(klass):
            return vars(klass)[name]
    return None


def _construction_only(prop: property) -> bool:
    return prop.fset is not None and prop.fset.__qualname__.startswith("construction_only.")


#: settable until the task joins a controller, fixed afterwards (in CONSTRUCTION_ONLY)
FIXED_ONCE_OWNED = {"name"}
#: the settings of a HybridTask's inner ForceTask's own rows (weight, hard ↔ soft): the hybrid's rows carry it
HYBRID_FORCE_ROWS = {"weight", "hard", "configure", "priority"}
#: setters a class refuses with an error of its own (each has a test below)
REFUSED = {"OrientationTask.set_position_reference", "PositionTask.set_orientation_reference", "StiffnessTask.inertia"}


def settable(cls) -> set[str]:
    """The data descriptors of ``cls`` that accept a value: properties with a setter (not the
    construction-only ones, whose setter raises) and Params with a check."""
    out = set()
    for name in dir(cls):
        if name.startswith("_") or name in FIXED_ONCE_OWNED:
            continue
        attr = _static(cls, name)
        if isinstance(attr, property) and attr.fset is not None and not _construction_only(attr):
            out.add(name)
        elif isinstance(attr, Param) and attr.check is not None:
            out.add(name)
    return out


def setter_methods(cls) -> set[str]:
    return {name for name in dir(cls) if not name.startswith("_") and inspect.isfunction(_static(cls, name))
            and (name.startswith(SETTER_METHOD_PREFIXES) or name in SETTER_METHODS)}


def other_public(cls) -> set[str]:
    """Public names that are neither settable descriptors nor methods: read-only and construction-only
    descriptors, class-level values."""
    out = set()
    for name in dir(cls):
        if name.startswith("_") or name in settable(cls):
            continue
        attr = _static(cls, name)
        if inspect.isfunction(attr):
            continue
        out.add(name)
    return out


# ----------------------------------------------------------------------------- the states
_CACHE: dict = {}


def _panda():
    if "panda" not in _CACHE:
        _CACHE["panda"] = robots.load("panda")
    return _CACHE["panda"]


def _moving_down(speed: float):
    """Two states 10 ms apart, the tool moving along −z at ``speed`` (and a little sideways)."""
    panda = _panda()
    q0 = panda.q_home + np.array([0.05, -0.04, 0.03, 0.06, -0.05, 0.04, 0.02])
    data = panda.model.createData()
    J = pin.computeFrameJacobian(panda.model, data, q0, panda.frame_id("panda_hand_tcp"), pin.LOCAL_WORLD_ALIGNED)
    v0 = np.linalg.pinv(J) @ np.array([0.01, -0.01, -speed, 0.02, 0.0, -0.02])
    q1 = q0 + 0.01 * v0
    q2 = q1 + 0.01 * 1.02 * v0
    return [(q0, v0), (q1, 1.02 * v0), (q2, 1.04 * v0)]


STATES = _moving_down(0.05)
FAST = _moving_down(0.2)       # faster than a ForceTask's default speed limit (0.1 m/s)
#: the wrist wrench (robot on environment, world axes at the tool): 3 N pushed along −z, some friction
WRENCH = {"wrench": np.array([1.0, -0.5, -3.0, 0.1, -0.05, 0.02])}
LIGHT = {"wrench": np.array([0.3, -0.2, -0.2, 0.0, 0.0, 0.0])}   # below the contact threshold (0.5 N)
BARELY = {"wrench": np.array([0.3, -0.2, -0.4, 0.0, 0.0, 0.0])}  # 0.4 N: contact for a threshold of 0.3
NO_FORCE = {"wrench": np.array([0.3, -0.2, 0.0, 0.0, 0.0, 0.0])}  # nothing felt along −z (the runaway protection acts)
#: per tick: the same 3 N along −z, the tangential force changing (the tangential feedforward's low-pass moves)
SLIDING = [{"wrench": np.array([tx, ty, -3.0, 0.1, -0.05, 0.02])} for tx, ty in ((1.0, -0.5), (2.5, 0.5), (-1.0, 1.5))]
#: per tick: 9.9 N (the ramp from it to 10 N ends at the next tick with ramp_time 0.05 s), then 5 N: off the ramp,
#: 5 N from the reference (outside the band of 0.2 · 10 N, inside that of 1 · 10 N) before f_d was reached
OFF_THE_RAMP = [{"wrench": np.array([1.0, -0.5, -fz, 0.1, -0.05, 0.02])} for fz in (9.9, 5.0, 5.0)]
#: per tick: a bias under the contact threshold at the start of the search (0.2 N, then 0.3 N along −z)
FREE_BIAS = [{"wrench": np.array([0.1, -0.1, -fz, 0.0, 0.0, 0.0])} for fz in (0.2, 0.3, 0.3)]


def _near_the_upper_limit(joint=0, dq=0.01, v=0.5):
    panda = _panda()
    q = panda.q_home.copy()
    q[joint] = panda.q_upper[joint] - dq
    vel = np.zeros(7)
    vel[joint] = v
    return [(q, vel), (q + DT * vel, vel), (q + 2 * DT * vel, vel)]


def _near_the_velocity_limit(joint=0):
    panda = _panda()
    vel = np.zeros(7)
    vel[joint] = panda.velocity_limit[joint] - 0.05
    return [(panda.q_home, vel), (panda.q_home + DT * vel, vel), (panda.q_home + 2 * DT * vel, vel)]


# ----------------------------------------------------------------------------- the cases
@dataclass
class Case:
    """``make(kw)`` builds ``(stack, obj)`` with constructor keywords ``kw``; ``change(obj)`` sets the new value
    on a built controller. ``fresh`` gives the new value from the start: constructor keywords, or ``None``:
    ``change`` applied right after the controller is built, before its first tick."""

    make: Callable[[dict], tuple[list, Any]]
    change: Callable[[Any], None]
    fresh: dict | None = None
    old: dict = field(default_factory=dict)
    states: list = field(default_factory=lambda: STATES)
    #: the sensors of every tick, or a list of them, one per state
    sensors: dict | list | None = None
    #: applied in every run right before the tick of the change (after it), with that tick's time
    at_change_tick: Callable[[Any, float], None] | None = None
    #: applied in every run right after the controller is built
    setup: Callable[[Any], None] | None = None
    #: the change moves the QP's active set or re-lays the QP out (hard ↔ soft): the changed controller's solver
    #: starts from the old active set (or cold), the fresh one's from the new: their torques agree within the
    #: solver's tolerance at the tick of the change, to 1e-9 from the next tick on
    settles: bool = False


def _ee_stack(cls, **kw):
    def make(ctor):
        task = cls("panda_hand_tcp", **{"kp": 100.0, **kw, **ctor})
        return [task, tasks.PostureTask(), tasks.TorqueLimit()], task
    return make


def _offset_pose(task, dp=(0.03, -0.02, 0.01), axis=(0.0, 0.0, 1.0), angle=0.1):
    ref = task.reference
    R = pin.AngleAxis(angle, np.asarray(axis, dtype=float)).toRotationMatrix() @ ref.rotation
    return pin.SE3(R, ref.translation + np.asarray(dp))


def _frame_cases(cls, name):
    make = _ee_stack(cls)
    c = {
        f"{name}.set_gains": Case(make, lambda t: t.set_gains(40.0, 9.0), fresh={"kp": 40.0, "kd": 9.0}),
        f"{name}.set_reference": Case(make, lambda t: t.set_reference(_offset_pose(t), np.full(6, 0.1),
                                                                      np.full(6, 0.5))),
    }
    if cls is not tasks.PositionTask:   # (a PositionTask refuses an orientation reference: tested below)
        c[f"{name}.set_orientation_reference"] = Case(
            make, lambda t: t.set_orientation_reference(_offset_pose(t).rotation, [0.1, 0.0, -0.1], [0.5, 0.2, 0.0]))
    if cls is not tasks.OrientationTask:
        c[f"{name}.set_position_reference"] = Case(
            make, lambda t: t.set_position_reference(t.reference.translation + [0.03, -0.02, 0.01], [0.1, 0, 0],
                                                     [0.0, 0.5, 0]))
    return c


def _posture_make(ctor):
    post = tasks.PostureTask(**{"kp": 10.0, "weight": 1e-2, **ctor})
    return [tasks.PositionTask("panda_hand_tcp", kp=100.0), post, tasks.TorqueLimit()], post


def _joint_impedance_make(ctor):
    task = tasks.JointImpedanceTask(**{"stiffness": 50.0, **ctor})
    return [task, tasks.TorqueLimit()], task


def _com_make(ctor):
    com = tasks.CoMTask(**{"kp": 20.0, **ctor})
    return [com, tasks.PostureTask(), tasks.TorqueLimit()], com


def _momentum_make(ctor):
    mom = tasks.MomentumTask(**{"kd": 10.0, "weight": 1.0, "components": "both", **ctor})
    return [mom, tasks.PostureTask(), tasks.TorqueLimit()], mom


def _q_ref():
    return _panda().q_home + np.array([0.1, -0.1, 0.05, 0.1, -0.05, 0.1, 0.2])


# ForceTask: a base configuration in which the law's state after the first tick does not depend on the
# parameter under test (ki = 0 unless the case is about the integral). With the default ramp_time (0.2 s) the
# reference ramps from the force felt at the first tick (3 N of WRENCH) and the integrator is off on the ramp:
# the cases about the PI law itself set ramp_time = 0 (f_r = f_d at once) and integral_band = 1 (no band).
_FORCE_BASE = {"ki": 0.0, "kp": 0.5}
_PI = {"ki": 20.0, "ramp_time": 0.0, "integral_band": 1.0}


def _force_make(ctor):
    kw = {**_FORCE_BASE, **ctor}
    task = tasks.ForceTask("panda_hand_tcp", **kw)
    return [task, tasks.PostureTask(), tasks.TorqueLimit()], task


_FLIP = np.diag([1.0, -1.0, -1.0])  # a task frame whose z axis is −z (world): the hybrid pushes down too


def _hybrid_make(ctor):
    """A HybridTask pushing along −z; ``ctor["force_options"]`` go to its ForceTask (over _FORCE_BASE)."""
    kw = dict(ctor)
    options = {**_FORCE_BASE, **kw.pop("force_options", {})}
    task = tasks.HybridTask("panda_hand_tcp", rotation=_FLIP, force_options=options, **kw)
    return [task, tasks.PostureTask(), tasks.TorqueLimit()], task


def _as_hybrid(force_kw: dict | None) -> dict | None:
    """ForceTask keywords as a HybridTask's (``f_d`` its own, the others its ``force_options``)."""
    if force_kw is None:
        return None
    kw = dict(force_kw)
    out = {"f_d": kw.pop("f_d")} if "f_d" in kw else {}
    return {**out, "force_options": kw}


#: the ForceTask parameter cases: (key, change(force task), fresh keywords, old keywords, states, sensors)
def _force_param_cases():
    fe = {"law": "fe", "k_e": 2000.0}
    return [
        # on the ramp (e = 0.05 N at tick 1)
        ("kp", lambda f: setattr(f, "kp", 2.0), {"kp": 2.0}, {}, STATES, WRENCH),
        # the integral of e = 7 N from tick 0 (f_r = f_d at once, no band): K_I ∫e changes with K_I
        ("ki", lambda f: setattr(f, "ki", 5.0), {"ki": 5.0}, _PI, STATES, WRENCH),
        ("damping", lambda f: setattr(f, "damping", 10.0), {"damping": 10.0}, {}, STATES, WRENCH),
        # the integral (7 N · 1 ms a tick) is clamped by the new bound in both runs
        ("integral_limit", lambda f: setattr(f, "integral_limit", 1e-3), {"integral_limit": 1e-3}, _PI, STATES,
         WRENCH),
        # 0.2 m/s along d and no force felt (the protection acts only then): regulated with the default bound
        # (0.1 m/s), free with 1 m/s (the search push whole from the start, ramp_time = 0: it does not depend on
        # when the regulator let go)
        ("speed_limit", lambda f: setattr(f, "speed_limit", 1.0), {"speed_limit": 1.0}, {"ramp_time": 0.0}, FAST,
         NO_FORCE),
        ("k_speed", lambda f: setattr(f, "k_speed", 5.0), {"k_speed": 5.0}, {}, FAST, NO_FORCE),
        # 0.2 N (no contact) while travelling 0.5 mm: the search stops at the second tick with 0.1 mm
        ("search_distance", lambda f: setattr(f, "search_distance", 1e-4), {"search_distance": 1e-4}, {},
         STATES, LIGHT),
        # 0.4 N: no contact with the default threshold (the search stops after 0.1 mm), contact with 0.3 N (from
        # tick 1 on, or tick 0 with 0.3 N from the start: no ramp, so f_r = f_d either way)
        ("contact_threshold", lambda f: setattr(f, "contact_threshold", 0.3),
         {"contact_threshold": 0.3}, {"search_distance": 1e-4, "ramp_time": 0.0}, STATES, BARELY),
        ("k_e", lambda f: setattr(f, "k_e", 5000.0), {**fe, "k_e": 5000.0}, fe, STATES, WRENCH),
        ("kpf", lambda f: setattr(f, "kpf", 100.0), {**fe, "kpf": 100.0}, fe, STATES, WRENCH),
        ("kvf", lambda f: setattr(f, "kvf", 5.0), {**fe, "kvf": 5.0}, fe, STATES, WRENCH),
        ("law", lambda f: setattr(f, "law", "fd"), {"law": "fd", "k_e": 2000.0}, {"k_e": 2000.0}, STATES, WRENCH),
        ("derivative", lambda f: setattr(f, "derivative", "force"), {**fe, "derivative": "force"}, fe, STATES, WRENCH),
        ("compensate_tangential", lambda f: setattr(f, "compensate_tangential", False),
         {"compensate_tangential": False}, {}, STATES, WRENCH),
        # the integrator's state itself: on the ramp (from the 3 N felt at tick 0) it does not integrate, so only
        # the assignment changes it, and K_I ∫ enters the command
        ("integral", lambda f: setattr(f, "integral", 0.3), None, {"ki": 20.0}, STATES, WRENCH),
        # the tangential feedforward's low-pass: its first value is the raw reading (tick 0), then it moves
        # with dt/(T + dt)
        ("tangential_filter", lambda f: setattr(f, "tangential_filter", 0.005), {"tangential_filter": 0.005}, {},
         STATES, SLIDING),
        ("tangential_filter(0)", lambda f: setattr(f, "tangential_filter", 0.0), {"tangential_filter": 0.0}, {},
         STATES, SLIDING),
        # on the ramp from 3 N (started at tick 0 whatever ramp_time): + 10 N · dt / ramp_time a tick
        # the tare at the start of the search: a reading of 0.2 N (under the contact threshold) is its first value
        # at tick 0, then it moves with dt/(T + dt) towards the 0.3 N read next
        ("tare_filter", lambda f: setattr(f, "tare_filter", 0.2), {"tare_filter": 0.2}, {"tare_filter": 0.05},
         STATES, FREE_BIAS),
        ("ramp_time", lambda f: setattr(f, "ramp_time", 0.05), {"ramp_time": 0.05}, {}, STATES, WRENCH),
        ("ramp_time(0)", lambda f: setattr(f, "ramp_time", 0.0), {"ramp_time": 0.0}, {}, STATES, WRENCH),
        # tick 0 on the ramp (no integration whatever the band), tick 1 off it, 5 N from f_d: integrated with a
        # band of 1 · f_d, not with 0.2 · f_d
        ("integral_band", lambda f: setattr(f, "integral_band", 1.0), {"integral_band": 1.0},
         {"ki": 20.0, "ramp_time": 0.05}, STATES, OFF_THE_RAMP),
        ("set_force_reference", lambda f: f.set_force_reference(15.0), {"f_d": 15.0}, {}, STATES, WRENCH),
        ("set_force_reference(fdot, fddot)", lambda f: f.set_force_reference(15.0, 20.0, 300.0), None,
         {"law": "fd", "k_e": 2000.0}, STATES, WRENCH),
    ]


def _cases() -> dict[str, Case]:
    panda = _panda()
    c: dict[str, Case] = {}
    for cls in (tasks.FrameTask, tasks.PositionTask, tasks.OrientationTask):
        c.update(_frame_cases(cls, cls.__name__))

    # posture, joint impedance
    c["PostureTask.set_gains"] = Case(_posture_make, lambda t: t.set_gains(30.0, 4.0), fresh={"kp": 30.0, "kd": 4.0})
    c["PostureTask.set_reference"] = Case(_posture_make, lambda t: t.set_reference(_q_ref()),
                                          fresh={"reference": _q_ref()})
    c["PostureTask.set_reference(q, v, a)"] = Case(
        _posture_make, lambda t: t.set_reference(_q_ref(), np.full(7, 0.2), np.full(7, -0.5)))
    c["PostureTask.set_reference(dict)"] = Case(_posture_make, lambda t: t.set_reference({"panda_joint2": 0.1}))
    c["JointImpedanceTask.set_gains"] = Case(_joint_impedance_make, lambda t: t.set_gains(80.0, 5.0),
                                             fresh={"stiffness": 80.0, "damping": 5.0})
    c["JointImpedanceTask.set_reference"] = Case(
        _joint_impedance_make, lambda t: t.set_reference(_q_ref(), np.full(7, 0.2), np.full(7, -0.5)))
    c["JointImpedanceTask.set_reference(q)"] = Case(_joint_impedance_make, lambda t: t.set_reference(_q_ref()),
                                                    fresh={"reference": _q_ref()})

    # CoM, momentum
    c["CoMTask.set_gains"] = Case(_com_make, lambda t: t.set_gains(50.0, 3.0), fresh={"kp": 50.0, "kd": 3.0})
    c["CoMTask.set_reference"] = Case(_com_make, lambda t: t.set_reference(t.c_ref + [0.02, -0.01, 0.01],
                                                                           [0.1, 0.0, 0.0], [0.0, 0.3, 0.0]))
    c["CoMTask.set_reference(c)"] = Case(
        _com_make, lambda t: t.set_reference(_home_com() + [0.02, -0.01, 0.01]),
        fresh={"reference": _home_com() + [0.02, -0.01, 0.01]})
    c["MomentumTask.kd"] = Case(_momentum_make, lambda t: setattr(t, "kd", 3.0), fresh={"kd": 3.0})
    c["MomentumTask.set_reference"] = Case(_momentum_make, lambda t: t.set_reference(np.full(6, 0.1), np.full(6, 0.5)))

    # force: the ForceTask itself and a HybridTask's .force
    for key, change, fresh, old, states, sensors in _force_param_cases():
        c[f"ForceTask.{key}"] = Case(_force_make, change, fresh=fresh, old=old, states=states, sensors=sensors)
        old_h, fresh_h = _as_hybrid(old), _as_hybrid(fresh)
        if fresh_h is not None and "force_options" in fresh_h:  # the fresh options include the old ones
            fresh_h["force_options"] = {**old_h["force_options"], **fresh_h["force_options"]}
        c[f"HybridTask.force.{key}"] = Case(_hybrid_make, lambda h, change=change: change(h.force),
                                            fresh=fresh_h, old=old_h, states=states, sensors=sensors)
    c["HybridTask.set_gains"] = Case(_hybrid_make, lambda h: h.set_gains([200.0, 300.0], 25.0),
                                     fresh={"kp": [200.0, 300.0], "kd": 25.0}, sensors=WRENCH)
    c["HybridTask.set_orientation_gains"] = Case(_hybrid_make, lambda h: h.set_orientation_gains(100.0, 15.0),
                                                 fresh={"orientation_kp": 100.0, "orientation_kd": 15.0},
                                                 sensors=WRENCH)
    for alias in ("set_reference", "set_position_reference"):
        c[f"HybridTask.{alias}"] = Case(
            _hybrid_make, lambda h, alias=alias: getattr(h, alias)(h.reference + [0.02, -0.01, 0.0], [0.1, 0.1, 0.0],
                                                                   [0.3, -0.2, 0.0]), sensors=WRENCH)
    c["HybridTask.set_orientation_reference"] = Case(
        _hybrid_make, lambda h: h.set_orientation_reference(
            pin.AngleAxis(0.1, np.array([1.0, 0.0, 0.0])).toRotationMatrix() @ h.orientation_reference),
        sensors=WRENCH)
    c["HybridTask.set_force_reference"] = Case(_hybrid_make, lambda h: h.set_force_reference(15.0),
                                               fresh={"f_d": 15.0}, sensors=WRENCH)

    # impedance
    def imp_make(cls, shaping):
        def make(ctor):
            kw = {"damping_ratio": None, **ctor}
            if shaping:
                kw.setdefault("inertia", 2.0)
            stiffness = kw.pop("stiffness", 300.0)
            if kw.get("damping") is None and kw["damping_ratio"] is None:
                kw.pop("damping_ratio")
            task = cls("panda_hand_tcp", stiffness, **kw)
            return [task, tasks.OrientationTask("panda_hand_tcp"), tasks.PostureTask(), tasks.TorqueLimit()], task
        return make

    for cls, shaping in ((tasks.ImpedanceTask, True), (tasks.StiffnessTask, False)):
        n = cls.__name__
        make = imp_make(cls, shaping)
        sensors = WRENCH if shaping else None
        c[f"{n}.stiffness"] = Case(make, lambda t: setattr(t, "stiffness", [100.0, 200.0, 400.0]),
                                   fresh={"stiffness": [100.0, 200.0, 400.0]}, sensors=sensors)
        c[f"{n}.damping"] = Case(make, lambda t: setattr(t, "damping", 15.0), fresh={"damping": 15.0},
                                 sensors=sensors)
        c[f"{n}.damping(None)"] = Case(make, lambda t: setattr(t, "damping", None), fresh={"damping": None},
                                       old={"damping": 15.0}, sensors=sensors)
        c[f"{n}.damping_ratio"] = Case(make, lambda t: setattr(t, "damping_ratio", 0.3),
                                       fresh={"damping_ratio": 0.3}, sensors=sensors)
        c[f"{n}.set_reference"] = Case(make, lambda t: t.set_reference(t.reference + [0.02, -0.01, 0.01],
                                                                       [0.1, 0.0, 0.0], [0.0, 0.3, 0.0]),
                                       sensors=sensors)
    c["ImpedanceTask.inertia"] = Case(imp_make(tasks.ImpedanceTask, True), lambda t: setattr(t, "inertia", 5.0),
                                      fresh={"inertia": 5.0}, sensors=WRENCH)

    # contacts (point and sole) with a force reference on their λ
    def contact_make(cls, ref):
        def make(ctor):
            kw = {"mu": 0.5, "kp": 0.0, **ctor}
            if cls is tasks.SurfaceContact:
                contact = cls("panda_hand_tcp", 0.1, 0.05, sole_x=(1.0, 0.0, 0.0), **kw)
            else:
                contact = cls("panda_hand_tcp", **kw)
            fref = tasks.ContactForceTask(contact, reference=ref, weight=1.0)
            return [contact, fref, tasks.OrientationTask("panda_hand_tcp"), tasks.PostureTask(),
                    tasks.TorqueLimit()], (contact, fref)
        return make

    for cls, dim in ((tasks.PointContact, 3), (tasks.SurfaceContact, 6)):
        n = cls.__name__
        normal = np.r_[0.0, 0.0, 10.0, np.zeros(dim - 3)]
        sideways = np.r_[8.0, 0.0, 10.0, np.zeros(dim - 3)]   # outside μ = 0.5: the cone binds
        make = contact_make(cls, normal)
        c[f"{n}.mu"] = Case(contact_make(cls, sideways), lambda o: setattr(o[0], "mu", 0.3), fresh={"mu": 0.3})
        c[f"{n}.f_min"] = Case(make, lambda o: setattr(o[0], "f_min", 15.0), fresh={"f_min": 15.0}, settles=True)
        c[f"{n}.f_max"] = Case(make, lambda o: setattr(o[0], "f_max", 5.0), fresh={"f_max": 5.0}, settles=True)
        # a zero-length ramp started half a tick before the last tick: fully on / off there
        # (settles: switched off, a contact holds λ = 0 by other rows than its cone's, so the solver starts the
        # tick of the switch from another active set than a fresh controller does: the same optimum within eps)
        c[f"{n}.activate"] = Case(make, lambda o: o[0].activate(T_CHANGE - DT / 2, duration=0.0),
                                  fresh={"active": True}, old={"active": False}, settles=True)

        c[f"{n}.deactivate"] = Case(make, lambda o: o[0].deactivate(T_CHANGE - DT / 2, duration=0.0),
                                    fresh={"active": False}, settles=True)
        # the default ramp duration of the deactivation that follows (in every run)
        c[f"{n}.transition"] = Case(make, lambda o: setattr(o[0], "transition", 0.0), fresh={"transition": 0.0},
                                    at_change_tick=lambda o, t: o[0].deactivate(t - DT / 2))
        c[f"ContactForceTask.set_reference[{n}]"] = Case(
            make, lambda o, dim=dim: o[1].set_reference(np.r_[1.0, -1.0, 20.0, np.zeros(dim - 3)]))

    def sole_make(ctor):  # a moment about world y beyond the CoP bound along x_s (0.1 m · 10 N), not along y_s
        kw = {"mu": 0.5, "kp": 0.0, "sole_x": (1.0, 0.0, 0.0), **ctor}
        contact = tasks.SurfaceContact("panda_hand_tcp", 0.1, 0.05, **kw)
        fref = tasks.ContactForceTask(contact, reference=[0.0, 0.0, 10.0, 0.0, 1.5, 0.0], weight=1.0)
        return [contact, fref, tasks.OrientationTask("panda_hand_tcp"), tasks.PostureTask(),
                tasks.TorqueLimit()], (contact, fref)
    c["SurfaceContact.sole_x"] = Case(sole_make, lambda o: setattr(o[0], "sole_x", (0.0, 1.0, 0.0)),
                                      fresh={"sole_x": (0.0, 1.0, 0.0)}, settles=True)  # (the CoP bound turns active)

    # limits
    near = _near_the_upper_limit()

    def pos_limit_make(ctor):   # a posture holding joint 1 where it is, 1 cm below its limit, moving up
        lim = tasks.JointPositionLimit(**ctor)
        return [tasks.PostureTask(reference=near[0][0]), lim, tasks.TorqueLimit()], lim

    c["JointPositionLimit.horizon"] = Case(pos_limit_make, lambda lim: setattr(lim, "horizon", 0.1),
                                           fresh={"horizon": 0.1}, states=near)

    def vel_limit_make(ctor):
        lim = tasks.JointVelocityLimit(**{"horizon": 0.01, **ctor})
        post = tasks.PostureTask(weight=1.0)
        return [post, lim, tasks.TorqueLimit()], (lim, post)

    def push(o):  # a posture asking joint 1 to accelerate through its velocity bound
        a = np.zeros(7)
        a[0] = 50.0
        o[1].set_reference(panda.q_home, np.zeros(7), a)

    for alias in ("horizon", "T"):
        c[f"JointVelocityLimit.{alias}"] = Case(vel_limit_make, lambda o, a=alias: setattr(o[0], a, 0.02),
                                                fresh={"horizon": 0.02}, states=_near_the_velocity_limit(),
                                                setup=push)
    return c


def _home_com():
    panda = _panda()
    return pin.centerOfMass(panda.model, panda.model.createData(), panda.q_home).copy()




# generic Task setters: weight, hard, configure — for every task class
def _generic_cases(c: dict[str, Case]) -> None:
    task_makes = {
        "FrameTask": _ee_stack(tasks.FrameTask),
        "PositionTask": _ee_stack(tasks.PositionTask),
        "OrientationTask": _ee_stack(tasks.OrientationTask),
        "PostureTask": _posture_make,
        "CoMTask": _com_make,
        "MomentumTask": _momentum_make,
        "ForceTask": _force_make,
        "HybridTask": _hybrid_make,
        "JointImpedanceTask": _joint_impedance_make,
    }
    sensors = {"ForceTask": WRENCH, "HybridTask": WRENCH, "ImpedanceTask": WRENCH}
    for n, make in task_makes.items():
        s = sensors.get(n)
        c[f"{n}.weight"] = Case(make, lambda t: setattr(t, "weight", 7.0), fresh={"weight": 7.0}, sensors=s)
        c[f"{n}.hard"] = Case(make, lambda t: setattr(t, "hard", True), fresh={"hard": True}, sensors=s, settles=True)
        c[f"{n}.configure"] = Case(make, lambda t: t.configure("soft", 7.0), fresh={"weight": 7.0, "hard": False},
                                   old={"hard": True}, sensors=s, settles=True)
        # a level of its own changes the torque only against a rival in the same stack (one level alone is one QP)
        c[f"{n}.priority"] = Case(_with_rival(make), lambda t: setattr(t, "priority", 2), fresh={"priority": 2},
                                  sensors=s, settles=True)


def _with_rival(make):
    """``make`` with a posture task pulling elsewhere at weight 1 (what a lower level gives way to)."""
    def made(ctor):
        stack, task = make(ctor)
        return [*stack, tasks.PostureTask(kp=50.0, weight=1.0, reference=_panda().q_home + 0.3, name="rival")], task
    return made


def _imp_generic(c: dict[str, Case]) -> None:
    for cls, shaping in ((tasks.ImpedanceTask, True), (tasks.StiffnessTask, False)):
        n = cls.__name__

        def make(ctor, cls=cls, shaping=shaping):
            kw = dict(ctor)
            if shaping:
                kw.setdefault("inertia", 2.0)
            task = cls("panda_hand_tcp", 300.0, **kw)
            return [task, tasks.OrientationTask("panda_hand_tcp"), tasks.PostureTask(), tasks.TorqueLimit()], task

        s = WRENCH if shaping else None
        c[f"{n}.weight"] = Case(make, lambda t: setattr(t, "weight", 7.0), fresh={"weight": 7.0}, sensors=s)
        c[f"{n}.hard"] = Case(make, lambda t: setattr(t, "hard", True), fresh={"hard": True}, sensors=s, settles=True)
        c[f"{n}.configure"] = Case(make, lambda t: t.configure("soft", 7.0), fresh={"weight": 7.0, "hard": False},
                                   old={"hard": True}, sensors=s, settles=True)
        c[f"{n}.priority"] = Case(make, lambda t: setattr(t, "priority", 2), fresh={"priority": 2}, sensors=s,
                                  settles=True)


def _contact_force_generic(c: dict[str, Case]) -> None:
    def make(ctor):
        contact = tasks.PointContact("panda_hand_tcp", mu=0.5)
        fref = tasks.ContactForceTask(contact, reference=[1.0, -1.0, 10.0], **ctor)
        return [contact, fref, tasks.OrientationTask("panda_hand_tcp"), tasks.PostureTask(), tasks.TorqueLimit()], fref

    c["ContactForceTask.weight"] = Case(make, lambda t: setattr(t, "weight", 7.0), fresh={"weight": 7.0})
    # no hard keyword: hard from the start is configure("hard") before the first tick
    c["ContactForceTask.hard"] = Case(make, lambda t: setattr(t, "hard", True), settles=True)
    c["ContactForceTask.configure"] = Case(make, lambda t: t.configure("hard", 3.0), settles=True)
    def rivalled(ctor):  # a second reference on the same wrench (what a lower level gives way to)
        stack, fref = make(ctor)
        return [*stack, tasks.ContactForceTask(stack[0], reference=[-2.0, 3.0, 5.0], weight=1e-3, name="rival")], fref

    c["ContactForceTask.priority"] = Case(rivalled, lambda t: setattr(t, "priority", 2), fresh={"priority": 2},
                                          settles=True)


def all_cases() -> dict[str, Case]:
    if "cases" not in _CACHE:
        c = _cases()
        _generic_cases(c)
        _imp_generic(c)
        _contact_force_generic(c)
        _CACHE["cases"] = c
    return _CACHE["cases"]


#: setters that do not reach the torque (library bugs: an xfail each, with the reason)
KNOWN_BROKEN: dict[str, str] = {}


# ----------------------------------------------------------------------------- running a case
#: the tick before which a case changes its parameter (of the three ticks of a case's states)
CHANGE_TICK = 1
T_CHANGE = CHANGE_TICK * DT


def _run(case: Case, ctor: dict, change_first: bool, change_at_tick: bool):
    """The torques of the three ticks and the QP of the tick of the change."""
    stack, obj = case.make(dict(ctor))
    ctrl = osc.Controller(_panda(), stack, dt=DT)
    if case.setup is not None:
        case.setup(obj)
    if change_first:
        case.change(obj)
    taus, qp = [], None
    for k, (q, v) in enumerate(case.states):
        t = DT * k
        if k == CHANGE_TICK:
            if change_at_tick:
                case.change(obj)
            if case.at_change_tick is not None:
                case.at_change_tick(obj, t)
        sensors = case.sensors[k] if isinstance(case.sensors, list) else case.sensors
        tau, res = ctrl.step(q, v, sensors, t=t)
        assert res.solved, res.fallback
        taus.append(tau.copy())
        if k == CHANGE_TICK:
            qp = [np.array(a) for a in ctrl.qp()]
    return taus, qp


def _check_case(case: Case):
    """A parameter changed on a built controller before tick 1 against a fresh controller with the new value
    from the start (constructor keywords, or the same setter before its first tick) and one that keeps the
    old value, at the same states and sensors: at tick 1 the QPs and the torques of the changed and the fresh
    controllers are equal to 1e-9 (a case that ``settles``: the torques within the solver's tolerance at tick 1,
    to 1e-9 at tick 2), and the torque differs from the old value's."""
    changed, qp_changed = _run(case, case.old, change_first=False, change_at_tick=True)
    if case.fresh is None:
        fresh, qp_fresh = _run(case, case.old, change_first=True, change_at_tick=False)
    else:
        fresh, qp_fresh = _run(case, {**case.old, **case.fresh}, change_first=False, change_at_tick=False)
    kept, _ = _run(case, case.old, change_first=False, change_at_tick=False)
    for name, a, b in zip("HgAbClu", qp_changed, qp_fresh):
        assert a.shape == b.shape, (name, a.shape, b.shape)
        finite = np.isfinite(b)
        np.testing.assert_array_equal(np.isfinite(a), finite, err_msg=f"QP {name}: infinite bounds differ")
        scale = 1.0 + (np.abs(b[finite]).max() if finite.any() else 0.0)
        np.testing.assert_allclose(a[finite], b[finite], rtol=0, atol=1e-9 * scale, err_msg=f"QP {name} at the change")
    t1 = CHANGE_TICK
    tol = 1e-5 * (1.0 + np.abs(fresh[t1]).max()) if case.settles else 1e-9
    np.testing.assert_allclose(changed[t1], fresh[t1], rtol=0, atol=tol, err_msg="torque at the tick of the change")
    np.testing.assert_allclose(changed[t1 + 1], fresh[t1 + 1], rtol=0, atol=1e-9,
                               err_msg="torque at the tick after the change")
    assert np.abs(changed[t1] - kept[t1]).max() > 1e-6, \
        f"the change did not reach the torque: {changed[t1]} vs {kept[t1]}"


def _params():
    out = []
    for key in sorted(all_cases()):
        marks = []
        if key in KNOWN_BROKEN:
            marks = [pytest.mark.xfail(reason=KNOWN_BROKEN[key], strict=True, raises=AssertionError)]
        out.append(pytest.param(key, marks=marks, id=key))
    return out


@pytest.mark.parametrize("key", _params())
def test_a_setter_reaches_the_next_tick(key):
    _check_case(all_cases()[key])


def test_set_position_reference_of_an_orientation_task_is_refused():
    stack, task = _ee_stack(tasks.OrientationTask)({})
    osc.Controller(_panda(), stack)
    with pytest.raises(TypeError, match="no position reference"):
        task.set_position_reference([0.3, 0.0, 0.5])


def test_set_orientation_reference_of_a_position_task_is_refused():
    """(It used to store a rotation the position rows never read, silently.)"""
    stack, task = _ee_stack(tasks.PositionTask)({})
    osc.Controller(_panda(), stack)
    with pytest.raises(TypeError, match="no orientation reference"):
        task.set_orientation_reference(np.eye(3))


def test_inertia_of_an_impedance_without_shaping_is_refused():
    task = tasks.StiffnessTask("panda_hand_tcp", 300.0)
    osc.Controller(_panda(), [task, tasks.PostureTask()])
    with pytest.raises(ValueError, match="without inertia shaping"):
        task.inertia = 2.0


# ----------------------------------------------------------------------------- completeness
def _case_key(key: str) -> str:
    """``Class.name`` of a case key (``Class.name(variant)``, ``Class.name[variant]``, ``HybridTask.force.name``)."""
    return key.split("(")[0].split("[")[0]


def _covered() -> set[str]:
    return {_case_key(k) for k in all_cases()} | REFUSED


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_setter_has_a_case(cls):
    """Every settable descriptor and setter method of the class (and of a HybridTask's ``.force``) has a case
    above; a parameter added later without one fails here."""
    names = settable(cls) | setter_methods(cls)
    covered = {k.split(".", 1)[1] for k in _covered() if k.split(".", 1)[0] == cls.__name__}
    missing = {n for n in names if n not in covered}
    assert not missing, f"{cls.__name__}: setters without a case in tests/test_setters.py: {sorted(missing)}"
    if cls is tasks.HybridTask:  # its force task's parameters, reached through .force
        force_names = settable(tasks.ForceTask) | setter_methods(tasks.ForceTask)
        force_names -= HYBRID_FORCE_ROWS   # its rows are the hybrid's: see the xfail below
        covered_force = {_case_key(k).split(".force.", 1)[1] for k in all_cases() if k.startswith("HybridTask.force.")}
        missing = force_names - covered_force
        assert not missing, f"HybridTask.force: setters without a case: {sorted(missing)}"
    unknown = {m for m in dir(cls) if not m.startswith("_") and inspect.isfunction(_static(cls, m))} \
        - setter_methods(cls) - OTHER_METHODS
    assert not unknown, f"{cls.__name__}: public methods neither setters nor listed in OTHER_METHODS: {sorted(unknown)}"


def _built(cls):
    """An instance of ``cls`` that belongs to a built controller."""
    panda = _panda()
    if cls in (tasks.PointContact, tasks.SurfaceContact):
        stack, (obj, _) = ({tasks.PointContact: lambda: _point(), tasks.SurfaceContact: lambda: _sole()}[cls])()
    elif cls is tasks.ContactForceTask:
        contact = tasks.PointContact("panda_hand_tcp")
        obj = tasks.ContactForceTask(contact)
        stack = [contact, obj, tasks.PostureTask()]
    elif cls in (tasks.JointPositionLimit, tasks.JointVelocityLimit, tasks.TorqueLimit):
        obj = cls()
        stack = [tasks.PostureTask(), obj]
    elif cls in (tasks.PostureTask, tasks.CoMTask, tasks.MomentumTask, tasks.JointImpedanceTask):
        obj = cls()
        stack = [obj] if cls is tasks.PostureTask else [obj, tasks.PostureTask()]
    elif cls in (tasks.ImpedanceTask, tasks.StiffnessTask):
        obj = cls("panda_hand_tcp", 300.0)
        stack = [obj, tasks.PostureTask()]
    else:
        obj = cls("panda_hand_tcp")
        stack = [obj, tasks.PostureTask()]
    ctrl = osc.Controller(panda, stack)
    return ctrl, obj


def _point():
    c = tasks.PointContact("panda_hand_tcp")
    return [c, tasks.PostureTask()], (c, None)


def _sole():
    c = tasks.SurfaceContact("panda_hand_tcp", 0.1, 0.05, sole_x=(1.0, 0.0, 0.0))
    return [c, tasks.PostureTask()], (c, None)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_the_construction_only_list_is_complete(cls):
    """Every public attribute that is not a setter is listed in CONSTRUCTION_ONLY (or is an interface flag);
    and the instance holds no public plain attribute (it would take any value and change nothing)."""
    listed = CONSTRUCTION_ONLY[cls] | INTERFACE_FLAGS
    unlisted = other_public(cls) - listed
    assert not unlisted, f"{cls.__name__}: public attributes neither setters nor listed: {sorted(unlisted)}"
    stale = CONSTRUCTION_ONLY[cls] - other_public(cls)
    assert not stale, f"{cls.__name__}: listed as construction-only but not attributes (any more?): {sorted(stale)}"
    _, obj = _built(cls)
    plain = sorted(k for k in vars(obj) if not k.startswith("_"))
    assert not plain, f"{cls.__name__}: public instance attributes: {plain}"


def _construction_only_params():
    return [pytest.param(cls, name, id=f"{cls.__name__}.{name}") for cls in CLASSES
            for name in sorted(CONSTRUCTION_ONLY[cls])]


@pytest.mark.parametrize("cls,name", _construction_only_params())
def test_construction_only_attributes_refuse_an_assignment(cls, name):
    ctrl, obj = _built(cls)
    before = getattr(obj, name)
    value = before
    if name == "name":
        value = "renamed"
    with pytest.raises(AttributeError):
        setattr(obj, name, value)
    assert name not in vars(obj)


def test_interface_flags_of_a_library_task_refuse_an_assignment():
    """The user-task interface flags (relaxable, constant_jacobian, tau_identity, uses_wrench) are the compiled
    object's on a library task: read-only (they used to be class attributes an assignment shadowed silently)."""
    accepted = []
    for cls in CLASSES:
        for name in sorted(INTERFACE_FLAGS & other_public(cls)):
            _, obj = _built(cls)
            try:
                setattr(obj, name, not getattr(obj, name))
            except AttributeError:
                continue
            accepted.append(f"{cls.__name__}.{name}")
    assert not accepted, f"assignments the controller ignores: {accepted}"


@pytest.mark.parametrize("cls", [tasks.PostureTask, tasks.JointImpedanceTask], ids=lambda c: c.__name__)
def test_a_reference_set_before_the_controller_keeps_its_velocity_and_acceleration(cls):
    """(set_reference(q, v, a) before bind used to keep q only: v and a were dropped silently.)"""
    panda = _panda()
    q, v, a = _q_ref(), np.full(7, 0.2), np.full(7, -0.5)
    early = cls()
    early.set_reference(q, v, a)   # before the controller
    osc.Controller(panda, [early])
    late = cls()
    osc.Controller(panda, [late])
    late.set_reference(q, v, a)
    np.testing.assert_array_equal(early.q_ref, late.q_ref)
    np.testing.assert_array_equal(early.v_ref, v)
    np.testing.assert_array_equal(early.a_ref, a)


def test_a_com_reference_set_after_construction_wins_over_the_constructors():
    """(The constructor's reference used to be written at bind, over a later set_reference.)"""
    com = tasks.CoMTask(reference=[0.1, 0.0, 0.5])
    com.set_reference([0.2, 0.0, 0.4])
    osc.Controller(_panda(), [com, tasks.PostureTask()])
    np.testing.assert_array_equal(com.c_ref, [0.2, 0.0, 0.4])


@pytest.mark.parametrize("make,set_bad,read", [
    (lambda: tasks.CoMTask(), lambda t: t.set_reference([np.nan, 0.0, 0.0]), lambda t: t.c_ref),
    (lambda: tasks.HybridTask("panda_hand_tcp", rotation=_FLIP), lambda t: t.set_reference([np.nan, 0.0, 0.0]),
     lambda t: t.reference),
], ids=["CoMTask", "HybridTask"])
def test_a_refused_reference_leaves_the_default_reference(make, set_bad, read):
    """(A refused set_reference used to count as set: bind then skipped the default, the reference stayed 0.)"""
    refused, fresh = make(), make()
    with pytest.raises(ValueError, match="finite"):
        set_bad(refused)
    osc.Controller(_panda(), [refused, tasks.PostureTask()])
    osc.Controller(_panda(), [fresh, tasks.PostureTask()])
    assert np.linalg.norm(read(fresh)) > 0.1   # the default: measured at q_home, not the origin
    np.testing.assert_array_equal(read(refused), read(fresh))


def test_a_velocity_limit_horizon_set_before_the_controller_is_kept():
    """(bind used to overwrite it with the constructor's value or 10 dt.)"""
    given, default = tasks.JointVelocityLimit(), tasks.JointVelocityLimit()
    given.horizon = 0.02
    osc.Controller(_panda(), [tasks.PostureTask(), given], dt=1e-3)
    osc.Controller(_panda(), [tasks.PostureTask(), default], dt=2e-3)
    assert given.horizon == 0.02 and default.horizon == pytest.approx(0.02)
    assert tasks.JointVelocityLimit(horizon=0.05).horizon == 0.05


def test_the_check_catches_a_setter_that_does_not_write_through(monkeypatch):
    """Meta-test: a FrameTask.set_gains that works at construction but, once the task belongs to a controller,
    keeps the gains on the Python side only fails the check (the changed controller's QP stays the old one)."""
    case = all_cases()["FrameTask.set_gains"]
    _check_case(case)
    original = tasks.FrameTask.set_gains

    def set_gains(self, kp, kd=None):
        if self._owner() is None:
            original(self, kp, kd)
        else:
            self._gains_py = (kp, kd)

    monkeypatch.setattr(tasks.FrameTask, "set_gains", set_gains)
    with pytest.raises(AssertionError, match="QP g at the change"):  # gains enter g = −Σ w Aᵀ b
        _check_case(case)


@pytest.mark.parametrize("name", sorted(HYBRID_FORCE_ROWS))
def test_the_row_settings_of_a_hybrids_force_task_take_effect_or_refuse(name):
    change = {"weight": lambda f: setattr(f, "weight", 7.0), "hard": lambda f: setattr(f, "hard", True),
              "configure": lambda f: f.configure("hard", 7.0), "priority": lambda f: setattr(f, "priority", 2)}[name]
    case = Case(_hybrid_make, lambda h: change(h.force), sensors=WRENCH)
    try:
        changed, _ = _run(case, {}, change_first=False, change_at_tick=True)
    except (AttributeError, TypeError, ValueError):
        return   # refused: fine
    kept, _ = _run(case, {}, change_first=False, change_at_tick=False)
    assert np.abs(changed[CHANGE_TICK] - kept[CHANGE_TICK]).max() > 1e-6, \
        f"hybrid.force.{name}: accepted, no effect on the torque"
