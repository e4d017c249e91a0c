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
    ctrl = osc.Controller(robot, stack, formulation=formulation)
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
