"""The rows of every task family against oracles independent of the compiled core.

The compiled core computes each family's rows once (src/qposc_core/tasks/*.cpp, contact.cpp); the
expected rows here come from pinocchio's Python API only: central finite differences of frame
placements and CoM positions (Jacobians, velocities), of ``J(q(s)) v`` along ``q(s) = q ⊕ s v``
(the drift ``J̇ v``, the classical acceleration at ``q̈ = 0``), ``pin.crba`` for ``M``,
``pin.computeCentroidalMomentum`` for ``h_G``, and closed forms of the laws stated in tasks/*.py (the
force laws, stateful, also from their plain-Python oracle, tests/oracles/force_law.py).
FrameTask's rows are in tests/test_task_jacobians.py.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from oracles.force_law import ForceLaw
from osc.robot_data import RobotData

EPS = 1e-6  # central differences: truncation O(EPS²), rounding O(1e-16 / EPS)
LWA = pin.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def loaded():
    cache = {}

    def load(name):
        if name not in cache:
            cache[name] = robots.load(name)
        return cache[name]

    return load


# ----------------------------------------------------------------------------------- oracles
def _placement(robot, q, fid):
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, q)
    return d.oMf[fid].copy()


def _fd_jacobian(robot, q, fid, offset=None):
    """6 × nv: [velocity of the point ``offset`` (frame axes) of the frame; ω] per unit q̇, world
    axes, by central differences of placements along q ⊕ ε e_i."""
    offset = np.zeros(3) if offset is None else offset
    J = np.zeros((6, robot.nv))
    for i in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[i] = EPS
        Mp = _placement(robot, pin.integrate(robot.model, q, dq), fid)
        Mm = _placement(robot, pin.integrate(robot.model, q, -dq), fid)
        J[:3, i] = (Mp.act(offset) - Mm.act(offset)) / (2 * EPS)
        J[3:, i] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * EPS)
    return J


def _fd_velocity(robot, q, v, fid):
    """Twist [ṗ; ω] (world) of the frame origin by central differences along q ⊕ s v."""
    Mp = _placement(robot, pin.integrate(robot.model, q, EPS * v), fid)
    Mm = _placement(robot, pin.integrate(robot.model, q, -EPS * v), fid)
    return np.r_[(Mp.translation - Mm.translation), pin.log3(Mp.rotation @ Mm.rotation.T)] / (2 * EPS)


def _lwa_jacobian(robot, q, fid):
    d = robot.model.createData()
    return pin.computeFrameJacobian(robot.model, d, q, fid, LWA)


def _fd_drift(robot, q, v, fid):
    """J̇ v (6, world): d/ds J(q ⊕ s v) v at s = 0 (q̈ = 0), by central differences."""
    Jp = _lwa_jacobian(robot, pin.integrate(robot.model, q, EPS * v), fid)
    Jm = _lwa_jacobian(robot, pin.integrate(robot.model, q, -EPS * v), fid)
    return (Jp - Jm) @ v / (2 * EPS)


def _com(robot, q):
    return pin.centerOfMass(robot.model, robot.model.createData(), q).copy()


def _fd_com_jacobian(robot, q):
    J = np.zeros((3, robot.nv))
    for i in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[i] = EPS
        cp, cm = _com(robot, pin.integrate(robot.model, q, dq)), _com(robot, pin.integrate(robot.model, q, -dq))
        J[:, i] = (cp - cm) / (2 * EPS)
    return J


def _fd_com_drift(robot, q, v):
    def Jv(qq):
        return pin.jacobianCenterOfMass(robot.model, robot.model.createData(), qq) @ v

    return (Jv(pin.integrate(robot.model, q, EPS * v)) - Jv(pin.integrate(robot.model, q, -EPS * v))) / (2 * EPS)


def _momentum(robot, q, v):
    return pin.computeCentroidalMomentum(robot.model, robot.model.createData(), q, v).vector.copy()


def _mass_matrix(robot, q):
    M = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def _random_rotation(rng):
    return pin.exp3(rng.normal(size=3))


def _state(robot, rng, speed=1.0):
    return robot.random_configuration(rng), rng.normal(scale=speed, size=robot.nv)


def _row_controller(robot, items):
    """A controller that only evaluates the items' rows (a posture keeps the QP well posed)."""
    return osc.Controller(robot, list(items) + [tasks.PostureTask(kp=1.0, weight=1e-6)])


# ------------------------------------------------------------------------------------ posture
@pytest.mark.parametrize("name", ["ur5", "panda", "talos", "g1"])
def test_posture_rows(loaded, name):
    """A = [0 I] (the joints; a floating base is left free), b = q̈_r + K_P (q_r − q_j) + K_D (q̇_r − q̇_j)."""
    robot = loaded(name)
    rng = np.random.default_rng(1)
    na, nb = robot.na, robot.nv - robot.na
    kp, kd = rng.uniform(1, 50, na), rng.uniform(0.5, 10, na)
    task = tasks.PostureTask(kp=kp, kd=kd)
    task.bind(robot, 1e-3)
    rd = RobotData(robot, 1e-3)
    expected_A = np.zeros((na, robot.nv))
    expected_A[:, nb:] = np.eye(na)
    for k in range(3):
        q, v = _state(robot, rng)
        rd.update(q, v)
        qj, vj = q[robot.q_joints], v[robot.v_joints]
        task.set_reference(robot.q_home)  # the default reference: q_home, zero rates
        task.compute(rd)
        np.testing.assert_array_equal(task.A_qdd, expected_A)
        np.testing.assert_allclose(task.error, robot.q_home[robot.q_joints] - qj, atol=1e-12)
        np.testing.assert_allclose(task.b, kp * (robot.q_home[robot.q_joints] - qj) - kd * vj, atol=1e-11)
        # a reference with rates, given as a whole (nq / nv) configuration
        qr = robot.random_configuration(rng)
        vr, ar = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        task.set_reference(qr, v=vr, a=ar)
        task.compute(rd)
        qr, vr, ar = qr[robot.q_joints], vr[robot.v_joints], ar[robot.v_joints]
        np.testing.assert_allclose(task.b, ar + kp * (qr - qj) + kd * (vr - vj), atol=1e-11)
        # ... or as the joints alone, with scalar gains (kd defaults to 2 √kp)
        task.set_gains(4.0)
        task.set_reference(qr, v=vr, a=ar)
        task.compute(rd)
        np.testing.assert_allclose(task.b, ar + 4.0 * (qr - qj) + 4.0 * (vr - vj), atol=1e-11)
        task.set_gains(kp, kd)


