"""The compiled tick: :class:`~osc.Controller`'s per-tick work in one C++ call.

``osc._core`` (built from ``src/qposc_core`` by ``pip install``) runs, for one state, the
pinocchio pass, the wrist F/T payload compensation and reading checks (finite, stale,
timeout), every task's rows (with the force laws' state: integrator, contact search, runaway
protection), the QP assembly of the ``"reduced"`` formulation, the ProxSuite solve (same
settings, warm start and cold retry as :class:`~osc.solvers.ProxQPSolver`), the residual check,
the torque extraction and the clamp: the same QP as the Python path (:mod:`osc.formulation`,
:mod:`tasks`), row for row, in one call instead of about a hundred numpy / pinocchio calls.
``tests/test_core.py`` replays every supported scenario through both paths side by side
(τ and λ within 1e-6 relative; measured ≤ 1e-10).

The controller uses it when every item of its stack is one of :data:`SUPPORTED` (exact
types), the formulation is ``"reduced"``, the solver is a :class:`~osc.solvers.ProxQPSolver`
and the robot's joints are of a supported type; otherwise, or with ``QPOSC_CORE=0`` in the
environment, or when the extension was not built, it runs the Python path.
``Controller.core_status`` says which and why.

Parameters stay owned by the Python tasks: their setters (references, gains, weights,
contact ramps, force references, ``ForceTask.reset``) push the new values to the compiled
stack (:meth:`CompiledStack.push`); the per-tick reference setters have a one-call fast path
that checks the values in C++ (a refused value goes through the Python checks, which name
it). Parameters without a setter (the force laws' gains, limits and law; an impedance's
stiffness, damping and inertia; ``MomentumTask.kd``) are read when the controller is built:
assign one of them, then call ``Controller.rebuild()``.
A tick the compiled stack cannot accept (bad input, solver failure, residual, missing or stale
F/T reading) is handed whole to the Python path, which applies the failure policy of
:mod:`osc.safety`; the state the compiled stack keeps (held contact placements, force-law
state, last wrench) moves to the Python tasks before that tick and back after it.
"""

from __future__ import annotations

import os

import numpy as np

try:
    from . import _core
except ImportError as exc:  # not built (no compiler at install time)
    _core = None
    _IMPORT_ERROR = str(exc)
else:
    _IMPORT_ERROR = ""

__all__ = ["SUPPORTED", "CompiledStack", "available", "compile_stack", "kinematics"]

_JOINTS = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2, "JointModelPX": 3, "JointModelPY": 4,
           "JointModelPZ": 5, "JointModelFreeFlyer": 6, "JointModelRevoluteUnaligned": 7,
           "JointModelPrismaticUnaligned": 8, "JointModelRUBX": 9, "JointModelRUBY": 10, "JointModelRUBZ": 11}

#: the task, constraint and contact classes (exact types) the compiled tick implements; the rows of
#: a contact (friction pyramid, normal and CoP bounds, rigid motion) come with it
SUPPORTED = ("FrameTask", "PositionTask", "OrientationTask", "PostureTask", "CoMTask", "MomentumTask",
             "ContactForceTask", "ForceTask", "HybridTask", "ImpedanceTask", "StiffnessTask",
             "JointImpedanceTask", "TorqueLimit", "JointPositionLimit", "JointVelocityLimit", "PointContact",
             "SurfaceContact")

(FRAME, POSTURE, COM, FORCE_REF, TORQUE_LIMIT, JPOS_LIMIT, JVEL_LIMIT, CONE, MOTION, MOMENTUM, FORCE, HYBRID,
 IMPEDANCE, JOINT_IMPEDANCE) = range(14)
SOFT, HARD, CONSTRAINT = range(3)
_LAWS = {"explicit": 0, "fe": 1, "fd": 2}
_STATUS = ("contact", "searching", "no_contact")
_STATUS_CODE = {s: k for k, s in enumerate(_STATUS)}


def _force_law(task):
    """The ``_core.ForceLawState`` of a :class:`~tasks.ForceTask` (parameters and state)."""
    s = _core.ForceLawState()
    s.law, s.d = _LAWS[task.law], task.d
    s.f_d, s.fdot_d, s.fddot_d = task.f_d, task.fdot_d, task.fddot_d
    s.kp, s.ki, s.damping, s.integral_limit = task.kp_f, task.ki_f, task.damping, task.integral_limit
    s.speed_limit, s.k_speed, s.search_distance = task.speed_limit, task.k_speed, task.search_distance
    s.contact_threshold, s.k_e, s.kpf, s.kvf = task.contact_threshold, task.k_e or 0.0, task.kpf, task.kvf
    s.dt, s.derivative_velocity = task.dt, task.derivative == "velocity"
    s.compensate_tangential = task.compensate_tangential
    return s


