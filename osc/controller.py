"""The whole-body operational-space controller: one QP per tick, in the compiled core.

    >>> import numpy as np, robots, tasks, osc
    >>> panda = robots.load("panda")
    >>> ee = tasks.FrameTask("panda_hand_tcp", kp=100.0)
    >>> ctrl = osc.Controller(panda, [ee, tasks.PostureTask(), tasks.TorqueLimit()])
    >>> tau, res = ctrl.step(panda.q_home, np.zeros(7))

Each :meth:`Controller.step` is one call into the compiled core (``osc._core``), which

1. checks the state (shape, finite values) and runs the one pinocchio pass;
2. reads the wrist F/T sensor (payload compensation, dropout ride-through);
3. lets every task and constraint write its rows (the built-in families in C++; a user's own
   :class:`tasks.Task` through its ``compute(rd)``, called from the tick for its rows only);
4. stacks the QP over ``x = [q̈, τ, λ]`` and solves it with ProxSuite, kept alive and warm-started;
5. checks the solution and returns ``τ`` and a :class:`StepResult` (named fields, a :class:`Status`).

Failure policy (:mod:`osc.safety`): a tick's QP solution is used only if the solver reports
success, it is finite and its constraint residual is at most ``residual_tol``. Otherwise the
controller (1) re-solves once the *relaxed* problem (hard tasks and joint limits as exact-penalty
slacks; dynamics, contact cones and torque limits kept hard), built from the QP the tick
assembled, and, if that fails too, (2) returns the *safe hold* torque ``τ = clip(h(q, v) − M(q)
K_hold v, −τ_max, τ_max)`` (gravity and Coriolis compensation plus joint damping ``K_hold`` =
20 1/s). A stale wrist F/T reading (longer than ``wrench_timeout``) for a task that uses it, and
a user task whose rows are not finite, go to the hold directly. ``result.fallback`` says which
level fired and why (``"relaxed: …"`` / ``"hold: …"``). Every returned τ is clamped to the
torque limits ``τ_max`` (URDF effort limits, tightened by any :class:`~tasks.TorqueLimit` of
the stack) and, with a :class:`~tasks.TorqueRateLimit` in the stack, to ``τ_prev ± τ̇_max dt``;
``result.clipped`` says when that changed it by more than ``residual_tol``. A tick returns
within ``time_budget`` (default 5 ms; see the safety page of the documentation for what is measured and its exceptions):
the solve and its cold retry get 70 % of it as an iteration cap, the relaxed QP runs only in what
is left, then the hold answers.

The controller needs numpy, pinocchio and ProxSuite only (no MuJoCo, plotting or IK package).
"""

from __future__ import annotations

import math
import time
import weakref
from typing import TYPE_CHECKING, Sequence

import numpy as np

from . import _core

if TYPE_CHECKING:
    import pinocchio as pin

    import robots
from .robot_data import RobotData
from .safety import Relaxation
from .solvers import ProxQPSolver, QPSolver, make_solver

__all__ = ["Controller", "StepResult", "Status", "FORMULATIONS"]

#: the outcome of a tick: ``Status.SOLVED``, ``Status.RELAXED`` or ``Status.HOLD``
Status = _core.Status
#: the result of :meth:`Controller.step` (its docstring lists the fields)
StepResult = _core.StepResult
#: ``"reduced"`` (τ eliminated, the default) or ``"full"`` (x = [q̈, τ, λ], the dynamics as equalities)
FORMULATIONS = ("reduced", "full")

_perf = time.perf_counter


