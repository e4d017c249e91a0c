"""QP back ends for ``min ½ xᵀ H x + gᵀ x  s.t.  A x = b,  l ≤ C x ≤ u``.

:class:`ProxQPSolver` (default) holds the solver's settings. The controller's compiled tick solves
its QP with them in C++ (``osc._core.ProxQP``, ``src/qposc_core/solver.hpp``): on small QPs it first
solves the previous tick's active set exactly and keeps that answer when it is the QP's optimum
(the *active-set guess*); otherwise — whenever the active set changes — one dense ProxSuite ``QP``
kept alive solves it (``init`` once, then ``update`` and a warm-started ``solve``, one cold retry
after a failed warm start). :meth:`ProxQPSolver.solve` runs the same C++ solver on a QP given from
Python (the relaxed QP of a failed tick, the benchmarks). :class:`QpsolversSolver` calls any
``qpsolvers`` backend by name, for comparison: the controller then hands it the QP its tick
assembled and checks its answer the same way.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from . import _core

__all__ = ["QPSolution", "QPSolver", "ProxQPSolver", "QpsolversSolver", "make_solver"]


class QPSolution(NamedTuple):
    """Solver output: ``x`` (``None`` unless solved), success flag, status text, iterations."""

    x: np.ndarray | None
    solved: bool
    status: str
    iterations: int


def _counter(name: str, doc: str, before: float = 0) -> property:
    """A read-only statistic ``name`` of the compiled solver (``before`` until it exists)."""
    return property(lambda self: before if self._qp is None else getattr(self._qp, name), doc=doc)


class ProxQPSolver:
    """ProxSuite ``proxqp.dense``, kept alive and warm-started.

    Args:
        eps_abs: absolute tolerance of ProxSuite's stopping test: the primal and dual residuals, and for
            a solve from a cold start the duality gap too (``check_duality_gap``: the residuals alone
            accept, cold after an ``update``, a feasible point that is not the optimum).
        max_iter: iteration cap (the solve reports failure past it).
        warm_start: start each solve from the previous solution.
        eps_infeasible: ProxSuite's primal/dual infeasibility thresholds (``None``: its defaults); tiny
            values for problems feasible by construction, where the default test can report a false
            infeasibility.
        update_preconditioner: recompute ProxSuite's Ruiz equilibration at every solve (default: only
            when the QP is initialised; the matrices of one stack keep their structure and scale).
        max_iter_in: ProxSuite's inner-iteration cap (bounds the time of a failing solve).
        rho: ProxSuite's proximal parameter (its default is 1e-6). The stacks are positive definite by
            construction (``ε I`` in the cost), so a small ρ speeds up and sharpens the solve.
        active_set_guess: try the previous solve's active set first: its exact KKT solution (Cholesky of
            ``H`` and of the Schur complement of the active rows) is the answer when it is the QP's
            optimum within ``eps_abs`` — primal and dual residuals, multiplier signs, every other row
            feasible — which is what ProxSuite would return at iteration 0 from it (solver status
            ``"ACTIVE_SET_SOLVED"``). When the active set has changed (a contact starts to slide, a torque
            saturates) the guess changes it (``active_set_updates``), then ProxSuite solves. ``None`` (default): for QPs of at most :attr:`GUESS_AUTO_MAX_N`
            variables — every stack of the library's scenarios, where it costs less than ProxSuite's update and
            solve (see the benchmarks page). Needs ``warm_start``.
        confirm_with_proxsuite: hand an accepted guess to ProxSuite as its warm start, which then returns
            it at iteration 0 (the same answer, slower: ProxSuite's update and solve run every tick).
        active_set_updates: when the previous active set is not this QP's, change it and solve again, up to
            this many times, before ProxSuite solves (a primal–dual active-set step: the rows of wrong-signed
            multipliers leave, the violated rows enter; each change costs one Schur-complement solve, a
            fraction of ProxSuite's update and factorisation). An answer is still kept only as the QP's
            optimum within ``eps_abs``. 0: the previous active set only.
    """

    #: the largest QP (number of variables) that uses the active-set guess by default
    GUESS_AUTO_MAX_N = _core.ACTIVE_SET_GUESS_AUTO_MAX_N

    name = "proxsuite"

    def __init__(self, eps_abs: float = 1e-7, max_iter: int = 1000, warm_start: bool = True,
                 eps_infeasible: float | None = None, update_preconditioner: bool = False,
                 max_iter_in: int = 200, rho: float = 1e-8, active_set_guess: bool | None = None,
                 confirm_with_proxsuite: bool = False, active_set_updates: int = 3) -> None:
        if not (math.isfinite(eps_abs) and eps_abs > 0):
            raise ValueError(f"eps_abs must be finite and > 0, got {eps_abs!r}")
        if not (math.isfinite(rho) and rho > 0):
            raise ValueError(f"rho must be finite and > 0, got {rho!r}")
        if int(max_iter) < 1 or int(max_iter_in) < 1:
            raise ValueError(f"max_iter and max_iter_in must be >= 1, got {max_iter!r}, {max_iter_in!r}")
        if eps_infeasible is not None and not (math.isfinite(eps_infeasible) and eps_infeasible > 0):
            raise ValueError(f"eps_infeasible must be None or finite and > 0, got {eps_infeasible!r}")
        if active_set_guess not in (None, True, False):
            raise ValueError(f"active_set_guess must be None (auto), True or False, got {active_set_guess!r}")
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.warm_start = bool(warm_start)
        self.eps_infeasible = eps_infeasible
        self.update_preconditioner = bool(update_preconditioner)
        self.max_iter_in = int(max_iter_in)
        self.rho = float(rho)
        self.active_set_guess = active_set_guess
        self.confirm_with_proxsuite = bool(confirm_with_proxsuite)
        if (isinstance(active_set_updates, bool) or not isinstance(active_set_updates, (int, float))
                or int(active_set_updates) != active_set_updates or active_set_updates < 0):
            raise ValueError(f"active_set_updates must be a whole number >= 0, got {active_set_updates!r}")
        self.active_set_updates = int(active_set_updates)
        self._qp = None

    def settings(self) -> "_core.SolverSettings":
        """These settings as the compiled solver takes them."""
        s = _core.SolverSettings()
        s.eps_abs, s.max_iter, s.max_iter_in, s.rho = self.eps_abs, self.max_iter, self.max_iter_in, self.rho
        s.warm_start, s.update_preconditioner = self.warm_start, self.update_preconditioner
        s.eps_infeasible = -1.0 if self.eps_infeasible is None else float(self.eps_infeasible)
        s.active_set_guess = -1 if self.active_set_guess is None else int(bool(self.active_set_guess))
        s.confirm_with_proxsuite = self.confirm_with_proxsuite
        s.active_set_updates = self.active_set_updates
        return s

    def uses_active_set_guess(self, n: int) -> bool:
        """Whether a QP of ``n`` variables is solved from the active-set guess first (the compiled solver's rule)."""
        return _core.uses_active_set_guess(self.settings(), int(n))

    def reset(self) -> None:
        """Forget the QP object (the next solve initialises)."""
        if self._qp is not None:
            self._qp.reset()

    sec_per_iter = _counter("sec_per_iter", "The measured time of one ProxSuite iteration [s] (0 before the first "
                            "solve).", before=0.0)
    cold_retries = _counter("cold_retries", "Solves that failed warm-started and were retried from scratch.")
    guess_updates = _counter("guess_updates", "Working-set changes made by the accepted active-set guesses "
                             "(``active_set_updates``).")
    gap_resolves = _counter("gap_resolves", "Warm solves continued with ProxSuite's duality-gap test (their "
                            "complementarity was above ``eps_abs``).")
    guess_tries = _counter("guess_tries", "Solves that tried the active-set guess first.")
    guess_hits = _counter("guess_hits", "Solves the active-set guess answered.")

    def solve(self, H, g, A, b, C, l, u, time_limit: float = math.inf) -> QPSolution:
        """Solve one QP (the solver is kept between calls: warm start, active-set guess).

        ``time_limit`` [s]: the longest this call may take; it becomes an iteration cap from the
        measured time of one iteration (:attr:`sec_per_iter`), and a solve stopped by it fails."""
        if self._qp is None:
            self._qp = _core.ProxQP(self.settings())
        qp = self._qp
        n = H.shape[0]
        ok = qp.solve(H, g, A.reshape(-1, n), b, C.reshape(-1, n), l, u, float(time_limit))
        return QPSolution(qp.x if ok else None, ok, qp.status, qp.iterations)


@runtime_checkable
class QPSolver(Protocol):
    """What ``Controller(solver=…)`` accepts besides a name: an object that solves the tick's QP.

    ``solve`` gets ``min ½ xᵀ H x + gᵀ x  s.t.  A x = b,  l ≤ C x ≤ u`` (``A``/``C`` may have no rows;
    an infinite side of ``l``/``u`` is no bound) and returns a :class:`QPSolution`; the controller checks
    its answer's residual as it checks ProxSuite's. ``reset`` forgets any warm start (``ctrl.reset()``).
    """

    def solve(self, H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray, l: np.ndarray,
              u: np.ndarray) -> QPSolution: ...

    def reset(self) -> None: ...


class QpsolversSolver:
    """Any ``qpsolvers`` backend (``osqp``, ``daqp``, ``quadprog``, ``proxqp``, …), solved from scratch.

    ``l ≤ C x ≤ u`` is passed as ``G x ≤ h`` with ``G = [C; −C]`` (infinite sides dropped).

    Args:
        name: the qpsolvers backend (one of ``qpsolvers.available_solvers``).
        **options: passed to ``qpsolvers.solve_qp`` (e.g. ``eps_abs``).

    Raises:
        ValueError: when the backend ``name`` is not installed (the message lists those that are).
    """

    def __init__(self, name: str, **options: object) -> None:
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ValueError(
                f"qpsolvers backend {name!r} is not installed; available: {', '.join(sorted(qpsolvers.available_solvers))}"
            )
        self.name = name
        self.options = options
        self._qpsolvers = qpsolvers

    def reset(self) -> None:
        pass

    def solve(self, H, g, A, b, C, l, u) -> QPSolution:
        G = h = None
        if C is not None and C.shape[0]:
            up = np.isfinite(u)
            lo = np.isfinite(l)
            G = np.vstack([C[up], -C[lo]])
            h = np.concatenate([u[up], -l[lo]])
        Aeq = A if A is not None and A.shape[0] else None
        beq = b if Aeq is not None else None
        H = np.array(H)
        if self.name in ("osqp", "scs", "clarabel", "piqp"):  # sparse-matrix back ends
            import scipy.sparse as sp

            H = sp.csc_matrix(H)
            G = None if G is None else sp.csc_matrix(G)
            Aeq = None if Aeq is None else sp.csc_matrix(Aeq)
        problem = self._qpsolvers.Problem(H, np.array(g), G, h, Aeq, None if beq is None else np.array(beq))
        sol = self._qpsolvers.solve_problem(problem, solver=self.name, **self.options)
        ok = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
        iters = -1
        if isinstance(sol.extras, dict):
            raw = sol.extras.get("iter", sol.extras.get("iterations"))
            if np.ndim(raw) == 0 and raw is not None:
                iters = int(raw)
        return QPSolution(np.asarray(sol.x) if ok else None, ok, "solved" if ok else "failed", iters)


def make_solver(solver: str | QPSolver) -> QPSolver:
    """``"proxsuite"`` (default), ``"qpsolvers:<name>"`` or a bare qpsolvers name, or a solver object
    (with ``solve(H, g, A, b, C, l, u) -> QPSolution`` and ``reset()``)."""
    if not isinstance(solver, str):
        return solver
    if solver in ("proxsuite", "proxqp-dense"):
        return ProxQPSolver()
    if solver.startswith("qpsolvers:"):
        return QpsolversSolver(solver.split(":", 1)[1])
    return QpsolversSolver(solver)
