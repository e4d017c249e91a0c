"""The generalised-momentum disturbance observer (``Controller(disturbance_observer=K_O)``), checked in
MuJoCo against what it must estimate: a known constant joint torque (within 2 % after its settling time, with
the observer's first-order step response), nothing during a free motion of the exact model (the Ṁ v term), a
force the wrist sensor measures left alone, and the model's mass error of a standing humanoid."""

import numpy as np
import pytest

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop

K_O = 50.0  # [1/s]


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _held(panda, **kw):
    return osc.Controller(panda, [tasks.PostureTask(kp=100.0), tasks.TorqueLimit()], disturbance_observer=K_O, **kw)


def _record(ctrl):
    return lambda _sim, _res: {"r": ctrl.disturbance.copy()}


def test_a_constant_joint_torque_is_estimated_with_the_observers_time_constant(panda):
    ctrl = _held(panda)
    sim = Simulation(panda, [])
    dof, t0, d = sim.mj.dof_adr[1], 0.2, 5.0

    def hook(t, _c):
        sim.data.qfrc_applied[dof] = d if t >= t0 else 0.0

    log = run_closed_loop(sim, ctrl, 0.5, hook=hook, record=_record(ctrl))
    r, t = log.extra["r"], log.t
    assert np.max(np.abs(r[t < t0])) < 1e-6  # nothing before the push: the exact model
    settled = t >= t0 + 4.0 / K_O
    np.testing.assert_allclose(r[settled, 1], d, rtol=0.02)
    assert np.max(np.abs(np.delete(r[settled], 1, axis=1))) < 0.02 * d  # the other joints see nothing
    # the step response d (1 − e^{−K_O (t − t0)}): the torque applied over [t0, t0 + dt] is seen at t0 + dt
    rise = (t > t0) & (t < t0 + 3.0 / K_O)
    expected = d * (1.0 - np.exp(-K_O * (t[rise] - t0)))
    np.testing.assert_allclose(r[rise, 1], expected, atol=0.03 * d)


def test_the_estimate_is_compensated_by_the_torque(panda):
    """With the observer, the held posture returns to its reference under a constant joint torque; without it
    the posture PD keeps a steady error d / K_P."""
    errors = {}
    for observer in (None, K_O):
        ctrl = osc.Controller(panda, [tasks.PostureTask(kp=100.0), tasks.TorqueLimit()], disturbance_observer=observer)
        sim = Simulation(panda, [])
        dof = sim.mj.dof_adr[3]

        def hook(t, _c, sim=sim, dof=dof):
            sim.data.qfrc_applied[dof] = 3.0

        log = run_closed_loop(sim, ctrl, 0.6, hook=hook)
        errors[observer] = abs(log.q[-1, 3] - panda.q_home[3])
    assert errors[None] > 1e-3 and errors[K_O] < 0.02 * errors[None], errors


def test_a_free_motion_of_the_exact_model_is_no_disturbance(panda):
    """The tool sweeps a 10 cm circle at 0.5 Hz: Coriolis terms of the motion enter through Ṁ v; a wrong sign or
    a missing term would show as an estimate of the order of the Coriolis torques."""
    ee = tasks.FrameTask(panda.tool_frame, kp=400.0)
    ctrl = osc.Controller(panda, [ee, tasks.PostureTask(weight=1e-3), tasks.TorqueLimit()], disturbance_observer=K_O)
    start = ee.reference.translation.copy()
    w = 2 * np.pi * 0.5

    def hook(t, _c):
        s, c = np.sin(w * t), np.cos(w * t)
        ee.set_position_reference(start + 0.1 * np.array([0.0, s, c - 1.0]), 0.1 * w * np.array([0.0, c, -s]),
                                  -0.1 * w * w * np.array([0.0, s, c]))

    sim = Simulation(panda, [])
    log = run_closed_loop(sim, ctrl, 1.0, hook=hook, record=_record(ctrl))
    r = log.extra["r"][100:]
    assert np.max(np.abs(r)) < 0.05, np.max(np.abs(r))  # N·m, against Coriolis torques of ~1 N·m
    coriolis = np.max(np.abs(log.v[100:])) ** 2  # (the scale of C v for ~1 kg·m² links)
    assert coriolis > 0.1


