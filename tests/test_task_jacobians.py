"""FrameTask's rows against finite differences of the kinematics they claim to describe (the other
families' rows are in tests/test_task_rows.py)."""

import numpy as np
import pinocchio as pin
import pytest

import robots
import tasks
from osc.robot_data import RobotData

EPS = 1e-6


def _fk(robot, q, fid):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[fid].copy()


def _fd_jacobian(robot, q, fid):
    """6 × nv: [dp/dq ; ω per unit dq] by central differences (world axes)."""
    J = np.zeros((6, robot.nv))
    for i in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[i] = EPS
        Mp, Mm = _fk(robot, q + dq, fid), _fk(robot, q - dq, fid)
        J[:3, i] = (Mp.translation - Mm.translation) / (2 * EPS)
        J[3:, i] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * EPS)
    return J


def _fd_drift(robot, q, v, fid):
    """d/dt (J v) at q̈ = 0, by central differences along v."""
    data = robot.model.createData()

    def Jv(qq):
        pin.computeJointJacobians(robot.model, data, qq)
        pin.updateFramePlacements(robot.model, data)
        return pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED) @ v

    return (Jv(q + EPS * v) - Jv(q - EPS * v)) / (2 * EPS)


CASES = [("panda", tasks.FrameTask, slice(0, 6)), ("panda", tasks.PositionTask, slice(0, 3)),
         ("panda", tasks.OrientationTask, slice(3, 6)), ("ur5", tasks.FrameTask, slice(0, 6)),
         ("cartesian2d", tasks.PositionTask, slice(0, 3))]


@pytest.mark.parametrize("robot_name,cls,rows", CASES)
def test_frame_task_rows_match_finite_differences(robot_name, cls, rows):
    robot = robots.load(robot_name)
    rng = np.random.default_rng(3)
    task = cls(robot.tool_frame, kp=0.0, kd=0.0)
    task.bind(robot, 1e-3)
    rd = RobotData(robot, 1e-3)
    for _ in range(5):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        rd.update(q, v)
        task.compute(rd)
        fid = robot.frame_id(robot.tool_frame)
        np.testing.assert_allclose(task.A_qdd, _fd_jacobian(robot, q, fid)[rows], atol=1e-6)
        # with zero gains and zero reference motion, b = −J̇ v
        np.testing.assert_allclose(-task.b, _fd_drift(robot, q, v, fid)[rows], atol=1e-5)


def test_frame_task_error_and_pd_law():
    """b = a_r + K_P e + K_D (v_r − J v) − J̇ v, with e = [p_r − p; log3(R_r Rᵀ)]."""
    robot = robots.load("panda")
    task = tasks.FrameTask(robot.tool_frame, kp=[1, 2, 3, 4, 5, 6], kd=[0.5, 1, 1.5, 2, 2.5, 3])
    task.bind(robot, 1e-3)
    rd = RobotData(robot, 1e-3)
    q, v = robot.q_home + 0.1, np.full(robot.nv, 0.2)
    rd.update(q, v)
    fid = robot.frame_id(robot.tool_frame)
    M = _fk(robot, q, fid)
    ref = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.05])) @ M.rotation, M.translation + [0.01, -0.02, 0.03])
    vr, ar = np.arange(6) * 0.1, np.arange(6) * -0.3
    task.set_reference(ref, vr, ar)
    task.compute(rd)
    e = np.concatenate([ref.translation - M.translation, pin.log3(ref.rotation @ M.rotation.T)])
    np.testing.assert_allclose(task.error, e, atol=1e-12)
    J = rd.frame_jacobian(fid)
    expected = ar + task.kp * e + task.kd * (vr - J @ v) - rd.frame_drift(fid)
    np.testing.assert_allclose(task.b, expected, atol=1e-12)
    np.testing.assert_allclose(task.error[3:], [0.1, -0.2, 0.05], atol=1e-9)
