"""Fault injection (osc/validation/faults.py, harness delay, surface removal) does what it says."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc.validation.faults import Push, SensorFaults, with_mass_error
from osc.validation.harness import Log, Simulation, run_closed_loop


def test_sensor_noise_and_dropout():
    slider = robots.load("slider1d")
    sim = Simulation(slider, [])
    faults = SensorFaults(force_std=0.5, dropouts=[(0.010, 0.005)], seed=1)
    clean = sim.read_sensors()["ft_force"]
    noise = np.array([faults(sim)["ft_force"] - clean for _ in range(4000)])
    assert noise.std(axis=0) == pytest.approx([0.5, 0.5, 0.5], rel=0.05)
    assert np.abs(noise.mean(axis=0)).max() < 0.03
    assert faults.dropped == 0
    ctrl = osc.Controller(slider, [tasks.PostureTask(weight=1.0)])
    seen = []
    run_closed_loop(sim, ctrl, 0.02, sensors=faults,
                    record=lambda s, r: seen.append(np.isnan(ctrl.rd.sensors["ft_force"]).all()) or {})
    assert faults.dropped == 5 and sum(seen) == 5
    with pytest.raises(ValueError, match="force_std must be finite and >= 0"):
        SensorFaults(force_std=-1.0)


@pytest.mark.parametrize("part", ["links", "payload"])
@pytest.mark.parametrize("error", [-0.2, 0.2])
def test_mass_error_changes_only_the_controller_model(part, error):
    panda = robots.load("panda")
    wrong = with_mass_error(panda, error, part)
    m_true = sum(panda.model.inertias[i].mass for i in range(1, panda.model.njoints))
    m_wrong = sum(wrong.model.inertias[i].mass for i in range(1, panda.model.njoints))
    m_p = panda.payload.mass
    if part == "links":
        assert m_wrong == pytest.approx((1 + error) * m_true)
    else:
        assert m_wrong == pytest.approx(m_true + error * m_p)
        # only the last joint's body (which carries the hand) changed
        for i in range(1, 7):
            assert wrong.model.inertias[i] == panda.model.inertias[i]
        # the hand's weight as the sensor sees it: the joint-7 body's gravity wrench moves with it
        g_true = pin.computeGeneralizedGravity(panda.model, panda.model.createData(), panda.q_home)
        g_wrong = pin.computeGeneralizedGravity(wrong.model, wrong.model.createData(), panda.q_home)
        assert not np.allclose(g_true, g_wrong)
    assert wrong.payload.mass == pytest.approx((1 + error) * m_p)
    assert panda.payload.mass == m_p                        # the original is untouched
    assert wrong.urdf == panda.urdf                          # MuJoCo still simulates the true robot
    with pytest.raises(ValueError, match="mass error must be finite and > -1"):
        with_mass_error(panda, -1.0)


def test_actuation_delay_applies_older_torques():
    slider = robots.load("slider1d")
    sim = Simulation(slider, [])
    post = tasks.PostureTask(kp=400.0, weight=1.0, reference=[0.05])
    ctrl = osc.Controller(slider, [post, tasks.TorqueLimit()])
    def rec(s, _r):  # what the motor held during the last tick
        return {"ctrl": s.data.ctrl.copy()}

    log = run_closed_loop(sim, ctrl, 0.02, record=rec, delay=2)
    applied = log.extra["ctrl"][:, 0]
    np.testing.assert_array_equal(applied[3:], log.tau[:-3, 0])   # tick k held τ_{k−1−2}
    np.testing.assert_array_equal(applied[1:3], log.tau[[0, 0], 0])
    with pytest.raises(ValueError, match="delay must be a whole number"):
        run_closed_loop(sim, ctrl, 0.01, delay=-1)


def test_push_and_surface_removal(tmp_path):
    slider = robots.load("slider1d")
    wall = robots.wall(0.0, stiffness=1e4, damping=200.0)   # critically damped (1 kg): settles in ≈ 0.05 s
    sim = Simulation(slider, [wall], q0=[0.0])
    push = Push("tool", (5.0, 0.0, 0.0), start=0.0, duration=0.3)
    post = tasks.PostureTask(kp=0.0, kd=0.0, weight=1.0)     # gravity/Coriolis compensation only
    ctrl = osc.Controller(slider, [post])

    def hook(t, _c):
        push.apply(sim, t)
        if t >= 0.3 and sim.model.geom_contype[wall.geom_id]:
            wall.set_enabled(sim.model, False)

    log = run_closed_loop(sim, ctrl, 0.4, hook=hook)
    f = log.surface_force[:, 0]
    assert f[150:300].mean() == pytest.approx(5.0, rel=0.02)   # the push is felt by the wall
    assert np.all(f[310:] == 0.0)                              # then the wall is gone
    assert np.all(sim.data.xfrc_applied == 0.0)                 # and the push removed itself
    path = tmp_path / "log.npz"
    log.save(str(path))
    back = Log.load(str(path))
    np.testing.assert_array_equal(back.fallback, log.fallback)
    assert back.fallback.dtype.kind == "i" and not back.clipped.any()