def test_a_measured_wrench_is_not_taken_for_a_disturbance(panda):
    """A push on the tool, beyond the wrist sensor: the observer uses the measured wrench and leaves it alone,
    so an impedance with force sensing keeps its compliance."""
    imp = tasks.ImpedanceTask(panda.tool_frame, 500.0, damping_ratio=0.7, inertia=2.0)
    ctrl = osc.Controller(panda, [imp, tasks.OrientationTask(panda.tool_frame, kp=400.0),
                                  tasks.PostureTask(weight=1e-4), tasks.TorqueLimit()], disturbance_observer=K_O)
    imp.set_reference(_tool_position(panda))
    sim = Simulation(panda, [])
    body = sim.data.body(panda.tool_frame).id

    def hook(t, _c):
        sim.data.xfrc_applied[body, 0] = 10.0 * min(1.0, t / 0.02)

    log = run_closed_loop(sim, ctrl, 1.0, hook=hook, record=_record(ctrl))
    assert np.max(np.abs(log.extra["r"][-200:])) < 0.5  # N·m: the 10 N push (≈ 5 N·m at the shoulder) is measured
    x = sim.data.body(panda.tool_frame).xpos[0] - _tool_position(panda)[0]
    assert x == pytest.approx(10.0 / 500.0, rel=0.05)  # compliant: F / K_P


def _tool_position(panda):
    import pinocchio as pin

    data = panda.model.createData()
    pin.framesForwardKinematics(panda.model, data, panda.q_home)
    return data.oMf[panda.frame_id(panda.tool_frame)].translation.copy()


def test_the_observer_is_checked_and_reset(panda):
    with pytest.raises(ValueError, match="disturbance_observer must be None or a gain K_O finite and > 0"):
        osc.Controller(panda, [tasks.PostureTask()], disturbance_observer=-1.0)
    ctrl = _held(panda)
    q, v = panda.q_home, np.zeros(7)
    ctrl.step(q, v, t=0.0)
    ctrl.step(q, np.full(7, 0.1), t=0.001)  # a velocity the held torques did not cause: a disturbance
    assert np.max(np.abs(ctrl.disturbance)) > 0
    ctrl.reset()
    assert np.all(ctrl.disturbance == 0)
    assert np.all(osc.Controller(panda, [tasks.PostureTask()]).disturbance == 0)  # no observer: zeros


@pytest.mark.slow
@pytest.mark.parametrize("error", [-0.2, 0.2])
def test_a_standing_humanoid_with_a_wrong_mass_model_holds_its_com(error):
    """Talos with every link mass ±20 % in its model: without the observer the CoM sags by ~Δg / K_P (0.2 m);
    with it, the sway is tracked within the scenario's 5 mm."""
    from osc.validation import scenarios

    res = scenarios.get("talos-stand")({"mass_error": str(error), "observer": "30"})
    assert res.passed, "\n" + res.table()
    res0 = scenarios.get("talos-stand")({"mass_error": str(error)})
    assert res0.metrics["com_rms"].measured > 10 * res.metrics["com_rms"].measured


@pytest.mark.slow
@pytest.mark.parametrize("name,metric", [("g1-stand", "com_rms"), ("go2-stand", "com_rms"), ("panda-reach", "pos_rms")])
@pytest.mark.parametrize("error", ["-0.2", "0.2"])
def test_the_scenarios_hold_up_with_a_wrong_mass_model(name, metric, error):
    """The model-error knob of every scenario with the observer on: the metrics pass (com_rms < 5 mm,
    pos_rms < 2 mm); without the observer they fail by 10–200×."""
    from osc.validation import scenarios

    res = scenarios.get(name)({"mass_error": error, "observer": "30"})
    assert res.passed, "\n" + res.table()


@pytest.mark.slow
def test_a_wrong_payload_mass_is_tared_before_the_contact():
    """A payload 20 % heavier in the model biases the compensated F/T reading by 0.2 m_p g ≈ 1.5 N: the force
    task's tare at the start of its search takes it off (force_rms < 0.5 N); without the tare the wipe
    regulates the biased force."""
    from osc.validation import scenarios

    sc = scenarios.get("panda-wipe")
    tared = sc({"payload_error": "0.2"})
    assert tared.passed, "\n" + tared.table()
    untared = sc({"payload_error": "0.2", "tare": "0"})
    assert untared.metrics["force_rms"].measured > 1.0 > 20 * tared.metrics["force_rms"].measured