def _force_state(task) -> tuple:
    """The law state of a :class:`~tasks.ForceTask` as ``Tick.set_force_state`` takes it."""
    start, hold, fp, vp = task._search_start, task._hold, task._f_prev, task._vel_prev
    return (float(task._integral), _STATUS_CODE[task._status], bool(task._limited), start is not None,
            0.0 if start is None else float(start), hold is not None, np.zeros(3) if hold is None else hold,
            fp is not None, 0.0 if fp is None else float(fp), vp is not None, 0.0 if vp is None else float(vp),
            float(task._command), float(task._force))


def available() -> tuple[bool, str]:
    """(whether the compiled tick can be used, why not)."""
    if os.environ.get("QPOSC_CORE", "1").lower() in ("0", "off", "false", "no"):
        return False, "disabled by QPOSC_CORE"
    if _core is None:
        return False, f"osc._core not built ({_IMPORT_ERROR})"
    return True, ""


def kinematics(model):
    """A ``_core.Kinematics`` with the same joints, inertias, frames, damping, armature and gravity
    as the pinocchio ``model`` (ValueError for a joint type it does not know)."""
    joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        kind = jm.shortname()
        if kind not in _JOINTS:
            raise ValueError(f"joint {model.names[i]!r} of type {kind} is not supported by the compiled tick")
        s = _core.JointSpec()
        s.type = _JOINTS[kind]
        if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            s.axis = np.array(jm.extract().axis, dtype=float)
        s.parent = int(model.parents[i])
        M = model.jointPlacements[i]
        s.R, s.p = np.array(M.rotation), np.array(M.translation)
        Y = model.inertias[i]
        s.mass, s.lever, s.inertia = float(Y.mass), np.array(Y.lever), np.array(Y.inertia)
        s.name = model.names[i]
        joints.append(s)
    frames = []
    for f in model.frames:
        s = _core.FrameSpec()
        s.name, s.parent_joint, s.parent_frame = f.name, int(f.parentJoint), int(f.parentFrame)
        s.R, s.p, s.type = np.array(f.placement.rotation), np.array(f.placement.translation), int(f.type)
        frames.append(s)
    return _core.Kinematics(joints, frames, np.array(model.damping, dtype=float),
                            np.array(model.armature, dtype=float), np.array(model.gravity.linear, dtype=float))


