"""The compiled tick: :class:`~osc.Controller`'s per-tick work in one C++ call.

``osc._core`` (built from ``src/qposc_core`` by ``pip install``) runs, for one state, the
pinocchio pass, every task's rows, the QP assembly of the ``"reduced"`` formulation, the
ProxSuite solve (same settings, warm start and cold retry as :class:`~osc.solvers.ProxQPSolver`),
the residual check, the torque extraction and the clamp: the same QP as the Python path
(:mod:`osc.formulation`, :mod:`tasks`), row for row, in one call instead of about a hundred
numpy / pinocchio calls. ``tests/test_core.py`` checks the two paths against each other on
every supported stack (τ within 1e-6 relative).

The controller uses it when every item of its stack is one of :data:`SUPPORTED` (exact
types), the formulation is ``"reduced"``, the solver is a :class:`~osc.solvers.ProxQPSolver`
and the robot's joints are of a supported type; otherwise, or with ``QPOSC_CORE=0`` in the
environment, or when the extension was not built, it runs the Python path.
``Controller.core_status`` says which and why.

Parameters stay owned by the Python tasks: their setters (references, gains, weights,
contact ramps) push the new values to the compiled stack (:meth:`CompiledStack.push`).
A tick the compiled stack cannot accept (solver failure, residual, non-finite result) is
handed whole to the Python path, which applies the failure policy of :mod:`osc.safety`.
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

__all__ = ["available", "kinematics", "CompiledStack", "compile_stack", "SUPPORTED"]

_JOINTS = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2, "JointModelPX": 3, "JointModelPY": 4,
           "JointModelPZ": 5, "JointModelFreeFlyer": 6, "JointModelRevoluteUnaligned": 7,
           "JointModelPrismaticUnaligned": 8, "JointModelRUBX": 9, "JointModelRUBY": 10, "JointModelRUBZ": 11}

#: the task, constraint and contact classes (exact types) the compiled tick implements; the rows of
#: a contact (friction pyramid, normal and CoP bounds, rigid motion) come with it
SUPPORTED = ("FrameTask", "PositionTask", "OrientationTask", "PostureTask", "CoMTask", "MomentumTask",
             "ContactForceTask", "TorqueLimit", "JointPositionLimit", "JointVelocityLimit", "PointContact",
             "SurfaceContact")

FRAME, POSTURE, COM, FORCE_REF, TORQUE_LIMIT, JPOS_LIMIT, JVEL_LIMIT, CONE, MOTION, MOMENTUM = range(10)
SOFT, HARD, CONSTRAINT = range(3)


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


def _vec(x, n=None) -> np.ndarray:
    a = np.array(x, dtype=float).reshape(-1)
    if n is not None and a.shape != (n,):
        raise ValueError(f"expected {n} entries, got {a.shape}")
    return a


class CompiledStack:
    """A controller's stack as one ``_core.Tick``; built by :func:`compile_stack`."""

    def __init__(self, ctrl, form, contacts, items, index) -> None:
        robot = ctrl.robot
        solver = ctrl.solver
        s = _core.SolverSettings()
        s.eps_abs, s.max_iter, s.max_iter_in, s.rho = solver.eps_abs, solver.max_iter, solver.max_iter_in, solver.rho
        s.warm_start, s.update_preconditioner = solver.warm_start, solver.update_preconditioner
        s.eps_infeasible = -1.0 if solver.eps_infeasible is None else float(solver.eps_infeasible)
        self.kin = kinematics(robot.model)
        self.tick = _core.Tick(self.kin, robot.na, [c for _, c in contacts], [it for _, it in items],
                               form.A.shape[0], form.C.shape[0], float(ctrl._reg), ctrl._tau_max,
                               ctrl.residual_tol, s)
        self.na, self.nv, self.nlam = robot.na, robot.nv, form.nlam
        self.contacts = [c for c, _ in contacts]
        #: Python item -> index in the compiled stack
        self.index = index
        #: (task, slice of the errors vector) in the order the core writes them
        self.error_slices = []
        off = 0
        for obj, it in items:
            if it.role != CONSTRAINT:
                self.error_slices.append((obj, slice(off, off + it.dim)))
                off += it.dim
        self.n_errors = off
        na, nv, nl = self.na, self.nv, self.nlam
        #: slices of the step output: τ, q̈, λ, task errors (after 8 status entries)
        self.slices = (slice(8, 8 + na), slice(8 + na, 8 + na + nv), slice(8 + na + nv, 8 + na + nv + nl),
                       slice(8 + na + nv + nl, 8 + na + nv + nl + off))
        self.lam_slices = [(c, c.lam_slice) for c in self.contacts]
        self._contact_index = {id(c): j for j, (c, _) in enumerate(contacts)}

    # ------------------------------------------------------------------ parameter pushes
    def push(self, obj) -> None:
        """Copy ``obj``'s current parameters (a task or a contact) to the compiled stack."""
        j = self._contact_index.get(id(obj))
        if j is not None:
            t0, a0, slope = obj._ramp
            self.tick.set_ramp(j, float(t0), float(a0), float(slope), float(obj.ramp_force))
            return
        i, kind = self.index[id(obj)]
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

    def push_frame_position(self, obj) -> None:
        i, _ = self.index[id(obj)]
        self.tick.set_frame_position(i, obj._offset, obj._p_ref)

    def push_weight(self, obj) -> None:
        entry = self.index.get(id(obj))
        if entry is not None:
            self.tick.set_weight(entry[0], float(obj.weight))

    def reset_motion(self, contact) -> None:
        self.tick.reset_motion_ref(self._contact_index[id(contact)])

    def sync_to_python(self) -> None:
        """Hand the state the compiled stack keeps (held contact placements) to the Python tasks,
        before a tick runs through the Python path."""
        import pinocchio as pin

        for j, c in enumerate(self.contacts):
            motion = getattr(c, "_motion", None)
            if motion is None:
                continue
            ref = self.tick.motion_ref(j)
            motion._ref = None if ref is None else pin.SE3(ref[0], ref[1])

    def detach(self) -> None:
        """Stop receiving parameter pushes (the controller was rebuilt)."""
        for obj in self._objects:
            obj._core = None


