"""The active-set guess that warm-starts ProxSuite (osc/active_set_guess.py, and its C++ twin)."""

from pathlib import Path

import numpy as np
import pytest

import osc
import robots
import tasks
from osc._proxsuite import proxsuite
from oracles.active_set_guess import active_set_guess
from osc.solvers import ProxQPSolver


def _tight(H, g, A, b, C, l, u):
    """ProxSuite from scratch at 1e-12: the reference optimum and multipliers."""
    qp = proxsuite.proxqp.dense.QP(H.shape[0], A.shape[0], C.shape[0])
    qp.settings.eps_abs = 1e-12
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 100000
    qp.init(H, g, A, b, C, l, u)
    qp.solve()
    assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return np.array(qp.results.x), np.array(qp.results.y), np.array(qp.results.z)


def _random_qp(rng, n=6, neq=2, nin=6):
    R = rng.normal(size=(n, n))
    H = R @ R.T + 0.5 * np.eye(n)
    g = rng.normal(size=n) * 3.0
    A = rng.normal(size=(neq, n))
    b = rng.normal(size=neq)
    C = rng.normal(size=(nin, n))
    c0 = C @ np.linalg.lstsq(A, b, rcond=None)[0]  # a feasible point's rows, bounds around it
    l = c0 - rng.uniform(0.05, 1.0, size=nin)
    u = c0 + rng.uniform(0.05, 1.0, size=nin)
    l[::3] = -np.inf  # some one-sided rows
    return H, g, A, b, C, l, u


@pytest.mark.parametrize("seed", range(12))
def test_the_guess_on_the_optimal_active_set_is_the_optimum(seed):
    rng = np.random.default_rng(seed)
    H, g, A, b, C, l, u = _random_qp(rng)
    x, y, z = _tight(H, g, A, b, C, l, u)
    z_prev = np.where(np.abs(z) > 1e-9, z, 0.0)
    guess = active_set_guess(H, g, A, b, C, l, u, z_prev, 1e-7)
    assert guess is not None
    gx, gy, gz = guess
    np.testing.assert_allclose(gx, x, atol=1e-8)
    np.testing.assert_allclose(gy, y, atol=1e-7)
    np.testing.assert_allclose(gz, np.where(z_prev != 0.0, z, 0.0), atol=1e-7)
    # a KKT point: stationarity, feasibility, multipliers of the right sign, zero off the active set
    np.testing.assert_allclose(H @ gx + g + A.T @ gy + C.T @ gz, 0.0, atol=1e-9)
    np.testing.assert_allclose(A @ gx, b, atol=1e-10)
    c = C @ gx
    assert np.all(c <= u + 1e-9) and np.all(c >= l - 1e-9)
    assert np.all(gz[c < u - 1e-6] <= 0.0) and np.all(gz[c > l + 1e-6] >= 0.0)


def test_a_wrong_active_set_is_refused():
    H, g = np.eye(1), np.array([-1.0])  # min ½x² − x: x* = 1
    A, b = np.zeros((0, 1)), np.zeros(0)
    C, l, u = np.eye(1), np.array([-np.inf]), np.array([2.0])  # x ≤ 2, inactive at x*
    # the row held at u = 2 would need a multiplier of the wrong sign: it leaves the set
    assert active_set_guess(H, g, A, b, C, l, u, np.array([1.0]), 1e-7) is None
    x, y, z = active_set_guess(H, g, A, b, C, l, u, np.array([0.0]), 1e-7)
    np.testing.assert_allclose(x, [1.0])
    assert z[0] == 0.0 and y.shape == (0,)
    # min ½x² − 3x, x ≤ 2: the row is active at x* = 2; without it the guess violates it
    g3 = np.array([-3.0])
    assert active_set_guess(H, g3, A, b, C, l, u, np.array([0.0]), 1e-7) is None
    x, _, z = active_set_guess(H, g3, A, b, C, l, u, np.array([0.5]), 1e-7)
    np.testing.assert_allclose(x, [2.0])
    np.testing.assert_allclose(z, [1.0])  # H x + g + z = 2 − 3 + 1 = 0
    # a lower bound held with a positive multiplier is refused too
    assert active_set_guess(H, g3, A, b, C, np.array([2.0]), np.array([np.inf]), np.array([-1.0]), 1e-7) is None