class CompiledStack:
    """A controller's stack as one ``_core.Tick``; built by :func:`compile_stack`."""

    def __init__(self, ctrl, form, contacts, items) -> None:
        robot = ctrl.robot
        solver = ctrl.solver
        s = _core.SolverSettings()
        s.eps_abs, s.max_iter, s.max_iter_in, s.rho = solver.eps_abs, solver.max_iter, solver.max_iter_in, solver.rho
        s.warm_start, s.update_preconditioner = solver.warm_start, solver.update_preconditioner
        s.eps_infeasible = -1.0 if solver.eps_infeasible is None else float(solver.eps_infeasible)
        s.active_set_guess = -1 if solver.active_set_guess is None else int(bool(solver.active_set_guess))
        self.kin = kinematics(robot.model)
        self.tick = _core.Tick(self.kin, robot.na, [c for _, c in contacts], [it for _, it in items],
                               form.A.shape[0], form.C.shape[0], float(ctrl._reg), ctrl._tau_max,
                               ctrl.residual_tol, s)
        self.na, self.nv, self.nlam = robot.na, robot.nv, form.nlam
        self.contacts = [c for c, _ in contacts]
        #: the item kind of each item index (a stack item knows its index as ``_core_i``)
        self.kinds = [it.kind for _, it in items]
        #: the tasks whose errors the step returns, in its order (the constraints have none)
        self.error_tasks = [obj for obj, it in items if it.role != CONSTRAINT]
        # the step sets these tasks' ``error`` and the contacts' ``last_lambda`` itself
        self.tick.bind_python(self.error_tasks, [t.name for t in self.error_tasks], self.contacts)
        from .controller import StepResult

        # and the controller's per-tick state, and it builds the StepResult (Controller.step) from
        # its 15 fields in order (bindings.cpp run_impl)
        if len(StepResult._fields) != 15:
            raise RuntimeError(f"osc._core builds a StepResult of 15 fields, StepResult has {len(StepResult._fields)}")
        self.tick.bind_controller(ctrl, ctrl._rd, StepResult, float(ctrl.dt))
        #: the force tasks (ForceTask objects, also those inside a HybridTask) and their item index
        self.force_tasks = []
        #: a Python-path tick is running: the force tasks' state lives in Python meanwhile
        self.python_tick = False
        self.needs_wrench = False
        for i, (obj, it) in enumerate(items):
            if it.kind in (FORCE, HYBRID):
                self.force_tasks.append((obj if it.kind == FORCE else obj.force, i))
                self.needs_wrench = True
            elif it.kind == IMPEDANCE and obj.shaping:
                self.needs_wrench = True
        #: the F/T payload compensation runs in the compiled tick (the robot has a wrist sensor)
        self.has_estimator = robot.ft_sensor_link is not None and robot.payload is not None
        if self.has_estimator:
            from .sensing import WrenchEstimator

            est = WrenchEstimator(robot)
            pl = robot.payload
            self.tick.set_estimator(est.sensor_id, est.tool_id, float(pl.mass), np.asarray(pl.com, dtype=float),
                                    np.asarray(pl.inertia, dtype=float), float(ctrl.dt))
        self.tick.stale_ticks = int(ctrl._stale_ticks)
        if ctrl._rd.wrench is not None:
            self.tick.set_wrench(ctrl._rd.wrench, int(ctrl._rd.wrench_stale))
        self._contact_index = {id(c): j for j, (c, _) in enumerate(contacts)}

    # ------------------------------------------------------------------ parameter pushes
    def push(self, obj) -> None:
        """Copy ``obj``'s current parameters (a task or a contact) to the compiled stack."""
        j = self._contact_index.get(id(obj))
        if j is not None:
            t0, a0, slope = obj._ramp
            self.tick.set_ramp(j, float(t0), float(a0), float(slope), float(obj.ramp_force))
            return
        i = obj._core_i
        kind = self.kinds[i]
        tk = self.tick
        if kind == FRAME:
            tk.set_gains(i, obj.kp, obj.kd)
            tk.set_frame(i, obj._offset, obj._p_ref, obj._R_ref)
        elif kind == POSTURE:
            tk.set_gains(i, obj.kp, obj.kd)
            tk.set_posture(i, obj._offset, obj.q_ref)
        elif kind == COM:
            tk.set_gains(i, obj.kp, obj.kd)
            tk.set_com(i, obj.c_ref, obj.v_ref, obj.a_ref)
        elif kind == FORCE_REF:
            tk.set_force_ref(i, obj.b)
        elif kind == MOMENTUM:
            tk.set_momentum(i, obj.h_ref, obj.dh_ref, obj.kd)
        elif kind == FORCE:
            tk.set_force_reference(i, obj.f_d, obj.fdot_d, obj.fddot_d)
            tk.set_force_state(i, *_force_state(obj))
        elif kind == HYBRID:
            tk.set_hybrid(i, obj._x_ref, obj._v6_ref, obj._a6_ref, obj._R_ref)
        elif kind == IMPEDANCE:
            tk.set_impedance(i, obj._x_ref, obj._v_ref, obj._a_ref)
        elif kind == JOINT_IMPEDANCE:
            tk.set_joint_impedance(i, obj.q_ref, obj.v_ref, obj.a_ref)

    def push_force(self, task) -> None:
        """A ForceTask's (also inside a HybridTask) reference and law state."""
        i = task._core_i
        self.tick.set_force_reference(i, task.f_d, task.fdot_d, task.fddot_d)
        self.tick.set_force_state(i, *_force_state(task))

    def pull_force(self, task) -> None:
        """Copy the law state the compiled stack holds into the Python ForceTask."""
        if self.python_tick:
            return
        (task._integral, status, task._limited, has_start, start, has_hold, hold, has_fp, fp, has_vp, vp,
         task._command, task._force) = self.tick.get_force_state(task._core_i)
        task._status = _STATUS[status]
        task._search_start = start if has_start else None
        task._hold = np.array(hold) if has_hold else None
        task._f_prev = fp if has_fp else None
        task._vel_prev = vp if has_vp else None

    def push_frame_position(self, obj) -> None:
        self.tick.set_frame_position(obj._core_i, obj._offset, obj._p_ref)

    def push_weight(self, task) -> None:
        """A stack task's weight (``Controller._weight_changed``)."""
        self.tick.set_weight(task._core_i, float(task.weight))

    def reset_motion(self, contact) -> None:
        self.tick.reset_motion_ref(self._contact_index[id(contact)])

    def sync_to_python(self) -> None:
        """Hand the state the compiled stack keeps (held contact placements, force-law state) to the
        Python tasks, before a tick runs through the Python path (:meth:`sync_from_python` after)."""
        import pinocchio as pin

        for task, _ in self.force_tasks:
            self.pull_force(task)
        self.python_tick = True
        for j, c in enumerate(self.contacts):
            motion = getattr(c, "_motion", None)
            if motion is None:
                continue
            ref = self.tick.motion_ref(j)
            motion._ref = None if ref is None else pin.SE3(ref[0], ref[1])

    def sync_from_python(self, rd) -> None:
        """After a Python-path tick: its force-law state, held placements and wrench back to the
        compiled stack."""
        self.python_tick = False
        for task, _ in self.force_tasks:
            self.push_force(task)
        for j, c in enumerate(self.contacts):
            motion = getattr(c, "_motion", None)
            if motion is not None and motion._ref is None:
                self.tick.reset_motion_ref(j)
            elif motion is not None:
                self.tick.set_motion_ref(j, np.array(motion._ref.rotation), np.array(motion._ref.translation))
        if rd.wrench is not None:
            self.tick.set_wrench(rd.wrench, int(rd.wrench_stale))

    def detach(self) -> None:
        """Stop receiving parameter pushes (the controller was rebuilt)."""
        for obj in self._objects:
            if getattr(obj, "_refs_in_core", False):  # references held here only: take them back first
                obj._pull_refs()
            obj._core = None