def compile_stack(ctrl) -> tuple[CompiledStack | None, str]:
    """(the compiled stack of ``ctrl``, "") or (None, why the Python path is used)."""
    ok, why = available()
    if not ok:
        return None, why
    from tasks.com import CoMTask
    from tasks.contact import PointContact, SurfaceContact, _ContactMotion, _ContactRows
    from tasks.force import ContactForceTask
    from tasks.frame import FrameTask, OrientationTask, PositionTask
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
    for c in ctrl.contacts:
        if type(c) not in (PointContact, SurfaceContact) or c.pinned:
            return None, f"contact {c.name!r} ({type(c).__name__}{', pinned' if c.pinned else ''}) is not supported"
        s = _core.ContactSpec()
        s.fid, s.dim, s.lam0, s.radius = c.frame_id, c.dim, c.lam_slice.start, c.radius
        s.rNx, s.normal = c._rNx, np.array(c.basis[:, 2])
        t0, a0, slope = c._ramp
        s.t0, s.a0, s.slope, s.ramp_force = float(t0), float(a0), float(slope), float(c.ramp_force)
        s.f_min, s.f_max = c.f_min, c.f_max
        contacts.append((c, s))
    cidx = {id(c): j for j, (c, _) in enumerate(contacts)}
    items, index = [], {}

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
        elif t is CoMTask:
            kind = COM
            it.axes, it.kp, it.kd = list(obj.axes), obj.kp, obj.kd
            it.c_ref, it.cv_ref, it.ca_ref = obj.c_ref, obj.v_ref, obj.a_ref
        elif t is MomentumTask:
            kind = MOMENTUM
            it.r0, it.kd, it.h_ref, it.dh_ref = obj.rows.start, obj.kd, obj.h_ref, obj.dh_ref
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
        index[id(obj)] = (len(items), kind)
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
        stack = CompiledStack(ctrl, form, contacts, items, index)
    except ValueError as exc:
        return None, str(exc)
    stack._objects = [obj for obj, _ in items] + [c for c, _ in contacts]
    for obj in stack._objects:
        obj._core = stack
    for obj, (i, _) in ((o, index[id(o)]) for o, _ in items):
        obj._core_i = i
    return stack, ""
