"""The compiled core's robot model (osc.RobotData's pass) against pinocchio itself, on every robot of the
catalogue: M, h, frame placements, Jacobians, drifts, velocities, CoM and centroidal terms — with the
lean pass (stacks without CoM / momentum tasks) and with the full one."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _states(robot, n, seed=3):
    m = robot.model
    rng = np.random.default_rng(seed)
    for _ in range(n):
        if robot.floating_base:
            q = pin.randomConfiguration(m, np.full(m.nq, -1.0), np.full(m.nq, 1.0))
            q[7:] = rng.uniform(robot.q_lower, robot.q_upper)
        else:
            q = rng.uniform(robot.q_lower, robot.q_upper)
        yield pin.normalize(m, q), rng.normal(size=m.nv)


@pytest.mark.parametrize("name", ["panda", "ur5", "slider1d", "cartesian2d", "talos", "g1", "go2"])
def test_the_pass_is_pinocchios(name):
    robot = robots.load(name)
    m = robot.model
    d = m.createData()
    rd = osc.RobotData(robot)
    for q, v in _states(robot, 3):
        pin.computeAllTerms(m, d, q, v)
        pin.centerOfMass(m, d, pin.KinematicLevel.ACCELERATION, False)
        dhg = pin.computeCentroidalMomentumTimeVariation(m, d).vector
        rd.update(q, v)
        np.testing.assert_allclose(rd.M, d.M, atol=1e-10)
        np.testing.assert_allclose(rd.h, d.nle + np.asarray(m.damping) * v, atol=1e-10)
        np.testing.assert_allclose(rd.com(), d.com[0], atol=1e-12)
        np.testing.assert_allclose(rd.com_velocity(), d.vcom[0], atol=1e-12)
        np.testing.assert_allclose(rd.com_drift(), d.acom[0], atol=1e-10)
        np.testing.assert_allclose(rd.com_jacobian(), d.Jcom.reshape(3, -1), atol=1e-12)
        np.testing.assert_allclose(rd.centroidal_matrix(), d.Ag.reshape(6, -1), atol=1e-10)
        np.testing.assert_allclose(rd.centroidal_momentum(), d.hg.vector, atol=1e-10)
        np.testing.assert_allclose(rd.centroidal_drift(), dhg, atol=1e-9)
        for fid in range(1, m.nframes, max(1, m.nframes // 7)):
            oMf = pin.updateFramePlacement(m, d, fid)
            got = rd.frame_placement(fid)
            np.testing.assert_allclose(got.rotation, oMf.rotation, atol=1e-12)
            np.testing.assert_allclose(got.translation, oMf.translation, atol=1e-12)
            J = pin.getFrameJacobian(m, d, fid, LWA).reshape(6, -1)
            np.testing.assert_allclose(rd.frame_jacobian(fid), J, atol=1e-12)
            np.testing.assert_allclose(rd.frame_drift(fid), pin.getFrameClassicalAcceleration(m, d, fid, LWA).vector,
                                       atol=1e-10)
            np.testing.assert_allclose(rd.frame_velocity(fid), pin.getFrameVelocity(m, d, fid, LWA).vector, atol=1e-10)


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_the_lean_pass_of_a_tick_is_pinocchios(name):
    """A stack without CoM / momentum tasks runs the lean pass (no CoM terms): M, h and the frames are the
    same, and the CoM terms a user task asks for are computed at the same state on request."""
    robot = robots.load(name)
    m = robot.model
    d = m.createData()
    ctrl = osc.Controller(robot, [tasks.PostureTask(), tasks.TorqueLimit()])
    for q, v in _states(robot, 2, seed=5):
        ctrl.step(q, v)
        pin.computeAllTerms(m, d, q, v)
        rd = ctrl.rd
        np.testing.assert_allclose(rd.M, d.M, atol=1e-10)
        np.testing.assert_allclose(rd.h, d.nle + np.asarray(m.damping) * v, atol=1e-10)
        fid = m.nframes - 1
        np.testing.assert_allclose(rd.frame_jacobian(fid), pin.getFrameJacobian(m, d, fid, LWA).reshape(6, -1),
                                   atol=1e-12)
        np.testing.assert_allclose(rd.com(), d.com[0], atol=1e-12)  # on request after the lean pass
        np.testing.assert_allclose(rd.centroidal_matrix(), d.Ag.reshape(6, -1), atol=1e-10)
        assert rd.q is q and rd.v is v  # the arrays given to step


def test_bad_frame_ids_are_refused():
    rd = osc.RobotData(robots.load("panda"))
    with pytest.raises(IndexError, match="frame id 9999 is not in"):
        rd.frame_jacobian(9999)
    with pytest.raises(IndexError):
        rd.frame_placement(-1)


def test_a_controller_from_a_plain_pinocchio_model():
    model = pin.buildSampleModelManipulator()
    ctrl = osc.Controller(model, [tasks.PostureTask(kp=20.0, weight=1.0), tasks.TorqueLimit()])
    q = pin.neutral(model) + 0.1
    v = np.zeros(model.nv)
    tau, res = ctrl.step(q, v)
    assert res.solved
    d = model.createData()
    np.testing.assert_allclose(tau, pin.rnea(model, d, q, v, res.qdd) + np.asarray(model.damping) * v, atol=1e-8)
