"""Initial postures by inverse kinematics, with mink.

mink works on the robot's MuJoCo model (the same description as the pinocchio model;
every URDF link is a MuJoCo body, so any frame name a task uses is available here).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

import osc._proxsuite  # noqa: F401  (mink imports ProxSuite: load its bit-reproducible build first)

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["solve_posture"]


def solve_posture(
    robot: Robot,
    frame: str,
    target: pin.SE3,
    *,
    q_init: np.ndarray | None = None,
    posture_cost: float = 1e-3,
    position_tolerance: float = 1e-5,
    orientation_tolerance: float = 1e-4,
    max_iterations: int = 500,
    dt: float = 0.05,
) -> np.ndarray:
    """Joint configuration that puts ``frame`` at ``target`` (world), inside the joint limits.

    Differential IK with mink (frame task + small posture regularisation towards
    ``q_init`` + configuration limits), integrated until the position error is below
    ``position_tolerance`` [m] and the orientation error below ``orientation_tolerance``
    [rad]. Raises ``RuntimeError`` if that is not reached (target out of reach).

    Args:
        robot: a fixed-base robot (mink works on its MuJoCo model ``robot.mj_model``, whose ``qpos`` is
            pinocchio's ``q`` for a fixed base only; the result is checked against the pinocchio model).
        frame: the frame to place: a body of the MuJoCo model (every URDF link is one).
        target: the frame's desired world placement (position [m] and orientation).
        q_init: start configuration ``(nq,)`` and posture target, in the robot's joint order; default
            ``robot.q_home``.
        posture_cost: weight of the posture task towards ``q_init`` relative to the frame task's 1
            [-] (a small regularisation: it picks one solution of a redundant robot).
        position_tolerance: the position error at which the IK stops [m].
        orientation_tolerance: the orientation error at which the IK stops [rad].
        max_iterations: the most differential-IK steps before giving up.
        dt: the integration step of each differential-IK velocity [s].

    Returns:
        The configuration ``(nq,)``, pinocchio order, inside the joint limits.

    Raises:
        KeyError: when ``frame`` is not a frame of the robot (the closest names are listed).
        TypeError: when ``frame`` is not a ``str``.
        RuntimeError: when the errors are not within the tolerances after ``max_iterations`` steps
            (the target is likely out of reach), or when mink's and pinocchio's kinematics disagree.
    """
    robot.frame_id(frame)  # clear error for unknown names
    model = robot.mj_model
    q0 = robot.q_home if q_init is None else np.asarray(q_init, dtype=float)
    import mink  # imported here, after osc._proxsuite (see the imports)

    config = mink.Configuration(model, q0.copy())
    task = mink.FrameTask(frame, "body", position_cost=1.0, orientation_cost=1.0, lm_damping=1e-6)
    task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(target.rotation), target.translation))
    posture = mink.PostureTask(model, cost=posture_cost)
    posture.set_target(q0)
    limits = [mink.ConfigurationLimit(model)]
    err = np.full(6, np.inf)
    for _ in range(max_iterations):
        err = task.compute_error(config)
        if np.linalg.norm(err[:3]) < position_tolerance and np.linalg.norm(err[3:]) < orientation_tolerance:
            break
        vel = mink.solve_ik(config, [task, posture], dt, "proxqp", damping=1e-9, limits=limits)
        config.integrate_inplace(vel, dt)
    else:
        raise RuntimeError(
            f"IK for frame {frame!r} did not converge in {max_iterations} iterations "
            f"(position error {np.linalg.norm(err[:3]):.2e} m, orientation error {np.linalg.norm(err[3:]):.2e} rad); "
            "is the target reachable?"
        )
    q = config.q.copy()
    # the result must agree with pinocchio's kinematics of the same description
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    gap = np.linalg.norm(data.oMf[robot.frame_id(frame)].translation - target.translation)
    if gap > 10 * position_tolerance:  # pragma: no cover - would mean the two models disagree
        raise RuntimeError(f"mink and pinocchio disagree on {frame!r} by {gap:.2e} m")
    return q
