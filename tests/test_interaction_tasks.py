"""Interaction tasks: closed-form closed loops in MuJoCo and clear errors."""

import numpy as np
import pytest

import osc
import robots
import tasks
from osc.validation.harness import Simulation, run_closed_loop


def test_joint_impedance_static_deflection_matches_stiffness():
    """Seed 002: M ë + K_D ė + K_P e = τ_ext → a constant joint torque τ_ext deflects by τ_ext / K_P."""
    panda = robots.load("panda")
    K = np.array([200.0, 200.0, 150.0, 150.0, 50.0, 50.0, 20.0])
    task = tasks.JointImpedanceTask(stiffness=K, damping=np.sqrt(K), weight=1.0)
    ctrl = osc.Controller(panda, [task, tasks.TorqueLimit()])
    sim = Simulation(panda, [])
    tau_ext = np.array([2.0, -3.0, 1.0, 2.0, 0.5, -0.5, 0.2])

    def hook(t, _c):
        sim.data.qfrc_applied[sim.mj.dof_adr] = tau_ext

    log = run_closed_loop(sim, ctrl, 2.0, hook=hook)
    # a TorqueLimit in the stack: the QP's own τ stays inside the limits (nothing for the final clamp)
    assert not log.clipped.any() and np.max(log.torque_ratio) <= 1.0 + 1e-6
    dq = log.q[-1] - panda.q_home
    np.testing.assert_allclose(dq, tau_ext / K, rtol=0.01, atol=1e-5)


def test_force_task_without_wrench_is_a_clear_error():
    panda = robots.load("panda")
    ctrl = osc.Controller(panda, [tasks.ForceTask("panda_hand_tcp"), tasks.PostureTask()])
    with pytest.raises(ValueError, match="needs the measured wrench"):
        ctrl.step(panda.q_home, np.zeros(7))


@pytest.mark.parametrize("kwargs,match", [
    ({"law": "pid"}, "law must be one of"),
    ({"law": "fe"}, "needs the environment stiffness"),
    ({"direction": (0, 0, 0)}, "direction must be non-zero"),
    ({"kp": -1.0}, "kp must be finite and >= 0"),
])
def test_force_task_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tasks.ForceTask("panda_hand_tcp", **kwargs)


def test_impedance_task_bad_parameters():
    with pytest.raises(ValueError, match="not both"):
        tasks.ImpedanceTask("panda_hand_tcp", 100.0, damping=10.0, damping_ratio=0.7)
    with pytest.raises(ValueError, match="inertia must be > 0"):
        tasks.ImpedanceTask("panda_hand_tcp", 100.0, inertia=0.0)
    with pytest.raises(ValueError, match="axes"):
        tasks.ImpedanceTask("panda_hand_tcp", 100.0, axes=(0, 3))
    with pytest.raises(ValueError, match="no inertia shaping"):
        tasks.StiffnessTask("panda_hand_tcp", 100.0, inertia=1.0)


def test_stiffness_task_is_the_seed_law_on_the_slider():
    """τ = k_p (x_d − x) − k_v ẋ exactly (J = 1, no gravity or Coriolis along the joint)."""
    r = robots.load("slider1d", mass=2.0)
    task = tasks.StiffnessTask("tool", 50.0, damping=7.0, axes=(0,))
    task.set_reference([0.3, 0.0, 0.0])
    ctrl = osc.Controller(r, [task])
    for x, v in [(0.0, 0.0), (0.1, 0.5), (-0.2, -1.0)]:
        tau, res = ctrl.step(np.array([x]), np.array([v]))
        assert tau[0] == pytest.approx(50.0 * (0.3 - x) - 7.0 * v, abs=1e-6)