def test_multipliers_below_the_tolerance_or_on_infinite_bounds_are_not_held():
    # ProxSuite leaves multipliers of 1e-17 and less, of either sign, on inactive rows
    H, g = np.eye(1), np.array([-1.0])
    A, b = np.zeros((0, 1)), np.zeros(0)
    C, l, u = np.eye(1), np.array([-np.inf]), np.array([2.0])
    for z in (-2e-17, 3e-17, -1.0):  # the last: a lower bound that is −∞
        x, _, zg = active_set_guess(H, g, A, b, C, l, u, np.array([z]), 1e-7)
        np.testing.assert_allclose(x, [1.0])
        assert zg[0] == 0.0


def test_degenerate_active_sets_are_left_to_proxsuite():
    H, g = np.eye(2), np.array([-1.0, -1.0])
    A, b = np.zeros((0, 2)), np.zeros(0)
    C = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    l, u = np.full(3, -np.inf), np.array([0.5, 0.5, 1.0])
    # three rows held on two variables
    assert active_set_guess(H, g, A, b, C, l, u, np.array([1.0, 1.0, 1.0]), 1e-7) is None
    # two identical rows held together: S is singular
    C2 = np.array([[1.0, 0.0], [1.0, 0.0]])
    assert active_set_guess(H, g, A, b, C2, np.full(2, -np.inf), np.array([0.5, 0.5]),
                            np.array([1.0, 1.0]), 1e-7) is None
    # H not positive definite
    assert active_set_guess(-np.eye(2), g, A, b, C, l, u, np.zeros(3), 1e-7) is None


def _drifting_qps(k=40):
    """A sequence of slowly changing QPs (one active row most of the time), like a control loop's."""
    rng = np.random.default_rng(7)
    H, g, A, b, C, l, u = _random_qp(rng, n=8, neq=2, nin=8)
    dg = rng.normal(size=8) * 0.02
    return [(H, g + t * dg, A, b, C, l, u) for t in range(k)]


def test_proxqp_solver_warm_starts_from_the_guess():
    qps = _drifting_qps()
    with_guess, without = ProxQPSolver(), ProxQPSolver(active_set_guess=False)
    iters = {"guess": [], "plain": []}
    for qp in qps:
        x_ref = _tight(*qp)[0]
        s1, s2 = with_guess.solve(*qp), without.solve(*qp)
        assert s1.solved and s2.solved
        np.testing.assert_allclose(s1.x, x_ref, atol=1e-8)  # the exact optimum
        np.testing.assert_allclose(s2.x, x_ref, atol=1e-5)  # ProxSuite's tolerance
        iters["guess"].append(s1.iterations)
        iters["plain"].append(s2.iterations)
    assert with_guess.guess_tries == len(qps) - 1
    assert with_guess.guess_hits >= len(qps) - 5  # all but the ticks where the active set changes
    assert without.guess_tries == 0
    assert sum(iters["guess"]) < sum(iters["plain"])


def test_guess_settings():
    assert ProxQPSolver().uses_active_set_guess(10)
    assert not ProxQPSolver().uses_active_set_guess(ProxQPSolver.GUESS_AUTO_MAX_N + 1)
    assert ProxQPSolver(active_set_guess=True).uses_active_set_guess(100)
    assert not ProxQPSolver(active_set_guess=False).uses_active_set_guess(5)
    assert not ProxQPSolver(warm_start=False, active_set_guess=True).uses_active_set_guess(5)
    with pytest.raises(ValueError, match="active_set_guess must be None"):
        ProxQPSolver(active_set_guess="yes")


def test_the_controller_reports_the_guesses():
    panda = robots.load("panda")
    contact = tasks.PointContact(panda.tool_frame, normal=(0.0, 0.0, 1.0), mu=0.5, f_max=200.0, rigid=True)
    stack = [contact, tasks.ContactForceTask(contact, reference=np.array([0.0, 0.0, 10.0])),
             tasks.OrientationTask(panda.tool_frame), tasks.PostureTask(), tasks.TorqueLimit()]
    ctrl = osc.Controller(panda, stack)
    q, v = panda.q_home.copy(), np.zeros(7)
    for k in range(20):
        q[2] = panda.q_home[2] + 0.001 * k
        _, res = ctrl.step(q, v, t=0.001 * k)
        assert res.solved
    tried, accepted = ctrl.active_set_guesses
    assert tried == 19 and accepted >= 15
    assert res.iterations == 0  # ProxSuite accepted the guess as it stands


