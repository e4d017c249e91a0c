"""The QP solution satisfies the physics; both formulations and other backends agree."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from oracles.formulation import assemble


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
        assert res.solved, res.solver_status
        assert not res.clipped and res.torque_ratio <= 1.0 + 1e-6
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
        # the QP's own τ is inside the limits: the final clamp (which would hide a wrong limit row) changed nothing
        assert not res.clipped, res.torque_ratio
        assert res.torque_ratio <= 1.0 + 1e-6
        np.testing.assert_allclose(res.torque_ratio, np.max(np.abs(tau) / lim.tau_max), atol=1e-9)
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
        assert r2.solved and not r2.clipped and r2.torque_ratio <= 1.0 + 1e-6   # another solver's τ, unclamped
        # ProxSuite runs at eps_abs = 1e-7 (one iteration per tick); the posture rows carry a
        # weight of 1e-3, so weakly determined directions differ by up to ~1e-4 N·m.
        np.testing.assert_allclose(t1, t2, atol=1e-3 if backend == "osqp" else 1e-4)


def test_qp_is_warm_started_not_reinitialised():
    """The ProxSuite QP object lives between ticks: the next solves are warm-started (the active-set
    guess from the last one's multipliers), never re-initialised."""
    robot = robots.load("panda")
    ctrl = osc.Controller(robot, _stack(robot))
    ctrl.step(robot.q_home, np.zeros(robot.nv))
    assert ctrl.active_set_guesses == (0, 0)  # the first solve initialises
    for q, v in _random_states(robot, 3):
        ctrl.step(q, v)
    assert ctrl.active_set_guesses[0] == 3  # each later solve started from the previous one's active set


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
    assert res.solved and not res.clipped and res.torque_ratio <= 1.0 + 1e-6
    data = robot.model.createData()
    np.testing.assert_allclose(tau, pin.rnea(robot.model, data, q, v, res.qdd), atol=1e-8)
    # the achievable part of the commanded acceleration is met: kp * error along the joint axes
    J = ctrl.rd.frame_jacobian(robot.frame_id(robot.tool_frame))[:3]
    np.testing.assert_allclose(J @ res.qdd, J @ np.linalg.pinv(J) @ (50.0 * pos.error), atol=1e-3)


@pytest.mark.parametrize("order", ["impedance_first", "frame_first"])
@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_cost_assembly_matches_the_numpy_oracle(order, formulation):
    """The assembled QP equals the numpy stacking of every task's rows (tests/oracles/formulation.py), in
    any task order, with λ columns in the QP (a pinned contact of an impedance task) and constant rows
    (posture, torque limits) stacked once."""
    robot = robots.load("panda")
    imp = tasks.ImpedanceTask(robot.tool_frame, stiffness=300.0, inertia=2.0, name="imp")
    frame = tasks.OrientationTask(robot.tool_frame, kp=50.0, weight=0.5)
    soft = [imp, frame] if order == "impedance_first" else [frame, imp]
    ctrl = osc.Controller(robot, soft + [tasks.PostureTask(kp=5.0, weight=1e-2), tasks.TorqueLimit()],
                          formulation=formulation)
    assert ctrl.qp_size["contact_wrench"] == 3 and ctrl.qp_size["variables"] > robot.nv
    for k, (q, v) in enumerate(_random_states(robot, 3, seed=4)):
        if k == 2:  # a weight change reaches the constant rows too
            ctrl.task("posture").weight = 0.3
        ctrl.step(q, v, sensors={"wrench": np.array([1.0, -2.0, 3.0, 0.0, 0.0, 0.0])})
        for got, want in zip(ctrl.qp(), assemble(ctrl)):
            np.testing.assert_allclose(got, want, atol=1e-9)


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_floating_base_assembly_matches_the_numpy_oracle(formulation):
    """Talos' balance stack: H, g, the equality rows (base dynamics, rigid contacts) and the inequality
    rows (friction cones, CoP bounds, torque limits) equal the numpy stacking of every item."""
    from osc.validation.scenarios import get
    from osc.validation.scenarios.whole_body import balance_stack

    robot = robots.load("talos")
    *_, stack = balance_stack(robot, get("talos-stand").resolve())
    ctrl = osc.Controller(robot, stack, formulation=formulation)
    q = robot.q_home.copy()
    v = np.random.default_rng(3).normal(scale=0.3, size=robot.nv)
    ctrl.step(q, v)
    for got, want in zip(ctrl.qp(), assemble(ctrl)):
        np.testing.assert_allclose(got, want, atol=1e-8)
