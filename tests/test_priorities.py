"""Strict task priorities (``task.priority``): checked against an independent oracle (the recursive null-space
projection of lexicographic least squares, numpy pseudo-inverses), the strictness itself (a lower level's
target never moves what the levels above achieve), one level being exactly today's QP, the checks, a level
giving way, and (slow) the MuJoCo scenarios ``panda-priority`` and ``talos-priority``."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _state(panda, seed=0):
    rng = np.random.default_rng(seed)
    return panda.q_home + rng.normal(scale=0.2, size=7), rng.normal(scale=0.5, size=7)


def _stack(panda, levels=(1, 2, 3), elbow_target=None, torque_limit=False):
    tool = tasks.FrameTask("panda_hand_tcp", kp=100.0, priority=levels[0])
    elbow = tasks.PositionTask("panda_link4", kp=50.0, priority=levels[1])
    posture = tasks.PostureTask(kp=10.0, priority=levels[2])
    items = [tool, elbow, posture] + ([tasks.TorqueLimit()] if torque_limit else [])
    ctrl = osc.Controller(panda, items)
    d = panda.model.createData()
    pin.framesForwardKinematics(panda.model, d, panda.q_home)
    target = d.oMf[panda.frame_id("panda_link4")].translation + (
        np.array([0.0, 0.1, 0.05]) if elbow_target is None else elbow_target)
    elbow.set_position_reference(target)
    tool.set_position_reference(tool.reference.translation + np.array([0.02, -0.01, 0.0]))
    return ctrl, (tool, elbow, posture)


def _rows(task):
    return np.asarray(task._impl.A), np.asarray(task._impl.b)


def test_three_levels_are_the_lexicographic_least_squares_solution(panda):
    """Oracle: x1 = A1⁺ b1, then x_k = x_{k−1} + Z (A_k Z)⁺ (b_k − A_k x_{k−1}) with Z an orthonormal basis of the
    null space of the rows above (SVD; no inequality active: the Panda without torque limits, fixed base)."""
    q, v = _state(panda)
    ctrl, (tool, elbow, posture) = _stack(panda)
    _tau, res = ctrl.step(q, v)
    assert res.levels == 3 and res.level_failure is None
    x = np.zeros(7)
    Z = np.eye(7)  # an orthonormal basis of what the levels above leave free
    for task in (tool, elbow, posture):
        if Z.shape[1] == 0:
            break
        A, b = _rows(task)
        U, sv, Vt = np.linalg.svd(A @ Z)
        r = int(np.sum(sv > 1e-9))
        x = x + Z @ (Vt[:r].T @ ((U[:, :r].T @ (b - A @ x)) / sv[:r]))  # x + Z (A Z)⁺ (b − A x)
        Z = Z @ Vt[r:].T
    np.testing.assert_allclose(res.qdd, x, atol=1e-6)


def test_a_lower_level_never_moves_what_the_levels_above_achieve(panda):
    """The tool's rows A q̈ are the same whatever the elbow asks (level 2) — bit-level up to the solver's
    tolerance — while the elbow's own rows do change; with one weighted level they would not be."""
    q, v = _state(panda, 3)
    rng = np.random.default_rng(1)
    tool_acc, elbow_acc = [], []
    for _ in range(4):
        ctrl, (tool, elbow, _p) = _stack(panda, elbow_target=rng.normal(scale=0.2, size=3), torque_limit=True)
        _tau, res = ctrl.step(q, v)
        assert res.levels >= 2
        tool_acc.append(_rows(tool)[0] @ res.qdd)
        elbow_acc.append(_rows(elbow)[0] @ res.qdd)
    assert np.ptp(np.array(tool_acc), axis=0).max() < 1e-7
    assert np.ptp(np.array(elbow_acc), axis=0).max() > 1e-2
    weighted = []
    for seed in range(2):
        ctrl, (tool, elbow, _p) = _stack(panda, levels=(1, 1, 1), elbow_target=np.random.default_rng(seed).normal(
            scale=0.2, size=3))
        _tau, res = ctrl.step(q, v)
        weighted.append(_rows(tool)[0] @ res.qdd)
    assert np.ptp(np.array(weighted), axis=0).max() > 1e-3  # weights trade the tool for the elbow


def test_one_priority_is_exactly_one_qp(panda):
    q, v = _state(panda, 5)
    a, _ = _stack(panda, levels=(1, 1, 1))
    b, _ = _stack(panda, levels=(2, 2, 2))  # one level, whatever its number
    tau_a, res_a = a.step(q, v)
    tau_b, res_b = b.step(q, v)
    np.testing.assert_array_equal(tau_a, tau_b)
    assert res_a.levels == res_b.levels == 1 and a.levels == [1] and b.levels == [2]