# ----------------------------------------------------------------------------------- CoM
@pytest.mark.parametrize("name", ["talos", "go2", "panda"])
@pytest.mark.parametrize("axes", ["xyz", "xy", "z", "yx", "xz"])
def test_com_rows(loaded, name, axes):
    """Rows on the kept axes (in the given order): A = J_com[axes] (differences of the CoM),
    b = c̈_r + K_P (c_r − c) + K_D (ċ_r − ċ) − J̇_com v (differences of J_com(q ⊕ s v) v)."""
    robot = loaded(name)
    rng = np.random.default_rng(2)
    rows = ["xyz".index(a) for a in axes]
    kp, kd = rng.uniform(1, 50, len(axes)), rng.uniform(0.5, 10, len(axes))
    task = tasks.CoMTask(kp=kp, kd=kd, axes=axes)
    task.bind(robot, 1e-3)
    rd = RobotData(robot, 1e-3)
    for _ in range(3):
        q, v = _state(robot, rng)
        rd.update(q, v)
        cr, vr, ar = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        task.set_reference(cr, vr, ar)
        task.compute(rd)
        c = _com(robot, q)
        Jc = _fd_com_jacobian(robot, q)
        e = (cr - c)[rows]
        assert task.A_qdd.shape == (len(axes), robot.nv)
        np.testing.assert_allclose(task.A_qdd, Jc[rows], atol=1e-9)
        np.testing.assert_allclose(task.error, e, atol=1e-12)
        expected = ar[rows] + kp * e + kd * (vr - Jc @ v)[rows] - _fd_com_drift(robot, q, v)[rows]
        np.testing.assert_allclose(task.b, expected, atol=1e-8)


@pytest.mark.parametrize("name", ["talos", "go2"])
def test_com_rows_give_the_com_acceleration(loaded, name):
    """J_com q̈ + J̇_com v from the rows (kp = kd = 0, zero reference: b = −J̇ v) is c̈ by second
    differences of the CoM along q(s) = q ⊕ (s v + ½ s² a)."""
    robot = loaded(name)
    rng = np.random.default_rng(3)
    q, v = _state(robot, rng, 0.5)
    a = rng.normal(size=robot.nv)
    rd = RobotData(robot, 1e-3)
    rd.update(q, v)
    task = tasks.CoMTask(kp=0.0, kd=0.0)
    task.bind(robot, 1e-3)
    task.set_reference(np.zeros(3))
    task.compute(rd)

    def c(s):
        return _com(robot, pin.integrate(robot.model, q, s * v + 0.5 * s * s * a))

    h = 1e-4
    np.testing.assert_allclose(task.A_qdd @ a - task.b, (c(h) - 2 * c(0.0) + c(-h)) / h**2, atol=1e-7)
    np.testing.assert_allclose(rd.com_velocity(), (c(EPS) - c(-EPS)) / (2 * EPS), atol=1e-9)


# -------------------------------------------------------------------------------- momentum
_MOMENTUM_ROWS = {"linear": slice(0, 3), "angular": slice(3, 6), "both": slice(0, 6)}


@pytest.mark.parametrize("name", ["talos", "go2"])
@pytest.mark.parametrize("components", ["linear", "angular", "both"])
def test_momentum_rows(loaded, name, components):
    """A = A_G[rows] (h_G(q, e_i) column by column; the linear rows also m · CoM differences),
    b = ḣ_r + K_D (h_r − h_G) − Ȧ_G v (differences of h_G(q ⊕ s v, v)), error = h_r − h_G."""
    robot = loaded(name)
    rng = np.random.default_rng(4)
    rows = _MOMENTUM_ROWS[components]
    n = rows.stop - rows.start
    kd = rng.uniform(0.5, 10, n)
    task = tasks.MomentumTask(kd=kd, components=components)
    task.bind(robot, 1e-3)
    rd = RobotData(robot, 1e-3)
    mass = pin.computeTotalMass(robot.model)
    for _ in range(3):
        q, v = _state(robot, rng)
        rd.update(q, v)
        hr, dhr = rng.normal(size=n), rng.normal(size=n)
        task.set_reference(hr, dhr)
        task.compute(rd)
        AG = np.column_stack([_momentum(robot, q, e) for e in np.eye(robot.nv)])
        np.testing.assert_allclose(AG[:3], mass * _fd_com_jacobian(robot, q), atol=1e-7)
        h = _momentum(robot, q, v)
        dh = (_momentum(robot, pin.integrate(robot.model, q, EPS * v), v)
              - _momentum(robot, pin.integrate(robot.model, q, -EPS * v), v)) / (2 * EPS)
        scale = max(1.0, np.abs(dh).max())
        np.testing.assert_allclose(task.A_qdd, AG[rows], atol=1e-10 * mass)
        np.testing.assert_allclose(task.error, hr - h[rows], atol=1e-10 * mass)
        np.testing.assert_allclose(task.b, dhr + kd * (hr - h[rows]) - dh[rows], atol=1e-8 * scale)


