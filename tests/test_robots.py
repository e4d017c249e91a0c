"""One description → pinocchio and MuJoCo: same dynamics, joint order, actuators."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import robots

ALL = ["panda", "ur5", "slider1d", "cartesian2d"]


@pytest.fixture(scope="module", params=ALL)
def robot(request):
    return robots.load(request.param)


def test_catalogue_lists_the_issue_robots():
    assert set(ALL) <= set(robots.available())


def test_mass_matrix_and_bias_agree_with_mujoco(robot):
    """M(q) and h(q, v) of pinocchio and MuJoCo agree to 1e-8 at 20 random states."""
    mj = robot.build_mujoco()
    data = mj.make_data()
    pdata = robot.model.createData()
    rng = np.random.default_rng(42)
    M_mj = np.zeros((mj.model.nv, mj.model.nv))
    worst_M = worst_h = 0.0
    for _ in range(20):
        q = robot.random_configuration(rng)
        v = rng.normal(scale=2.0, size=robot.nv)
        mj.set_state(data, q, v)
        mujoco.mj_fullM(mj.model, data, M_mj)
        M = pin.crba(robot.model, pdata, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.rnea(robot.model, pdata, q, v, np.zeros(robot.nv))
        idx = mj.dof_adr
        worst_M = max(worst_M, np.abs(M_mj[np.ix_(idx, idx)] - M).max())
        worst_h = max(worst_h, np.abs(data.qfrc_bias[idx] - h).max())
    assert worst_M < 1e-8
    assert worst_h < 1e-8


def test_joint_order_and_actuators(robot):
    m = robot.mj_model
    names = [m.joint(i).name for i in range(m.njnt)]
    assert names == robot.joint_names
    assert m.nu == robot.na
    for i, (jname, effort) in enumerate(zip(robot.actuated_joints, robot.effort_limit)):
        act = m.actuator(f"{jname}_motor")
        assert m.actuator_trnid[act.id, 0] == mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jname)
        np.testing.assert_allclose(m.actuator_ctrlrange[act.id], [-effort, effort])
        assert m.actuator_gainprm[act.id, 0] == 1.0 and np.all(m.actuator_biasprm[act.id] == 0)


def test_torque_command_reaches_the_joint(robot):
    """ctrl = τ is exactly the generalised actuator force in MuJoCo."""
    mj = robot.build_mujoco()
    data = mj.make_data()
    mj.set_state(data, robot.q_home)
    tau = 0.1 * robot.effort_limit * np.linspace(-1, 1, robot.na)
    mj.set_torque(data, tau)
    mujoco.mj_forward(mj.model, data)
    np.testing.assert_allclose(data.qfrc_actuator[mj.dof_adr], tau, atol=1e-12)


def test_panda_has_seven_joints_and_fingers_fixed():
    panda = robots.load("panda")
    assert panda.nv == 7 and panda.na == 7
    assert not any("finger" in j for j in panda.joint_names)
    np.testing.assert_allclose(panda.effort_limit, [87, 87, 87, 87, 12, 12, 12])
    assert panda.model.existFrame("panda_hand_tcp")


def test_cartesian2d_matches_seed_dynamics():
    """Seed 001: M = diag(m1, m1 + m2) in (q1, q2) order, gravity (m1 + m2) g on q2."""
    r = robots.load("cartesian2d", m1=1.5, m2=0.5)
    data = r.model.createData()
    q = np.array([0.3, -0.2])
    M = pin.crba(r.model, data, q)
    i1, i2 = r.joint_index("q1"), r.joint_index("q2")
    assert M[i1, i1] == pytest.approx(1.5)
    assert M[i2, i2] == pytest.approx(2.0)
    assert M[i1, i2] == pytest.approx(0.0)
    g = pin.computeGeneralizedGravity(r.model, data, q)
    assert g[i2] == pytest.approx(2.0 * 9.81, rel=1e-3)
    assert g[i1] == pytest.approx(0.0)


def test_slider1d_mass_parameter():
    r = robots.load("slider1d", mass=2.5)
    M = pin.crba(r.model, r.model.createData(), np.zeros(1))
    assert M[0, 0] == pytest.approx(2.5)
    with pytest.raises(ValueError, match="mass"):
        robots.load("slider1d", mass=-1.0)


def test_unknown_names_give_close_matches():
    with pytest.raises(KeyError, match="panda"):
        robots.load("pandaa")
    panda = robots.load("panda")
    with pytest.raises(KeyError, match="panda_hand_tcp"):
        panda.frame_id("panda_hand_tc")
    with pytest.raises(TypeError, match="robot 'ur5' takes no parameter"):
        robots.load("ur5", mass=1.0)


def test_scenes_do_not_leak_between_models():
    r = robots.load("slider1d")
    with_wall = r.build_mujoco([robots.wall(0.1, stiffness=1e3)])
    plain = r.build_mujoco()
    assert with_wall.model.njnt == plain.model.njnt + 1
    assert r.mj_model.njnt == 1