def test_whole_body_stacks_use_the_guess_and_large_qps_do_not():
    talos = robots.load("talos")
    feet = [tasks.SurfaceContact(f.frame, f.half_length, f.half_width, mu=0.3, f_min=5.0) for f in talos.feet]
    ctrl = osc.Controller(talos, [*feet, tasks.CoMTask(), tasks.PostureTask(), tasks.TorqueLimit()])
    assert 20 < ctrl.qp_size["variables"] <= ProxQPSolver.GUESS_AUTO_MAX_N
    for k in range(3):
        _, res = ctrl.step(talos.q_home, np.zeros(talos.nv), t=0.001 * k)
    assert ctrl.active_set_guesses == (2, 2) and res.solver_status == "ACTIVE_SET_SOLVED"
    # beyond GUESS_AUTO_MAX_N variables ProxSuite alone
    rng = np.random.default_rng(1)
    n = ProxQPSolver.GUESS_AUTO_MAX_N + 1
    H, g, A, b, C, l, u = _random_qp(rng, n=n, neq=2, nin=n)
    solver = ProxQPSolver()
    for _ in range(3):
        assert solver.solve(H, g, A, b, C, l, u).solved
    assert solver.guess_tries == 0


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_guess_is_the_numpy_oracle(seed):
    from osc import _core

    rng = np.random.default_rng(100 + seed)
    H, g, A, b, C, l, u = _random_qp(rng)
    _, _, z = _tight(H, g, A, b, C, l, u)
    cg = _core.ActiveSetGuess(H.shape[0], A.shape[0], C.shape[0])
    for z_prev in (np.where(np.abs(z) > 1e-9, z, 0.0), np.zeros_like(z), -z):
        py, cc = active_set_guess(H, g, A, b, C, l, u, z_prev, 1e-7), cg.solve(H, g, A, b, C, l, u, z_prev, 1e-7)
        assert (py is None) == (cc is None)
        if py is not None:
            for a, c in zip(py, cc):
                np.testing.assert_allclose(c, a, atol=1e-10)
    with pytest.raises(ValueError, match="sizes differ"):
        cg.solve(H[:-1, :-1], g[:-1], A[:, :-1], b, C[:, :-1], l, u, z, 1e-7)


@pytest.mark.parametrize("seed", range(4))
def test_zero_equality_rows_do_not_stop_the_guess(seed):
    """A released contact's motion rows stay in the QP as 0 = 0: the guess leaves them out (zero multiplier)
    and finds the optimum of the QP without them; a zero row with b ≠ 0 (infeasible) is refused. The compiled
    guess agrees with the oracle."""
    from osc import _core

    rng = np.random.default_rng(100 + seed)
    H, g, A, b, C, l, u = _random_qp(rng)
    x, _, z = _tight(H, g, A, b, C, l, u)
    z_prev = np.where(np.abs(z) > 1e-9, z, 0.0)
    A0, b0 = np.vstack([A[:1], np.zeros((3, A.shape[1])), A[1:]]), np.r_[b[:1], 0.0, 0.0, 0.0, b[1:]]
    cg = _core.ActiveSetGuess(H.shape[0], A0.shape[0], C.shape[0])
    for guess in (active_set_guess(H, g, A0, b0, C, l, u, z_prev, 1e-7), cg.solve(H, g, A0, b0, C, l, u, z_prev, 1e-7)):
        assert guess is not None
        gx, gy, _ = guess
        np.testing.assert_allclose(gx, x, atol=1e-8)
        assert gy.shape == (A0.shape[0],) and np.all(gy[1:4] == 0.0)
    b1 = b0.copy()
    b1[2] = 1e-3  # 0 = 1e-3
    assert active_set_guess(H, g, A0, b1, C, l, u, z_prev, 1e-7) is None
    assert cg.solve(H, g, A0, b1, C, l, u, z_prev, 1e-7) is None


def _recorded_s2_qps():
    """Two QPs of the peers' S2 closed loop (tick 0 and tick 1467: the contact force at 11 N)."""
    z = np.load(Path(__file__).parent / "data" / "s2_cold_start_qps.npz")
    return [tuple(z[f"{k}{i}"] for k in "H g A b C l u".split()) for i in (0, 1)]


