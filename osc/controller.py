"""The whole-body operational-space controller: one QP per tick.

    >>> import robots, tasks, osc
    >>> panda = robots.load("panda")
    >>> ee = tasks.FrameTask("panda_hand_tcp", kp=100.0)
    >>> ctrl = osc.Controller(panda, [ee, tasks.PostureTask(), tasks.TorqueLimit()])
    >>> tau, res = ctrl.step(panda.q_home, np.zeros(7))

Each :meth:`Controller.step`:

1. checks the inputs (shapes, finite values);
2. runs one pinocchio pass (:class:`~osc.robot_data.RobotData`);
3. lets every task and constraint write its rows (:class:`~osc.formulation.Formulation`);
4. solves the QP (ProxSuite, kept alive and warm-started);
5. returns ``τ`` and a :class:`StepResult`.

Failure policy (:mod:`osc.safety`): a tick's QP solution is used only if the solver
reports success, it is finite and its constraint residual is at most ``residual_tol``.
Otherwise the controller (1) re-solves once the *relaxed* problem (hard tasks and joint
limits as exact-penalty slacks; dynamics, contact cones and torque limits kept hard) and,
if that fails too, (2) returns the *safe hold* torque ``τ = clip(h(q, v) − M(q) K_hold v,
−τ_max, τ_max)`` (gravity and Coriolis compensation plus joint damping ``K_hold`` = 20 1/s).
A stale wrist F/T reading (longer than ``wrench_timeout``) for a task that uses it goes to
the hold directly. ``result.fallback`` says which level fired and why (``"relaxed: …"`` /
``"hold: …"``), ``result.solved`` is ``False`` then. Every returned τ is clamped to the
torque limits ``τ_max`` (URDF effort limits, tightened by any :class:`~tasks.TorqueLimit` of
the stack); ``result.clipped`` says when that changed it by more than ``residual_tol``.
It never returns a torque it did not check.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np

from tasks.base import Constraint, Task
from tasks.contact import Contact

from . import core as _corelib
from .formulation import Formulation
from .robot_data import RobotData
from .safety import Relaxation, clamp_torque, constraint_violation, safe_hold
from .solvers import make_solver

__all__ = ["Controller", "StepResult"]

_perf = time.perf_counter
_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


class StepResult(NamedTuple):
    """Everything one tick produced. Times are seconds.

    Attributes:
        tau: joint torques sent to the actuators (na).
        qdd: joint accelerations the QP planned (nv).
        lam: contact wrenches (empty without contacts).
        task_errors: each task's error (reference − measured) by task name.
        solved: the QP solver reported success.
        status: the solver's status string.
        iterations: solver iterations.
        fallback: ``None``, or which fallback level produced ``tau`` and why:
            ``"relaxed: <reason>"`` (the relaxed QP's solution) or ``"hold: <reason>"`` (the
            safe hold torque); see :mod:`osc.safety`.
        t_model, t_assembly, t_solve, t_total: time in the pinocchio pass, in the task
            rows and QP assembly, in the (nominal) solver, and in the whole ``step`` call.
        relaxed: ``tau`` comes from the relaxed QP (some hard row is violated, see
            ``Controller.relaxation.slack``).
        clipped: ``tau`` was clamped to the torque limits by more than ``residual_tol``.
        residual: constraint residual of the accepted solution (NaN for the hold).
    """

    tau: np.ndarray
    qdd: np.ndarray
    lam: np.ndarray
    task_errors: dict
    solved: bool
    status: str
    iterations: int
    fallback: str | None
    t_model: float
    t_assembly: float
    t_solve: float
    t_total: float
    relaxed: bool = False
    clipped: bool = False
    residual: float = 0.0


@dataclass
class _Stack:
    tasks: list = field(default_factory=list)
    constraints: list = field(default_factory=list)


class Controller:
    """QP-based operational-space controller for one robot.

    Args:
        robot: a :class:`robots.Robot`.
        tasks: tasks and constraints, in any order (``Task`` instances become costs or hard
            equalities, ``Constraint`` instances inequalities).
        dt: control period [s] (used by limits with horizons).
        solver: ``"proxsuite"`` (default) or a qpsolvers backend name (``"osqp"``, ``"daqp"``,
            ``"quadprog"``, …) or a solver object.
        formulation: ``"reduced"`` (τ eliminated, default) or ``"full"`` (x = [q̈, τ]).
        regularization: ``ε`` of the ``ε ‖x‖²`` term that keeps the Hessian positive definite.
        residual_tol: largest constraint residual ``max(‖A x − b‖∞, bound violation)`` a QP
            solution may have to be used (units of the rows: m/s², rad/s², N·m, N).
        relax: on a failed tick, try the relaxed QP before the safe hold.
        wrench_timeout: longest F/T dropout [s] a task using the measured wrench rides
            through on the last valid reading; beyond it the controller holds.
        compiled: run the ticks through the compiled tick (:mod:`osc.core`) when the stack allows
            it (default). ``False`` keeps the Python path, whose tasks fill their rows
            (``A_qdd``, ``b``) every tick for inspection; the torques are the same.
    """

    HOLD_DAMPING = 20.0  # [1/s] joint damping of the safe hold torque

    def __init__(
        self,
        robot,
        tasks: Sequence[Task | Constraint],
        *,
        dt: float = 1e-3,
        solver="proxsuite",
        formulation: str = "reduced",
        regularization: float = 1e-9,
        residual_tol: float = 1e-5,
        relax: bool = True,
        wrench_timeout: float = 0.1,
        compiled: bool = True,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0 [s], got {dt!r}")
        if not (math.isfinite(residual_tol) and residual_tol > 0):
            raise ValueError(f"residual_tol must be finite and > 0, got {residual_tol!r}")
        if not (math.isfinite(wrench_timeout) and wrench_timeout >= 0):
            raise ValueError(f"wrench_timeout must be finite and >= 0 [s], got {wrench_timeout!r}")
        self.residual_tol = float(residual_tol)
        self.relax = bool(relax)
        self.wrench_timeout = float(wrench_timeout)
        self._stale_ticks = round(wrench_timeout / dt)
        self.robot = robot
        self.dt = float(dt)
        self._rd = RobotData(robot, dt)
        self._rd_pending = None  # (q, v, t) of a compiled tick, not yet passed to _rd
        self._core = None
        self._solver = make_solver(solver)
        self._want_compiled = bool(compiled)
        self._mode = formulation
        self._reg = regularization
        self.stack = _Stack()
        self.contacts: list = []
        names = set()

        me = weakref.ref(self)

        def claim(item):
            # a task or contact holds per-controller state (rows, λ columns, integrators)
            owner = getattr(item, "_controller", None)
            if owner is not None and owner() is not None and owner() is not self:
                raise ValueError(f"{item.name!r} already belongs to another controller; "
                                 "give each controller its own task and contact objects")
            item._controller = me

        def bind(item):
            try:
                item.bind(robot, self.dt)
            except KeyError as exc:  # unknown frame / joint: say which task asked for it
                raise KeyError(f"{type(item).__name__} {item.name!r}: {exc.args[0]}") from None

        def add(item):
            if isinstance(item, Contact):
                if item in self.contacts:
                    return
                claim(item)
                self.contacts.append(item)
                bind(item)
                for sub in item.items():
                    add(sub)
                return
            if isinstance(item, Task):
                self.stack.tasks.append(item)
            elif isinstance(item, Constraint):
                self.stack.constraints.append(item)
            else:
                raise TypeError(f"expected tasks.Task, tasks.Constraint or tasks.Contact, got {type(item).__name__}")
            if item.name in names:
                raise ValueError(f"two tasks are named {item.name!r}; give each a unique name")
            names.add(item.name)
            claim(item)
            # contacts a task owns (force, impedance with force sensing) join the stack first
            for contact in getattr(item, "contacts", ()):
                add(contact)
            bind(item)

        for item in tasks:
            add(item)
        self._next_t = 0.0
        self._q_shape = (robot.nq,)
        self._v_shape = (robot.nv,)
        self._prev_v: np.ndarray | None = None
        self._estimator = None
        self.rebuild()

    # ----------------------------------------------------------------- structure
    @property
    def rd(self) -> RobotData:
        """The pinocchio data of the last tick's state (:class:`~osc.robot_data.RobotData`).

        After a compiled tick (:mod:`osc.core`) the Python-side pass runs here, on first access.
        """
        pending = self._rd_pending
        if pending is not None:
            self._rd_pending = None
            self._rd.update(pending[0], pending[1], self._rd.sensors)
            self._rd.t = pending[2]
        return self._rd

    @property
    def solver(self):
        """The QP solver of the nominal tick. Setting it rebuilds the controller (a solver other than
        :class:`~osc.solvers.ProxQPSolver` runs the Python path)."""
        return self._solver

    @solver.setter
    def solver(self, value) -> None:
        self._solver = make_solver(value)
        self.rebuild()

    def _weight_changed(self, task) -> None:
        """Called by ``Task.weight``'s setter: the new weight reaches both paths."""
        form = getattr(self, "formulation", None)
        if form is not None:
            form.weight_changed(task)
        if self._core is not None:
            self._core.push_weight(task)

    @property
    def cold_retries(self) -> int:
        """Nominal solves that failed warm-started and were retried from scratch (both paths)."""
        core = 0 if self._core is None else self._core.tick.cold_retries
        return core + getattr(self._solver, "cold_retries", 0)

    @property
    def active_set_guesses(self) -> tuple[int, int]:
        """``(tried, accepted)``: ticks the ProxSuite warm start was computed from the previous
        active set, and ticks ProxSuite accepted that guess at iteration 0 (both paths; see
        :mod:`osc.active_set_guess`)."""
        tried = getattr(self._solver, "guess_tries", 0)
        hits = getattr(self._solver, "guess_hits", 0)
        if self._core is not None:
            tried += self._core.tick.guess_tries
            hits += self._core.tick.guess_hits
        return tried, hits

    @property
    def compiled(self) -> bool:
        """Whether ticks run through the compiled tick (:mod:`osc.core`); see :attr:`core_status`."""
        return self._core is not None

    @property
    def tasks(self) -> list[Task]:
        return list(self.stack.tasks)

    @property
    def constraints(self) -> list[Constraint]:
        return list(self.stack.constraints)

    def task(self, name: str) -> Task | Constraint:
        for item in self.stack.tasks + self.stack.constraints:
            if item.name == name:
                return item
        from robots.robot import close_matches_message

        raise KeyError(close_matches_message("task", name, [t.name for t in self.stack.tasks + self.stack.constraints]))

    def rebuild(self) -> None:
        """Re-layout the QP (after a task was switched between hard and soft)."""
        self.formulation = Formulation(self.robot, self.stack.tasks, self.stack.constraints, self._mode, self._reg,
                                       contacts=self.contacts)
        self._solver.reset()
        self.relaxation = Relaxation(self.formulation)
        self._needs_wrench = self.needs_wrench
        # τ_max: the URDF effort limits, tightened by every TorqueLimit of the stack
        tau_max = self.robot.effort_limit.copy()
        for con in self.stack.constraints:
            if hasattr(con, "tau_max"):
                tau_max = np.minimum(tau_max, con.tau_max)
        self._tau_max = tau_max
        if self._core is not None:
            self._core.detach()
        #: "compiled" or why the Python path runs the ticks
        self._core, why = _corelib.compile_stack(self) if self._want_compiled else (None, "compiled=False")
        self.core_status = "compiled" if self._core is not None else f"python: {why}"

    @property
    def tau_max(self) -> np.ndarray:
        """Torque limits every returned τ respects [N·m or N] (a copy)."""
        return self._tau_max.copy()

    @property
    def needs_wrench(self) -> bool:
        """Whether a task uses the measured wrench (``sensors`` must then carry the F/T reading)."""
        return any(getattr(t, "uses_wrench", False) for t in self.stack.tasks)

    @property
    def qp_size(self) -> dict:
        """Variables, equality rows, inequality rows and stacked cost rows of the QP."""
        return dict(self.formulation.sizes)

    # ----------------------------------------------------------------- tick
    def _check_state(self, q, v):
        robot = self.robot
        if type(q) is not np.ndarray or q.dtype != np.float64:
            q = np.asarray(q, dtype=float)
        if type(v) is not np.ndarray or v.dtype != np.float64:
            v = np.asarray(v, dtype=float)
        if q.shape != self._q_shape:
            raise ValueError(f"q must have shape ({robot.nq},) for robot {robot.name!r}, got {q.shape}")
        if v.shape != self._v_shape:
            raise ValueError(f"v must have shape ({robot.nv},) for robot {robot.name!r}, got {v.shape}")
        return q, v

    def _read_wrench(self, rd, sensors) -> None:
        """Set ``rd.wrench`` (robot on environment, world axes at the tool frame origin).

        ``sensors`` may hold ``"wrench"`` (already compensated) or the raw wrist readings
        ``"ft_force"`` / ``"ft_torque"`` (sensor frame), compensated here for the payload
        (:class:`~osc.sensing.WrenchEstimator`). A non-finite reading (sensor dropout) is not
        used: the last valid wrench is kept and ``rd.wrench_stale`` counts the ticks since.
        """
        if "ft_force" in sensors:
            if self._estimator is None:
                from .sensing import WrenchEstimator

                self._estimator = WrenchEstimator(self.robot)
            f = sensors["ft_force"]
            m = sensors["ft_torque"] if "ft_torque" in sensors else _ZERO3
            if type(f) is not np.ndarray or type(m) is not np.ndarray or f.shape != (3,) or m.shape != (3,):
                f, m = np.asarray(f, dtype=float), np.asarray(m, dtype=float)
                if f.shape != (3,) or m.shape != (3,):
                    raise ValueError(f"sensors['ft_force'] and ['ft_torque'] must have shape (3,), got {f.shape}, {m.shape}")
            if not math.isfinite(f @ f + m @ m):
                rd.wrench_stale += 1
                return
            qdd_est = None
            if self._prev_v is not None:
                qdd_est = rd.v - self._prev_v
                qdd_est *= 1.0 / self.dt
            rd.wrench = self._estimator.estimate(rd, f, m, qdd_est)
            rd.wrench_stale = 0
            return
        if "wrench" in sensors:
            w = np.asarray(sensors["wrench"], dtype=float)
            if w.shape != (6,):
                raise ValueError(f"sensors['wrench'] must have shape (6,), got {w.shape}")
        else:
            if self._needs_wrench:
                raise KeyError(f"sensors has no 'ft_force' (+ 'ft_torque') or 'wrench' entry, got keys {sorted(sensors)}; "
                               "a task of this controller uses the measured wrench")
            return
        if np.all(np.isfinite(w)):
            rd.wrench = w
            rd.wrench_stale = 0
        else:
            rd.wrench_stale += 1

    @staticmethod
    def _raise_if_not_finite(q, v) -> None:
        bad = [f"q[{i}]={q[i]}" for i in np.flatnonzero(~np.isfinite(q))]
        bad += [f"v[{i}]={v[i]}" for i in np.flatnonzero(~np.isfinite(v))]
        if bad:
            raise ValueError(f"state is not finite: {', '.join(bad)}")

    def step(self, q, v, sensors=None, t: float | None = None) -> tuple[np.ndarray, StepResult]:
        """Compute the joint torques for state ``(q, v)``; see the module docstring.

        Args:
            q, v: joint positions and velocities (pinocchio convention).
            sensors: readings for tasks that use them (e.g. ``{"wrench": …}``, see
                :mod:`osc.sensing`); ``None`` if there are none.
            t: controller time [s] (contact ramps, integrators); default: the previous
                tick's time plus ``dt`` (0 at the first tick).
        """
        t0 = _perf()
        core = self._core
        if core is not None:
            # the compiled tick (osc.core) does the whole step, bookkeeping included; it refuses (None)
            # a tick the Python path must run
            if sensors is None:
                out = core.tick.run(q, v, self._next_t if t is None else float(t), t0, 0, None, None, None, 0, None)
            else:
                out = self._compiled_step(core, q, v, sensors, t, t0)
            if out is not None:
                return out
            core.sync_to_python()  # the Python path runs this tick (checks, failure policy)
            try:
                return self._python_step(q, v, sensors, t, t0)
            finally:
                core.sync_from_python(self._rd)
        return self._python_step(q, v, sensors, t, t0)

    def _python_step(self, q, v, sensors, t, t0):
        """One tick through the Python path (:mod:`osc.formulation`, :mod:`osc.safety`)."""
        q, v = self._check_state(q, v)
        rd = self._rd
        rd.t = self._next_t if t is None else float(t)
        self._next_t = rd.t + self.dt
        self._rd_pending = None
        rd.update(q, v, sensors)
        if sensors is not None:
            self._read_wrench(rd, sensors)
        h = rd.h
        # NaN/inf anywhere in q or v reaches h = C(q, v) v + g(q) (IEEE: NaN·0 = NaN), so one
        # test of h catches a bad state; the exact check that names the entries runs only then.
        if not math.isfinite(h @ h):
            self._raise_if_not_finite(q, v)
        t1 = _perf()
        if self._needs_wrench and rd.wrench_stale and (rd.wrench is None or rd.wrench_stale > self._stale_ticks):
            # no usable F/T reading: the force tasks cannot be computed on fresh data
            why = ("no valid F/T reading yet" if rd.wrench is None else
                   f"F/T reading stale for {rd.wrench_stale} ticks (wrench_timeout {self.wrench_timeout:g} s)")
            return self._hold_result(rd, v, f"hold: {why}", "sensor", 0, t0, t1, t1, t1)
        form = self.formulation
        H, g, A, b, C, l, u = form.assemble(rd)
        t2 = _perf()
        sol = self._solver.solve(H, g, A, b, C, l, u)
        t3 = _perf()
        tol = self.residual_tol
        x = sol.x
        fallback = None
        relaxed = False
        residual = float("nan")
        if not sol.solved:
            fallback = f"QP not solved (status {sol.status})"
        elif not math.isfinite(x @ x):
            fallback = "QP solution is not finite"
        else:
            residual = constraint_violation(x, A, b, C, l, u)
            if not residual <= tol:
                fallback = f"constraint residual {residual:.3g} > residual_tol {tol:g}"
        if fallback is not None:
            x = None
            if self.relax:
                x, rsol, residual = self.relaxation.solve(H, g, A, b, C, l, u, tol)
                if x is None:
                    why = (f"status {rsol.status}" if not rsol.solved else
                           "not finite" if math.isnan(residual) else f"residual {residual:.3g}")
                    fallback += f"; relaxed QP failed ({why})"
            if x is None:
                return self._hold_result(rd, v, f"hold: {fallback}", sol.status, sol.iterations, t0, t1, t2, t3)
            fallback = f"relaxed: {fallback}"
            relaxed = True
        qdd, tau, lam = form.extract(x, rd)
        clipped = clamp_torque(tau, self._tau_max, tol)
        if clipped is None:
            return self._hold_result(rd, v, "hold: torque is not finite", sol.status, sol.iterations, t0, t1, t2, t3)
        for c in self.contacts:
            c.last_lambda = lam[c.lam_slice]
        errors = {t.name: t.error for t in self.stack.tasks}
        self._prev_v = v
        t4 = _perf()
        return tau, StepResult(
            tau=tau,
            qdd=qdd,
            lam=lam,
            task_errors=errors,
            solved=fallback is None,
            status=sol.status,
            iterations=sol.iterations,
            fallback=fallback,
            t_model=t1 - t0,
            t_assembly=t2 - t1,
            t_solve=t3 - t2,
            t_total=t4 - t0,
            relaxed=relaxed,
            clipped=clipped,
            residual=residual,
        )

    def _compiled_step(self, core, q, v, sensors, t, t0):
        """A tick with sensor readings through the compiled stack (:mod:`osc.core`): ``(tau, result)``,
        or ``None`` if this tick must run through the Python path (bad input, no or stale F/T reading,
        solver failure, residual: the Python path then checks the input and applies the failure
        policy)."""
        tt = self._next_t if t is None else float(t)
        stale = self._rd.wrench_stale
        # sensor mode: 1 raw F/T (compensated in C++), 2 a compensated wrench
        f = sensors.get("ft_force")
        if f is not None:
            return core.tick.run(q, v, tt, t0, 1, f, sensors.get("ft_torque"), self._prev_v, stale, sensors)
        f = sensors.get("wrench")
        if f is None and core.needs_wrench:
            return None  # the Python path raises: no F/T entry
        return core.tick.run(q, v, tt, t0, 0 if f is None else 2, f, None, None, stale, sensors)

    def _hold_result(self, rd, v, fallback, status, iterations, t0, t1, t2, t3):
        """The safe hold torque and its :class:`StepResult` (level 2 of the failure policy)."""
        tau = safe_hold(rd, self._tau_max, self.HOLD_DAMPING)
        self._prev_v = v
        errors = {t.name: t.error for t in self.stack.tasks}
        t4 = _perf()
        return tau, StepResult(
            tau=tau, qdd=np.zeros(self.robot.nv), lam=np.zeros(self.formulation.nlam), task_errors=errors,
            solved=False, status=status, iterations=iterations, fallback=fallback,
            t_model=t1 - t0, t_assembly=t2 - t1, t_solve=t3 - t2, t_total=t4 - t0,
            relaxed=False, clipped=False, residual=float("nan"),
        )

    def contact_forces(self, result: StepResult) -> dict:
        """λ of each contact (environment on robot, world axes) from a step result."""
        return {c.name: result.lam[c.lam_slice] for c in self.contacts}

    # ----------------------------------------------------------------- status
    def status(self) -> str:
        """One line per task: its error norm and mode (like PlaCo's ``dump_status``)."""
        lines = [f"{'task':<32} {'mode':<14} {'|error|':>12}  status"]
        for t in self.stack.tasks:
            mode = "hard" if t.hard else f"soft w={t.weight:g}"
            err = float(np.linalg.norm(t.error)) if np.size(t.error) else 0.0
            lines.append(f"{t.name:<32} {mode:<14} {err:12.3e}  {getattr(t, 'status', '')}".rstrip())
        for c in self.stack.constraints:
            lines.append(f"{c.name:<32} {'constraint':<14} {'':>12}")
        return "\n".join(lines)

    def dump_status(self) -> None:
        print(self.status())
