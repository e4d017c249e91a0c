"""Contact wrench variables: friction pyramid rows, bounds, ramps, and the QP with λ."""

import math

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from tasks.contact import friction_pyramid, tangent_basis
from tasks.hybrid import selection_matrices


def test_tangent_basis_is_a_rotation_with_the_normal_last():
    for n in ([0, 0, 1], [1, 0, 0], [0.3, -0.5, 0.8]):
        R = tangent_basis(n)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], np.asarray(n) / np.linalg.norm(n))


@pytest.mark.parametrize("facets", [4, 8])
def test_friction_pyramid_is_inscribed_in_the_cone(facets):
    mu = 0.5
    G = friction_pyramid([0, 0, 1], mu, facets)
    assert G.shape == (facets, 3)
    rng = np.random.default_rng(0)
    inner = mu * math.cos(math.pi / facets)
    for _ in range(500):
        f = np.r_[rng.uniform(-1, 1, 2), 1.0]
        inside_pyramid = np.all(G @ f <= 1e-12)
        t = np.linalg.norm(f[:2])
        if inside_pyramid:
            assert t <= mu + 1e-12            # never outside the true cone
        if t <= inner - 1e-9:
            assert inside_pyramid             # the inscribed circle is always admitted
    with pytest.raises(ValueError, match="mu"):
        friction_pyramid([0, 0, 1], -0.1)
    with pytest.raises(ValueError, match="facets"):
        friction_pyramid([0, 0, 1], 0.5, 2)


def test_selection_matrices_are_complementary():
    S_f, S_m = selection_matrices([2])
    np.testing.assert_allclose(S_f + S_m, np.eye(3))
    np.testing.assert_allclose(S_f @ S_m, np.zeros((3, 3)))
    assert np.trace(S_f) == 1
    with pytest.raises(ValueError):
        selection_matrices([3])


def _pressing_panda(formulation="reduced"):
    """Peer scenario S2 in miniature: a rigid point contact at the tool, 3-D λ, force reference."""
    panda = robots.load("panda")
    contact = tasks.PointContact("panda_hand_tcp", normal=(0, 0, 1), mu=0.5, f_max=200.0, rigid=True, kp=100.0)
    fref = tasks.ContactForceTask(contact, reference=[0.0, 0.0, 10.0], weight=1.0)
    rot = tasks.OrientationTask("panda_hand_tcp", kp=100.0)
    ctrl = osc.Controller(panda, [contact, fref, rot, tasks.PostureTask(), tasks.TorqueLimit()], formulation=formulation)
    return panda, contact, fref, ctrl


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_qp_with_contact_wrench_satisfies_the_dynamics(formulation):
    panda, contact, fref, ctrl = _pressing_panda(formulation)
    data = panda.model.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = panda.q_home + rng.uniform(-0.1, 0.1, 7)
        v = rng.normal(scale=0.1, size=7)
        tau, res = ctrl.step(q, v)
        assert res.solved, res.solver_status
        assert not res.clipped and res.torque_ratio <= 1.0 + 1e-6
        lam = ctrl.contact_forces(res)[contact.name]
        J = ctrl.rd.frame_jacobian(contact.frame_id)[:3]
        # M q̈ + h = τ + Jᵀ λ, with h including the URDF joint damping
        lhs = pin.rnea(panda.model, data, q, v, res.qdd) + panda.model.damping * v
        np.testing.assert_allclose(lhs, tau + J.T @ lam, atol=1e-6)
        np.testing.assert_allclose(lam, [0, 0, 10.0], atol=1e-3)   # the reference is feasible
        # the rigid contact rows hold: J q̈ + J̇ v = −K_P e − K_D J v
        motion = [t for t in ctrl.tasks if t.name.endswith(":motion")][0]
        np.testing.assert_allclose(motion.A_qdd @ res.qdd, motion.b, atol=1e-6)


def test_friction_cone_and_normal_bounds_are_enforced():
    panda, contact, fref, ctrl = _pressing_panda()
    fref.set_reference([8.0, 0.0, 10.0])          # asks for friction far outside μ = 0.5
    _, res = ctrl.step(panda.q_home, np.zeros(7))
    lam = res.lam[contact.lam_slice]
    assert np.linalg.norm(lam[:2]) <= 0.5 * lam[2] + 1e-6
    fref.set_reference([0.0, 0.0, -20.0])         # a contact asked to pull
    _, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.lam[contact.lam_slice][2] >= -1e-6
    assert res.solved and not res.clipped and res.torque_ratio <= 1.0 + 1e-6


