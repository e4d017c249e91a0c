"""QP solvers compared on the QPs a scenario's controller really solved.

1. :func:`record_qps` runs the scenario in MuJoCo and keeps, after every tick, a copy of the QP the
   controller's compiled tick assembled and solved (``ctrl.qp()``: ``H, g, A, b, C, l, u``) and of
   its ProxSuite answer — the controller's hot path is unchanged.
2. :func:`compare_solvers` solves every recorded QP again:

   * with each ``qpsolvers`` backend installed here (``proxqp``, ``osqp``, ``daqp``, ``quadprog``,
     ``piqp``, ``clarabel``, …), from scratch as ``qpsolvers.solve_problem`` does, at one common
     absolute tolerance ``eps`` mapped onto each backend's own settings (:data:`TOLERANCE_OPTIONS`;
     quadprog is an exact active-set method and has none) — the time includes qpsolvers'
     own problem checks and conversions, which a user of that interface pays;
   * with ProxSuite's own API, one ``QP`` object kept alive (``update`` + ``solve`` per tick, as
     the controller does), varying its settings: the active-set guess (``osc._core.ActiveSetGuess``)
     on/off, warm start on/off, ``eps_abs`` 1e-5 / 1e-7 / 1e-9, dense vs sparse backend.

   and reports the median/p90/p99 time [µs], iterations, failures and the agreement
   ``max_k ‖x_k − x_k^proxsuite‖_∞`` with the controller's own ProxSuite answer, plus the same
   distance to a tight reference solve (ProxSuite, ``eps_abs`` = 1e-11, cold) that says which of the
   two is closer to the true optimum.

``l ≤ C x ≤ u`` is passed to qpsolvers as ``G x ≤ h`` with ``G = [C; −C]`` (infinite sides dropped),
the usual formatting, done once before the timing.
"""

from __future__ import annotations

import time
import warnings
from typing import NamedTuple

import numpy as np

__all__ = [
    "PROXSUITE_VARIANTS",
    "TOLERANCE_OPTIONS",
    "RecordedQP",
    "compare_solvers",
    "format_solvers",
    "record_qps",
    "solve_proxsuite",
    "solve_qpsolvers",
]

SPARSE_BACKENDS = ("osqp", "scs", "clarabel")


def TOLERANCE_OPTIONS(solver: str, eps: float) -> dict:
    """Settings giving backend ``solver`` the absolute tolerance ``eps`` (primal/dual residuals)."""
    table = {
        "proxqp": {"eps_abs": eps, "eps_rel": 0.0},
        "osqp": {"eps_abs": eps, "eps_rel": 0.0, "max_iter": 100000},
        "piqp": {"eps_abs": eps, "eps_rel": 0.0},
        "clarabel": {"tol_feas": eps, "tol_gap_abs": eps, "tol_gap_rel": 0.0},
        "daqp": {"primal_tol": eps},
        "highs": {"primal_feasibility_tolerance": eps, "dual_feasibility_tolerance": eps},
        "qpalm": {"eps_abs": eps, "eps_rel": 0.0},
        "scs": {"eps_abs": eps, "eps_rel": 0.0},
        "quadprog": {},  # exact active-set (Goldfarb–Idnani), no tolerance
    }
    return dict(table.get(solver, {}))


#: (label, backend, warm start, eps_abs, active-set guess) of the ProxSuite rows
PROXSUITE_VARIANTS = (
    ("dense warm+guess eps=1e-7", "dense", True, 1e-7, True),
    ("dense warm eps=1e-5", "dense", True, 1e-5, False),
    ("dense warm eps=1e-7", "dense", True, 1e-7, False),
    ("dense warm eps=1e-9", "dense", True, 1e-9, False),
    ("dense cold eps=1e-7", "dense", False, 1e-7, False),
    ("sparse warm eps=1e-7", "sparse", True, 1e-7, False),
    ("sparse cold eps=1e-7", "sparse", False, 1e-7, False),
)


