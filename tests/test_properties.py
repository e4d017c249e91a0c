"""Property tests (hypothesis): over random states, references, gains and stacks of every
robot, the returned τ is finite, inside the torque limits, and — unless the safe hold was
returned — consistent with the rigid-body dynamics of the planned q̈. With a TorqueLimit in the
stack, a solved or relaxed tick's τ is inside the limits before the final clamp too (the QP itself
respects them: ``not res.clipped``, ``res.torque_ratio ≤ 1``)."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import osc
import robots
import tasks

ROBOTS = ["panda", "ur5", "slider1d", "cartesian2d"]
_CACHE: dict = {}


def _robot(name):
    if name not in _CACHE:
        _CACHE[name] = robots.load(name)
    return _CACHE[name]


finite = {"allow_nan": False, "allow_infinity": False}


@st.composite
def problems(draw, robot):
    nq, nv = robot.nq, robot.nv
    lo = np.where(np.isfinite(robot.q_lower), robot.q_lower, -np.pi)
    hi = np.where(np.isfinite(robot.q_upper), robot.q_upper, np.pi)
    # states a little outside the joint range too (a real robot can overshoot)
    u = np.array(draw(st.lists(st.floats(-0.05, 1.05, **finite), min_size=nq, max_size=nq)))
    q = lo + u * (hi - lo)
    v = np.array(draw(st.lists(st.floats(-5.0, 5.0, **finite), min_size=nv, max_size=nv)))
    return {
        "q": q,
        "v": v,
        "offset": np.array(draw(st.lists(st.floats(-0.5, 0.5, **finite), min_size=3, max_size=3))),
        "kp": draw(st.floats(0.0, 1e4, **finite)),
        "kd": draw(st.floats(0.0, 500.0, **finite)),
        "posture_kp": draw(st.floats(0.0, 1e3, **finite)),
        "weight": draw(st.floats(1e-4, 1e3, **finite)),
        "hard": draw(st.booleans()),
        "torque_scale": draw(st.one_of(st.none(), st.floats(0.01, 1.0, **finite))),
        "joint_limits": draw(st.booleans()),
        "formulation": draw(st.sampled_from(["reduced", "full"])),
        "steps": draw(st.integers(1, 3)),
    }


@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_torque_never_exceeds_the_limits(name, data):
    robot = _robot(name)
    p = data.draw(problems(robot))
    ee = tasks.FrameTask(robot.tool_frame, kp=p["kp"], kd=p["kd"], weight=p["weight"], hard=p["hard"])
    stack = [ee, tasks.PostureTask(kp=p["posture_kp"])]
    if p["torque_scale"] is not None:
        stack.append(tasks.TorqueLimit(scale=p["torque_scale"]))
    if p["joint_limits"]:
        stack += [tasks.JointPositionLimit(), tasks.JointVelocityLimit()]
    ctrl = osc.Controller(robot, stack, formulation=p["formulation"])
    ref = ee.reference
    ee.set_reference(pin.SE3(ref.rotation, ref.translation + p["offset"]))
    tau_max = ctrl.tau_max
    assert np.all(tau_max <= robot.effort_limit)
    if p["torque_scale"] is not None:
        np.testing.assert_allclose(tau_max, p["torque_scale"] * robot.effort_limit)
    data_pin = robot.model.createData()
    q, v = p["q"], p["v"]
    for _ in range(p["steps"]):
        tau, res = ctrl.step(q, v)
        assert tau.shape == (robot.na,) and np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= tau_max), (tau, tau_max, res.fallback)
        assert res.solved == (res.fallback is None)
        assert res.relaxed == (res.fallback is not None and res.fallback.startswith("relaxed"))
        if res.fallback is None or res.relaxed:
            assert res.residual <= ctrl.residual_tol
            if p["torque_scale"] is not None:  # the QP's own τ respects the limits: nothing for the clamp
                assert not res.clipped, (res.torque_ratio, res.fallback)
                # (within the residual tolerance the solution is accepted with, in N·m)
                assert res.torque_ratio <= 1.0 + ctrl.residual_tol / tau_max.min(), (res.torque_ratio, res.fallback)
            if not res.clipped:  # τ is the inverse dynamics of the planned q̈
                id_tau = pin.rnea(robot.model, data_pin, q, v, res.qdd) + robot.model.damping * v
                np.testing.assert_allclose(tau, id_tau, atol=1e-4 * (1.0 + np.abs(tau).max()))
        else:
            assert res.fallback.startswith("hold")
        v = v * 0.5  # a few more ticks from nearby states (warm start, solver state)


FLOATING = ["talos", "g1", "go2"]


@pytest.mark.parametrize("name", FLOATING)
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_floating_base_torque_never_exceeds_the_limits(name, data):
    """The balance stack on a floating base: τ finite and inside the limits over random joint
    offsets, base velocities, CoM references and gains; when solved (not clipped, not held), τ
    and λ satisfy the whole dynamics, base rows included."""
    from osc.validation.scenarios import get
    from osc.validation.scenarios.whole_body import balance_stack

    robot = _robot(name)
    p = get("talos-stand").resolve()
    p["kp_com"] = data.draw(st.floats(0.0, 1e3, **finite))
    p["kp_posture"] = data.draw(st.floats(0.0, 1e3, **finite))
    p["w_posture"] = data.draw(st.floats(1e-4, 10.0, **finite))
    p["kp_contact"] = data.draw(st.floats(0.0, 1e3, **finite))
    *_, com, _posture, _forces, stack = balance_stack(robot, p)
    ctrl = osc.Controller(robot, stack, formulation=data.draw(st.sampled_from(["reduced", "full"])))
    offset = np.array(data.draw(st.lists(st.floats(-0.1, 0.1, **finite), min_size=3, max_size=3)))
    com.set_reference(com.c_ref + offset)
    q = robot.q_home.copy()
    dq = np.array(data.draw(st.lists(st.floats(-0.2, 0.2, **finite), min_size=robot.na, max_size=robot.na)))
    q[robot.q_joints] = np.clip(q[robot.q_joints] + dq, robot.q_lower, robot.q_upper)
    v = np.array(data.draw(st.lists(st.floats(-1.0, 1.0, **finite), min_size=robot.nv, max_size=robot.nv)))
    tau, res = ctrl.step(q, v)
    assert tau.shape == (robot.na,) and np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= ctrl.tau_max), (tau, res.fallback)
    assert any(isinstance(c, tasks.TorqueLimit) for c in ctrl.constraints)
    if res.solved or res.relaxed:  # the balance stack has a TorqueLimit: the QP's τ is inside it unclamped
        assert not res.clipped, (res.torque_ratio, res.fallback)
        assert res.torque_ratio <= 1.0 + ctrl.residual_tol / ctrl.tau_max.min(), (res.torque_ratio, res.fallback)
    if res.fallback is None and not res.clipped:
        rhs = robot.selection.T @ tau
        for c in ctrl.contacts:
            rhs = rhs + c.jacobian(ctrl.rd).T @ res.lam[c.lam_slice]
        lhs = pin.rnea(robot.model, robot.model.createData(), q, v, res.qdd) + robot.model.damping * v
        np.testing.assert_allclose(lhs, rhs, atol=1e-4 * (1.0 + np.abs(rhs).max()))
