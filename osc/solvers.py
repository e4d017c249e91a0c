"""QP back ends for ``min ½ xᵀ H x + gᵀ x  s.t.  A x = b,  l ≤ C x ≤ u``.

:class:`ProxQPSolver` (default) keeps one ProxSuite dense ``QP`` object alive between
ticks: the first call (or a change of problem size) runs ``init``; every later call runs
``update`` with the new matrices and solves warm-started from the previous solution.
:class:`QpsolversSolver` calls any backend of ``qpsolvers`` by name, for comparison.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._proxsuite import proxsuite
from .active_set_guess import active_set_guess

__all__ = ["QPSolution", "ProxQPSolver", "QpsolversSolver", "make_solver"]


class QPSolution(NamedTuple):
    """Solver output: ``x`` (``None`` unless solved), success flag, status text, iterations."""

    x: np.ndarray | None
    solved: bool
    status: str
    iterations: int


def _compiled_guess(n: int, neq: int, nin: int):
    """``osc._core.ActiveSetGuess`` for a QP of this size, or ``None`` without the compiled tick."""
    from . import core

    if not core.available()[0]:
        return None
    return core._core.ActiveSetGuess(n, neq, nin)


class ProxQPSolver:
    """ProxSuite ``proxqp.dense`` kept alive and warm-started.

    Args:
        eps_abs: absolute primal/dual residual tolerance.
        max_iter: iteration cap (the solve reports failure past it).
        warm_start: start each solve from the previous tick's primal and dual solution.
        eps_infeasible: ProxSuite's primal/dual infeasibility thresholds (``None``: its
            defaults); tiny values for problems feasible by construction, where the default
            test can report a false infeasibility.
        update_preconditioner: recompute ProxSuite's Ruiz equilibration at every tick (default:
            only when the QP is initialised, which halves the solve time of the larger stacks).
        max_iter_in: ProxSuite's inner-iteration cap (bounds the time of a failing solve).
        rho: ProxSuite's proximal parameter (its default is 1e-6). The stacks here are positive
            definite by construction (``ε I`` in the cost), so a small ρ only speeds up and
            sharpens the solve: on talos-stand's recorded QPs 1e-8 takes 1.0 iteration instead
            of 4.6 (177 vs 352 µs) and lands 10× closer to an exact active-set solution (max
            |Δλ| 0.07 N instead of 0.7 N); on panda-wipe and s2 it is as fast and closer too.
        active_set_guess: warm-start ProxSuite from the exact KKT solution on the previous
            tick's active set when that solution is the QP's optimum
            (:mod:`osc.active_set_guess`); ProxSuite then accepts it at iteration 0. ``None``
            (default): for QPs of at most :attr:`GUESS_AUTO_MAX_N` variables, where it pays
            (S2's Panda contact QP, 10 variables: 4.8 instead of 14.5 µs per solve); above,
            the extra Cholesky factorisation costs more than the ProxSuite iterations it saves
            (go2-stand, 30 variables: 33 instead of 25 µs). Needs ``warm_start``.
    """

    #: the largest QP (number of variables) that uses the active-set guess by default
    GUESS_AUTO_MAX_N = 20

    name = "proxsuite"

    def __init__(self, eps_abs: float = 1e-7, max_iter: int = 1000, warm_start: bool = True,
                 eps_infeasible: float | None = None, update_preconditioner: bool = False,
                 max_iter_in: int = 200, rho: float = 1e-8, active_set_guess: bool | None = None) -> None:
        if not (math.isfinite(eps_abs) and eps_abs > 0):
            raise ValueError(f"eps_abs must be finite and > 0, got {eps_abs!r}")
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.warm_start = bool(warm_start)
        self.eps_infeasible = eps_infeasible
        self.update_preconditioner = bool(update_preconditioner)
        self.max_iter_in = int(max_iter_in)
        if not (math.isfinite(rho) and rho > 0):
            raise ValueError(f"rho must be finite and > 0, got {rho!r}")
        self.rho = float(rho)
        if active_set_guess not in (None, True, False):
            raise ValueError(f"active_set_guess must be None (auto), True or False, got {active_set_guess!r}")
        self.active_set_guess = active_set_guess
        #: ticks the active-set guess was computed / accepted by ProxSuite at iteration 0
        self.guess_tries = 0
        self.guess_hits = 0
        self._z_prev = None
        self._qp = None
        self._dims: tuple[int, int, int] | None = None
        self._solved_status = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        #: solves that failed warm-started and were retried from scratch
        self.cold_retries = 0

    def reset(self) -> None:
        """Forget the QP object (next solve re-initialises)."""
        self._qp = None
        self._dims = None
        self._z_prev = None

    def uses_active_set_guess(self, n: int) -> bool:
        """Whether a QP of ``n`` variables is warm-started from the active-set guess."""
        if not self.warm_start or self.active_set_guess is False:
            return False
        return self.active_set_guess is True or n <= self.GUESS_AUTO_MAX_N

    def _make(self, n: int, neq: int, nin: int):
        qp = proxsuite.proxqp.dense.QP(n, neq, nin)
        s = qp.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.max_iter
        s.max_iter_in = self.max_iter_in
        s.default_rho = self.rho
        s.verbose = False
        s.compute_timings = False
        if self.eps_infeasible is not None:
            s.eps_primal_inf = s.eps_dual_inf = float(self.eps_infeasible)
        s.initial_guess = (
            proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            if self.warm_start
            else proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        )
        return qp

    def solve(self, H, g, A, b, C, l, u) -> QPSolution:
        qp = self._qp
        if qp is None or (H.shape[0], A.shape[0], C.shape[0]) != self._dims:
            n, neq, nin = H.shape[0], A.shape[0], C.shape[0]
            self._dims = (n, neq, nin)
            self._args = (neq > 0, nin > 0)
            qp = self._qp = self._make(n, neq, nin)
            self._z_prev = None
            self._guess = self.uses_active_set_guess(n)
            # the compiled guess if osc._core is built (numpy's linalg calls cost ≈ 5 µs each)
            self._guess_core = _compiled_guess(n, neq, nin) if self._guess else None
            has_eq, has_in = self._args
            qp.init(H, g, A if has_eq else None, b if has_eq else None,
                    C if has_in else None, l if has_in else None, u if has_in else None)
        else:
            has_eq, has_in = self._args
            # the Ruiz equilibration computed at init is kept (the matrices of one stack keep their
            # structure and scale from tick to tick); recomputing it every tick doubled the solve
            # time of talos-stand (measured 477 → 226 µs on its recorded QPs)
            qp.update(H, g, A if has_eq else None, b if has_eq else None, C if has_in else None,
                      l if has_in else None, u if has_in else None, self.update_preconditioner)
        guessed = False
        if self._guess and self._z_prev is not None:
            self.guess_tries += 1
            core = self._guess_core
            guess = (active_set_guess(H, g, A, b, C, l, u, self._z_prev, self.eps_abs) if core is None else
                     core.solve(H, g, A, b, C, l, u, self._z_prev, self.eps_abs))
            if guess is not None:
                res = qp.results
                res.x, res.y, res.z = guess
                guessed = True
        qp.solve()
        res = qp.results
        info = res.info
        ok = info.status == self._solved_status
        if guessed and ok and info.iter == 0:
            self.guess_hits += 1
        if not ok and self.warm_start:
            # A warm start from a far-away previous solution can end in a false "primal infeasible"
            # (seen on Talos: daqp and a cold ProxSuite solve the same QP to 1e-13); retry once cold.
            first = info.status.name
            s = qp.settings
            s.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
            s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            res = qp.results
            info = res.info
            ok = info.status == self._solved_status
            self.cold_retries += 1
            if not ok:
                self._z_prev = None
                return QPSolution(None, False, f"{first}, cold retry {info.status.name}", info.iter)
        self._z_prev = np.array(res.z) if ok else None
        return QPSolution(res.x if ok else None, ok, info.status.name, info.iter)


class QpsolversSolver:
    """Any ``qpsolvers`` backend (``osqp``, ``daqp``, ``quadprog``, ``proxqp``, …), solved from scratch.

    ``l ≤ C x ≤ u`` is passed as ``G x ≤ h`` with ``G = [C; −C]`` (infinite sides dropped).
    """

    def __init__(self, name: str, **options) -> None:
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
        if self.name in ("osqp", "scs", "clarabel", "piqp"):  # sparse-matrix back ends
            import scipy.sparse as sp

            H = sp.csc_matrix(H)
            G = None if G is None else sp.csc_matrix(G)
            Aeq = None if Aeq is None else sp.csc_matrix(Aeq)
        problem = self._qpsolvers.Problem(H, g, G, h, Aeq, beq)
        sol = self._qpsolvers.solve_problem(problem, solver=self.name, **self.options)
        ok = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
        iters = -1
        if isinstance(sol.extras, dict):
            raw = sol.extras.get("iter", sol.extras.get("iterations"))
            if np.ndim(raw) == 0 and raw is not None:
                iters = int(raw)
        return QPSolution(np.asarray(sol.x) if ok else None, ok, "solved" if ok else "failed", iters)


def make_solver(solver) -> ProxQPSolver | QpsolversSolver:
    """``"proxsuite"`` (default, persistent), ``"qpsolvers:<name>"`` or a bare qpsolvers name, or an instance."""
    if not isinstance(solver, str):
        return solver
    if solver in ("proxsuite", "proxqp-dense"):
        return ProxQPSolver()
    if solver.startswith("qpsolvers:"):
        return QpsolversSolver(solver.split(":", 1)[1])
    return QpsolversSolver(solver)
