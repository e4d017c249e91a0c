"""The QP solution satisfies the physics; both formulations and other backends agree."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks


def _stack(robot, hard=False):
    ee = tasks.FrameTask(robot.tool_frame, kp=100.0, hard=hard)
    return [ee, tasks.PostureTask(kp=10.0, weight=1e-3), tasks.TorqueLimit(),
            tasks.JointPositionLimit(), tasks.JointVelocityLimit()]


def _random_states(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = robot.q_home + rng.uniform(-0.3, 0.3, robot.nq)
        q = np.clip(q, robot.q_lower + 0.05, robot.q_upper - 0.05)
        yield q, rng.normal(scale=0.3, size=robot.nv)


@pytest.mark.parametrize("formulation", ["reduced", "full"])
@pytest.mark.parametrize("robot_name", ["panda", "ur5"])
def test_dynamics_equality_holds(robot_name, formulation):
    """M q̈ + h = τ (recomputed independently with pinocchio's RNEA, plus the URDF joint
    damping D v that MuJoCo also simulates) to 1e-6."""
    robot = robots.load(robot_name)
    ctrl = osc.Controller(robot, _stack(robot), formulation=formulation)
    data = robot.model.createData()
    for q, v in _random_states(robot, 10):
        tau, res = ctrl.step(q, v)
        assert res.solved, res.status
        tau_rnea = pin.rnea(robot.model, data, q, v, res.qdd) + robot.model.damping * v
        np.testing.assert_allclose(tau, tau_rnea, atol=1e-6)


def test_reduced_and_full_give_the_same_torque():
    robot = robots.load("panda")
    a = osc.Controller(robot, _stack(robot), formulation="reduced")
    b = osc.Controller(robot, _stack(robot), formulation="full")
    for q, v in _random_states(robot, 10, seed=1):
        ta, _ = a.step(q, v)
        tb, _ = b.step(q, v)
        np.testing.assert_allclose(ta, tb, atol=1e-5)


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_hard_task_is_met_exactly(formulation):
    robot = robots.load("panda")
    stack = _stack(robot, hard=True)
    ctrl = osc.Controller(robot, stack, formulation=formulation, compiled=False)  # reads the task rows
    ee = stack[0]
    for q, v in _random_states(robot, 5, seed=2):
        _, res = ctrl.step(q, v)
        assert res.solved
        np.testing.assert_allclose(ee.A_qdd @ res.qdd, ee.b, atol=1e-6)


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_torque_limits_are_respected_when_active(formulation):
    """A fast reference with 20 % of the effort limits: τ stays within the limits."""
    robot = robots.load("panda")
    ee = tasks.FrameTask(robot.tool_frame, kp=2000.0)
    lim = tasks.TorqueLimit(scale=0.2)
    ctrl = osc.Controller(robot, [ee, tasks.PostureTask(), lim], formulation=formulation)
    ref = ee.reference
    ee.set_reference(pin.SE3(ref.rotation, ref.translation + [0.2, 0.2, -0.2]))
    active = 0
    for q, v in _random_states(robot, 10, seed=3):
        tau, res = ctrl.step(q, v)
        assert res.solved
        assert np.all(np.abs(tau) <= lim.tau_max + 1e-6)
        active += np.any(np.abs(tau) > lim.tau_max - 1e-3)
    assert active > 0  # the limit really was the binding constraint


@pytest.mark.parametrize("backend", ["osqp", "daqp", "quadprog"])
def test_qpsolvers_backends_agree_with_proxsuite(backend):
    qpsolvers = pytest.importorskip("qpsolvers")
    if backend not in qpsolvers.available_solvers:
        pytest.skip(f"{backend} not installed")
    robot = robots.load("panda")
    ref = osc.Controller(robot, _stack(robot))
    other = osc.Controller(robot, _stack(robot), solver=backend)
    for q, v in _random_states(robot, 5, seed=4):
        t1, _ = ref.step(q, v)
        t2, r2 = other.step(q, v)
        assert r2.solved
        # ProxSuite runs at eps_abs = 1e-7 (one iteration per tick); the posture rows carry a
        # weight of 1e-3, so weakly determined directions differ by up to ~1e-4 N·m.
        np.testing.assert_allclose(t1, t2, atol=1e-3 if backend == "osqp" else 1e-4)


def test_qp_is_warm_started_not_reinitialised():
    robot = robots.load("panda")
    ctrl = osc.Controller(robot, _stack(robot))
    ctrl.step(robot.q_home, np.zeros(robot.nv))
    qp_object = ctrl.solver._qp
    for q, v in _random_states(robot, 3):
        ctrl.step(q, v)
    assert ctrl.solver._qp is qp_object


@pytest.mark.parametrize("robot_name", ["slider1d", "cartesian2d"])
def test_small_robots(robot_name):
    """1- and 2-DoF robots (1-column Jacobians) go through the same QP."""
    robot = robots.load(robot_name)
    pos = tasks.PositionTask(robot.tool_frame, kp=50.0)
    ctrl = osc.Controller(robot, [pos, tasks.PostureTask(weight=1e-4), tasks.TorqueLimit()])
    ref = pos.reference
    pos.set_reference(pin.SE3(ref.rotation, ref.translation + [0.1, 0.0, 0.1]))
    q, v = robot.q_home.copy(), np.zeros(robot.nv)
    tau, res = ctrl.step(q, v)
    assert res.solved
    data = robot.model.createData()
    np.testing.assert_allclose(tau, pin.rnea(robot.model, data, q, v, res.qdd), atol=1e-8)
    # the achievable part of the commanded acceleration is met: kp * error along the joint axes
    J = ctrl.rd.frame_jacobian(robot.frame_id(robot.tool_frame))[:3]
    np.testing.assert_allclose(J @ res.qdd, J @ np.linalg.pinv(J) @ (50.0 * pos.error), atol=1e-3)


def _reference_cost(form, rd):
    """H, g of the cost from every soft task's full mapped rows (the generic path), for comparison."""
    H = form.reg.copy()
    g = np.zeros(form.n)
    for task in form.soft:
        A, corr = form._mapped(task, rd.M, rd.h)
        b = task.b if corr is None else task.b - corr
        H += task.weight * A.T @ A
        g -= task.weight * A.T @ b
    return H, g


