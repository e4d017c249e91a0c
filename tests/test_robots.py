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


# ---------------------------------------------------------------- floating base
FLOATING = ["talos", "g1", "go2"]


@pytest.fixture(scope="module", params=FLOATING)
def floating(request):
    return robots.load(request.param)


def _velocity_map(q):
    """T with v_mujoco = T v_pinocchio (free-flyer linear velocity: base frame → world)."""
    T = np.eye(len(q) - 1)
    T[:3, :3] = pin.Quaternion(q[3:7]).toRotationMatrix()
    return T


def test_floating_state_round_trip(floating):
    """pinocchio (x, y, z, w) quaternion / base-frame velocity ↔ MuJoCo (w, x, y, z) / world velocity."""
    mj = floating.build_mujoco()
    data = mj.make_data()
    rng = np.random.default_rng(1)
    q = floating.random_configuration(rng)
    v = rng.normal(size=floating.nv)
    mj.set_state(data, q, v)
    a = mj.qpos_adr
    np.testing.assert_allclose(data.qpos[a[3:7]], [q[6], q[3], q[4], q[5]])
    np.testing.assert_allclose(data.qvel[mj.dof_adr[:3]], _velocity_map(q)[:3, :3] @ v[:3], atol=1e-14)
    q2, v2 = mj.get_state(data)
    np.testing.assert_allclose(q2, q, atol=1e-14)
    np.testing.assert_allclose(v2, v, atol=1e-13)


def test_floating_dynamics_agree_with_mujoco(floating):
    """M_pin = Tᵀ M_mj T, and forward dynamics (aba vs mj_forward) agree at random states."""
    mj = floating.build_mujoco()
    data = mj.make_data()
    pdata = floating.model.createData()
    rng = np.random.default_rng(7)
    M_mj = np.zeros((mj.model.nv, mj.model.nv))
    idx = mj.dof_adr
    worst_M = worst_a = 0.0
    for _ in range(10):
        q = floating.random_configuration(rng)
        q[2] += 10.0  # far above anything
        v = rng.normal(size=floating.nv)
        tau = np.clip(rng.normal(size=floating.na), -floating.effort_limit, floating.effort_limit)
        mj.set_state(data, q, v)
        mj.set_torque(data, tau)
        mujoco.mj_forward(mj.model, data)
        assert data.ncon == 0 and data.nefc == 0
        mujoco.mj_fullM(mj.model, data, M_mj)
        T = _velocity_map(q)
        M = pin.crba(floating.model, pdata, q)
        M = np.triu(M) + np.triu(M, 1).T
        worst_M = max(worst_M, np.abs(T.T @ M_mj[np.ix_(idx, idx)] @ T - M).max())
        a = pin.aba(floating.model, pdata, q, v, floating.selection.T @ tau - floating.model.damping * v)
        # MuJoCo's linear acceleration is d/dt of the world-frame velocity: R (a_lin + ω × v_lin)
        a_mj = data.qacc[idx].copy()
        a_lin = a[:3] + np.array(pin.skew(v[3:6]) @ v[:3])
        a_mj[:3] = T[:3, :3].T @ a_mj[:3]
        worst_a = max(worst_a, np.abs(a_mj - np.concatenate([a_lin, a[3:]])).max())
    assert worst_M < 1e-8
    assert worst_a < 1e-6


def test_floating_robots_stand_on_their_feet(floating):
    """At q_home the feet touch the ground z = 0 (soles flat), and the actuators are the joints."""
    assert floating.floating_base and floating.nv == floating.na + 6 and floating.nq == floating.nv + 1
    data = floating.model.createData()
    pin.framesForwardKinematics(floating.model, data, floating.q_home)
    for foot in floating.feet:
        M = data.oMf[floating.frame_id(foot.frame)]
        assert abs(M.translation[2] - foot.radius) < 1e-3  # sole on the floor / sphere touching it
        if foot.kind == "surface":
            assert M.rotation[2, 2] > 0.999
    m = floating.mj_model
    assert m.nu == floating.na
    assert m.jnt_type[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")] == mujoco.mjtJoint.mjJNT_FREE