def compile_stack(ctrl) -> tuple[CompiledStack | None, str]:
    """(the compiled stack of ``ctrl``, "") or (None, why the Python path is used)."""
    ok, why = available()
    if not ok:
        return None, why
    from tasks.com import CoMTask
    from tasks.contact import PointContact, SurfaceContact, _ContactMotion, _ContactRows
    from tasks.force import ContactForceTask, ForceTask
    from tasks.frame import FrameTask, OrientationTask, PositionTask
    from tasks.hybrid import HybridTask
    from tasks.impedance import ImpedanceTask, JointImpedanceTask, StiffnessTask
    from tasks.limits import JointPositionLimit, JointVelocityLimit, TorqueLimit
    from tasks.momentum import MomentumTask
    from tasks.posture import PostureTask

    from .solvers import ProxQPSolver

    form = ctrl.formulation
    if form.mode != "reduced":
        return None, f"formulation {form.mode!r} (the compiled tick implements 'reduced')"
    if type(ctrl.solver) is not ProxQPSolver:
        return None, f"solver {getattr(ctrl.solver, 'name', type(ctrl.solver).__name__)!r} (the compiled tick uses ProxSuite)"
    if form.nu not in (0, 6):
        return None, f"{form.nu} unactuated rows"
    contacts = []
    # pinned contacts are the ones a task owns (its ``contacts``, as the controller adds them)
    owned = {id(c) for t in form.soft + form.hard for c in getattr(t, "contacts", ())}
    for c in ctrl.contacts:
        if type(c) not in (PointContact, SurfaceContact) or (c.pinned and id(c) not in owned):
            return None, f"contact {c.name!r} ({type(c).__name__}{', pinned' if c.pinned else ''}) is not supported"
        s = _core.ContactSpec()
        s.fid, s.dim, s.lam0, s.radius = c.frame_id, c.dim, c.lam_slice.start, c.radius
        s.rNx, s.normal = c._rNx, np.array(c.basis[:, 2])
        t0, a0, slope = c._ramp
        s.t0, s.a0, s.slope, s.ramp_force = float(t0), float(a0), float(slope), float(c.ramp_force)
        s.f_min, s.f_max = c.f_min, c.f_max
        contacts.append((c, s))
    cidx = {id(c): j for j, (c, _) in enumerate(contacts)}
    items = []

    def add(obj, role, row):
        it = _core.Item()
        it.role, it.row, it.dim = role, row, obj.dim
        t = type(obj)
        if t in (FrameTask, PositionTask, OrientationTask):
            kind = FRAME
            it.fid, it.r0 = obj.frame_id, obj._rows.start
            it.kp, it.kd, it.offset, it.p_ref, it.R_ref = obj.kp, obj.kd, obj._fresh_offset(), obj._p_ref, obj._R_ref
        elif t is PostureTask:
            kind = POSTURE
            it.kp, it.kd, it.offset, it.q_ref = obj.kp, obj.kd, obj._fresh_offset(), obj.q_ref
            it.q_lo, it.q_hi = obj._q_lo, obj._q_hi
        elif t is CoMTask:
            kind = COM
            it.axes, it.kp, it.kd = list(obj.axes), obj.kp, obj.kd
            it.c_ref, it.cv_ref, it.ca_ref = obj.c_ref, obj.v_ref, obj.a_ref
        elif t is MomentumTask:
            kind = MOMENTUM
            it.r0, it.kd, it.h_ref, it.dh_ref = obj.rows.start, obj.kd, obj.h_ref, obj.dh_ref
        elif t is ForceTask:
            kind = FORCE
            it.fid, it.contact, it.B, it.err_dim = obj.frame_id, cidx[id(obj.contact)], obj.lam_blocks[0][1], 1
            it.fl = _force_law(obj)
        elif t is HybridTask:
            kind = HYBRID
            it.fid, it.contact = obj.frame_id, cidx[id(obj.force.contact)]
            it.B, it.err_dim, it.n_motion = obj.lam_blocks[0][1], obj.n_motion + 1, obj.n_motion
            it.P, it.kp_m, it.kd6 = obj._P, obj._kp_m, obj._kd6
            it.v6_ref, it.a6_ref, it.p_ref, it.R_ref = obj._v6_ref, obj._a6_ref, obj._x_ref, obj._R_ref
            it.hold_orientation = obj.hold_orientation
            it.fl = _force_law(obj.force)
        elif t in (ImpedanceTask, StiffnessTask):
            kind = IMPEDANCE
            it.fid, it.D, it.stiffness, it.err_dim = obj.frame_id, obj.D, obj.stiffness, obj.k
            it.damping = np.zeros(0) if obj.damping is None else obj.damping
            it.inertia = obj.inertia if obj.shaping else np.zeros(0)
            it.damping_ratio = obj.damping_ratio
            it.p_ref, it.cv_ref, it.ca_ref = obj._x_ref, obj._v_ref, obj._a_ref
            if obj.shaping:
                it.contact, it.B = cidx[id(obj.contacts[0])], obj.lam_blocks[0][1]
        elif t is JointImpedanceTask:
            kind = JOINT_IMPEDANCE
            it.kp, it.kd, it.q_ref, it.lim_a, it.lim_b = obj.kp, obj.kd, obj.q_ref, obj.v_ref, obj.a_ref
        elif t is ContactForceTask:
            kind = FORCE_REF
            it.contact, it.scale, it.b_const = cidx[id(obj.contact)], obj.scale, obj.b
        elif t is TorqueLimit:
            kind = TORQUE_LIMIT
            it.lim_b = obj.tau_max
        elif t is JointPositionLimit:
            kind = JPOS_LIMIT
            it.lim_a, it.lim_b, it.horizon = obj.q_min, obj.q_max, obj.horizon
        elif t is JointVelocityLimit:
            kind = JVEL_LIMIT
            it.lim_b, it.horizon = obj.v_max, obj.T
        elif t is _ContactRows:
            kind = CONE
            c = obj.contact
            it.contact, it.G, it.normal_row = cidx[id(c)], c.cone_rows(), obj._normal_row
        elif t is _ContactMotion:
            kind = MOTION
            it.contact, it.kp, it.kd = cidx[id(obj.contact)], obj.kp, obj.kd
            if obj._ref is not None:
                it.R_ref, it.p_ref, it.has_ref = np.array(obj._ref.rotation), np.array(obj._ref.translation), True
        else:
            raise TypeError(f"{type(obj).__name__} {obj.name!r}")
        if role == SOFT:
            it.weight = float(obj.weight)
        it.kind = kind
        items.append((obj, it))

    try:
        for task in form.soft:
            add(task, SOFT, 0)
        for task, rows in zip(form.hard, form.hard_rows):
            add(task, HARD, rows.start + form.m_dyn)
        for con, rows in zip(form.constraints, form.cons_rows):
            add(con, CONSTRAINT, rows.start)
    except TypeError as exc:
        return None, f"{exc} is not supported by the compiled tick"
    try:
        stack = CompiledStack(ctrl, form, contacts, items)
    except ValueError as exc:
        return None, str(exc)
    stack._objects = [obj for obj, _ in items] + [c for c, _ in contacts]
    for obj in stack._objects:
        obj._core = stack
    for i, (obj, _) in enumerate(items):
        obj._core_i = i
    for task, i in stack.force_tasks:  # a HybridTask's inner ForceTask talks to the hybrid item
        task._core, task._core_i = stack, i
        stack._objects.append(task)
        stack.tick.set_force_state(i, *_force_state(task))
    return stack, ""
