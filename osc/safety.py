"""What one control tick does when something is wrong: checks and the fallback policy.

The QP of a tick (see :mod:`osc.formulation`)::

    min ½ xᵀ H x + gᵀ x   s.t.   A x = b,   l ≤ C x ≤ u

is accepted only if the solver reports success, ``x`` is finite and the **constraint
residual** ``r(x) = max(‖A x − b‖∞, max(l − C x, C x − u, 0))`` is at most ``residual_tol``
(:func:`constraint_violation`: one matrix–vector product per block). Otherwise the
controller applies, in order:

1. **relaxed** — :class:`Relaxation` re-solves the *elastic* problem once: every relaxable
   row (hard tasks; joint position / velocity limits) gets a slack ``s ≥ 0`` with the exact
   (L1) penalty ``ρ₁ 1ᵀs + ½ ρ₂ sᵀs``::

       min ½ xᵀ H x + gᵀ x + ρ₁ 1ᵀs + ½ ρ₂ sᵀs
       s.t. A_k x = b_k,  l_k ≤ C_k x ≤ u_k                    (kept rows: dynamics, τ limits, friction cones)
            |A_r x − b_r| ≤ s_e,   l_r − s_i ≤ C_r x ≤ u_r + s_i,   s_i ≥ 0   (relaxed rows)

   The penalty is exact: if the original problem is feasible and ρ₁ exceeds its largest
   multiplier of a relaxed row, both have the same solution (``s = 0``); otherwise the
   relaxed rows are violated as little as possible in the L1 sense while the physics
   (dynamics, unilateral and friction-cone contacts, torque limits) still holds exactly.
   The result is accepted under the same checks (on the kept rows).
   It runs in what is left of the tick's time budget (``Controller(time_budget=…)``), or not at all.
2. **hold** — the safe hold ``τ = clip(h(q, v) − M(q) K_hold v, −τ_max, τ_max)``: gravity,
   Coriolis and joint-damping compensation plus joint damping ``K_hold``, inside the
   torque limits (computed by the compiled tick, ``Tick.hold``).

Last, every returned τ is clamped to ``±τ_max`` by the compiled tick; the result reports it
when the excess was above the tolerance (a QP without :class:`~tasks.TorqueLimit`).
The relaxed QP is built here from the QP the tick assembled (``Tick.qp()``), never assembled
a second time.
"""

from __future__ import annotations

import time

import numpy as np

from .solvers import ProxQPSolver, QPSolution

__all__ = ["Relaxation", "constraint_violation"]


def constraint_violation(x: np.ndarray, A, b, C, l, u) -> float:
    """``max(‖A x − b‖∞, max(l − C x), max(C x − u), 0)``; NaN if ``x`` is not finite."""
    r = 0.0
    if A.shape[0]:
        e = A @ x
        e -= b
        r = float(np.abs(e).max())
    if C.shape[0]:
        c = C @ x
        ri = float(np.maximum(c - u, l - c).max())  # NaN propagates
        if not ri <= r:
            r = ri
    return r