class RecordedQP(NamedTuple):
    """One tick's QP ``min ½xᵀHx + gᵀx, Ax = b, l ≤ Cx ≤ u`` and the controller's solution."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    x: np.ndarray | None
    iterations: int


def record_qps(name: str, ticks: int = 500, warmup: int = 100, overrides: dict | None = None):
    """The QPs (and the controller's own answers) of ``warmup + ticks`` closed-loop ticks of scenario
    ``name`` (MuJoCo)."""
    from ..validation.scenarios import get

    sc = get(name)
    params = sc.resolve(overrides)
    dt = params.get("dt", 1e-3)
    st = sc.setup(params, (warmup + ticks) * dt)
    ctrl = st.controller
    qps: list[RecordedQP] = []

    def record(_sim, res):
        H, g, A, b, C, l, u = (np.array(m) for m in ctrl.qp())
        x = np.array(ctrl.tick.solver.x) if res.solved else None
        qps.append(RecordedQP(H, g, A, b, C, l, u, x, int(res.iterations)))
        return {}

    st.run((warmup + ticks) * dt, record=record)
    return qps, ctrl, params


# ----------------------------------------------------------------------------- solving
def _as_G_h(C, l, u):
    if C is None or C.shape[0] == 0:
        return None, None
    up, lo = np.isfinite(u), np.isfinite(l)
    return np.vstack([C[up], -C[lo]]), np.concatenate([u[up], -l[lo]])


def solve_qpsolvers(qps, solver: str, eps: float = 1e-7):
    """Solve each QP with qpsolvers backend ``solver`` from scratch; ``(times [s], xs, iterations)``."""
    import qpsolvers

    opts = TOLERANCE_OPTIONS(solver, eps)
    sparse = solver in SPARSE_BACKENDS
    if sparse:
        import scipy.sparse as sp
    problems = []
    for qp in qps:
        G, h = _as_G_h(qp.C, qp.l, qp.u)
        A = qp.A if qp.A.shape[0] else None
        b = qp.b if A is not None else None
        H = qp.H
        if sparse:
            H = sp.csc_matrix(H)
            G = None if G is None else sp.csc_matrix(G)
            A = None if A is None else sp.csc_matrix(A)
        problems.append(qpsolvers.Problem(H, qp.g, G, h, A, b))
    perf = time.perf_counter_ns
    times, xs, iters = [], [], []
    solve = qpsolvers.solve_problem
    with warnings.catch_warnings():  # osqp's "raise_error" deprecation notice, once per solve
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        sols = []
        for prob in problems:
            t0 = perf()
            sol = solve(prob, solver=solver, **opts)
            t1 = perf()
            sols.append((sol, t0, t1))
    for sol, t0, t1 in sols:
        times.append((t1 - t0) * 1e-9)
        ok = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
        xs.append(np.asarray(sol.x) if ok else None)
        it = -1
        if isinstance(sol.extras, dict):
            raw = sol.extras.get("iter", sol.extras.get("iterations"))
            if raw is not None and np.ndim(raw) == 0:
                it = int(raw)
            info = sol.extras.get("info")
            if it < 0 and info is not None:
                for attr in ("iter", "iterations"):
                    if hasattr(info, attr):
                        it = int(getattr(info, attr))
                        break
        iters.append(it)
    return np.array(times), xs, np.array(iters)


def _sparse_pattern(mats):
    """csc builder with the union sparsity pattern of ``mats`` (ProxSuite's sparse ``update``
    needs the same pattern at every tick; explicit zeros are kept)."""
    import scipy.sparse as sp

    shape = mats[0].shape
    mask = np.zeros(shape, dtype=bool)
    for M in mats:
        mask |= M != 0
    if not mask.any() and shape[0] and shape[1]:
        mask[0, 0] = True  # an all-zero matrix still needs a structure
    rows, cols = np.nonzero(mask.T)  # column-major order
    rows, cols = cols, rows
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.add.at(indptr, cols + 1, 1)
    indptr = np.cumsum(indptr)

    def build(M):
        return sp.csc_matrix((M[rows, cols], rows, indptr), shape=shape)

    return build


def solve_proxsuite(qps, backend: str = "dense", warm: bool = True, eps: float = 1e-7, max_iter: int = 10000,
                    rho: float | None = None, update_preconditioner: bool = False, guess: bool = False):
    """Solve the QPs in order with one ProxSuite ``QP`` object (``init`` once, then ``update`` +
    ``solve`` per tick, timed); ``(times [s], xs, iterations)``. ``rho`` (default: the
    controller's :class:`~osc.solvers.ProxQPSolver` value) and ``update_preconditioner`` as there;
    ``guess``: warm-start from the active-set guess when it holds (as the controller does on small
    QPs: the compiled ``osc._core.ActiveSetGuess``; its time is included)."""
    import proxsuite

    from .. import _core
    from ..solvers import ProxQPSolver

    if rho is None:
        rho = ProxQPSolver().rho

    px = proxsuite.proxqp
    qp0 = qps[0]
    n, neq, nin = qp0.H.shape[0], qp0.A.shape[0], qp0.C.shape[0]
    has_eq, has_in = neq > 0, nin > 0
    if backend == "dense":
        solver = px.dense.QP(n, neq, nin)

        def conv(qp):
            return qp.H, qp.A, qp.C
    elif backend == "sparse":
        bH = _sparse_pattern([np.triu(qp.H) for qp in qps])  # proxsuite reads the upper triangle
        bA = _sparse_pattern([qp.A for qp in qps]) if has_eq else None
        bC = _sparse_pattern([qp.C for qp in qps]) if has_in else None
        solver = px.sparse.QP(n, neq, nin)

        def conv(qp):
            return bH(np.triu(qp.H)), bA(qp.A) if has_eq else None, bC(qp.C) if has_in else None
    else:
        raise ValueError(f"backend must be 'dense' or 'sparse', got {backend!r}")
    s = solver.settings
    s.eps_abs = float(eps)
    s.eps_rel = 0.0
    s.max_iter = int(max_iter)
    s.verbose = False
    s.default_rho = float(rho)
    s.check_duality_gap = not warm  # as the controller's solver (solver.cpp): cold, residuals accept non-optima
    s.eps_duality_gap_abs = float(eps)
    s.eps_duality_gap_rel = 0.0
    s.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT if warm else px.InitialGuess.NO_INITIAL_GUESS
    mats = [conv(qp) for qp in qps]  # formatting done before the timing
    H, A, C = mats[0]
    solver.init(H, qp0.g, A if has_eq else None, qp0.b if has_eq else None,
                C if has_in else None, qp0.l if has_in else None, qp0.u if has_in else None)
    ok_status = px.QPSolverOutput.PROXQP_SOLVED
    perf = time.perf_counter_ns
    times, xs, iters = [], [], []
    if guess and not (backend == "dense" and warm):
        raise ValueError("the active-set guess needs the dense backend with warm start")
    z_prev = None
    fast = _core.ActiveSetGuess(n, neq, nin) if guess else None  # as the controller's solver
    for k, (qp, (H, A, C)) in enumerate(zip(qps, mats)):
        t0 = perf()
        if k:
            solver.update(H, qp.g, A if has_eq else None, qp.b if has_eq else None,
                          C if has_in else None, qp.l if has_in else None, qp.u if has_in else None,
                          update_preconditioner)
            if guess and z_prev is not None:
                start = fast.solve(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u, z_prev, eps)
                if start is not None:
                    r = solver.results
                    r.x, r.y, r.z = start
        solver.solve()
        t1 = perf()
        res = solver.results
        z_prev = np.array(res.z) if guess and res.info.status == ok_status else None
        times.append((t1 - t0) * 1e-9)
        xs.append(np.array(res.x) if res.info.status == ok_status else None)
        iters.append(int(res.info.iter))
    return np.array(times), xs, np.array(iters)


def solve_daqp_direct(qps, eps: float = 1e-7):
    """DAQP through its own ``daqp.solve`` (no qpsolvers layer): ``l ≤ C x ≤ u`` and ``A x = b`` as
    one two-sided block (equality rows flagged), from scratch each tick; ``(times [s], xs, iterations)``."""
    import ctypes

    import daqp

    prepared = []
    for qp in qps:
        M = np.vstack([qp.C, qp.A])
        up = np.concatenate([np.minimum(qp.u, 1e30), qp.b])
        lo = np.concatenate([np.maximum(qp.l, -1e30), qp.b])
        sense = np.zeros(M.shape[0], dtype=ctypes.c_int)
        sense[qp.C.shape[0]:] = 5  # equality rows (as qpsolvers' daqp interface sets them)
        prepared.append((np.ascontiguousarray(qp.H), qp.g, np.ascontiguousarray(M), up, lo, sense))
    perf = time.perf_counter_ns
    times, xs, iters = [], [], []
    for H, g, M, up, lo, sense in prepared:
        t0 = perf()
        x, _, flag, info = daqp.solve(H, g, M, up, lo, sense, primal_tol=eps)
        t1 = perf()
        times.append((t1 - t0) * 1e-9)
        xs.append(np.array(x) if flag > 0 and np.all(np.isfinite(x)) else None)
        iters.append(int(info.get("iterations", -1)) if isinstance(info, dict) else -1)
    return np.array(times), xs, np.array(iters)


def _agreement(xs, ref) -> tuple[float, float, int]:
    """(max, median) over ticks of ‖x − x_ref‖_∞, and the number of unsolved ticks."""
    d = [float(np.max(np.abs(x - r))) for x, r in zip(xs, ref) if x is not None and r is not None]
    failed = sum(x is None for x in xs)
    if not d:
        return float("nan"), float("nan"), failed
    return float(np.max(d)), float(np.median(d)), failed


def _row(label, kind, times, xs, iters, ref, tight, warmup, options) -> dict:
    from .tick import stats_us

    sl = slice(warmup, None)
    dmax, dmed, failed = _agreement(xs[sl], ref[sl])
    tmax, _, _ = _agreement(xs[sl], tight[sl])
    it = iters[sl]
    it = it[it >= 0]
    return {
        "solver": label,
        "kind": kind,
        "options": options,
        "time_us": stats_us(times[sl]),
        "iterations_median": float(np.median(it)) if it.size else None,
        "iterations_max": int(it.max()) if it.size else None,
        "failed": failed,
        "max_abs_diff_vs_proxsuite": dmax,
        "median_abs_diff_vs_proxsuite": dmed,
        "max_abs_diff_vs_tight": tmax,
    }


def compare_solvers(name: str, ticks: int = 500, warmup: int = 100, overrides: dict | None = None,
                    eps: float = 1e-7, solvers=None, pin_core: bool | int = True, qps=None) -> dict:
    """The comparison of the module docstring for scenario ``name``; ``qps`` skips the recording."""
    import qpsolvers

    from .tick import SCHEMA, machine_info, pin_one_core
    from ..solvers import ProxQPSolver

    core = None
    if pin_core is not False:
        core = pin_one_core(None if pin_core is True else int(pin_core))
    params = None
    if qps is None:
        qps, ctrl, params = record_qps(name, ticks=ticks, warmup=warmup, overrides=overrides)
        size = ctrl.qp_size
    else:
        size = {"variables": qps[0].H.shape[0], "equalities": qps[0].A.shape[0],
                "inequalities": qps[0].C.shape[0]}
    warmup = min(warmup, len(qps) - 1)
    ref = [qp.x for qp in qps]
    if any(x is None for x in ref[warmup:]):
        raise RuntimeError(f"{name}: the controller's ProxSuite did not solve every recorded QP")
    _, tight, _ = solve_proxsuite(qps, "dense", warm=False, eps=1e-11, max_iter=100000)
    rows = []
    for label, backend, warm, e, guess in PROXSUITE_VARIANTS:
        t, xs, it = solve_proxsuite(qps, backend, warm, e, guess=guess)
        rows.append(_row("proxsuite " + label, "proxsuite API, persistent QP (update+solve)", t, xs, it,
                         ref, tight, warmup, {"backend": backend, "warm_start": warm, "eps_abs": e,
                                              "active_set_guess": guess}))
    # ProxSuite's own defaults (rho 1e-6, equilibration recomputed at every update), for comparison
    t, xs, it = solve_proxsuite(qps, "dense", True, 1e-7, rho=1e-6, update_preconditioner=True)
    rows.append(_row("proxsuite dense warm eps=1e-7, ProxSuite defaults (rho 1e-6, preconditioner each tick)",
                     "proxsuite API, persistent QP (update+solve)", t, xs, it, ref, tight, warmup,
                     {"backend": "dense", "warm_start": True, "eps_abs": 1e-7, "rho": 1e-6,
                      "update_preconditioner": True}))
    if "daqp" in qpsolvers.available_solvers:
        t, xs, it = solve_daqp_direct(qps, eps)
        rows.append(_row("daqp direct (daqp.solve)", "daqp API, from scratch", t, xs, it, ref, tight, warmup,
                         {"primal_tol": eps}))
    names = sorted(qpsolvers.available_solvers) if solvers is None else list(solvers)
    for s in names:
        try:
            t, xs, it = solve_qpsolvers(qps, s, eps)
        except Exception as exc:  # noqa: BLE001 - a backend that cannot take this problem is reported
            rows.append({"solver": s, "kind": "qpsolvers", "error": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append(_row(s, "qpsolvers.solve_problem, from scratch", t, xs, it, ref, tight, warmup,
                         TOLERANCE_OPTIONS(s, eps)))
    return {
        "schema": SCHEMA,
        "kind": "solvers",
        "scenario": name,
        "params": params,
        "qps": len(qps),
        "warmup": warmup,
        "eps": eps,
        "qp_size": size,
        "pinned_core": core,
        "reference": ("the controller's own ProxSuite solution (dense, warm start, eps_abs 1e-7, warm-started"
                      " from the active-set guess on QPs of at most "
                      f"{ProxQPSolver.GUESS_AUTO_MAX_N} variables)"),
        "rows": rows,
        "machine": machine_info(),
    }


def format_solvers(res: dict) -> str:
    sz = res["qp_size"]
    lines = [
        (f"scenario {res['scenario']}: {res['qps'] - res['warmup']} recorded QPs timed after {res['warmup']} "
         f"(QP {sz['variables']} variables, {sz['equalities']} equalities, {sz['inequalities']} inequalities; "
         f"common tolerance eps = {res['eps']:g}; pinned core {res['pinned_core']})"),
        ("agreement: max over ticks of |x - x_proxsuite|_inf (x_proxsuite = the controller's answer); "
         "'vs tight' = the same against an eps 1e-11 solve"),
        f"{'solver':<34} {'median':>8} {'p90':>8} {'p99':>8} {'iter':>5} {'fail':>4} {'|dx| max':>9} {'vs tight':>9}",
    ]
    for r in res["rows"]:
        if "error" in r:
            lines.append(f"{r['solver']:<34} error: {r['error'][:80]}")
            continue
        t = r["time_us"]
        it = "-" if r["iterations_median"] is None else f"{r['iterations_median']:.0f}"
        lines.append(f"{r['solver']:<34} {t['median']:8.1f} {t['p90']:8.1f} {t['p99']:8.1f} {it:>5} {r['failed']:>4} "
                     f"{r['max_abs_diff_vs_proxsuite']:9.1e} {r['max_abs_diff_vs_tight']:9.1e}")
    lines.append("times [µs]: proxsuite rows = update()+solve() of one persistent QP object; qpsolvers rows = "
                 "solve_problem() from scratch (includes qpsolvers' checks/conversion)")
    return "\n".join(lines)
