"""Reliability and safety: input checks, the failure policy (relaxed QP, safe hold), torque
limits, determinism. Every QP here is the real one (ProxSuite), on the real robot models."""

import gc

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc.safety import Relaxation, constraint_violation
from osc.solvers import ProxQPSolver, QPSolution


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _gravity(robot, q):
    return pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)



def _inside_before_the_clamp(res):
    """A solved or relaxed tick of a stack with a TorqueLimit: the QP's own τ respects the limits (the final
    clamp to ±τ_max changed nothing and would hide a wrong torque-limit row otherwise)."""
    assert res.solved or res.relaxed, res.fallback
    assert not res.clipped, (res.torque_ratio, res.fallback)
    assert res.torque_ratio <= 1.0 + 1e-6, (res.torque_ratio, res.fallback)


# ----------------------------------------------------------------------------- inputs
def test_unknown_names_list_close_matches(panda):
    with pytest.raises(KeyError, match=r"FrameTask 'FrameTask:panda_hand_tpc': unknown frame .*closest: panda_hand_tcp"):
        osc.Controller(panda, [tasks.FrameTask("panda_hand_tpc")])
    with pytest.raises(KeyError, match=r"PointContact 'PointContact:panda_hnd_tcp': unknown frame .*panda_hand_tcp"):
        osc.Controller(panda, [tasks.PointContact("panda_hnd_tcp"), tasks.PostureTask()])
    with pytest.raises(KeyError, match=r"unknown frame 'panda_link88'.*closest: panda_link8"):
        osc.Controller(panda, [tasks.ForceTask("panda_link88")])
    post = tasks.PostureTask()
    ctrl = osc.Controller(panda, [post])
    with pytest.raises(KeyError, match=r"unknown joint 'panda_joint9'.*closest: panda_joint"):
        post.set_reference({"panda_joint9": 0.1})
    post.set_reference({"panda_joint1": 0.3})  # a known joint changes only that entry
    assert post.q_ref[0] == 0.3 and np.array_equal(post.q_ref[1:], panda.q_home[1:])
    with pytest.raises(KeyError, match="closest: posture"):
        ctrl.task("postur")


def test_wrong_shapes_are_named(panda):
    ee = tasks.FrameTask("panda_hand_tcp")
    post = tasks.PostureTask()
    osc.Controller(panda, [ee, post])
    with pytest.raises(ValueError, match=r"position must have shape \(3,\), got \(2,\)"):
        ee.set_position_reference([0.1, 0.2])
    with pytest.raises(ValueError, match=r"velocity must have shape \(6,\)"):
        ee.set_reference(ee.reference, velocity=np.zeros(3))
    with pytest.raises(ValueError, match=r"posture reference must have shape \(7,\), got \(6,\)"):
        post.set_reference(np.zeros(6))
    with pytest.raises(ValueError, match=r"kp must be a scalar or have shape \(6,\)"):
        ee.set_gains(np.ones(5))
    fctrl = osc.Controller(panda, [tasks.ForceTask("panda_hand_tcp"), tasks.PostureTask()])
    with pytest.raises(ValueError, match=r"sensors\['ft_force'\] and \['ft_torque'\] must have shape \(3,\)"):
        fctrl.step(panda.q_home, np.zeros(7), {"ft_force": np.zeros(2), "ft_torque": np.zeros(3)})
    with pytest.raises(KeyError, match=r"sensors has no 'ft_force'.*got keys \['ft_forc'\]"):
        fctrl.step(panda.q_home, np.zeros(7), {"ft_forc": np.zeros(3)})
    with pytest.raises(ValueError, match="force control needs the measured wrench"):
        fctrl.step(panda.q_home, np.zeros(7))