def test_a_fully_determined_level_is_skipped(panda):
    """Tool (6) and elbow (3 rows) leave no direction of the Panda's 7 for the posture: level 3 is skipped,
    every level counts as solved."""
    q, v = _state(panda)
    ctrl, _tasks = _stack(panda, torque_limit=True)
    _tau, res = ctrl.step(q, v)
    assert res.levels == 3 and len(res.level_times) == 3


def test_priority_zero_is_hard_and_the_setter_relayouts(panda):
    tool = tasks.FrameTask("panda_hand_tcp", priority=0)
    assert tool.hard and tool.priority == 0
    posture = tasks.PostureTask(priority=2)
    ctrl = osc.Controller(panda, [tool, posture, tasks.TorqueLimit()])
    assert ctrl.levels == [2]
    posture.priority = 0
    assert posture.hard and ctrl.qp_size["equalities"] == 13
    posture.priority = 3
    assert not posture.hard and ctrl.levels == [3]
    tool.priority = 1
    assert ctrl.levels == [1, 3]
    _tau, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.levels == 2
    assert "-- level 1" in ctrl.status() and "-- level 3" in ctrl.status()


@pytest.mark.parametrize("bad", [-1, 1.5, "2", True, None])
def test_a_bad_priority_is_refused(bad):
    with pytest.raises(ValueError, match=r"priority must be an int >= 0 \(0: hard, 1, 2, …: strict levels\), got"):
        tasks.PostureTask(priority=bad)


def test_hard_and_a_strict_level_conflict_is_refused():
    with pytest.raises(ValueError, match=r"hard=True is priority 0, got priority=2"):
        tasks.PostureTask(hard=True, priority=2)


def test_another_solver_refuses_strict_levels(panda):
    with pytest.raises(ValueError, match="strict priority levels are solved by the compiled tick's ProxSuite only"):
        osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(priority=2)], solver="daqp")


class Runaway(tasks.Task):
    """A level-2 task whose right-hand side overflows the solver (finite, but 1e150)."""

    def __init__(self):
        super().__init__("runaway", priority=2)
        self.dim = 1

    def bind(self, robot, dt):
        self.A_qdd = np.zeros((1, robot.nv))
        self.A_qdd[0, 0] = 1.0
        self.b = np.array([1e150])
        self.error = np.zeros(1)

    def compute(self, rd):
        pass


def test_a_level_that_fails_gives_way_and_the_levels_above_are_kept(panda):
    tool = tasks.FrameTask("panda_hand_tcp", kp=100.0)
    ctrl = osc.Controller(panda, [tool, Runaway(), tasks.PostureTask(priority=3), tasks.TorqueLimit()])
    alone = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp", kp=100.0), tasks.TorqueLimit()])
    q, v = _state(panda, 2)
    tau, res = ctrl.step(q, v)
    assert res.solved and res.levels == 1
    assert res.level_failure.startswith("level 2 (runaway) gave way: ")
    np.testing.assert_allclose(_rows(tool)[0] @ res.qdd, _rows(tool)[1], atol=1e-6)  # the tool's level holds
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= panda.effort_limit)
    assert alone.step(q, v)[1].levels == 1


def test_physics_holds_at_every_level(panda):
    """With torque limits at a tenth of the Panda's, the lower levels stay inside them too."""
    q, v = _state(panda, 4)
    tool = tasks.FrameTask("panda_hand_tcp", kp=100.0)
    elbow = tasks.PositionTask("panda_link4", kp=500.0, priority=2)
    ctrl = osc.Controller(panda, [tool, elbow, tasks.PostureTask(priority=3), tasks.TorqueLimit(scale=0.1)])
    elbow.set_position_reference(np.array([0.3, 0.4, 0.6]))
    tau, res = ctrl.step(q, v)
    assert res.levels >= 2
    assert np.all(np.abs(tau) <= 0.1 * panda.effort_limit + 1e-6) and res.torque_ratio <= 1 + 1e-6


@pytest.mark.slow
def test_panda_priority_keeps_the_tool_and_beats_the_weighted_elbow():
    from osc.validation import scenarios

    res = scenarios.get("panda-priority")()
    assert res.passed, "\n" + res.table()
    assert res.metrics["tool_plan_residual"].measured < 1e-6
    assert res.metrics["elbow_vs_weighted"].measured < 1.0


@pytest.mark.slow
def test_talos_priority_keeps_the_com_whatever_the_hands_ask():
    from osc.validation import scenarios

    res = scenarios.get("talos-priority")()
    assert res.passed, "\n" + res.table()
    assert res.metrics["com_vs_alone"].measured < 0.01 * res.metrics["com_vs_alone_weighted"].measured
