"""The numpy oracle of the compiled active-set guess (``src/qposc_core/active_set_guess.hpp``): the
previous tick's active set, solved exactly. Tests only: the library has the compiled one alone.

For the QP of a tick

    min ½ xᵀ H x + gᵀ x   s.t.   A x = b,   l ≤ C x ≤ u          (H positive definite)

and a working set ``W`` of inequality rows, each held at one of its bounds, the candidate is the
solution of the KKT system

    [ H    A_Wᵀ ] [ x ]   [ −g  ]
    [ A_W  0    ] [ y ] = [ b_W ],      A_W = [A; C_W],   b_W = [b; bound_W],

computed through the Schur complement ``S = A_W H⁻¹ A_Wᵀ`` (Cholesky factors of ``H`` and ``S``)
with one step of iterative refinement when ``A_W x = b_W`` is off by more than ``1e-3 tol``. ``W`` is the set of rows whose multiplier was beyond
``± tol`` in the previous tick's solution (``z > tol``: held at ``u``; ``z < −tol``: held at ``l``;
ProxSuite's sign convention, ``H x + g + Aᵀ y + Cᵀ z = 0``). ProxSuite leaves multipliers of
1e-17 and less, of either sign, on rows that are not active; a threshold of zero would hold them.

The candidate is kept only if it satisfies the KKT conditions of the whole QP within ``tol``:

* ``A_W x = b_W`` and ``H x + g + A_Wᵀ y = 0`` (primal and dual residuals, as a solver's convergence
  test reads them),
* every row outside ``W`` within ``[l − tol, u + tol]`` (no row would enter the set), and
* every multiplier of ``W`` of its bound's sign (no row would leave it), except on a row with ``l = u``;

equality rows that are all zero (a released contact's motion rows, ``0 = 0``, which keep the QP's size) are left
out of ``A_W`` (they would make ``S`` singular: the guess would fail on every tick of a swing) with a zero
multiplier, and hold if their ``b`` is within ``tol``;

complementarity holds by construction. Then it *is* the QP's optimum, up to
rounding. :class:`osc.solvers.ProxQPSolver` hands it to ProxSuite as the warm start; ProxSuite's
own residual test accepts it at iteration 0, which on the small stacks of a fixed-base arm costs a
third of the usual one or two iterations (``benchmarks/peers.py``, S2). When the active set
changed (a contact starts to slide, a torque saturates), or ``W`` is degenerate (more rows than
variables, nearly dependent rows), the guess is dropped and ProxSuite starts from the previous
solution as it did before: ProxSuite solves every tick either way.

``tests/test_active_set_guess.py`` checks the compiled guess against this readable one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["active_set_guess"]

#: smallest ratio of the diagonal of S's Cholesky factor (rows of W nearly dependent below it)
DEPENDENT_ROWS_RATIO = 1e-7
#: one refinement step when ``A_W x − b_W`` exceeds this fraction of ``tol``
REFINE_RATIO = 1e-3


def active_set_guess(H, g, A, b, C, l, u, z_prev, tol: float):
    """The KKT solution on the active set of ``z_prev`` as ``(x, y, z)``, or ``None`` if it is not
    the QP's optimum (or ``W`` is degenerate); see the module docstring. ``tol`` (the solver's
    ``eps_abs``): the multiplier threshold of ``W`` and the feasibility tolerance of the rows
    outside it."""
    n = H.shape[0]
    m_eq_all = A.shape[0]
    # equality rows that are all zero (a released contact's motion rows, 0 = 0) are left out of W: they
    # would make S singular; they hold if their b is within tol, and their multiplier is zero
    zero = ~np.any(A != 0.0, axis=1) if m_eq_all else np.zeros(0, dtype=bool)
    if np.any(np.abs(b[zero]) > tol):
        return None
    eq = np.flatnonzero(~zero)
    A, b = A[eq], b[eq]
    m_eq = A.shape[0]
    if z_prev is None or not z_prev.size:
        rows, upper = np.zeros(0, dtype=int), np.zeros(0, dtype=bool)
    else:
        up = (z_prev > tol) & np.isfinite(u)
        lo = ~up & (z_prev < -tol) & np.isfinite(l)
        rows = np.flatnonzero(up | lo)
        upper = up[rows]
    m = m_eq + rows.size
    if m > n:
        return None
    bound = np.where(upper, u[rows], l[rows])
    AW = np.vstack([A, C[rows]]) if rows.size else A
    bW = np.concatenate([b, bound]) if rows.size else b
    try:
        L = np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        return None
    h = np.linalg.solve(L, g)
    if m:
        G = np.linalg.solve(L, AW.T)
        try:
            Ls = np.linalg.cholesky(G.T @ G)
        except np.linalg.LinAlgError:
            return None
        d = np.abs(np.diag(Ls))
        if not d.min() > DEPENDENT_ROWS_RATIO * d.max():
            return None

        def schur_solve(r):
            return np.linalg.solve(Ls.T, np.linalg.solve(Ls, r))

        y = schur_solve(-G.T @ h - bW)
        x = np.linalg.solve(L.T, -h - G @ y)
        # one step of iterative refinement on the unregularised KKT system, unless the rows of W
        # already hold to 1e-3 tol (the Schur complement loses accuracy in A_W x = b_W first, when H
        # is badly conditioned: force regularisations of 1e-5 on whole-body stacks)
        r2 = bW - AW @ x
        if np.abs(r2).max() > REFINE_RATIO * tol:
            r1 = np.linalg.solve(L, -g - H @ x - AW.T @ y)
            dy = schur_solve(G.T @ r1 - r2)
            x = x + np.linalg.solve(L.T, r1 - G @ dy)
            y = y + dy
    else:
        y = np.zeros(0)
        x = np.linalg.solve(L.T, -h)
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        return None
    # the KKT residuals within tol, as a solver's convergence test reads them: A_W x = b_W, H x + g + A_Wᵀ y = 0
    if m and not np.abs(bW - AW @ x).max() <= tol:
        return None
    dual = H @ x + g + (AW.T @ y if m else 0.0)
    if not np.abs(dual).max() <= tol:
        return None
    zw = y[m_eq:]
    fixed = l[rows] == u[rows]  # a row with l = u (an equality) holds whatever its multiplier's sign
    if not np.all(fixed | np.where(upper, zw > 0.0, zw < 0.0)):
        return None  # a row of W would leave it
    z = np.zeros(C.shape[0])
    z[rows] = zw
    free = z == 0.0
    c = C[free] @ x
    if np.any(c > u[free] + tol) or np.any(c < l[free] - tol):
        return None  # a row outside W would enter it
    y_full = np.zeros(m_eq_all)
    y_full[eq] = y[:m_eq]
    return x, y_full, z
