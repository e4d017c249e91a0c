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
2. **hold** — the safe hold ``τ = clip(h(q, v) − M(q) K_hold v, −τ_max, τ_max)``: gravity,
   Coriolis and joint-damping compensation plus joint damping ``K_hold``, inside the
   torque limits.

Last, every returned τ is clamped to ``±τ_max`` (:func:`clamp_torque`); the result reports
it when the excess was above the tolerance (a QP without :class:`~tasks.TorqueLimit`).
"""

from __future__ import annotations

import numpy as np

from .solvers import ProxQPSolver, QPSolution

__all__ = ["Relaxation", "clamp_torque", "constraint_violation", "relaxation_masks", "safe_hold"]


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


def relaxation_masks(form) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks of the equality and inequality rows of ``form`` that may be relaxed.

    Equality rows: the dynamics rows (``full`` formulation) never; a hard task's rows unless
    the task sets ``relaxable = False``. Inequality rows: a constraint's rows unless it sets
    ``relaxable = False`` (torque limits, contact friction cones and normal-force bounds).
    """
    eq = np.zeros(form.A.shape[0], dtype=bool)
    off = form.m_dyn
    for task, rows in zip(form.hard, form.hard_rows):
        eq[rows.start + off: rows.stop + off] = getattr(task, "relaxable", True)
    ineq = np.zeros(form.C.shape[0], dtype=bool)
    for con, rows in zip(form.constraints, form.cons_rows):
        ineq[rows] = getattr(con, "relaxable", True)
    return eq, ineq


class Relaxation:
    """The elastic (exact-penalty) QP of a failed tick; see the module docstring.

    Args:
        form: the controller's :class:`~osc.formulation.Formulation` (for the row masks).
        rho: ``ρ₁``, the L1 penalty per unit of violation of a relaxed row.
        rho2: ``ρ₂``, a small quadratic penalty that makes the slacks' Hessian positive.
    """

    def __init__(self, form, rho: float = 1e4, rho2: float = 100.0) -> None:
        if not (np.isfinite(rho) and rho > 0 and np.isfinite(rho2) and rho2 > 0):
            raise ValueError(f"relaxation penalties must be finite and > 0, got rho={rho!r}, rho2={rho2!r}")
        self.rho, self.rho2 = float(rho), float(rho2)
        self.eq_mask, self.in_mask = relaxation_masks(form)
        self.n_slack = int(self.eq_mask.sum() + self.in_mask.sum())
        # its own solver: other sizes than the nominal QP, whose warm start must survive
        self.solver = ProxQPSolver(eps_abs=1e-6, max_iter=5000, warm_start=False, eps_infeasible=1e-12)
        self.slack: np.ndarray = np.zeros(self.n_slack)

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

    def solve(self, H, g, A, b, C, l, u, tol: float) -> tuple[np.ndarray | None, QPSolution, float]:
        """``(x or None, solver output, residual of the kept rows)``; ``x`` only if it passes the checks."""
        Hz, gz, Az, bz, Cz, lz, uz = self.build(H, g, A, b, C, l, u)
        sol = self.solver.solve(Hz, gz, Az, bz, Cz, lz, uz)
        if not sol.solved or not np.all(np.isfinite(sol.x)):
            return None, sol, float("nan")
        n = H.shape[0]
        x = sol.x[:n]
        self.slack = np.maximum(sol.x[n:], 0.0)
        kept = constraint_violation(x, A[~self.eq_mask], b[~self.eq_mask],
                                    C[~self.in_mask], l[~self.in_mask], u[~self.in_mask])
        # the relaxed rows must hold up to their own slacks (a check of the solver, not of the task)
        elastic = constraint_violation(sol.x, Az, bz, Cz, lz, uz)
        res = max(kept, elastic)
        if not res <= tol:
            return None, sol, res
        return x.copy(), sol, res


def safe_hold(rd, tau_max: np.ndarray, damping: float) -> np.ndarray:
    """``clip((h − M K_hold v)_a, −τ_max, τ_max)``: compensate gravity and velocity terms, damp the
    joints (the actuated rows ``_a``: all of them for a fixed base, the joints below a floating one)."""
    nu = rd.nv - rd.na
    tau = rd.h[nu:] - rd.M[nu:] @ (damping * rd.v)
    np.clip(tau, -tau_max, tau_max, out=tau)
    return tau


def clamp_torque(tau: np.ndarray, tau_max: np.ndarray, tol: float) -> bool | None:
    """Clamp ``tau`` in place to ``±tau_max``.

    Returns ``False`` if it was inside (up to ``tol``), ``True`` if it was clamped by more
    than ``tol``, ``None`` if ``tau`` is not finite (left unchanged).
    """
    excess = np.abs(tau)
    excess -= tau_max
    worst = excess.max()
    if worst <= 0.0:
        return False
    if not worst < np.inf:  # NaN or inf
        return None
    np.minimum(tau, tau_max, out=tau)
    np.maximum(tau, -tau_max, out=tau)
    return bool(worst > tol)
