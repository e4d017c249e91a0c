"""A readable numpy assembly of a controller's QP from its tasks' rows: the oracle of the compiled
formulation (``src/qposc_core/formulation.cpp``).

After a tick, every task exposes the rows it wrote (``A_qdd``, ``A_tau``, ``lam_blocks`` / ``A_lam``,
``b``, ``lower``, ``upper``) and ``ctrl.rd`` the tick's ``M``, ``h``; :func:`assemble` stacks them the
way the formulation's docstring states — cost ``H = ε I + Σ w AᵀA``, ``g = −Σ w Aᵀ b``, the
dynamics rows, the hard tasks, the constraints — with τ eliminated (``"reduced"``,
``τ = M_a q̈ + h_a − J_aᵀ λ``) or kept (``"full"``).
"""

from __future__ import annotations

import numpy as np


def _lam_columns(ctrl) -> dict:
    """id(compiled contact) → its column slice within λ."""
    return {id(c._impl): c.lam_slice for c in ctrl.contacts}


def _layout(ctrl):
    """(nv, na, nu, reduced, λ offset, number of variables, stacked contact Jacobians) of the last tick."""
    rd = ctrl.rd
    nv, na = rd.nv, rd.na
    reduced = ctrl.formulation == "reduced"
    lam_off = nv if reduced else nv + na
    n = lam_off + sum(c.dim for c in ctrl.contacts)
    Jc = np.vstack([c.jacobian(rd) for c in ctrl.contacts]) if ctrl.contacts else np.zeros((0, nv))
    return nv, na, nv - na, reduced, lam_off, n, Jc


def mapped_rows(ctrl, task):
    """(rows over the QP variables, right-hand-side correction) of one task's current blocks."""
    rd = ctrl.rd
    nv, na, nu, reduced, lam_off, n, Jc = _layout(ctrl)
    cols = _lam_columns(ctrl)
    dim = task.dim
    A = np.zeros((dim, n))
    corr = np.zeros(dim)
    if task.A_qdd is not None:
        A[:, :nv] += task.A_qdd
    for contact, B in task.lam_blocks or ():
        s = cols[id(contact)]
        A[:, lam_off + s.start: lam_off + s.stop] += B
    if task.A_lam is not None:
        A[:, lam_off:] += task.A_lam
    At = task.A_tau
    if At is not None:
        if reduced:  # τ = M_a q̈ + h_a − J_aᵀ λ
            A[:, :nv] += At @ rd.M[nu:]
            A[:, lam_off:] -= At @ Jc[:, nu:].T
            corr = At @ rd.h[nu:]
        else:
            A[:, nv:nv + na] += At
    return A, corr


def assemble(ctrl, regularization: float = 1e-9):
    """``(H, g, A, b, C, l, u)`` of the controller's last tick, from its tasks' rows."""
    rd = ctrl.rd
    nv, na, nu, reduced, lam_off, n, Jc = _layout(ctrl)
    H = regularization * np.eye(n)
    g = np.zeros(n)
    eq_rows, eq_rhs = [], []
    # the dynamics rows: the unactuated base rows (reduced), all of them (full)
    m_dyn = nu if reduced else nv
    if m_dyn:
        D = np.zeros((m_dyn, n))
        D[:, :nv] = rd.M[:m_dyn]
        if not reduced:
            D[nu:, nv:nv + na] = -np.eye(na)
        D[:, lam_off:] = -Jc[:, :m_dyn].T
        eq_rows.append(D)
        eq_rhs.append(-rd.h[:m_dyn])
    for task in ctrl.tasks:
        A, corr = mapped_rows(ctrl, task)
        rhs = task.b - corr
        if task.hard:
            eq_rows.append(A)
            eq_rhs.append(rhs)
        else:
            H += task.weight * A.T @ A
            g -= task.weight * A.T @ rhs
    C_rows, lo, up = [], [], []
    for con in ctrl.constraints:
        A, corr = mapped_rows(ctrl, con)
        C_rows.append(A)
        lo.append(con.lower - corr)
        up.append(con.upper - corr)

    def stack(rows, width):
        return np.vstack(rows) if rows else np.zeros((0, width))

    def cat(parts):
        return np.concatenate(parts) if parts else np.zeros(0)

    return H, g, stack(eq_rows, n), cat(eq_rhs), stack(C_rows, n), cat(lo), cat(up)