def test_momentum_rows_give_the_momentum_rate(loaded):
    """A_G q̈ + Ȧ_G v from the rows (kd = 0: b = −Ȧ_G v) is ḣ_G by differences of
    h_G(q ⊕ (s v + ½ s² a), v + s a); the linear part is also m c̈ (second differences of the CoM)."""
    talos = loaded("talos")
    rng = np.random.default_rng(5)
    q, v = _state(talos, rng, 0.5)
    a = rng.normal(size=talos.nv)
    rd = RobotData(talos, 1e-3)
    rd.update(q, v)
    task = tasks.MomentumTask(kd=0.0, components="both")
    task.bind(talos, 1e-3)
    task.compute(rd)
    rate = task.A_qdd @ a - task.b

    def path(s):
        return pin.integrate(talos.model, q, s * v + 0.5 * s * s * a)

    h = 1e-5
    dh = (_momentum(talos, path(h), v + h * a) - _momentum(talos, path(-h), v - h * a)) / (2 * h)
    np.testing.assert_allclose(rate, dh, atol=1e-9 * np.abs(dh).max())
    h = 1e-4
    cdd = (_com(talos, path(h)) - 2 * _com(talos, path(0.0)) + _com(talos, path(-h))) / h**2
    np.testing.assert_allclose(rate[:3], pin.computeTotalMass(talos.model) * cdd, atol=2e-5)


# ------------------------------------------------------------------------------------ force
def _wrench_along(rng, d, f):
    """A wrench reading (robot on environment, world) whose force along ``d`` is ``f``, with a random
    tangential force and moment."""
    fv = rng.normal(scale=3.0, size=3)
    fv += (f - d @ fv) * d
    return np.r_[fv, rng.normal(size=3)]


def _unit(rng):
    x = rng.normal(size=3)
    return x / np.linalg.norm(x)


