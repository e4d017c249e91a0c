"""The QP of one control tick, over ``x = [q̈, τ, λ]``.

Physics (λ = wrenches of the environment on the robot, world axes at each contact frame
origin, see :mod:`tasks.contact`)::

    M(q) q̈ + h(q, v) = Sᵀ τ + J_cᵀ λ ,   S = [0  I]  (na × nv)

A fixed-base robot is fully actuated (``S = I``); a floating-base robot has ``n_u = 6``
unactuated base rows first (``v = [base twist (6), joints (na)]``), split as ``M = [M_u; M_a]``,
``h = [h_u; h_a]``, ``J_c = [J_u  J_a]``. Two formulations give the same solution:

``"reduced"`` (default)
    τ is eliminated with the actuated rows of the dynamics, ``τ = M_a q̈ + h_a − J_aᵀ λ``, and
    the QP is solved over ``y = [q̈, λ]``: a task row ``A_q q̈ + A_τ τ + A_λ λ ≈ b`` becomes
    ``(A_q + A_τ M_a) q̈ + (A_λ − A_τ J_aᵀ) λ ≈ b − A_τ h_a``. The unactuated rows stay as
    equalities (the Newton–Euler equations of the base), ``M_u q̈ − J_uᵀ λ = −h_u``: none for a
    fixed base, six for a floating base. Smaller QP.
``"full"``
    x is kept whole and the dynamics is an equality constraint
    ``[M  −Sᵀ  −J_cᵀ] x = −h``.

Costs: ``Σ w_i ‖A_i x − b_i‖² + ε ‖x‖²`` assembled as ``H = εI + Σ w_i A_iᵀA_i``,
``g = −Σ w_i A_iᵀ b_i``; a task that declares ``constant_jacobian`` (posture, limits,
friction cones) has its matrix computed once. Hard tasks become equality rows,
constraints inequality rows. Tasks write λ columns as ``lam_blocks``: a list of
``(contact, block)`` pairs, ``block`` being ``dim × contact.dim``.

This is the reference implementation: the compiled tick (:mod:`osc.core`) builds the same
``"reduced"`` QP in C++, row for row, for the task families it implements.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from tasks.base import Constraint, Task

__all__ = ["Formulation", "FORMULATIONS"]

FORMULATIONS = ("reduced", "full")


class Formulation:
    """Preallocated QP matrices filled by the tasks every tick."""

    def __init__(
        self,
        robot,
        tasks: Sequence[Task],
        constraints: Sequence[Constraint],
        mode: str = "reduced",
        regularization: float = 1e-9,
        contacts: Sequence = (),
    ) -> None:
        if mode not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {mode!r}")
        if not (np.isfinite(regularization) and regularization >= 0):
            raise ValueError(f"regularization must be finite and >= 0, got {regularization!r}")
        self.mode = mode
        self.nv, self.na = robot.nv, robot.na
        self.reduced = mode == "reduced"
        nv, na = self.nv, self.na
        #: unactuated (base) rows of the dynamics, first in v: 0 (fixed base) or 6 (free flyer)
        self.nu = nv - na
        self.floating = self.nu > 0
        self.contacts = list(contacts)
        off = 0
        for c in self.contacts:
            c.lam_slice = slice(off, off + c.dim)
            off += c.dim
        self.nlam = off
        self.lam_off = nv if self.reduced else nv + na
        self.n = self.lam_off + self.nlam
        self.tau_cols = slice(nv, nv + na)  # full mode only
        self.lam_cols = slice(self.lam_off, self.n)
        self.soft = [t for t in tasks if not t.hard]
        self.hard = [t for t in tasks if t.hard]
        self.constraints = list(constraints)

        def layout(items):
            out, r = [], 0
            for it in items:
                out.append(slice(r, r + it.dim))
                r += it.dim
            return out, r

        self.soft_rows, m_cost = layout(self.soft)
        self.hard_rows, m_hard = layout(self.hard)
        self.cons_rows, m_in = layout(self.constraints)
        m_dyn = self.nu if self.reduced else nv
        self.A = np.zeros((m_dyn + m_hard, self.n))
        self.b = np.zeros(m_dyn + m_hard)
        self.C = np.zeros((m_in, self.n))
        self.l = np.zeros(m_in)
        self.u = np.zeros(m_in)
        self.m_dyn = m_dyn
        self._no_lam = np.zeros(0)
        self._no_lam.flags.writeable = False
        self._buffers: dict[int, np.ndarray] = {}
        self.Jc = np.zeros((self.nlam, nv))  # stacked contact Jacobians of the current tick
        self.JcT = self.Jc.T
        self.reg = float(regularization) * np.eye(self.n)
        self.sizes = {"variables": self.n, "equalities": m_dyn + m_hard, "inequalities": m_in,
                      "cost_rows": m_cost, "contact_wrench": self.nlam}
        if not self.reduced:
            # the dynamics rows are [M  −Sᵀ  −J_cᵀ] x = −h
            self.A[:nv, nv:nv + na] = -np.asarray(robot.selection).T
        self.prepare()

    def _actuated(self, M: np.ndarray, h: np.ndarray):
        """(M_a, h_a, J_aᵀ): the actuated rows of the dynamics (views; the whole arrays for a fixed base)."""
        if not self.floating:
            return M, h, self.JcT
        nu = self.nu
        return M[nu:], h[nu:], self.JcT[nu:]

    # ------------------------------------------------------------------ rows
    def _mapped(self, item, M: np.ndarray, h: np.ndarray):
        """(A over the QP variables, rhs correction) of ``item``'s current row blocks."""
        Aq, At = item.A_qdd, item.A_tau
        blocks = getattr(item, "lam_blocks", None)
        if self.reduced and self.nlam == 0:  # the fast path: columns are q̈ only
            if At is None:
                return Aq, None
            if self.floating:
                M, h = M[self.nu:], h[self.nu:]
            if item.tau_identity:  # rows on τ alone: τ = M_a q̈ + h_a
                return M, h
            return (At @ M if Aq is None else Aq + At @ M), At @ h  # b_reduced = b − A_τ h_a
        nv = self.nv
        # one buffer per item, reused every tick: an item sets the same blocks at every tick,
        # so the columns it never writes stay zero
        A = self._buffers.get(id(item))
        if A is None:
            A = self._buffers[id(item)] = np.zeros((item.dim, self.n))
        corr = None
        if self.reduced and At is not None:
            M, h, JaT = self._actuated(M, h)
        if item.tau_identity and self.reduced:  # τ rows alone: [M_a, −J_aᵀ], rhs correction h_a
            A[:, :nv] = M
            np.negative(JaT, out=A[:, self.lam_cols])
            return A, h
        if Aq is not None:
            A[:, :nv] = Aq
        if blocks:
            off = self.lam_off
            for contact, B in blocks:
                s = contact.lam_slice
                A[:, off + s.start: off + s.stop] = B
        if At is not None:
            if self.reduced:  # τ = M_a q̈ + h_a − J_aᵀ λ
                if Aq is None:
                    A[:, :nv] = At @ M
                else:
                    A[:, :nv] += At @ M
                A[:, self.lam_cols] -= At @ JaT
                corr = At @ h
            else:
                A[:, self.tau_cols] = At
        return A, corr

    def _is_constant(self, item) -> bool:
        """Rows whose mapped matrix never changes (posture, joint limits, cones; τ rows in full mode)."""
        if not getattr(item, "constant_jacobian", False):
            return False
        return not (self.reduced and item.A_tau is not None)

    def prepare(self) -> None:
        """Precompute the parts of H, g, A and C that come from constant rows (after ``bind``)."""
        dummy_M = np.zeros((self.nv, self.nv))
        dummy_h = np.zeros(self.nv)
        self.H_const = self.reg.copy()
        self._soft_plan = []
        for task, rows in zip(self.soft, self.soft_rows):
            if self._is_constant(task):
                A, _ = self._mapped(task, dummy_M, dummy_h)
                self.H_const += task.weight * (A.T @ A)
                self._soft_plan.append((task, True, -task.weight * A.T))
            else:
                self._soft_plan.append((task, False, None))
        #: the constant soft rows, whose weights are baked into H_const (see :meth:`weight_changed`)
        self._const_soft = {id(t) for t, const, _ in self._soft_plan if const}
        off = self.m_dyn
        self._hard_plan = []
        for task, rows in zip(self.hard, self.hard_rows):
            r = slice(rows.start + off, rows.stop + off)
            const = self._is_constant(task)
            if const:
                self.A[r], _ = self._mapped(task, dummy_M, dummy_h)
            self._hard_plan.append((task, r, const))
        self._cons_plan = []
        for con, rows in zip(self.constraints, self.cons_rows):
            const = self._is_constant(con)
            if const:
                self.C[rows], _ = self._mapped(con, dummy_M, dummy_h)
            self._cons_plan.append((con, rows, const))
        self._single_constraint = self.constraints[0] if len(self.constraints) == 1 else None
        self._single_const = bool(self._cons_plan and self._cons_plan[0][2])

    def weight_changed(self, task) -> None:
        """``task``'s weight changed: recompute the precomputed parts if they hold it."""
        if id(task) in self._const_soft:
            self.prepare()

    def update_contacts(self, rd) -> None:
        """Stack the contact Jacobians of this tick (before the tasks are computed)."""
        for c in self.contacts:
            self.Jc[c.lam_slice] = c.jacobian(rd)

    def assemble(self, rd):
        """Compute every task and constraint at the state of ``rd``; return the QP data.

        Cost: ``H = εI + Σ w AᵀA``, ``g = −Σ w Aᵀ b``; rows with a constant matrix contribute
        their precomputed ``w AᵀA`` and only a matrix–vector product to ``g`` per tick.
        """
        M, h = rd.M, rd.h
        if self.nlam:
            self.update_contacts(rd)
        H = self.H_const
        g = None
        for task, const, G in self._soft_plan:
            task.compute(rd)
            if const:
                gi = G @ task.b
            else:
                A, corr = self._mapped(task, M, h)
                b = task.b if corr is None else task.b - corr
                Aw = A.T * (-task.weight)
                H = H - Aw @ A  # new array: H_const is never modified
                gi = Aw @ b
            if g is None:
                g = gi
            else:
                g += gi
        if g is None:
            g = np.zeros(self.n)
        A_eq, b_eq = self.A, self.b
        if self.m_dyn:  # dynamics rows: all of them (full) or the unactuated base rows (reduced)
            k = self.m_dyn
            A_eq[:k, :self.nv] = M[:k]
            if self.nlam:
                np.negative(self.JcT[:k], out=A_eq[:k, self.lam_cols])
            np.negative(h[:k], out=b_eq[:k])
        for task, r, const in self._hard_plan:
            task.compute(rd)
            if const:
                b_eq[r] = task.b
                continue
            A, corr = self._mapped(task, M, h)
            A_eq[r] = A
            b_eq[r] = task.b if corr is None else task.b - corr
        C, l, u = self.C, self.l, self.u
        if self._single_constraint is not None:
            # one constraint block: hand its mapped rows to the solver without copying
            con = self._single_constraint
            con.compute(rd)
            if self._single_const:
                return H, g, A_eq, b_eq, C, con.lower, con.upper
            A, corr = self._mapped(con, M, h)
            if corr is None:
                return H, g, A_eq, b_eq, A, con.lower, con.upper
            return H, g, A_eq, b_eq, A, con.lower - corr, con.upper - corr
        for con, rows, const in self._cons_plan:
            con.compute(rd)
            if const:
                l[rows] = con.lower
                u[rows] = con.upper
                continue
            A, corr = self._mapped(con, M, h)
            C[rows] = A
            if corr is None:
                l[rows] = con.lower
                u[rows] = con.upper
            else:
                np.subtract(con.lower, corr, out=l[rows])
                np.subtract(con.upper, corr, out=u[rows])
        return H, g, A_eq, b_eq, C, l, u

    # ------------------------------------------------------------------ solution
    def extract(self, x: np.ndarray, rd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q̈, τ, λ) from the QP solution."""
        qdd = x[: self.nv].copy()
        if self.nlam:
            lam = x[self.lam_cols].copy()
        else:
            lam = self._no_lam
        if self.reduced:
            M, h, JaT = self._actuated(rd.M, rd.h)
            tau = M @ qdd
            tau += h
            if self.nlam:
                tau -= JaT @ lam
        else:
            tau = x[self.tau_cols].copy()
        return qdd, tau, lam