class Relaxation:
    """The elastic (exact-penalty) QP of a failed tick; see the module docstring.

    Args:
        eq_mask, in_mask: which equality / inequality rows may be relaxed (``Tick.relaxable_rows()``:
            hard tasks and joint limits; never the dynamics, torque limits, friction cones and
            normal-force bounds).
        rho: ``ρ₁``, the L1 penalty per unit of violation of a relaxed row.
        rho2: ``ρ₂``, a small quadratic penalty that makes the slacks' Hessian positive.
    """

    def __init__(self, eq_mask, in_mask, rho: float = 1e4, rho2: float = 100.0) -> None:
        if not (np.isfinite(rho) and rho > 0 and np.isfinite(rho2) and rho2 > 0):
            raise ValueError(f"relaxation penalties must be finite and > 0, got rho={rho!r}, rho2={rho2!r}")
        self.rho, self.rho2 = float(rho), float(rho2)
        self.eq_mask = np.asarray(eq_mask, dtype=bool)
        self.in_mask = np.asarray(in_mask, dtype=bool)
        self.n_slack = int(self.eq_mask.sum() + self.in_mask.sum())
        # its own solver: other sizes than the nominal QP, whose warm start must survive
        # (its Ruiz equilibration recomputed at each solve: the relaxed QPs of one stack are far apart)
        self.solver = ProxQPSolver(eps_abs=1e-6, max_iter=1000, warm_start=False, eps_infeasible=1e-12,
                                   update_preconditioner=True)
        self.slack: np.ndarray = np.zeros(self.n_slack)  # the last relaxed solve's slacks [s_e; s_i]
        self._build_time = 0.0  # [s] the last build's duration (a solve is not started without the time for one)

    def prepare(self, n: int) -> None:
        """Allocate and initialise the solver for the relaxed QP of an ``n``-variable problem (the
        controller calls it when it lays out its QP), so that a failing tick does not pay ProxSuite's
        ``init`` (a millisecond on a whole-body stack) inside its time budget."""
        me, mi = self.eq_mask.size, self.in_mask.size
        qp = (np.eye(n), np.zeros(n), np.zeros((me, n)), np.zeros(me), np.zeros((mi, n)),
              np.full(mi, -1.0), np.full(mi, 1.0))
        self.solve(*qp, tol=1.0)
        # the trivial QP's one iteration is all fixed cost: until a real relaxed QP is solved, the solver's
        # prior from the QP's size estimates an iteration (ProxQP::solve)
        self.solver._qp.sec_per_iter = 0.0

    @property
    def possible(self) -> bool:
        """False if nothing can be relaxed (the nominal problem's failure cannot be repaired)."""
        return self.n_slack > 0

    def build(self, H, g, A, b, C, l, u):
        """The elastic QP's ``(H, g, A, b, C, l, u)`` over ``z = [x; s_e; s_i]``."""
        n = H.shape[0]
        er, ir = self.eq_mask, self.in_mask
        ke, ki = int(er.sum()), int(ir.sum())
        k = ke + ki
        N = n + k
        Hz = np.zeros((N, N))
        Hz[:n, :n] = H
        Hz[n:, n:] = self.rho2 * np.eye(k)
        gz = np.concatenate([g, np.full(k, self.rho)])
        Ak, bk = A[~er], b[~er]
        Az = np.zeros((Ak.shape[0], N))
        Az[:, :n] = Ak
        Ck, lk, uk = C[~ir], l[~ir], u[~ir]
        Ar, br = A[er], b[er]
        Cr, lr, ur = C[ir], l[ir], u[ir]
        m = Ck.shape[0] + 2 * ke + 2 * ki + ki
        Cz = np.zeros((m, N))
        lz = np.full(m, -np.inf)
        uz = np.full(m, np.inf)
        r = Ck.shape[0]
        Cz[:r, :n] = Ck
        lz[:r], uz[:r] = lk, uk
        Ie, Ii = np.eye(ke), np.eye(ki)
        # A_r x − s_e ≤ b_r   and   A_r x + s_e ≥ b_r
        Cz[r:r + ke, :n] = Ar
        Cz[r:r + ke, n:n + ke] = -Ie
        uz[r:r + ke] = br
        r += ke
        Cz[r:r + ke, :n] = Ar
        Cz[r:r + ke, n:n + ke] = Ie
        lz[r:r + ke] = br
        r += ke
        # C_r x − s_i ≤ u_r   and   C_r x + s_i ≥ l_r   (infinite sides stay infinite)
        Cz[r:r + ki, :n] = Cr
        Cz[r:r + ki, n + ke:] = -Ii
        uz[r:r + ki] = ur
        r += ki
        Cz[r:r + ki, :n] = Cr
        Cz[r:r + ki, n + ke:] = Ii
        lz[r:r + ki] = lr
        r += ki
        # s_i ≥ 0 (s_e ≥ 0 follows from its two rows)
        Cz[r:r + ki, n + ke:] = Ii
        lz[r:r + ki] = 0.0
        return Hz, gz, Az, bk, Cz, lz, uz

    def solve(self, H, g, A, b, C, l, u, tol: float,
              time_limit: float = float("inf")) -> tuple[np.ndarray | None, QPSolution, float]:
        """``(x or None, solver output, residual of the kept rows)``; ``x`` only if it passes the checks.

        ``time_limit`` [s]: the longest the build and the solve may take. The build is skipped (status
        ``"TIME_BUDGET_EXCEEDED"``) when its own last duration does not fit; the solve gets what is
        left, as an iteration cap (:meth:`osc.solvers.ProxQPSolver.solve`)."""
        t0 = time.perf_counter()
        if not self._build_time < time_limit:
            return None, QPSolution(None, False, "TIME_BUDGET_EXCEEDED", 0), float("nan")
        Hz, gz, Az, bz, Cz, lz, uz = self.build(H, g, A, b, C, l, u)
        built = time.perf_counter()
        self._build_time = built - t0
        sol = self.solver.solve(Hz, gz, Az, bz, Cz, lz, uz, time_limit - (built - t0))
        if not sol.solved or not np.all(np.isfinite(sol.x)):
            return None, sol, float("nan")
        n = H.shape[0]
        x = sol.x[:n]
        #: the violations of the relaxed rows (the solver's slacks, not clipped: a negative one is an error)
        self.slack = sol.x[n:].copy()
        kept = constraint_violation(x, A[~self.eq_mask], b[~self.eq_mask],
                                    C[~self.in_mask], l[~self.in_mask], u[~self.in_mask])
        # the relaxed rows must hold up to their own slacks, and every slack be ≥ 0 (a check of the
        # solver and of the elastic problem's rows, not of the task)
        elastic = constraint_violation(sol.x, Az, bz, Cz, lz, uz)
        negative = -float(self.slack.min()) if self.slack.size else 0.0
        res = max(kept, elastic, negative)
        if not res <= tol:
            return None, sol, res
        return x.copy(), sol, res