def _reference(H, g, A, b, C, l, u):
    """A fresh ProxSuite solve (init, not update) to 1e-11 with its duality-gap test."""
    s = proxsuite.proxqp.dense.QP(H.shape[0], A.shape[0], C.shape[0])
    s.settings.eps_abs, s.settings.eps_rel, s.settings.verbose = 1e-11, 0.0, False
    s.settings.check_duality_gap, s.settings.eps_duality_gap_abs = True, 1e-11
    s.init(H, g, A, b, C, l, u)
    s.solve()
    return np.array(s.results.x)


@pytest.mark.parametrize("warm_start", [False, True])
def test_a_solve_after_an_update_is_the_optimum_cold_or_warm(warm_start):
    # ProxSuite's residual test alone accepts, cold after an update, a feasible non-optimal point at
    # iteration 1 here (multipliers on rows away from their bound; the contact force 7e-4 N, not 11 N)
    first, second = _recorded_s2_qps()
    solver = ProxQPSolver(warm_start=warm_start, active_set_guess=False)
    assert solver.solve(*first).solved
    sol = solver.solve(*second)
    assert sol.solved, sol.status
    H, g = second[0], second[1]
    x_ref = _reference(*second)
    objective = lambda x: 0.5 * x @ H @ x + g @ x  # noqa: E731
    assert x_ref[-1] == pytest.approx(11.03, abs=0.01)  # the normal force the stack asks for
    assert objective(sol.x) - objective(x_ref) < 1e-8
    np.testing.assert_allclose(sol.x, x_ref, atol=1e-4)


def test_working_set_updates_reach_the_optimum_from_a_neighbouring_active_set():
    """On 40 random QPs, the previous active set one row away from each one's (a row dropped, or a row added at
    a bound the optimum does not touch): the plain guess refuses it; with working-set updates (one row in or
    out each, no line search: a heuristic that may cycle, after which ProxSuite solves) the compiled guess
    returns the QP's optimum (ProxSuite's at 1e-12) in at least 90 % of the cases — and whenever it answers,
    from any start, the answer is that optimum. (Working sets of as many rows as variables are left out.)"""
    from osc import _core

    reached = tried = 0
    for seed in range(40):
        rng = np.random.default_rng(300 + seed)
        H, g, A, b, C, l, u = _random_qp(rng, n=10, neq=2, nin=8)
        x, _, z = _tight(H, g, A, b, C, l, u)
        active = np.flatnonzero(np.abs(z) > 1e-9)
        inactive = np.flatnonzero((np.abs(z) <= 1e-9) & np.isfinite(u))
        z_prev = np.where(np.abs(z) > 1e-9, z, 0.0)
        neighbours = []
        if active.size:
            dropped = z_prev.copy()
            dropped[active[seed % active.size]] = 0.0
            neighbours.append(dropped)
        if inactive.size and A.shape[0] + active.size + 1 < H.shape[0]:
            added = z_prev.copy()
            added[inactive[seed % inactive.size]] = 1.0  # held at u, which the optimum does not touch
            neighbours.append(added)
        cg = _core.ActiveSetGuess(H.shape[0], A.shape[0], C.shape[0])
        for z_near in neighbours:
            assert cg.solve(H, g, A, b, C, l, u, z_near, 1e-7) is None  # not this QP's active set
            got = cg.solve(H, g, A, b, C, l, u, z_near, 1e-7, max_updates=6)
            tried += 1
            if got is not None:
                reached += 1
                np.testing.assert_allclose(got[0], x, atol=1e-7)
                assert cg.last_updates >= 1
        for z_far in (np.zeros_like(z), -z, rng.normal(size=z.size)):
            got = cg.solve(H, g, A, b, C, l, u, z_far, 1e-7, max_updates=6)
            if got is not None:
                np.testing.assert_allclose(got[0], x, atol=1e-7)
    assert tried >= 60 and reached >= 0.9 * tried, f"{reached} of {tried} neighbouring active sets reached"
    with pytest.raises(ValueError, match="max_updates"):
        cg.solve(H, g, A, b, C, l, u, z, 1e-7, max_updates=-1)


def test_active_set_updates_setting():
    assert ProxQPSolver().active_set_updates == 3
    assert ProxQPSolver(active_set_updates=0).settings().active_set_updates == 0
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises((ValueError, TypeError), match="active_set_updates"):
            ProxQPSolver(active_set_updates=bad)
