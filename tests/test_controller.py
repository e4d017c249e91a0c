"""Controller API: clear errors on bad input, safe fallback, determinism, diagnostics."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _ctrl(panda, **kw):
    return osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), tasks.TorqueLimit()], **kw)


def test_step_returns_torque_and_result(panda):
    ctrl = _ctrl(panda)
    tau, res = ctrl.step(panda.q_home, np.zeros(7))
    assert tau.shape == (7,) and res.solved and res.fallback is None
    assert not res.clipped and res.torque_ratio <= 1.0 + 1e-6
    assert set(res.task_errors) == {"FrameTask:panda_hand_tcp", "posture"}
    assert res.t_total >= res.t_solve > 0 and res.t_model > 0 and res.t_assembly > 0
    # at rest at the reference, the torque is the gravity torque
    g = pin.computeGeneralizedGravity(panda.model, panda.model.createData(), panda.q_home)
    np.testing.assert_allclose(tau, g, atol=1e-6)
    assert "posture" in ctrl.status()


@pytest.mark.parametrize("q,v,match", [
    (np.zeros(6), np.zeros(7), r"q must have shape \(7,\)"),
    (np.zeros(7), np.zeros((7, 1)), r"v must have shape \(7,\)"),
    (np.r_[np.zeros(6), np.nan], np.zeros(7), r"q\[6\]=nan"),
    (np.zeros(7), np.r_[np.inf, np.zeros(6)], r"v\[0\]=inf"),
])
def test_bad_state_is_rejected(panda, q, v, match):
    with pytest.raises(ValueError, match=match):
        _ctrl(panda).step(q, v)


def test_bad_task_parameters_are_named(panda):
    with pytest.raises(KeyError, match="panda_hand_tcp"):
        osc.Controller(panda, [tasks.FrameTask("panda_hand_tpc")])
    with pytest.raises(ValueError, match="kp must be >= 0"):
        tasks.FrameTask("panda_hand_tcp", kp=-1.0)
    with pytest.raises(ValueError, match="kd must be finite"):
        tasks.PositionTask("panda_hand_tcp", kd=float("nan"))
    with pytest.raises(ValueError, match="weight must be finite and > 0"):
        tasks.PostureTask(weight=0.0)
    ee = tasks.FrameTask("panda_hand_tcp")
    with pytest.raises(ValueError, match="not a rotation matrix"):
        ee.set_reference(pin.SE3(2 * np.eye(3), np.zeros(3)))
    post = tasks.PostureTask()
    osc.Controller(panda, [post])
    with pytest.raises(ValueError, match="outside the joint limits: panda_joint4"):
        post.set_reference(np.zeros(7))
    with pytest.raises(ValueError, match="two tasks are named"):
        osc.Controller(panda, [tasks.PostureTask(), tasks.PostureTask()])
    with pytest.raises(ValueError, match="formulation must be one of"):
        _ctrl(panda, formulation="sparse")


@pytest.mark.parametrize("relax", [True, False])
def test_infeasible_qp_falls_back(panda, relax):
    """Hard conflicting tasks and torque limits far below the gravity load: the QP fails and
    the controller says so; it returns the relaxed QP's torque (hard tasks as exact-penalty
    slacks, torque limits kept) or, without relaxation, the damped gravity hold, both inside
    the limits (tests/test_safety.py has the details)."""
    ee = tasks.PositionTask("panda_hand_tcp", kp=100.0, hard=True)
    ee2 = tasks.PositionTask("panda_hand_tcp", kp=100.0, hard=True, name="conflict")
    ctrl = osc.Controller(panda, [ee, ee2, tasks.TorqueLimit(scale=1e-3)], relax=relax)
    ref = ee.reference
    ee2.set_reference(pin.SE3(ref.rotation, ref.translation + 0.1))
    v = np.full(7, 0.1)
    tau, res = ctrl.step(panda.q_home, v)
    assert not res.solved and res.fallback and "QP not solved" in res.fallback
    assert res.relaxed == relax and res.fallback.startswith("relaxed" if relax else "hold")
    lim = 1e-3 * panda.effort_limit
    assert np.all(np.abs(tau) <= lim)
    if relax:  # the relaxed QP keeps the torque limits itself: the final clamp has nothing to cut
        assert not res.clipped and res.torque_ratio <= 1.0 + 1e-6, res.torque_ratio
        assert res.torque_ratio == pytest.approx(1.0, abs=1e-6)   # and they are active
    else:
        rd = ctrl.rd
        np.testing.assert_allclose(tau, np.clip(rd.h - rd.M @ (ctrl.HOLD_DAMPING * v), -lim, lim))


def test_same_inputs_same_torque_bit_for_bit(panda):
    a, b = _ctrl(panda), _ctrl(panda)
    rng = np.random.default_rng(0)
    states = [(panda.q_home + rng.uniform(-0.2, 0.2, 7), rng.normal(size=7)) for _ in range(20)]
    ta = [a.step(q, v)[0] for q, v in states]
    tb = [b.step(q, v)[0] for q, v in states]
    assert all(np.array_equal(x, y) for x, y in zip(ta, tb))


def test_gains_can_change_between_ticks(panda):
    ee = tasks.FrameTask("panda_hand_tcp", kp=10.0)
    ctrl = osc.Controller(panda, [ee, tasks.PostureTask()])
    ref = ee.reference
    ee.set_reference(pin.SE3(ref.rotation, ref.translation + [0.05, 0, 0]))
    _, r1 = ctrl.step(panda.q_home, np.zeros(7))
    ee.set_gains(40.0)
    _, r2 = ctrl.step(panda.q_home, np.zeros(7))
    fid = panda.frame_id("panda_hand_tcp")
    J = ctrl.rd.frame_jacobian(fid)[:3]
    # commanded tool acceleration scales with kp (drift is zero at rest)
    np.testing.assert_allclose(J @ r2.qdd, 4.0 * (J @ r1.qdd), rtol=1e-3)
