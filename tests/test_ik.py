import numpy as np
import pinocchio as pin
import pytest

import robots
from robots.ik import solve_posture


def test_mink_posture_puts_the_tool_at_the_pose():
    panda = robots.load("panda")
    target = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.array([0.4, 0.1, 0.5]))
    q = solve_posture(panda, "panda_hand_tcp", target)
    data = panda.model.createData()
    pin.framesForwardKinematics(panda.model, data, q)
    M = data.oMf[panda.frame_id("panda_hand_tcp")]
    assert np.linalg.norm(M.translation - target.translation) < 1e-4
    assert np.linalg.norm(pin.log3(M.rotation.T @ target.rotation)) < 1e-3
    assert np.all(q >= panda.q_lower - 1e-9) and np.all(q <= panda.q_upper + 1e-9)


def test_unreachable_target_raises():
    panda = robots.load("panda")
    with pytest.raises(RuntimeError, match="did not converge"):
        solve_posture(panda, "panda_hand_tcp", pin.SE3(np.eye(3), np.array([3.0, 0, 0])), max_iterations=50)
