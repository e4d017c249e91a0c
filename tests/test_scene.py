"""The compliant surfaces obey f = k_e (x − x_e) in MuJoCo's steady state, measured, within 1 %."""

import mujoco
import numpy as np
import pytest

import robots


def _settle_against(mj, surface, tool_body, direction, push, steps=6000, kp=400.0):
    """PD on the joints (plain joint-space spring, no model of the wall) pushing the tool along
    ``direction`` towards a point ``push`` metres beyond the rest surface; returns (x − x_e, f)."""
    data = mj.make_data()
    robot = mj.robot
    q = np.zeros(robot.nq)
    mj.set_state(data, q)
    # joint-space target: tool position target projected on the prismatic axes
    target = np.asarray(surface.position) + push * np.asarray(direction)
    kd = 2.0 * np.sqrt(kp) * 2.0
    import pinocchio as pin

    pdata = robot.model.createData()
    for _ in range(steps):
        q, v = mj.get_state(data)
        pin.computeAllTerms(robot.model, pdata, q, v)
        pin.updateFramePlacements(robot.model, pdata)
        fid = robot.frame_id(robot.tool_frame)
        J = pin.getFrameJacobian(robot.model, pdata, fid, pin.LOCAL_WORLD_ALIGNED).reshape(6, robot.nv)[:3]
        p = pdata.oMf[fid].translation
        f_cmd = kp * (target - p) - kd * (J @ v)
        tau = J.T @ f_cmd + pdata.nle  # stiffness control + gravity compensation
        mj.set_torque(data, tau)
        mujoco.mj_step(mj.model, data)
    tool = data.body(tool_body).xpos.copy()
    return surface.penetration(tool), surface.normal_force(mj.model, data), surface.plate_displacement(data)


@pytest.mark.parametrize("k_e", [1e3, 2e4, 1e5])
def test_wall_force_law_slider(k_e):
    r = robots.load("slider1d")
    wall = robots.wall(0.1, stiffness=k_e, damping=0.0)
    mj = r.build_mujoco([wall])
    pen, f, _ = _settle_against(mj, wall, "tool", (1.0, 0.0, 0.0), push=0.05)
    assert pen > 0 and f > 1.0
    assert f == pytest.approx(k_e * pen, rel=0.01)


def test_slanted_plane_force_law_cartesian2d():
    """Seed 001's 45° surface: normal force along u = (x − z)/√2."""
    r = robots.load("cartesian2d")
    k_e = 1000.0
    plane = robots.slanted_plane((0.5, 0.0, 0.0), np.pi / 4, stiffness=k_e)
    mj = r.build_mujoco([plane])
    u = -np.asarray(plane.unit_normal)
    np.testing.assert_allclose(u, [1 / np.sqrt(2), 0, -1 / np.sqrt(2)], atol=1e-12)
    pen, f, _ = _settle_against(mj, plane, "tool", u, push=0.01)
    assert pen > 0
    assert f == pytest.approx(k_e * pen, rel=0.01)


def test_no_force_before_contact():
    r = robots.load("slider1d")
    wall = robots.wall(0.1, stiffness=1e3)
    mj = r.build_mujoco([wall])
    pen, f, _ = _settle_against(mj, wall, "tool", (1.0, 0.0, 0.0), push=-0.03)
    assert pen < 0
    assert f == 0.0


def test_bad_surface_parameters():
    with pytest.raises(ValueError, match="stiffness"):
        robots.wall(0.1, stiffness=-5.0)
    with pytest.raises(ValueError, match="normal"):
        robots.CompliantSurface(position=(0, 0, 0), normal=(0, 0, 0), stiffness=1e3)
    with pytest.raises(ValueError, match="damping"):
        robots.table(0.2, stiffness=1e3, damping=float("nan"))


def test_coulomb_friction_model_opposes_sliding_and_keeps_the_contact():
    """The scene's friction: |F_t| = μ N against the sliding direction, steady normal force."""
    import osc
    import tasks
    from osc.validation.harness import Simulation, run_closed_loop

    r = robots.load("cartesian2d")
    mu = 0.3
    table = robots.table(0.0, center=(0.0, 0.0), stiffness=5000.0, friction=mu, size=(2.0, 2.0))
    task = tasks.StiffnessTask("tool", [200.0, 200.0], damping=[40.0, 40.0], axes=(0, 2))
    ctrl = osc.Controller(r, [task])
    q0 = np.zeros(2)
    q0[r.joint_index("q2")] = 0.005
    sim = Simulation(r, [table], q0=q0)

    def hook(t, _c):  # slide along +x at 0.2 m/s while pressing 10 N
        task.set_reference([0.2 * t, 0.0, -0.05], [0.2, 0.0, 0.0])

    log = run_closed_loop(sim, ctrl, 1.0, hook=hook)
    f = log.surface_force[300:, 0]
    assert f.min() > 0                                            # never lost
    assert np.max(np.abs(np.diff(f))) < 0.2                       # no chatter (MuJoCo friction: jumps of ~10 N)
    ix = sim.model.body("tool").id
    Fx = sim._xfrc_friction[ix, 0]
    assert Fx == pytest.approx(-mu * f[-1], rel=0.02)             # opposes the +x motion, μN
    frictionless = robots.table(0.0, stiffness=5000.0, friction=0.3, friction_model="mujoco")
    assert not frictionless.applies_friction
