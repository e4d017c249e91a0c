"""Wrist F/T sensing: the payload-compensated wrench equals the known external wrench."""

import numpy as np
import pytest

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop


def test_payload_of_the_panda_hand():
    panda = robots.load("panda")
    assert panda.payload.mass == pytest.approx(0.73 + 2 * 0.015)
    assert panda.mj_model.body_subtreemass[panda.mj_model.body("panda_link8").id] == pytest.approx(panda.payload.mass)


@pytest.mark.parametrize("moving", [False, True])
def test_estimated_wrench_matches_applied_force(moving):
    """A known force and moment applied to the tool in MuJoCo is recovered from the flange
    sensor after removing the hand's weight (and inertia, while moving)."""
    panda = robots.load("panda")
    tool = tasks.FrameTask("panda_hand_tcp", kp=100.0)
    ctrl = osc.Controller(panda, [tool, tasks.PostureTask(), tasks.TorqueLimit()])
    sim = Simulation(panda, [])
    start = tool.reference
    body = sim.data.body("panda_hand_tcp")
    F = np.array([4.0, -3.0, 6.0])
    Mom = np.array([0.2, 0.1, -0.3])
    w = 2.0

    def hook(t, _c):
        sim.data.xfrc_applied[body.id, :3] = F
        sim.data.xfrc_applied[body.id, 3:] = Mom
        if moving:
            s, c = np.sin(w * t), np.cos(w * t)
            tool.set_position_reference(start.translation + 0.05 * np.array([0.0, s, c - 1.0]),
                                        0.05 * w * np.array([0.0, c, -s]), -0.05 * w * w * np.array([0.0, s, c]))

    got = []

    def record(sim_, res):
        got.append(None if ctrl.rd.wrench is None else ctrl.rd.wrench.copy())
        return {}

    run_closed_loop(sim, ctrl, 1.0, hook=hook, record=record, sensors=Simulation.read_sensors)
    est = np.array(got[200:])
    # body COM of the massless tcp body is its origin: the applied wrench acts there
    assert sim.model.body_ipos[body.id] == pytest.approx(np.zeros(3))
    expected = -np.concatenate([F, Mom])  # robot on environment = − environment on robot
    err = np.abs(est - expected).max(axis=0)
    assert np.all(err[:3] < (0.15 if moving else 0.01)), err
    assert np.all(err[3:] < (0.02 if moving else 1e-3)), err


def test_non_finite_reading_keeps_the_last_wrench():
    panda = robots.load("panda")
    ctrl = osc.Controller(panda, [tasks.PostureTask()])
    q, v = panda.q_home, np.zeros(7)
    ctrl.step(q, v, {"wrench": np.arange(6.0)})
    ctrl.step(q, v, {"wrench": np.full(6, np.nan)})
    np.testing.assert_allclose(ctrl.rd.wrench, np.arange(6.0))
    assert ctrl.rd.wrench_stale == 1
    with pytest.raises(ValueError, match="shape"):
        ctrl.step(q, v, {"wrench": np.zeros(3)})