@pytest.mark.parametrize("name", ["panda", "ur5"])
@pytest.mark.parametrize("law", ["explicit", "fe", "fd"])
def test_force_rows(loaded, name, law):
    """Row 0: d·(J q̈) = a − d·J̇v (J, ẋ, J̇v by differences), with the law's acceleration a; rows 1–3 pin
    λ (B = [0; I]) to −ff d − t_lp (tangential compensation: the tangential force low-passed) or −ff d;
    a, ff and the law's state tick by tick from the oracle of the laws (tests/oracles/force_law.py: the
    explicit law's ramp, conditional integration, f (fe), f_d (fd)). The first tick's numbers also in
    closed form. A flipped sign of J̇v moves b₀ by 2 d·J̇v (asserted ≫ tolerance)."""
    robot = loaded(name)
    rng = np.random.default_rng(6)
    fid = robot.frame_id(robot.tool_frame)
    dt, f_d, k_e, kp, ki, damping, kpf, kvf = 1e-3, 12.0, 2000.0, 0.7, 15.0, 40.0, 300.0, 25.0
    for k in range(4):
        d = _unit(rng)
        compensate = k % 2 == 0
        options = dict(f_d=f_d, law=law, k_e=k_e, kp=kp, ki=ki, damping=damping, kpf=kpf, kvf=kvf, speed_limit=1e3,
                       compensate_tangential=compensate, ramp_time=[0.2, 0.005][k // 2], integral_band=0.5)
        task = tasks.ForceTask(robot.tool_frame, direction=d, **options)
        oracle = ForceLaw(d, dt, **options)
        ctrl = _row_controller(robot, [task])
        q, v = _state(robot, rng, 1.5)
        for tick in range(6):
            f = rng.uniform(2.0, 20.0)
            wrench = _wrench_along(rng, d, f)
            ctrl.step(q, v, {"wrench": wrench})
            J = _fd_jacobian(robot, q, fid)[:3]
            vel = d @ _fd_velocity(robot, q, v, fid)[:3]
            drift = d @ _fd_drift(robot, q, v, fid)[:3]
            assert abs(drift) > 0.05  # the drift's sign matters at this state
            x = _placement(robot, q, fid).translation
            want = oracle.tick(d @ x, vel, wrench[:3])
            e = f_d - f
            if tick == 0:  # closed forms: the first tick, touching (f ≥ 2 N), fresh
                if law == "explicit":  # the ramp starts at the force felt (f_r = min(f, f_d)); ∫ only once f ≥ f_d
                    f_r = min(f, f_d)
                    ff, a = f_r + kp * (f_r - f) + ki * (f_r - f) * dt, -damping * vel
                else:  # f̈_d = ḟ_d = 0, ḟ = k_e d·ẋ (derivative="velocity")
                    ff, a = (f if law == "fe" else f_d), (kvf * (0.0 - k_e * vel) + kpf * e) / k_e
                assert (want.command, want.a) == (pytest.approx(ff, abs=1e-12), pytest.approx(a, rel=1e-9, abs=1e-9))
                t = wrench[:3] - f * d  # the first tangential reading, fed forward as it is
                np.testing.assert_allclose(want.lam, (-ff * d - t) if compensate else -ff * d, atol=1e-12)
            A = np.zeros((4, robot.nv))
            A[0] = d @ J
            np.testing.assert_allclose(task.A_qdd, A, atol=1e-9)
            (contact, B), = task.lam_blocks
            assert contact is task.contact._impl
            np.testing.assert_array_equal(B, np.r_[np.zeros((1, 3)), np.eye(3)])
            np.testing.assert_allclose(task.b[0], want.a - drift, atol=1e-8 * max(1.0, abs(want.a)))
            np.testing.assert_allclose(task.b[1:], want.lam, atol=1e-12)
            np.testing.assert_allclose(task.error, [e], atol=1e-12)
            assert task.command == pytest.approx(want.command, abs=1e-12)
            assert task.force == pytest.approx(f, abs=1e-12)
            assert (task.status, task.integral, task.f_ref) == (want.status, pytest.approx(want.integral, abs=1e-15),
                                                                 pytest.approx(want.f_ref, abs=1e-12))
            q = pin.integrate(robot.model, q, 1e-3 * v)
            v = v + rng.normal(scale=0.05, size=robot.nv)


# ----------------------------------------------------------------------------------- hybrid
@pytest.mark.parametrize("force_axis", [0, 1, 2])
@pytest.mark.parametrize("hold", [True, False], ids=["orientation", "free-orientation"])
def test_hybrid_rows(loaded, force_axis, hold):
    """Motion rows on the free task-frame axes F: Fᵀ J_lin q̈ = K_P Fᵀ (x_r − x) + Fᵀ (K_D (ẋ_r − ẋ) + ẍ_r
    − J̇_lin v); orientation rows J_ang q̈ = K_R log3(R_r Rᵀ) − K_ω ω − J̇_ang v; then the force task's
    four rows along d = R[:, force_axis] (J, ẋ, ω, J̇v by differences; the law from the oracle of the laws,
    over two ticks: the ramp and the tangential filter carry over)."""
    robot = loaded("panda")
    rng = np.random.default_rng(7 + force_axis)
    fid = robot.frame_id(robot.tool_frame)
    kp, kd, kr, kw = np.array([30.0, 60.0]), 7.0, np.array([10.0, 20.0, 30.0]), np.array([1.0, 2.0, 3.0])
    fkp, fki, fdamp, f_d = 0.3, 10.0, 30.0, 9.0
    n = 5 if hold else 2
    for _ in range(3):
        R = _random_rotation(rng)
        force_options = {"speed_limit": 1e3, "kp": fkp, "ki": fki, "damping": fdamp}
        task = tasks.HybridTask(robot.tool_frame, force_axis=force_axis, rotation=R, f_d=f_d, kp=kp, kd=kd,
                                orientation_kp=kr if hold else None, orientation_kd=kw if hold else None,
                                force_options=force_options)
        ctrl = _row_controller(robot, [task])
        d = R[:, force_axis]
        oracle = ForceLaw(d, ctrl.dt, f_d=f_d, **force_options)
        q, v = _state(robot, rng, 1.5)
        pr, vr, ar, Rr = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), _random_rotation(rng)
        task.set_reference(pr, vr, ar)
        task.set_orientation_reference(Rr)
        for tick in range(2):
            f = rng.uniform(2.0, 20.0)
            wrench = _wrench_along(rng, d, f)
            ctrl.step(q, v, {"wrench": wrench})
            Mf = _placement(robot, q, fid)
            J = _fd_jacobian(robot, q, fid)
            twist = _fd_velocity(robot, q, v, fid)
            drift = _fd_drift(robot, q, v, fid)
            assert np.all(np.abs(drift) > 1e-3)  # every row's drift sign matters
            F = R[:, [i for i in range(3) if i != force_axis]]
            np.testing.assert_allclose(task.free_axes, F, atol=1e-15)
            assert task.dim == n + 4
            e = F.T @ (pr - Mf.translation)
            A = np.zeros((n + 4, robot.nv))
            b = np.zeros(n + 4)
            A[:2] = F.T @ J[:3]
            b[:2] = kp * e + F.T @ (kd * (vr - twist[:3]) + ar - drift[:3])
            err = np.r_[e, np.zeros(3)] if hold else e
            if hold:
                er = pin.log3(Rr @ Mf.rotation.T)
                A[2:5] = J[3:]
                b[2:5] = kr * er - kw * twist[3:] - drift[3:]
                err[2:5] = er
            # the force rows
            want = oracle.tick(d @ Mf.translation, d @ twist[:3], wrench[:3])
            if tick == 0:  # the first tick, touching: the ramp starts at the force felt, ∫ only once f ≥ f_d
                f_r = min(f, f_d)
                ff = f_r + fkp * (f_r - f) + fki * (f_r - f) * ctrl.dt
                assert want.command == pytest.approx(ff, abs=1e-12)
                np.testing.assert_allclose(want.lam, (f - ff) * d - wrench[:3], atol=1e-12)
            A[n] = d @ J[:3]
            b[n] = want.a - d @ drift[:3]
            b[n + 1:] = want.lam
            np.testing.assert_allclose(task.A_qdd, A, atol=2e-9)
            np.testing.assert_allclose(task.b, b, atol=1e-7)
            np.testing.assert_allclose(task.error, np.r_[err, f_d - f], atol=1e-12)
            assert (task.status, task.force.command) == (want.status, pytest.approx(want.command, abs=1e-12))
            (contact, B), = task.lam_blocks
            assert contact is task.force.contact._impl
            np.testing.assert_array_equal(B, np.r_[np.zeros((n + 1, 3)), np.eye(3)])
            q = pin.integrate(robot.model, q, 1e-3 * v)


# -------------------------------------------------------------------------------- impedance
def _sqrtm_spd(S):
    w, V = np.linalg.eigh(S)
    return V @ np.diag(np.sqrt(w)) @ V.T


def _impedance_terms(robot, q, v, fid, D, pr, vr):
    J = _fd_jacobian(robot, q, fid)[:3]
    x = _placement(robot, q, fid).translation
    e = D.T @ (x - pr)
    edot = D.T @ (_fd_velocity(robot, q, v, fid)[:3] - vr)
    return D.T @ J, e, edot, D.T @ _fd_drift(robot, q, v, fid)[:3]


IMPEDANCE_AXES = [(0, 1, 2), (0, 2), (1,)]


@pytest.mark.parametrize("name", ["panda", "ur5"])
@pytest.mark.parametrize("axes", IMPEDANCE_AXES, ids=str)
@pytest.mark.parametrize("damping", ["given", "ratio"])
@pytest.mark.parametrize("cls", [tasks.ImpedanceTask, tasks.StiffnessTask])
def test_impedance_rows_without_inertia(loaded, name, axes, damping, cls):
    """ẍ* = ẍ_r − Λ⁻¹ (K_D ė + K_P e), Λ⁻¹ = Dᵀ J M⁻¹ Jᵀ D (J by differences, M = crba), e = Dᵀ(x − x_r):
    rows Dᵀ J q̈ = Dᵀ ẍ_r − Λ⁻¹ (K_D ė + K_P e) − Dᵀ J̇ v; ``damping_ratio`` ζ gives
    K_D = ζ (Λ^½ K_P^½ + K_P^½ Λ^½). A StiffnessTask is the same rows."""
    robot = loaded(name)
    rng = np.random.default_rng(8)
    fid = robot.frame_id(robot.tool_frame)
    k = len(axes)
    K, Kd, zeta = rng.uniform(50, 500, k), rng.uniform(5, 50, k), 0.7
    for _ in range(3):
        R = _random_rotation(rng)
        kw = {"damping": Kd} if damping == "given" else {"damping_ratio": zeta}
        task = cls(robot.tool_frame, K, rotation=R, axes=axes, **kw)
        task.bind(robot, 1e-3)
        rd = RobotData(robot, 1e-3)
        q, v = _state(robot, rng)
        rd.update(q, v)
        pr, vr, ar = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        task.set_reference(pr, vr, ar)
        task.compute(rd)
        D = R[:, list(axes)]
        JD, e, edot, drift = _impedance_terms(robot, q, v, fid, D, pr, vr)
        Linv = JD @ np.linalg.solve(_mass_matrix(robot, q), JD.T)
        if damping == "given":
            KD = np.diag(Kd)
        else:
            L_half = _sqrtm_spd(np.linalg.inv(Linv))
            KD = zeta * (L_half @ np.diag(np.sqrt(K)) + np.diag(np.sqrt(K)) @ L_half)
        expected = D.T @ ar - Linv @ (KD @ edot + K * e) - drift
        assert task.dim == k and not task.lam_blocks
        np.testing.assert_allclose(task.A_qdd, JD, atol=1e-9)
        np.testing.assert_allclose(task.error, -e, atol=1e-12)
        np.testing.assert_allclose(task.b, expected, atol=2e-8 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("name", ["panda", "ur5"])
@pytest.mark.parametrize("axes", IMPEDANCE_AXES, ids=str)
@pytest.mark.parametrize("damping", ["given", "ratio"])
def test_impedance_rows_with_inertia_shaping(loaded, name, axes, damping):
    """ẍ* = ẍ_r + M_d⁻¹ (Dᵀ F_ext − K_D ė − K_P e), F_ext = −wrench[:3] (environment on robot), rows
    Dᵀ J q̈ = ẍ* − Dᵀ J̇ v, then λ pinned to F_ext (B = [0; I]); ζ gives K_D = 2 ζ √(K_P M_d)."""
    robot = loaded(name)
    rng = np.random.default_rng(9)
    fid = robot.frame_id(robot.tool_frame)
    k = len(axes)
    K, Kd, Md, zeta = rng.uniform(50, 500, k), rng.uniform(5, 50, k), rng.uniform(0.5, 5, k), 0.8
    for _ in range(3):
        R = _random_rotation(rng)
        kw = {"damping": Kd} if damping == "given" else {"damping_ratio": zeta}
        task = tasks.ImpedanceTask(robot.tool_frame, K, inertia=Md, rotation=R, axes=axes, **kw)
        ctrl = _row_controller(robot, [task])
        q, v = _state(robot, rng)
        pr, vr, ar = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        task.set_reference(pr, vr, ar)
        wrench = rng.normal(scale=10.0, size=6)
        ctrl.step(q, v, {"wrench": wrench})
        D = R[:, list(axes)]
        JD, e, edot, drift = _impedance_terms(robot, q, v, fid, D, pr, vr)
        F_ext = -wrench[:3]
        KD = Kd if damping == "given" else 2 * zeta * np.sqrt(K * Md)
        a = D.T @ ar + (D.T @ F_ext - KD * edot - K * e) / Md
        assert task.dim == k + 3
        np.testing.assert_allclose(task.A_qdd, np.r_[JD, np.zeros((3, robot.nv))], atol=1e-9)
        np.testing.assert_allclose(task.b[:k], a - drift, atol=1e-8 * max(1.0, np.abs(a).max()))
        np.testing.assert_allclose(task.b[k:], F_ext, atol=1e-12)
        np.testing.assert_allclose(task.error, -e, atol=1e-12)
        (contact, B), = task.lam_blocks
        assert contact is task.contacts[0]._impl
        np.testing.assert_array_equal(B, np.r_[np.zeros((k, 3)), np.eye(3)])


def test_stiffness_task_is_the_stiffness_law_on_the_cartesian_robot(loaded):
    """With J constant and invertible (cartesian2d: x = q2, z = q1): τ = M J⁻¹ ẍ* + h =
    Jᵀ (K_P (x_d − x) − K_D ẋ) + h, the PD-plus-gravity stiffness law."""
    robot = loaded("cartesian2d")
    K, Kd = np.array([80.0, 200.0]), np.array([9.0, 15.0])
    task = tasks.StiffnessTask("tool", K, damping=Kd, axes=(0, 2))
    xd = np.array([0.3, 0.0, -0.2])
    task.set_reference(xd)
    ctrl = osc.Controller(robot, [task])
    fid = robot.frame_id("tool")
    rng = np.random.default_rng(10)
    data = robot.model.createData()
    for _ in range(4):
        q, v = rng.uniform(-0.5, 0.5, 2), rng.normal(size=2)
        tau, res = ctrl.step(q, v)
        assert res.solved
        J = _fd_jacobian(robot, q, fid)[[0, 2]]
        x = _placement(robot, q, fid).translation[[0, 2]]
        h = pin.rnea(robot.model, data, q, v, np.zeros(2)) + robot.model.damping * v
        np.testing.assert_allclose(tau, J.T @ (K * (xd[[0, 2]] - x) - Kd * (J @ v)) + h, atol=1e-7)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_joint_impedance_rows(loaded, name):
    """M q̈ = M q̈_r + K_D (q̇_r − q̇) + K_P (q_r − q), M from pin.crba."""
    robot = loaded(name)
    rng = np.random.default_rng(11)
    K, Kd = rng.uniform(10, 300, robot.nv), rng.uniform(1, 30, robot.nv)
    task = tasks.JointImpedanceTask(stiffness=K, damping=Kd)
    task.bind(robot, 1e-3)
    rd = RobotData(robot, 1e-3)
    for _ in range(3):
        q, v = _state(robot, rng)
        qr, vr, ar = robot.random_configuration(rng), rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        task.set_reference(qr, vr, ar)
        rd.update(q, v)
        task.compute(rd)
        M = _mass_matrix(robot, q)
        np.testing.assert_allclose(task.A_qdd, M, atol=1e-12)
        np.testing.assert_allclose(task.error, qr - q, atol=1e-12)
        np.testing.assert_allclose(task.b, M @ ar + Kd * (vr - v) + K * (qr - q), atol=1e-10)
    task.set_gains(25.0)  # K_D defaults to 2 √K_P
    task.set_reference(qr)
    task.compute(rd)
    np.testing.assert_allclose(task.b, 10.0 * (0.0 - v) + 25.0 * (qr - q), atol=1e-10)


# ----------------------------------------------------------------------------------- limits
@pytest.mark.parametrize("name", ["panda", "talos"])
def test_limit_rows(loaded, name):
    """Joint rows A = [0 I]: position 2 (q_lim ∓ margin − q − v T)/T² (so q + v T + ½ q̈ T² lands on the
    bound), velocity (±s v_max − v)/T_v (T_v = 10 dt by default), torque A_τ = I, ±s τ_max."""
    robot = loaded(name)
    rng = np.random.default_rng(12)
    dt, T, margin, s = 2e-3, 0.08, 0.01, 0.5
    pos = tasks.JointPositionLimit(horizon=T, margin=margin)
    vel = tasks.JointVelocityLimit(scale=s)
    vel2 = tasks.JointVelocityLimit(horizon=0.03)
    tq = tasks.TorqueLimit(scale=s)
    tq2 = tasks.TorqueLimit(limits=np.arange(1.0, robot.na + 1))
    items = (pos, vel, vel2, tq, tq2)
    for c in items:
        c.bind(robot, dt)
    rd = RobotData(robot, dt)
    na, nb = robot.na, robot.nv - robot.na
    joints = np.zeros((na, robot.nv))
    joints[:, nb:] = np.eye(na)
    qmin, qmax = robot.q_lower + margin, robot.q_upper - margin
    for k in range(4):
        q, v = _state(robot, rng)
        if k == 3:  # outside the range: both ends of the bound push back
            q[robot.q_joints] = robot.q_upper + 0.2
        rd.update(q, v)
        for c in items:
            c.compute(rd)
        qj, vj = q[robot.q_joints], v[robot.v_joints]
        for c in (pos, vel, vel2):
            np.testing.assert_array_equal(c.A_qdd, joints)
        np.testing.assert_allclose(pos.lower, 2 * (qmin - qj - vj * T) / T**2, rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(pos.upper, 2 * (qmax - qj - vj * T) / T**2, rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(qj + vj * T + 0.5 * pos.upper * T**2, qmax, atol=1e-12)
        np.testing.assert_allclose(qj + vj * T + 0.5 * pos.lower * T**2, qmin, atol=1e-12)
        assert vel.horizon == pytest.approx(10 * dt)
        np.testing.assert_allclose(vel.lower, (-s * robot.velocity_limit - vj) / (10 * dt), rtol=1e-13)
        np.testing.assert_allclose(vel.upper, (s * robot.velocity_limit - vj) / (10 * dt), rtol=1e-13)
        np.testing.assert_allclose(vel2.upper, (robot.velocity_limit - vj) / 0.03, rtol=1e-13)
        for c, lim in ((tq, s * robot.effort_limit), (tq2, np.arange(1.0, na + 1))):
            assert c.A_qdd is None
            np.testing.assert_array_equal(c.A_tau, np.eye(na))
            np.testing.assert_array_equal(c.upper, lim)
            np.testing.assert_array_equal(c.lower, -lim)
    assert np.all(pos.lower <= pos.upper) and np.all(pos.upper < 0)


# ------------------------------------------------------------------------------- contacts
@pytest.mark.parametrize("dim", [3, 6])
def test_contact_force_task_rows(loaded, dim):
    """λ block diag(scale), no q̈ / τ block, b = scale ∘ λ_ref, error = λ_ref − λ of the last solved tick."""
    robot = loaded("panda")
    rng = np.random.default_rng(13)
    contact = (tasks.PointContact(robot.tool_frame, mu=1.0) if dim == 3 else
               tasks.SurfaceContact(robot.tool_frame, 0.1, 0.05, mu=1.0))
    scale = rng.uniform(0.2, 5.0, dim)
    ref = np.r_[rng.normal(size=2), 20.0, rng.normal(scale=0.1, size=dim - 3)]
    task = tasks.ContactForceTask(contact, reference=ref, scale=scale, weight=1.0)
    ctrl = _row_controller(robot, [contact, task])
    q = robot.q_home
    _, res = ctrl.step(q, np.zeros(robot.nv))
    assert res.solved
    assert task.A_qdd is None and task.A_tau is None
    (c, B), = task.lam_blocks
    assert c is contact._impl
    np.testing.assert_array_equal(B, np.diag(scale))
    np.testing.assert_allclose(task.b, scale * ref, rtol=1e-15)
    np.testing.assert_allclose(task.error, ref, rtol=1e-15)  # no tick solved before: λ = 0
    lam1 = res.lam[contact.lam_slice].copy()
    assert np.abs(lam1).max() > 1.0
    ref2 = ref + rng.normal(size=dim)
    task.set_reference(ref2)
    _, res = ctrl.step(q, np.zeros(robot.nv))
    np.testing.assert_allclose(task.b, scale * ref2, rtol=1e-15)
    np.testing.assert_allclose(task.error, ref2 - lam1, atol=1e-12)


def _item(ctrl, name):
    found = [t for t in ctrl.tasks + ctrl.constraints if t.name == name]
    assert len(found) == 1, name
    return found[0]


@pytest.mark.parametrize("facets", [3, 4, 6, 8])
def test_point_contact_cone_rows(loaded, facets):
    """Rows d_k − μ cos(π/m) n (d_k unit tangents 2π/m apart), −n ≤ −f_min α, n ≤ f_max α: a pyramid
    inscribed in the cone |f_t| ≤ μ f_n (its vertices on the cone, the inscribed circle admitted)."""
    robot = loaded("panda")
    rng = np.random.default_rng(14 + facets)
    for _ in range(3):
        n, mu, f_min, f_max = _unit(rng), rng.uniform(0.2, 1.0), rng.uniform(0, 5), rng.uniform(50, 500)
        contact = tasks.PointContact(robot.tool_frame, normal=n, mu=mu, facets=facets, f_min=f_min, f_max=f_max)
        ctrl = _row_controller(robot, [contact])
        ctrl.step(robot.q_home, np.zeros(robot.nv))
        cone = _item(ctrl, f"{contact.name}:cone")
        (c, G), = cone.lam_blocks
        assert c is contact._impl and G.shape == (facets + 2, 3)
        upper = np.r_[np.zeros(facets), -f_min, f_max]
        np.testing.assert_allclose(cone.upper, upper, rtol=1e-15)
        assert np.all(cone.lower == -np.inf)
        np.testing.assert_allclose(G[facets], -n, atol=1e-15)
        np.testing.assert_allclose(G[facets + 1], n, atol=1e-15)
        P = G[:facets]
        np.testing.assert_allclose(P @ n, -mu * math.cos(math.pi / facets), atol=1e-14)
        T = P - np.outer(P @ n, n)  # the tangent directions d_k
        np.testing.assert_allclose(np.linalg.norm(T, axis=1), 1.0, atol=1e-14)
        Tn = np.roll(T, -1, axis=0)
        np.testing.assert_allclose(np.sum(T * Tn, axis=1), math.cos(2 * math.pi / facets), atol=1e-14)
        np.testing.assert_allclose(np.cross(T, Tn) @ n, math.sin(2 * math.pi / facets), atol=1e-14)
        # the pyramid's edges (bisectors of consecutive facets) lie on the cone
        for u in T + Tn:
            edge = n + mu * u / np.linalg.norm(u)
            assert np.max(P @ edge) == pytest.approx(0.0, abs=1e-14)
        # forces: admitted ⇒ in the cone; inside the inscribed cone ⇒ admitted
        t1 = T[0]
        t2 = np.cross(n, t1)
        for _ in range(300):
            fn = rng.uniform(f_min + 1e-3, f_max)
            r = rng.uniform(0, 1.2 * mu) * fn
            th = rng.uniform(0, 2 * math.pi)
            f = fn * n + r * (math.cos(th) * t1 + math.sin(th) * t2)
            admitted = np.all(G @ f <= upper + 1e-9)
            if admitted:
                assert r <= mu * fn * (1 + 1e-12)
            if r < mu * math.cos(math.pi / facets) * fn * (1 - 1e-9):
                assert admitted
        # a pulling force and one above f_max are refused
        assert np.any(G @ (-n) > upper) and np.any(G @ ((f_max + 1) * n) > upper)


def test_cone_normal_bounds_follow_the_activation_ramp(loaded):
    """While the contact ramps on over T from t₀, α = (t − t₀)/T scales both normal bounds."""
    robot = loaded("panda")
    contact = tasks.PointContact(robot.tool_frame, f_min=4.0, f_max=200.0, active=False)
    ctrl = _row_controller(robot, [contact])
    contact.activate(0.0, duration=0.1, force=80.0)
    cone = _item(ctrl, f"{contact.name}:cone")
    for t, alpha in ((0.025, 0.25), (0.05, 0.5), (0.2, 1.0)):
        ctrl.step(robot.q_home, np.zeros(robot.nv), t=t)
        i = contact.normal_row_index
        assert cone.upper[i] == pytest.approx(-4.0 * alpha, rel=1e-12)
        assert cone.upper[i + 1] == pytest.approx((80.0 if alpha < 1 else 200.0) * alpha, rel=1e-12)


def test_surface_contact_cone_rows(loaded):
    """A tilted sole (normal n, x_s = sole_x projected on the surface, y_s = n × x_s): a wrench
    [f; p × f + τ_n n] of a force f at the centre of pressure p = a x_s + b y_s is admitted iff f is in
    the pyramid, |a| ≤ l_x, |b| ≤ l_y and |τ·n| ≤ μ min(l_x, l_y) f_n."""
    robot = loaded("panda")
    rng = np.random.default_rng(15)
    lx, ly, mu = 0.1, 0.05, 0.4
    for _ in range(3):
        n = _unit(rng)
        sx = _unit(rng)
        contact = tasks.SurfaceContact(robot.tool_frame, lx, ly, normal=n, sole_x=sx, mu=mu, f_max=500.0)
        ctrl = _row_controller(robot, [contact])
        ctrl.step(robot.q_home, np.zeros(robot.nv))
        cone = _item(ctrl, f"{contact.name}:cone")
        (_, G), = cone.lam_blocks
        assert G.shape == (4 + 2 + 6, 6)
        xs = sx - (sx @ n) * n
        xs /= np.linalg.norm(xs)
        ys = np.cross(n, xs)
        np.testing.assert_allclose(contact.basis, np.column_stack([xs, ys, n]), atol=1e-14)
        upper = cone.upper
        np.testing.assert_array_equal(upper[6:], 0.0)
        yaw_arm = mu * min(lx, ly)
        seen = set()
        for _ in range(2000):
            fn = rng.uniform(1.0, 100.0)
            r = rng.uniform(0, mu * math.cos(math.pi / 4)) * fn * 0.999
            th = rng.uniform(0, 2 * math.pi)
            f = fn * n + r * (math.cos(th) * xs + math.sin(th) * ys)
            a, b = rng.uniform(-1.5 * lx, 1.5 * lx), rng.uniform(-1.5 * ly, 1.5 * ly)
            tau = np.cross(a * xs + b * ys, f) + rng.uniform(-1.5, 1.5) * yaw_arm * fn * n
            yaw = tau @ n / (yaw_arm * fn)
            margins = np.array([abs(a) / lx, abs(b) / ly, abs(yaw)])
            if np.any(np.abs(margins - 1) < 1e-6):
                continue
            inside = bool(np.all(margins < 1))
            seen.add((inside, tuple(margins < 1)))
            assert bool(np.all(G @ np.r_[f, tau] <= upper + 1e-9)) == inside, (a, b, yaw)
        assert len(seen) == 8  # every combination of the three bounds was exercised


def _sphere_foot_oracle(robot, q, v, fid, radius, n):
    """(J, J v, J̇ v) of the material point at the contact point c − r n of a sphere foot (centre at the
    frame origin): J by differences of that material point; J̇ v = d/ds (J_lin + r [n]× J_ang)(q ⊕ s v) v."""
    M = _placement(robot, q, fid)
    offset = M.rotation.T @ (-radius * n)
    J = _fd_jacobian(robot, q, fid, offset)[:3]
    Jd = _fd_drift(robot, q, v, fid)
    return J, Jd[:3] + radius * np.cross(n, Jd[3:])


MOTION_CASES = [("panda", "point"), ("talos", "surface"), ("go2", "sphere")]


@pytest.mark.parametrize("name,kind", MOTION_CASES)
def test_rigid_contact_motion_rows(loaded, name, kind):
    """J q̈ = K_P e − K_D J v − J̇ v towards the placement held since the first tick: J, J v, J̇ v of
    the contact point by differences (the frame origin; a sole's [linear; angular]; a sphere foot's
    material point at c − r n, e = n nᵀ (c_ref − c) only along the normal)."""
    robot = loaded(name)
    rng = np.random.default_rng(16)
    frames = {"panda": [robot.tool_frame], "talos": [f.frame for f in robot.feet],
              "go2": [f.frame for f in robot.feet]}[name]
    dim = 6 if kind == "surface" else 3
    for frame in frames:
        n = _unit(rng)
        kp, kd = rng.uniform(10, 100, dim), rng.uniform(1, 20, dim)
        if kind == "surface":
            contact = tasks.SurfaceContact(frame, 0.1, 0.05, normal=n, kp=kp, kd=kd)
        else:
            radius = robot.feet[0].radius if kind == "sphere" else 0.0
            contact = tasks.PointContact(frame, normal=n, kp=kp, kd=kd, radius=radius)
        ctrl = _row_controller(robot, [contact])
        q0, v0 = _state(robot, rng)
        ctrl.step(q0, v0)  # the placement at this first tick is held
        motion = _item(ctrl, f"{contact.name}:motion")
        q = pin.integrate(robot.model, q0, rng.normal(scale=0.05, size=robot.nv))
        v = rng.normal(size=robot.nv)
        ctrl.step(q, v)
        fid = robot.frame_id(frame)
        M0, M = _placement(robot, q0, fid), _placement(robot, q, fid)
        if kind == "surface":
            J = _fd_jacobian(robot, q, fid)
            drift = _fd_drift(robot, q, v, fid)
            e = np.r_[M0.translation - M.translation, pin.log3(M0.rotation @ M.rotation.T)]
        elif kind == "point":
            J = _fd_jacobian(robot, q, fid)[:3]
            drift = _fd_drift(robot, q, v, fid)[:3]
            e = M0.translation - M.translation
        else:
            J, drift = _sphere_foot_oracle(robot, q, v, fid, radius, n)
            e = n * (n @ (M0.translation - M.translation))
        assert np.all(np.abs(drift) > 1e-3)
        np.testing.assert_allclose(motion.A_qdd, J, atol=2e-9)
        np.testing.assert_allclose(motion.error, e, atol=1e-12)
        np.testing.assert_allclose(motion.b, kp * e - kd * (J @ v) - drift, atol=1e-7)


def test_rolling_sphere_contact_jacobian_and_point(loaded):
    """The sphere foot's λ Jacobian is the velocity of the foot's material point at c − r n, and its
    drift d/dt (J_p v) at q̈ = 0 (pinocchio's LWA Jacobians differenced along q ⊕ s v)."""
    go2 = loaded("go2")
    rng = np.random.default_rng(17)
    rd = RobotData(go2, 1e-3)
    for foot in go2.feet:
        n = _unit(rng)
        c = tasks.PointContact(foot.frame, normal=n, radius=foot.radius, kp=0.0)
        c.bind(go2, 1e-3)
        q, v = _state(go2, rng)
        rd.update(q, v)
        fid = go2.frame_id(foot.frame)
        M = _placement(go2, q, fid)
        np.testing.assert_allclose(c.contact_point(rd), M.translation - foot.radius * n, atol=1e-12)
        J, drift = _sphere_foot_oracle(go2, q, v, fid, foot.radius, n)
        np.testing.assert_allclose(c.jacobian(rd), J, atol=1e-9)
        np.testing.assert_allclose(c.contact_drift(rd), drift, atol=2e-8)