@pytest.mark.parametrize("make,match", [
    (lambda: tasks.FrameTask("panda_hand_tcp", kp=-1.0), "kp must be >= 0"),
    (lambda: tasks.FrameTask("panda_hand_tcp", kp=np.inf), "kp must be finite"),
    (lambda: tasks.PositionTask("panda_hand_tcp", kd=np.nan), "kd must be finite"),
    (lambda: tasks.PostureTask(weight=-1.0), "weight must be finite and > 0"),
    (lambda: tasks.PostureTask(weight=np.inf), "weight must be finite and > 0"),
    (lambda: tasks.ForceTask("panda_hand_tcp", kp=-0.1), "kp must be finite and >= 0"),
    (lambda: tasks.ForceTask("panda_hand_tcp", f_d=np.nan), "f_d must be finite"),
    (lambda: tasks.ImpedanceTask("panda_hand_tcp", stiffness=-5.0), "stiffness must be >= 0"),
    (lambda: tasks.ImpedanceTask("panda_hand_tcp", stiffness=100.0, inertia=0.0), "inertia must be > 0"),
    (lambda: tasks.PointContact("panda_hand_tcp", mu=np.nan), "mu of a rigid contact must be finite"),
    (lambda: tasks.TorqueLimit(scale=0.0), "scale must be finite and > 0"),
])
def test_bad_gains_and_weights_are_rejected(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_negative_torque_limits_are_rejected(panda):
    with pytest.raises(ValueError, match="limits must be >=? 0"):
        osc.Controller(panda, [tasks.PostureTask(), tasks.TorqueLimit(limits=-np.ones(7))])


def test_rotations_and_quaternions(panda):
    ee = tasks.FrameTask("panda_hand_tcp")
    osc.Controller(panda, [ee])
    with pytest.raises(ValueError, match=r"quaternion is not unit: norm 1\.1"):
        ee.set_orientation_reference(pin.Quaternion(1.1, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="quaternion is not finite"):
        ee.set_orientation_reference(pin.Quaternion(np.nan, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="4-vector; pass a pinocchio.Quaternion"):
        ee.set_orientation_reference([0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="not a rotation matrix"):
        ee.set_orientation_reference(np.diag([1.0, 1.0, -1.0]))   # a reflection
    quat = pin.Quaternion(np.cos(0.3), 0.0, np.sin(0.3), 0.0)       # unit: accepted
    ee.set_orientation_reference(quat)
    np.testing.assert_allclose(ee.reference.rotation, quat.toRotationMatrix(), atol=1e-15)
    hy = tasks.HybridTask("panda_hand_tcp", rotation=pin.Quaternion(1.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="orientation reference: quaternion is not unit"):
        hy.set_orientation_reference(pin.Quaternion(0.5, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="task frame rotation: quaternion is not unit"):
        tasks.HybridTask("panda_hand_tcp", rotation=pin.Quaternion(2.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="task frame rotation: not a rotation matrix"):
        tasks.ImpedanceTask("panda_hand_tcp", stiffness=100.0, rotation=2 * np.eye(3))


def test_references_outside_joint_limits(panda):
    with pytest.raises(ValueError, match=r"outside the joint limits: panda_joint4=0 not in \[-3\.072, -0\.0698\]"):
        osc.Controller(panda, [tasks.JointImpedanceTask(reference=np.zeros(7))])
    post = tasks.PostureTask()
    osc.Controller(panda, [post])
    q = panda.q_home.copy()
    q[0] = 3.5
    with pytest.raises(ValueError, match="panda_joint1=3.5 not in"):
        post.set_reference(q)
    with pytest.raises(ValueError, match="panda_joint2=-3 not in"):
        post.set_reference({"panda_joint2": -3.0})


def test_a_task_belongs_to_one_controller(panda):
    ee = tasks.FrameTask("panda_hand_tcp")
    a = osc.Controller(panda, [ee])
    with pytest.raises(ValueError, match="already belongs to another controller"):
        osc.Controller(panda, [ee])
    contact = tasks.PointContact("panda_hand_tcp")
    b = osc.Controller(panda, [contact, tasks.PostureTask()])
    with pytest.raises(ValueError, match="already belongs to another controller"):
        osc.Controller(panda, [contact, tasks.PostureTask()])
    del a, b  # once the first controller is gone its tasks may be reused
    osc.Controller(panda, [ee])  # freed at once: a controller holds no reference cycle
    osc.Controller(panda, [contact, tasks.PostureTask()])
    gc.collect()


# ----------------------------------------------------------------------------- failure policy
def _conflict(panda, **kw):
    ee = tasks.PositionTask("panda_hand_tcp", kp=100.0, hard=True)
    ee2 = tasks.PositionTask("panda_hand_tcp", kp=100.0, hard=True, name="conflict")
    ctrl = osc.Controller(panda, [ee, ee2, tasks.PostureTask(), tasks.TorqueLimit(scale=0.5)], **kw)
    ref = ee.reference
    ee2.set_reference(pin.SE3(ref.rotation, ref.translation + 0.1))
    return ee, ee2, ctrl


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_conflicting_hard_tasks_are_relaxed(panda, formulation):
    """Two hard tasks asking 10 m/s² apart: the nominal QP is infeasible; the relaxed one
    splits the conflict (L1: |r₁| + |r₂| = 10 per axis) and keeps dynamics and τ limits."""
    ee, ee2, ctrl = _conflict(panda, formulation=formulation)
    v = np.full(7, 0.1)
    tau, res = ctrl.step(panda.q_home, v)
    assert not res.solved and res.relaxed and res.fallback.startswith("relaxed: QP not solved")
    assert "INFEASIBLE" in res.solver_status
    r1 = ee.A_qdd @ res.qdd - ee.b
    r2 = ee2.A_qdd @ res.qdd - ee2.b
    np.testing.assert_allclose(np.abs(r1) + np.abs(r2), np.abs(ee2.b - ee.b), rtol=1e-4)
    assert np.all(np.abs(r1) > 1.0) and np.all(np.abs(r2) > 1.0)   # neither wins outright
    assert np.all(np.abs(tau) <= 0.5 * panda.effort_limit)
    _inside_before_the_clamp(res)
    rnea = pin.rnea(panda.model, panda.model.createData(), panda.q_home, v, res.qdd) + panda.model.damping * v
    np.testing.assert_allclose(tau, rnea, atol=1e-6)
    assert res.residual <= ctrl.residual_tol


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_torque_limits_below_the_gravity_load(panda, formulation):
    """Hard posture at rest needs τ = g; the limits (5 % of the effort limits) are below
    |g| at joint 4: the relaxed QP saturates there, with gravity's sign, inside the limits."""
    ctrl = osc.Controller(panda, [tasks.PostureTask(hard=True), tasks.TorqueLimit(scale=0.05)], formulation=formulation)
    tau, res = ctrl.step(panda.q_home, np.zeros(7))
    g = _gravity(panda, panda.q_home)
    lim = 0.05 * panda.effort_limit
    assert abs(g[3]) > lim[3]
    assert res.relaxed and not res.solved
    np.testing.assert_array_equal(ctrl.tau_max, lim)
    assert np.all(np.abs(tau) <= lim)
    assert tau[3] == pytest.approx(np.sign(g[3]) * lim[3], abs=1e-6)
    _inside_before_the_clamp(res)   # the relaxed QP itself saturates at the limit, not the clamp
    assert res.torque_ratio == pytest.approx(1.0, abs=1e-6)


def test_without_relaxation_the_safe_hold_applies(panda):
    _, _, ctrl = _conflict(panda, relax=False)
    v = np.full(7, 0.1)
    tau, res = ctrl.step(panda.q_home, v)
    assert not res.solved and not res.relaxed and res.fallback.startswith("hold: QP not solved")
    rd = ctrl.rd
    lim = 0.5 * panda.effort_limit
    np.testing.assert_allclose(tau, np.clip(rd.h - rd.M @ (ctrl.HOLD_DAMPING * v), -lim, lim))
    assert np.all(res.qdd == 0) and np.isnan(res.residual)


def test_a_contact_asked_to_pull(panda):
    """Soft pull: the QP is feasible and λ stays on the cone (no pull). Hard pull: infeasible,
    relaxed: the force row gives way, the cone (physics) does not."""
    contact = tasks.PointContact("panda_hand_tcp", normal=(0, 0, 1), mu=0.5, rigid=True, kp=100.0)
    pull = tasks.ContactForceTask(contact, reference=[0.0, 0.0, -20.0], weight=1.0)
    ctrl = osc.Controller(panda, [contact, pull, tasks.PostureTask(), tasks.TorqueLimit()])
    _, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.solved and res.lam[contact.lam_slice][2] >= -1e-6
    _inside_before_the_clamp(res)
    contact2 = tasks.PointContact("panda_hand_tcp", normal=(0, 0, 1), mu=0.5, rigid=True, kp=100.0)
    hard_pull = tasks.ContactForceTask(contact2, reference=[0.0, 0.0, -20.0]).configure("hard")
    ctrl2 = osc.Controller(panda, [contact2, hard_pull, tasks.PostureTask(), tasks.TorqueLimit()])
    tau, res = ctrl2.step(panda.q_home, np.zeros(7))
    lam = res.lam[contact2.lam_slice]
    assert res.relaxed and lam[2] >= -1e-6 and np.linalg.norm(lam[:2]) <= 0.5 * lam[2] + 1e-6
    assert np.all(np.abs(tau) <= panda.effort_limit)
    _inside_before_the_clamp(res)


def test_joint_limit_conflict_is_relaxed_not_the_torque_limit(panda):
    """Joint 1 racing towards its limit too fast to stop within the torque limits: the
    position-limit rows give way, the torque limits hold."""
    q = panda.q_home.copy()
    q[0] = panda.q_upper[0] - 0.01
    v = np.zeros(7)
    v[0] = 2.0
    ctrl = osc.Controller(panda, [tasks.PostureTask(), tasks.JointPositionLimit(horizon=0.01),
                                  tasks.TorqueLimit(scale=0.1)])
    tau, res = ctrl.step(q, v)
    assert res.relaxed and np.all(np.abs(tau) <= 0.1 * panda.effort_limit)
    assert tau[0] == pytest.approx(-0.1 * panda.effort_limit[0], rel=1e-6)   # full braking
    assert ctrl.relaxation.slack.max() > 1.0
    _inside_before_the_clamp(res)   # full braking from the QP, not from the clamp
    assert res.torque_ratio == pytest.approx(1.0, abs=1e-6)


# ----------------------------------------------------------------------------- the relaxed QP against an oracle
#: the penalties of the elastic problem osc.safety documents
RHO1, RHO2 = 1e4, 100.0


def _elastic_oracle(qp, eq_mask, in_mask):
    """The elastic QP of osc.safety's docstring, written here from the tick's QP and the masks, solved by
    quadprog (a dual active-set method; not ProxSuite, not Relaxation.build): over ``z = [x; s_e; s_i]``

        min ½ xᵀHx + gᵀx + ρ₁ 1ᵀs + ½ ρ₂ sᵀs
        s.t. A_k x = b_k,  l_k ≤ C_k x ≤ u_k             (kept rows)
             −s_e ≤ A_r x − b_r ≤ s_e                      (relaxed equalities)
             l_r − s_i ≤ C_r x ≤ u_r + s_i,  s_i ≥ 0,  s_e ≥ 0   (relaxed inequalities)

    one row of ``G z ≤ h`` per finite side. Returns ``(x, [s_e; s_i])``."""
    qpsolvers = pytest.importorskip("qpsolvers")
    if "quadprog" not in qpsolvers.available_solvers:
        pytest.skip("quadprog not installed")
    H, g, A, b, C, l, u = (np.array(a, dtype=float) for a in qp)
    eq_mask, in_mask = np.asarray(eq_mask, dtype=bool), np.asarray(in_mask, dtype=bool)
    n = H.shape[0]
    relaxed_eq, relaxed_in = list(np.flatnonzero(eq_mask)), list(np.flatnonzero(in_mask))
    k = len(relaxed_eq) + len(relaxed_in)
    N = n + k

    def slack_of(j):  # the row picking slack j
        e = np.zeros(N)
        e[n + j] = 1.0
        return e

    P = np.zeros((N, N))
    P[:n, :n] = H
    P[n:, n:] = RHO2 * np.eye(k)
    q = np.concatenate([g, np.full(k, RHO1)])
    G, h, E, f = [], [], [], []
    for r in range(A.shape[0]):
        row = np.concatenate([A[r], np.zeros(k)])
        if eq_mask[r]:
            s = slack_of(relaxed_eq.index(r))
            G += [row - s, -row - s, -s]
            h += [b[r], -b[r], 0.0]
        else:
            E.append(row)
            f.append(b[r])
    for r in range(C.shape[0]):
        row = np.concatenate([C[r], np.zeros(k)])
        s = slack_of(len(relaxed_eq) + relaxed_in.index(r)) if in_mask[r] else np.zeros(N)
        if np.isfinite(u[r]):
            G.append(row - s)
            h.append(u[r])
        if np.isfinite(l[r]):
            G.append(-row - s)
            h.append(-l[r])
        if in_mask[r]:
            G.append(-s)
            h.append(0.0)
    kw = {"A": np.array(E), "b": np.array(f)} if E else {}
    z = qpsolvers.solve_qp(P, q, G=np.array(G), h=np.array(h), solver="quadprog", **kw)
    assert z is not None, "the oracle found no solution"
    return z[:n], z[n:]


def _check_relaxed_answer(x, slack, qp, eq_mask, in_mask, oracle, tol=1e-5):
    """``x`` and the slacks agree with the oracle's (ProxSuite at eps_abs = 1e-6 against quadprog's exact
    active set: 1e-6 relative to the size of the answer), every slack is ≥ −1e-6, the kept rows hold and
    the relaxed rows hold up to their own slacks."""
    H, g, A, b, C, l, u = (np.array(a, dtype=float) for a in qp)
    eq_mask, in_mask = np.asarray(eq_mask, dtype=bool), np.asarray(in_mask, dtype=bool)
    x_o, s_o = oracle
    assert x.shape == x_o.shape and slack.shape == s_o.shape
    np.testing.assert_allclose(x, x_o, rtol=0, atol=1e-6 * (1.0 + np.abs(x_o).max()))
    np.testing.assert_allclose(slack, s_o, rtol=0, atol=1e-6 * (1.0 + np.abs(s_o).max()))
    assert slack.min() >= -1e-6, slack
    ke = int(eq_mask.sum())
    s_e, s_i = slack[:ke], slack[ke:]
    scale = tol * (1.0 + np.abs(x).max())
    ax, cx = A @ x - b, C @ x
    assert np.all(np.abs(ax[~eq_mask]) <= scale), ax[~eq_mask]             # dynamics, kept equalities
    assert np.all(cx[~in_mask] <= u[~in_mask] + scale)                     # τ limits, cones
    assert np.all(cx[~in_mask] >= l[~in_mask] - scale)
    assert np.all(np.abs(ax[eq_mask]) <= s_e + scale)                      # relaxed rows: within their slacks
    assert np.all(cx[in_mask] <= u[in_mask] + s_i + scale)
    assert np.all(cx[in_mask] >= l[in_mask] - s_i - scale)


def _x_of(ctrl, res):
    """The QP variable of a tick's answer: ``[q̈, λ]`` (reduced) or ``[q̈, τ, λ]`` (full)."""
    parts = [res.qdd] + ([res.tau] if ctrl.formulation == "full" else []) + [res.lam]
    return np.concatenate(parts)


def _conflicting_hard_tasks(panda, formulation):
    _, _, ctrl = _conflict(panda, formulation=formulation)
    return ctrl, panda.q_home, np.full(7, 0.1)


def _posture_below_gravity(panda, formulation):
    ctrl = osc.Controller(panda, [tasks.PostureTask(hard=True), tasks.TorqueLimit(scale=0.05)], formulation=formulation)
    return ctrl, panda.q_home, np.zeros(7)


def _racing_to_the_limit(panda, formulation):
    q = panda.q_home.copy()
    q[0] = panda.q_upper[0] - 0.01
    v = np.zeros(7)
    v[0] = 2.0
    ctrl = osc.Controller(panda, [tasks.PostureTask(), tasks.JointPositionLimit(horizon=0.01),
                                  tasks.JointVelocityLimit(), tasks.TorqueLimit(scale=0.1)], formulation=formulation)
    return ctrl, q, v


def _hard_pull(panda, formulation):
    contact = tasks.PointContact("panda_hand_tcp", normal=(0, 0, 1), mu=0.5, rigid=True, kp=100.0)
    pull = tasks.ContactForceTask(contact, reference=[0.0, 0.0, -20.0]).configure("hard")
    ctrl = osc.Controller(panda, [contact, pull, tasks.PostureTask(), tasks.TorqueLimit()], formulation=formulation)
    return ctrl, panda.q_home, np.zeros(7)


INFEASIBLE = [_conflicting_hard_tasks, _posture_below_gravity, _racing_to_the_limit, _hard_pull]


@pytest.mark.parametrize("formulation", ["reduced", "full"])
@pytest.mark.parametrize("make", INFEASIBLE, ids=[f.__name__.strip("_") for f in INFEASIBLE])
def test_the_relaxed_qp_is_the_documented_elastic_problem(panda, make, formulation):
    """On infeasible stacks the controller's relaxed answer (q̈, τ, λ and ``relaxation.slack``) is the
    solution of the elastic problem written independently here from ``ctrl.qp()`` and the relaxable-row
    masks, solved by quadprog."""
    ctrl, q, v = make(panda, formulation)
    tau, res = ctrl.step(q, v)
    assert res.relaxed and res.status == osc.Status.RELAXED, res.fallback
    assert (ctrl.relaxation.rho, ctrl.relaxation.rho2) == (RHO1, RHO2)
    eq, ineq = ctrl.tick.relaxable_rows()
    np.testing.assert_array_equal(ctrl.relaxation.eq_mask, eq)
    np.testing.assert_array_equal(ctrl.relaxation.in_mask, ineq)
    qp = [np.array(a) for a in ctrl.qp()]
    oracle = _elastic_oracle(qp, eq, ineq)
    assert oracle[1].max() > 1e-3   # really infeasible: some row gives way
    _check_relaxed_answer(_x_of(ctrl, res), ctrl.relaxation.slack, qp, eq, ineq, oracle)
    _inside_before_the_clamp(res)
    np.testing.assert_allclose(tau, res.tau)


_BUILD = Relaxation.build


def _build_without_the_sign_rows(self, H, g, A, b, C, l, u):
    """``Relaxation.build`` with its last block, the ``s_i ≥ 0`` rows, removed (a planted error of the
    elastic problem)."""
    Hz, gz, Az, bz, Cz, lz, uz = _BUILD(self, H, g, A, b, C, l, u)
    ki = int(self.in_mask.sum())
    sign = Cz[-ki:, H.shape[0] + int(self.eq_mask.sum()):]
    assert np.array_equal(sign, np.eye(ki)) and np.all(lz[-ki:] == 0.0)  # they are the last ki rows
    return Hz, gz, Az, bz, Cz[:-ki], lz[:-ki], uz[:-ki]


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_the_oracle_check_catches_a_relaxation_without_its_sign_rows(panda, monkeypatch, formulation):
    """Meta-test of the check above: with ``s_i ≥ 0`` removed from the elastic problem (a copy of
    ``Relaxation.build`` without that block), the check fails, both on the controller's answer and on the
    raw solution of the broken elastic QP (so it does not rest on the controller's own negative-slack guard)."""
    ctrl, q, v = _racing_to_the_limit(panda, formulation)
    eq, ineq = ctrl.tick.relaxable_rows()
    assert any(ineq)   # joint-limit rows: the case that has inequality slacks
    monkeypatch.setattr(Relaxation, "build", _build_without_the_sign_rows)
    _, res = ctrl.step(q, v)
    qp = [np.array(a) for a in ctrl.qp()]
    oracle = _elastic_oracle(qp, eq, ineq)
    with pytest.raises(AssertionError):
        _check_relaxed_answer(_x_of(ctrl, res), ctrl.relaxation.slack, qp, eq, ineq, oracle)
    relax = ctrl.relaxation
    sol = relax.solver.solve(*relax.build(*qp))
    n = qp[0].shape[0]
    with pytest.raises(AssertionError):
        _check_relaxed_answer(sol.x[:n], sol.x[n:], qp, eq, ineq, oracle)
    monkeypatch.undo()   # and with the real build the same check passes on the same tick's QP
    sol = relax.solver.solve(*relax.build(*qp))
    _check_relaxed_answer(sol.x[:n], sol.x[n:], qp, eq, ineq, oracle)


class _Broken:
    """A solver that claims success with a wrong answer (fault injection of the solver only)."""

    def __init__(self, x_of_n):
        self.x_of_n = x_of_n

    def reset(self):
        pass

    def solve(self, H, g, A, b, C, l, u):
        return QPSolution(self.x_of_n(H.shape[0]), True, "solved", 1)


@pytest.mark.parametrize("x_of_n,reason", [
    (lambda n: np.full(n, np.nan), "QP solution is not finite"),
    (lambda n: np.full(n, 1e3), "constraint residual"),
])
def test_a_wrong_solver_answer_is_caught(panda, x_of_n, reason):
    ctrl = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), tasks.TorqueLimit()],
                          solver=_Broken(x_of_n))
    tau, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.fallback.startswith(f"relaxed: {reason}") and res.relaxed
    _inside_before_the_clamp(res)
    # the relaxed QP (ProxSuite) finds the nominal answer: at rest at the reference, gravity
    np.testing.assert_allclose(tau, _gravity(panda, panda.q_home), atol=1e-5)


def test_the_penalty_is_exact_on_feasible_problems(panda):
    """Where the nominal QP is feasible the relaxed QP has the same solution (slacks 0)."""
    stack = [tasks.FrameTask("panda_hand_tcp", kp=100.0, hard=True), tasks.PostureTask(), tasks.TorqueLimit(),
             tasks.JointPositionLimit(), tasks.JointVelocityLimit()]
    ctrl = osc.Controller(panda, stack)
    relax = Relaxation(*ctrl.tick.relaxable_rows())
    rng = np.random.default_rng(3)
    nominal = ProxQPSolver(eps_abs=1e-9)
    for _ in range(5):
        q = np.clip(panda.q_home + rng.uniform(-0.3, 0.3, 7), panda.q_lower + 0.05, panda.q_upper - 0.05)
        ctrl.step(q, rng.normal(scale=0.3, size=7))
        qp = [np.array(a) for a in ctrl.qp()]  # the QP the tick assembled
        x0 = nominal.solve(*qp).x.copy()
        x1, _, res = relax.solve(*qp, tol=1e-5)
        assert x1 is not None and res <= 1e-5
        np.testing.assert_allclose(x1, x0, atol=1e-4)
        assert relax.slack.max() < 1e-5
        assert constraint_violation(x1, *qp[2:]) < 1e-5


def test_torque_is_clamped_and_reported_without_a_torque_limit(panda):
    ee = tasks.FrameTask("panda_hand_tcp", kp=1e5)
    ctrl = osc.Controller(panda, [ee, tasks.PostureTask()])
    ref = ee.reference
    ee.set_reference(pin.SE3(ref.rotation, ref.translation + [0.2, 0.0, 0.0]))
    tau, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.solved and res.clipped and res.fallback is None
    assert np.all(np.abs(tau) <= panda.effort_limit) and np.any(np.abs(tau) == panda.effort_limit)
    ee.set_reference(ref)
    _, res = ctrl.step(panda.q_home, np.zeros(7))
    assert not res.clipped


def test_ft_dropout_rides_through_then_holds(panda):
    """NaN readings: the last valid wrench is used (integral frozen) up to wrench_timeout,
    then the safe hold; readings that never were valid hold at once."""
    force = tasks.ForceTask("panda_hand_tcp", f_d=5.0)
    ctrl = osc.Controller(panda, [force, tasks.PostureTask(), tasks.TorqueLimit()], wrench_timeout=0.01)
    q, v = panda.q_home, np.zeros(7)
    nan = {"ft_force": np.full(3, np.nan), "ft_torque": np.zeros(3)}
    _, res = ctrl.step(q, v, nan)
    assert res.fallback == "hold: no valid F/T reading yet"
    good = {"wrench": np.array([0.0, 0.0, -6.0, 0.0, 0.0, 0.0])}  # pressing 6 N down
    ctrl.step(q, v, good)
    integral = force.integral
    assert integral != 0.0
    for k in range(10):
        _, res = ctrl.step(q, v, {"wrench": np.full(6, np.inf)})
        assert res.solved and ctrl.rd.wrench_stale == k + 1
        _inside_before_the_clamp(res)
        assert force.integral == integral   # frozen on stale data
    _, res = ctrl.step(q, v, {"wrench": np.full(6, np.nan)})
    assert res.fallback.startswith("hold: F/T reading stale for 11 ticks")
    _, res = ctrl.step(q, v, good)
    assert res.solved and ctrl.rd.wrench_stale == 0


# ----------------------------------------------------------------------------- determinism
def test_no_state_leaks_between_controllers(panda):
    """Interleaving two controllers of one robot (one of them failing every other tick)
    changes nothing in the other's torques, bit for bit."""
    def make():
        return osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp", kp=50.0), tasks.PostureTask(),
                                      tasks.TorqueLimit(), tasks.JointVelocityLimit()])
    rng = np.random.default_rng(7)
    states = [(panda.q_home + rng.uniform(-0.2, 0.2, 7), rng.normal(size=7)) for _ in range(15)]
    alone = make()
    ref = [alone.step(q, v)[0].copy() for q, v in states]
    a = make()
    _, _, other = _conflict(panda)
    out = []
    for q, v in states:
        _, r_other = other.step(q, -v)
        assert r_other.relaxed
        _inside_before_the_clamp(r_other)
        out.append(a.step(q, v)[0].copy())
    assert all(np.array_equal(x, y) for x, y in zip(ref, out))
    # and the same inputs give the same torque, failure path included
    _, _, again = _conflict(panda)
    t1 = [again.step(q, -v)[0].copy() for q, v in states]
    _, _, again2 = _conflict(panda)
    t2 = [again2.step(q, -v)[0].copy() for q, v in states]
    assert all(np.array_equal(x, y) for x, y in zip(t1, t2))