def test_contact_ramp_has_no_force_jump():
    panda, contact, fref, ctrl = _pressing_panda()
    dt = ctrl.dt
    forces = []
    for k in range(400):
        t = k * dt
        if k == 100:
            contact.deactivate(t, duration=0.1)
        _, res = ctrl.step(panda.q_home, np.zeros(7), t=t)
        assert res.solved and not res.clipped and res.torque_ratio <= 1.0 + 1e-6
        forces.append(res.lam[contact.lam_slice][2])
    forces = np.array(forces)
    assert forces[50] == pytest.approx(10.0, abs=1e-3)
    assert np.all(np.abs(forces[-50:]) < 1e-6)        # off
    assert np.max(np.abs(np.diff(forces))) < 0.2 + 1e-6  # at most f·dt/T per tick (10 N over 100 ticks)
    motion = [t for t in ctrl.tasks if t.name.endswith(":motion")][0]
    assert np.all(motion.A_qdd == 0)                  # motion rows released once the force is zero


def test_surface_contact_cop_rows():
    """CoP bounds along the sole's own axes: |τ_y| ≤ l_x f_n, |τ_x| ≤ l_y f_n, |τ_z| ≤ μ min(l) f_n."""
    c = tasks.SurfaceContact("panda_hand_tcp", half_length=0.1, half_width=0.05, mu=0.3, sole_x=(1.0, 0.0, 0.0))
    G = c.cone_rows()
    assert G.shape == (4 + 2 + 6, 6)
    upper = np.zeros(G.shape[0])
    upper[4], upper[5] = 0.0, 1000.0

    def admitted(w):
        return bool(np.all(G @ np.asarray(w, dtype=float) <= upper + 1e-9))

    # the CoP p of a wrench with normal force f_n satisfies τ = p × f: τ_y = −p_x f_n, τ_x = p_y f_n
    assert admitted([0, 0, 100.0, 0, 0, 0])
    assert admitted([0, 0, 100.0, 0, -9.0, 0])        # CoP 9 cm ahead (inside l_x = 10 cm)
    assert not admitted([0, 0, 100.0, 0, -11.0, 0])   # 11 cm ahead
    assert admitted([0, 0, 100.0, 4.0, 0, 0])         # CoP 4 cm sideways (inside l_y = 5 cm)
    assert not admitted([0, 0, 100.0, 6.0, 0, 0])     # 6 cm sideways
    assert admitted([0, 0, 100.0, 0, 0, 1.4])         # yaw 1.4 N·m < 0.3 · 0.05 · 100
    assert not admitted([0, 0, 100.0, 0, 0, 1.6])
    # a sole turned 90° about z swaps the two bounds
    turned = tasks.SurfaceContact("panda_hand_tcp", half_length=0.1, half_width=0.05, mu=0.3, sole_x=(0.0, 1.0, 0.0))
    G = turned.cone_rows()
    assert bool(np.all(G @ np.array([0, 0, 100.0, 9.0, 0, 0]) <= upper + 1e-9))


@pytest.mark.parametrize("loosen", ["activate", "raise_f_max"])
def test_a_bound_loosened_at_rest_takes_effect_at_the_next_tick(loosen):
    """A bound loosened between two ticks at an unchanged state (a contact activated, f_max raised) holds at
    the next tick. (ProxSuite, warm-started from the previous result, used to stop at iteration 0 on the old
    answer: its old multiplier of the loosened row still zeroed the dual residual, and its stopping test reads
    no complementarity; λ kept the old value while the state stayed put, though the assembled QP was right.)"""
    qpsolvers = pytest.importorskip("qpsolvers")
    if "daqp" not in qpsolvers.available_solvers:
        pytest.skip("daqp not installed")
    panda = robots.load("panda")
    contact = tasks.PointContact("panda_hand_tcp", normal=(0, 0, 1), mu=0.5, active=loosen != "activate",
                                 f_max=5.0 if loosen == "raise_f_max" else 1000.0)
    fref = tasks.ContactForceTask(contact, reference=[0.0, 0.0, 10.0], weight=1.0)
    ctrl = osc.Controller(panda, [contact, fref, tasks.OrientationTask("panda_hand_tcp"), tasks.PostureTask(),
                                  tasks.TorqueLimit()])
    q, v = panda.q_home, np.zeros(7)
    _, res = ctrl.step(q, v, t=0.0)
    assert res.lam[2] == pytest.approx(0.0 if loosen == "activate" else 5.0, abs=1e-3)
    if loosen == "activate":
        contact.activate(0.0005, duration=0.0)   # fully active from the next tick on
    else:
        contact.f_max = 1000.0
    for k in (1, 2, 3):
        _, res = ctrl.step(q, v, t=k * 1e-3)
        # the QP the tick assembled is right: an active-set solver finds the reference force on it
        H, g, A, b, C, l, u = (np.array(a) for a in ctrl.qp())
        finite = np.isfinite(u)
        x = qpsolvers.solve_qp(H, g, G=np.vstack([C[finite], -C[np.isfinite(l)]]),
                               h=np.concatenate([u[finite], -l[np.isfinite(l)]]), A=A, b=b, solver="daqp")
        assert x[-3:] == pytest.approx([0.0, 0.0, 10.0], abs=1e-3)
        assert res.solved
        np.testing.assert_allclose(res.lam, [0.0, 0.0, 10.0], atol=1e-3,
                                   err_msg=f"tick {k}: {res.solver_status}, {res.iterations} iterations")