@pytest.mark.parametrize("order", ["impedance_first", "frame_first"])
def test_cost_assembly_paths_agree(order):
    """The assembled H, g equal the sum over every soft task's mapped rows, in any task order, with
    λ columns in the QP (a pinned contact of an impedance task) and constant rows precomputed."""
    robot = robots.load("panda")
    imp = tasks.ImpedanceTask(robot.tool_frame, stiffness=300.0, inertia=2.0, name="imp")
    frame = tasks.OrientationTask(robot.tool_frame, kp=50.0, weight=0.5)
    soft = [imp, frame] if order == "impedance_first" else [frame, imp]
    ctrl = osc.Controller(robot, soft + [tasks.PostureTask(kp=5.0, weight=1e-2), tasks.TorqueLimit()])
    form = ctrl.formulation
    assert form.nlam == 3 and form.n > form.nv
    q, v = next(_random_states(robot, 1, seed=4))
    ctrl.step(q, v, sensors={"wrench": np.array([1.0, -2.0, 3.0, 0.0, 0.0, 0.0])})
    H, g, *_ = form.assemble(ctrl.rd)
    H_ref, g_ref = _reference_cost(form, ctrl.rd)
    np.testing.assert_allclose(H, H_ref, atol=1e-9)
    np.testing.assert_allclose(g, g_ref, atol=1e-9)


def test_floating_base_assembly_matches_the_generic_path():
    """Talos' balance stack: H, g, the equality rows and the inequality rows equal the mapping of
    every item."""
    from osc.scenarios import get
    from osc.scenarios.whole_body import balance_stack

    robot = robots.load("talos")
    *_, stack = balance_stack(robot, get("talos-stand").resolve())
    ctrl = osc.Controller(robot, stack)
    form = ctrl.formulation
    q = robot.q_home.copy()
    v = np.random.default_rng(3).normal(scale=0.3, size=robot.nv)
    ctrl.step(q, v)
    H, g, A, b, C, l, u = form.assemble(ctrl.rd)
    H_ref, g_ref = _reference_cost(form, ctrl.rd)
    np.testing.assert_allclose(H, H_ref, atol=1e-9)
    np.testing.assert_allclose(g, g_ref, atol=1e-9)
    rd = ctrl.rd
    for task, rows in zip(form.hard, form.hard_rows):
        Ai, corr = form._mapped(task, rd.M, rd.h)
        r = slice(rows.start + form.m_dyn, rows.stop + form.m_dyn)
        np.testing.assert_allclose(A[r], Ai, atol=1e-12)
        np.testing.assert_allclose(b[r], task.b if corr is None else task.b - corr, atol=1e-12)
    for con, rows in zip(form.constraints, form.cons_rows):
        Ai, corr = form._mapped(con, rd.M, rd.h)
        np.testing.assert_allclose(C[rows], Ai, atol=1e-12)
        lo = con.lower if corr is None else con.lower - corr
        np.testing.assert_allclose(l[rows], lo, atol=1e-9)