class Controller:
    """QP-based operational-space controller for one robot.

    Args:
        robot: a :class:`robots.Robot`, or a ``pinocchio.Model`` (a floating base is a first
            ``JointModelFreeFlyer``; effort limits from the model).
        tasks: tasks, constraints and contacts, in any order (``Task`` instances become costs or hard
            equalities, ``Constraint`` instances inequalities; a contact brings its cone and motion rows).
        dt: control period [s] (used by limits with horizons, integrators and the default time).
        solver: ``"proxsuite"`` (default; solved inside the compiled tick), a qpsolvers backend name
            (``"osqp"``, ``"daqp"``, ``"quadprog"``, …) or a solver object with ``solve(H, g, A, b, C,
            l, u) -> QPSolution``: the tick hands it the QP it assembled and checks its answer.
        formulation: ``"reduced"`` (τ eliminated, default) or ``"full"`` (x = [q̈, τ, λ]).
        regularization: ``ε`` of the ``ε ‖x‖²`` term that keeps the Hessian positive definite.
        residual_tol: largest constraint residual ``max(‖A x − b‖∞, bound violation)`` a QP
            solution may have to be used (units of the rows: m/s², rad/s², N·m, N).
        relax: on a failed tick, try the relaxed QP before the safe hold.
        wrench_timeout: longest F/T dropout [s] a task using the measured wrench rides
            through on the last valid reading (a NaN reading or ``sensors=None`` after valid
            readings both count as missing); beyond it the controller holds.
        time_budget: the longest one :meth:`step` may take [s] (default 5 ms). The QP solve and its
            cold retry get 70 % of it (as an iteration cap: ProxSuite cannot be interrupted); the relaxed
            QP runs only in what is left, then the safe hold answers. Not bounded: a controller's first
            tick (its caps come from a prior) and another solver's (``solver="osqp"``, …) own solve. Set
            it to the control period for a hard real-time loop (the relaxed QP of a whole-body stack
            needs ~4 ms; see *Safety and failure behaviour* in the documentation).
        disturbance_observer: ``K_O`` [1/s] of a generalised-momentum disturbance observer (``None``: none).
            Its estimate ``r`` of the unmodelled generalised force (model errors, friction, pushes) —
            ``ṙ = K_O (τ_d − r)``, a first-order low-pass of time constant ``1/K_O`` — enters the QP's
            dynamics as ``h − r`` every tick: τ compensates its actuated part, the contact forces its
            floating-base part. It uses the previous tick's τ and planned contact wrenches, and at the
            wrist of a robot with an F/T sensor the measured wrench, so a measured interaction force is
            not cancelled; an unmeasured push is (an impedance without force sensing turns stiff under
            it). ``ctrl.disturbance`` is the estimate. 20–50 1/s suit the library's stacks.
        com_offset_filter: time constant ``T`` [s] of an estimate of where the true centre of mass is,
            from the measured contact wrench (``sensors["contact_wrench"]``: foot F/T sensors or force
            plates); ``None``: none. The CoM lies on the line of action of the external force
            ``f`` (contacts plus a measured wrist wrench), quasi-statically ``n_O = c × f``; at the
            model CoM's height ``z`` that gives ``c_x = (z f_x − n_y)/f_z``, ``c_y = (n_x + z f_y)/f_z``,
            and the offset ``δ = c − c_model`` (x, y) follows it through a first-order low-pass of time
            constant ``T``, updated while the contacts carry at least half the weight. Every
            :class:`~tasks.CoMTask` then regulates ``c_model + δ`` (``ctrl.com_offset``). It corrects a
            wrong link CoM or mass distribution that neither the joint encoders nor the disturbance
            observer can see with the feet on the ground; it cannot see the CoM height, and the
            centroidal angular momentum rate it neglects averages out over ``T`` (0.2–1 s).

    **Strict priorities** (``task.priority``; 0 is ``hard=True``): the soft tasks of the lowest priority
    number are solved first, as one weighted QP (the physics, hard tasks and constraints included); the next
    level is then optimised only among the solutions that keep every task row of the levels above at its
    optimum (lexicographic least squares: ``A_i x`` of a least-squares optimum is unique, so the levels below
    keep ``A_i x = A_i x_i``), in the null space of those rows and of the tick's equalities, with the
    inequalities (friction cones, torque and joint limits) hard at every level; and so on. What strict
    guarantees: a level never changes what the levels above achieve, not even by ε; a level whose rows
    are already fixed by those above is skipped. Tasks of one level are weighted against each other as
    in a one-level stack; a stack whose soft tasks share one priority is exactly one QP (the same answer
    and speed). Hard tasks are constraints of every level. If the first level fails, the failure policy
    runs as for one QP; if a level below fails, the last level solved is kept and ``result.levels`` /
    ``result.level_failure`` say which level gave way and why. Solved by the compiled tick's ProxSuite
    (one warm-started solver per level; ``solver="proxsuite"`` only).

    Changing a task between hard and soft (``task.hard = …``, ``task.configure(…)``) or its ``priority``
    rebuilds the QP's layout at once; every other setter and attribute takes effect at the next tick.
    """

    HOLD_DAMPING = 20.0  # [1/s] joint damping of the safe hold torque

    def __init__(
        self,
        robot: robots.Robot | pin.Model,
        tasks: Sequence,
        *,
        dt: float = 1e-3,
        solver: str | QPSolver = "proxsuite",
        formulation: str = "reduced",
        regularization: float = 1e-9,
        residual_tol: float = 1e-5,
        relax: bool = True,
        wrench_timeout: float = 0.1,
        time_budget: float = 5e-3,
        disturbance_observer: float | None = None,
        com_offset_filter: float | None = None,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0 [s], got {dt!r}")
        if not (math.isfinite(residual_tol) and residual_tol > 0):
            raise ValueError(f"residual_tol must be finite and > 0, got {residual_tol!r}")
        if not (math.isfinite(wrench_timeout) and wrench_timeout >= 0):
            raise ValueError(f"wrench_timeout must be finite and >= 0 [s], got {wrench_timeout!r}")
        if formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
        if not (math.isfinite(regularization) and regularization >= 0):
            raise ValueError(f"regularization must be finite and >= 0, got {regularization!r}")
        if disturbance_observer is not None and not (math.isfinite(disturbance_observer) and disturbance_observer > 0):
            raise ValueError(f"disturbance_observer must be None or a gain K_O finite and > 0 [1/s], "
                             f"got {disturbance_observer!r}")
        if com_offset_filter is not None and not (math.isfinite(com_offset_filter) and com_offset_filter > 0):
            raise ValueError(f"com_offset_filter must be None or a time constant finite and > 0 [s], "
                             f"got {com_offset_filter!r}")
        if not (math.isfinite(time_budget) and time_budget > 0):
            raise ValueError(f"time_budget must be finite and > 0 [s], got {time_budget!r}")
        if not hasattr(robot, "frame_id"):  # a plain pinocchio model
            import pinocchio as pin

            if not isinstance(robot, pin.Model):
                hint = f" (robots.load({robot!r}) gives the catalogue's robot)" if isinstance(robot, str) else ""
                raise TypeError(f"Controller robot must be a robots.Robot or a pinocchio.Model, "
                                f"got {type(robot).__name__} {robot!r:.60}{hint}")
            from robots.robot import Robot

            robot = Robot.from_pinocchio(robot)
        self.robot = robot
        self.dt = float(dt)
        self.residual_tol = float(residual_tol)
        self.relax = bool(relax)
        self.wrench_timeout = float(wrench_timeout)
        self.time_budget = float(time_budget)
        self.disturbance_observer = None if disturbance_observer is None else float(disturbance_observer)
        self.com_offset_filter = None if com_offset_filter is None else float(com_offset_filter)
        self.formulation = formulation
        self.regularization = float(regularization)
        self._solver = make_solver(solver)
        #: the state and pinocchio pass every task reads (:class:`~osc.robot_data.RobotData`)
        self.rd = RobotData(robot, self.dt)
        self._tasks: list = []
        self._constraints: list = []
        self.contacts: list = []
        names: set[str] = set()
        for item in tasks:
            self._add(item, names)
        self.rebuild()

    def _claim(self, item) -> None:
        """A task or contact holds per-controller state (rows, λ columns, integrators): one controller each."""
        owner = getattr(item, "_controller", None)
        if owner is not None and owner() is not None and owner() is not self:
            raise ValueError(f"{item.name!r} already belongs to another controller; "
                             "give each controller its own task and contact objects")
        item._controller = weakref.ref(self)

    def _bind(self, item) -> None:
        try:
            item.bind(self.robot, self.dt)
        except KeyError as exc:  # unknown frame / joint: say which task asked for it
            raise KeyError(f"{type(item).__name__} {item.name!r}: {exc.args[0]}") from None

    def _add(self, item, names: set) -> None:
        from tasks.base import Constraint, Task
        from tasks.contact import Contact

        if isinstance(item, Contact):
            if item in self.contacts:
                return
            self._claim(item)
            self.contacts.append(item)
            self._bind(item)
            for sub in item.items():
                self._add(sub, names)
            return
        if isinstance(item, Task):
            self._tasks.append(item)
        elif isinstance(item, Constraint):
            self._constraints.append(item)
        else:
            raise TypeError(f"expected tasks.Task, tasks.Constraint or tasks.Contact, got {type(item).__name__}")
        if item.name in names:
            raise ValueError(f"two tasks are named {item.name!r}; give each a unique name")
        names.add(item.name)
        self._claim(item)
        item._check_compiled()
        # contacts a task owns (force, impedance with force sensing) join the stack first
        for contact in getattr(item, "contacts", ()):
            self._add(contact, names)
        self._bind(item)

    # ----------------------------------------------------------------- structure
    def rebuild(self) -> None:
        """Re-layout the QP (called by the tasks after a hard ↔ soft change; the tasks keep their state)."""
        robot = self.robot
        tau_max = robot.effort_limit.copy()
        for con in self._constraints:  # τ_max: the URDF effort limits, tightened by every TorqueLimit
            if hasattr(con, "tau_max"):
                tau_max = np.minimum(tau_max, con.tau_max)
        # the rate every returned τ keeps: the tightest TorqueRateLimit of the stack (none: no rate limit)
        rate = np.full(robot.na, np.inf)
        for con in self._constraints:
            if hasattr(con, "rate"):
                rate = np.minimum(rate, con.rate)
        cfg = _core.ControllerConfig()
        cfg.reduced = self.formulation == "reduced"
        cfg.regularization = self.regularization
        cfg.residual_tol = self.residual_tol
        cfg.dt = self.dt
        cfg.hold_damping = self.HOLD_DAMPING
        cfg.wrench_timeout = self.wrench_timeout
        cfg.stale_ticks = round(self.wrench_timeout / self.dt)
        cfg.robot_name = robot.name
        cfg.time_budget = self.time_budget
        cfg.observer_gain = self.disturbance_observer or 0.0
        cfg.com_offset_filter = self.com_offset_filter or 0.0
        if np.all(np.isfinite(rate)):  # (a TorqueRateLimit limits every joint: all finite, or none)
            cfg.torque_rate = rate
        proxsuite = isinstance(self._solver, ProxQPSolver)
        cfg.external_solver = not proxsuite
        if proxsuite:
            cfg.solver = self._solver.settings()
        wrist = None
        if robot.ft_sensor_link is not None and robot.payload is not None:
            wrist = _core.WristSensor()
            wrist.sensor_fid = robot.frame_id(robot.ft_sensor_link)
            wrist.tool_fid = robot.frame_id(robot.tool_frame)
            p = _core.Payload()
            p.mass, p.com, p.inertia = float(robot.payload.mass), np.asarray(robot.payload.com, dtype=float), \
                np.asarray(robot.payload.inertia, dtype=float)
            wrist.payload = p
        # the QP's rows in stack order: the tasks, then the constraints (inequalities)
        items = self._tasks + self._constraints
        old = getattr(self, "_tick", None)
        self._tick = _core.Tick(self.rd, [t._impl for t in items], [c._impl for c in self.contacts], tau_max, cfg,
                                wrist)
        if old is not None:  # a re-layout mid-run: time, velocity (and, in the shared tick data, τ_prev) go on
            self._tick.continue_from(old)
        self._torque_rate = rate
        # a tick the compiled step cannot finish (another solver's answer, the failure policy) comes back here;
        # a weak method: the tick must not keep its controller alive
        self._tick.set_completion(weakref.WeakMethod(self._complete))
        #: one tick, as :meth:`step` documents: the compiled tick's own entry point (no Python frame per tick)
        self.step = self._tick.step
        self._tau_max = tau_max
        self._solver.reset()
        eq, ineq = self._tick.relaxable_rows()
        #: the relaxed QP of a failed tick (:mod:`osc.safety`); ``relaxation.slack`` holds its violations
        self.relaxation = Relaxation(eq, ineq)
        if self.relax and self.relaxation.possible:
            self.relaxation.prepare(self._tick.qp_size["variables"])

    @property
    def solver(self):
        """The QP solver of the nominal tick. Setting it rebuilds the controller."""
        return self._solver

    @solver.setter
    def solver(self, value) -> None:
        self._solver = make_solver(value)
        self.rebuild()

    @property
    def tick(self):
        """The compiled tick (``osc._core.Tick``): ``tick.qp()`` is the last tick's QP."""
        return self._tick

    @property
    def cold_retries(self) -> int:
        """Nominal solves that failed warm-started and were retried from scratch."""
        return self._tick.solver.cold_retries + getattr(self._solver, "cold_retries", 0)

    @property
    def gap_resolves(self) -> int:
        """Warm-started solves whose answer broke complementarity (a multiplier on a row off its bound: not
        the optimum, though the residuals pass) and that ProxSuite went on solving with its duality-gap test."""
        return self._tick.solver.gap_resolves

    @property
    def active_set_guesses(self) -> tuple[int, int]:
        """``(tried, accepted)``: ticks the ProxSuite warm start was computed from the previous
        active set, and ticks ProxSuite accepted that guess at iteration 0."""
        s = self._tick.solver
        return s.guess_tries, s.guess_hits

    @property
    def tasks(self) -> list:
        return list(self._tasks)

    @property
    def constraints(self) -> list:
        return list(self._constraints)

    def task(self, name: str):
        """The task or constraint called ``name`` (``KeyError`` listing the closest names)."""
        for item in self._tasks + self._constraints:
            if item.name == name:
                return item
        from robots.robot import close_matches_message

        raise KeyError(close_matches_message("task", name, [t.name for t in self._tasks + self._constraints]))

    @property
    def tau_max(self) -> np.ndarray:
        """Torque limits every returned τ respects [N·m or N] (a copy)."""
        return self._tau_max.copy()

    @property
    def disturbance(self) -> np.ndarray:
        """The disturbance observer's estimate ``r`` (``nv``) [N·m or N]: the generalised force the model
        misses, as of the last tick (zeros without an observer)."""
        return self._tick.disturbance

    @property
    def com_offset(self) -> np.ndarray:
        """The estimated offset ``δ`` (3,) [m, world axes] of the true centre of mass from the model's, as
        of the last tick (zeros without ``com_offset_filter`` or a measured contact wrench)."""
        return self._tick.com_offset

    @property
    def torque_rate(self) -> np.ndarray:
        """Torque-rate limits every returned τ respects [N·m/s or N/s] (``inf``: none; a copy): those of
        the stack's :class:`~tasks.TorqueRateLimit` (whose default is ``robot.torque_rate_limit``)."""
        return self._torque_rate.copy()

    def reset(self) -> None:
        """Start a new run: the controller forgets the previous tick's time, torque (for the rate limit),
        velocity and F/T reading. (The tasks keep their own state: integrators, contact ramps.)"""
        self._tick.reset()

    @property
    def needs_wrench(self) -> bool:
        """Whether a task uses the measured wrench (``sensors`` must then carry the F/T reading)."""
        return self._tick.needs_wrench

    @property
    def qp_size(self) -> dict:
        """Variables, equality rows, inequality rows, stacked cost rows and λ size of the QP."""
        return self._tick.qp_size

    def qp(self):
        """The last tick's QP ``(H, g, A, b, C, l, u)`` (read-only views until the next tick)."""
        return self._tick.qp()

    # ----------------------------------------------------------------- tick
    def step(self, q: np.ndarray, v: np.ndarray, sensors: dict | None = None,
             t: float | None = None) -> tuple[np.ndarray, StepResult]:
        """Compute the joint torques for state ``(q, v)``; returns ``(tau, result)``.

        Args:
            q: joint positions ``(nq,)`` (pinocchio convention; a floating base first:
                ``[p (3), quaternion (x, y, z, w), joints]``).
            v: joint velocities ``(nv,)`` (pinocchio convention; a floating base first: its linear and
                angular velocity in the base frame).
            sensors: readings for tasks that use them: the raw wrist F/T reading
                ``{"ft_force": f, "ft_torque": m}`` (sensor frame; payload compensated here) or an
                already compensated ``{"wrench": [f; m]}`` (robot on environment, world axes at the
                tool frame origin); and, for ``com_offset_filter``, ``{"contact_wrench": [f; n]}``: the
                total wrench the environment applies on the robot through its support contacts (world
                axes, moment about the world origin; a non-finite entry counts as a dropout);
                ``None`` if there are none.
            t: controller time [s] (contact ramps, integrators); default: the previous tick's time
                plus ``dt`` (0 at the first tick). It must be finite and must not decrease
                (:meth:`reset` starts a new run).

        Refused with a ``ValueError`` naming the entry: a ``q`` or ``v`` entry that is not finite, a
        state that overflows the dynamics, a base quaternion ``q[3:7]`` whose norm is not 1 within
        1e-3, a ``t`` that is not finite or goes back. Every returned τ is finite, within ``±τ_max``
        and, with a :class:`~tasks.TorqueRateLimit` in the stack, within its band around the previous τ.
        """
        return self._tick.step(q, v, sensors, t)  # (replaced per instance by the tick's entry point itself)

    def _complete(self, res):
        """A tick the compiled step left open: another solver's answer, or the failure policy."""
        tick = self._tick
        if res.status == Status.UNSOLVED:
            t0 = _perf()
            sol = self._solver.solve(*tick.qp())
            tick.set_solve_info(res, sol.status, sol.iterations, _perf() - t0)
            if sol.solved and tick.accept(res, np.asarray(sol.x, dtype=float)):
                return res.tau, res
            reason = res.fallback if sol.solved else f"QP not solved (status {sol.status})"
        else:
            reason = res.fallback
        reason += self._collision_note()
        if self.relax:
            # the relaxed QP in what is left of the tick's budget (less a margin for the hold)
            left = tick.time_left() - 1e-4
            x, rsol, residual = self.relaxation.solve(*tick.qp(), self.residual_tol, time_limit=left)
            if x is not None:
                tick.accept_relaxed(res, x, residual, f"relaxed: {reason}")
                return res.tau, res
            why = (f"status {rsol.status}" if not rsol.solved else
                   "not finite" if math.isnan(residual) else f"residual {residual:.3g}")
            reason += f"; relaxed QP failed ({why})"
        tick.hold(res, f"hold: {reason}")
        return res.tau, res

    def _collision_note(self) -> str:
        """The collision pairs within their margin band at this tick (what a failed tick was keeping apart)."""
        close = []
        for c in self._constraints:
            pairs = getattr(c, "pairs", None)
            if pairs is None:
                continue
            band = c.margin + c.fade * (c.activation - c.margin)
            for (a, b), d in zip(pairs, np.asarray(c.error)):
                if d < band:
                    close.append(f"{a.name}–{b.name} {d * 1e3:.1f} mm")
        return f" (collision pairs at their margin: {', '.join(close)})" if close else ""

    def contact_forces(self, result) -> dict:
        """λ of each contact (environment on robot, world axes) from a step result."""
        return {c.name: result.lam[c.lam_slice] for c in self.contacts}

    # ----------------------------------------------------------------- status
    @property
    def levels(self) -> list[int]:
        """The strict priority levels of the soft tasks, in the order they are solved (``[1]``: one QP)."""
        return sorted({t.priority for t in self._tasks if not t.hard}) or [1]

    def status(self) -> str:
        """One line per task: its mode and error norm (like PlaCo's ``dump_status``); with strict priority
        levels, the tasks grouped by level (hard tasks and constraints first: they hold at every level)."""
        lines = [f"{'task':<32} {'mode':<18} {'|error|':>12}  status"]

        def line(t, mode):
            e = t.error
            err = float(np.linalg.norm(e)) if e is not None and np.size(e) else 0.0
            return f"{t.name:<32} {mode:<18} {err:12.3e}  {getattr(t, 'status', '')}".rstrip()

        levels = self.levels
        strict = len(levels) > 1
        for t in self._tasks:
            if t.hard:
                lines.append(line(t, "hard"))
        for c in self._constraints:
            lines.append(f"{c.name:<32} {'constraint':<18} {'':>12}")
        for lv in levels:
            if strict:
                lines.append(f"-- level {lv}")
            for t in self._tasks:
                if not t.hard and t.priority == lv:
                    lines.append(line(t, f"soft w={t.weight:g}"))
        return "\n".join(lines)

    def dump_status(self) -> None:
        print(self.status())

