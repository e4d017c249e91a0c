"""The CoM-offset estimate from the measured contact wrench (``Controller(com_offset_filter=T)``): its
closed form (the CoM on the line of action of the contact force, first-order low-pass of time constant T),
what it holds, its checks, MuJoCo's measured feet wrench against MuJoCo's own CoM, and a standing robot
whose model has every link CoM 1 cm off."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc.validation.harness import Simulation

T = 0.05  # [s]


@pytest.fixture(scope="module")
def go2():
    return robots.load("go2")


def _controller(robot, **kw):
    from osc.validation.scenarios.whole_body import foot_contacts

    contacts = foot_contacts(robot, mu=0.8, f_min=1.0, f_max=200.0, kp=0.0)
    com = tasks.CoMTask(kp=10.0)
    return osc.Controller(robot, [*contacts, com, tasks.PostureTask(kp=10.0)], com_offset_filter=T, **kw), com


def _model_com(robot, q):
    return pin.centerOfMass(robot.model, robot.model.createData(), q)


def _wrench(c, f):
    """The contact wrench [f; n_O] whose line of action passes through c."""
    return np.concatenate([f, np.cross(c, f)])


def test_the_offset_follows_the_line_of_action_with_a_first_order_lag(go2):
    ctrl, com = _controller(go2)
    q, v = go2.q_home, np.zeros(go2.nv)
    c = _model_com(go2, q)
    com.set_reference(c)
    delta = np.array([0.012, -0.005, 0.0])
    f = np.array([3.0, -2.0, go2.mass * 9.81])  # a horizontal push in f: the line is taken at the CoM height
    a = min(1.0, ctrl.dt / T)
    for k in range(1, 201):
        _tau, res = ctrl.step(q, v, {"contact_wrench": _wrench(c + delta, f)})
        if k in (1, 10, 200):
            np.testing.assert_allclose(ctrl.com_offset, delta * (1 - (1 - a) ** k), atol=1e-9)
    # the CoM task regulates the corrected CoM: its error is c_ref − (c_model + δ)
    np.testing.assert_allclose(res.task_errors[com.name], -ctrl.com_offset, atol=1e-9)


def test_a_point_on_the_line_above_or_below_the_com_gives_the_same_offset(go2):
    """Any point of the line of action gives the same wrench: the estimate takes the line at the model CoM's
    height (z is not observable this way)."""
    ctrl, _ = _controller(go2)
    q, v = go2.q_home, np.zeros(go2.nv)
    c = _model_com(go2, q)
    f = np.array([0.0, 0.0, go2.mass * 9.81])
    for _ in range(1000):  # (1 − Δt/T)^1000 ≈ 2e-9
        ctrl.step(q, v, {"contact_wrench": _wrench(c + np.array([0.01, 0.02, -0.2]), f)})
    np.testing.assert_allclose(ctrl.com_offset, [0.01, 0.02, 0.0], atol=1e-6)


def test_the_estimate_is_held_without_support_or_reading(go2):
    ctrl, _ = _controller(go2)
    q, v = go2.q_home, np.zeros(go2.nv)
    c = _model_com(go2, q)
    weight = go2.mass * 9.81
    for _ in range(300):
        ctrl.step(q, v, {"contact_wrench": _wrench(c + [0.01, 0, 0], [0, 0, weight])})
    held = ctrl.com_offset.copy()
    ctrl.step(q, v, {"contact_wrench": _wrench(c + [0.05, 0, 0], [0, 0, 0.4 * weight])})  # < half the weight
    ctrl.step(q, v, {"contact_wrench": np.full(6, np.nan)})  # a dropout
    ctrl.step(q, v, None)  # no reading
    ctrl.step(q, v, {})
    np.testing.assert_array_equal(ctrl.com_offset, held)
    ctrl.reset()
    ctrl.step(q, v)
    np.testing.assert_array_equal(ctrl.com_offset, 0.0)


def test_the_estimator_is_checked(go2):
    from osc.validation.scenarios.whole_body import foot_contacts

    def stack():
        return [*foot_contacts(go2, mu=0.8, f_min=1.0, f_max=200.0, kp=0.0), tasks.CoMTask()]

    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match=r"com_offset_filter must be None or a time constant .* got"):
            osc.Controller(go2, stack(), com_offset_filter=bad)
    ctrl = osc.Controller(go2, stack(), com_offset_filter=T)
    with pytest.raises(ValueError, match=r"sensors\['contact_wrench'\] must have shape \(6,\), got \(3,\)"):
        ctrl.step(go2.q_home, np.zeros(go2.nv), {"contact_wrench": np.zeros(3)})
    assert np.all(osc.Controller(go2, stack()).com_offset == 0)  # no estimator: zeros


def test_the_simulated_feet_wrench_puts_the_com_where_mujoco_has_it():
    """MuJoCo's contact forces on a robot standing still: the total is its weight, and the line of action
    passes through MuJoCo's own CoM (the oracle)."""
    from osc.validation import scenarios

    sc = scenarios.get("go2-stand")
    st = sc.setup(sc.resolve({"amplitude": "0"}), 0.6)  # no sway: at rest
    st.run(0.6)
    sim: Simulation = st.sim
    w = sim.contact_wrench()
    import mujoco

    root = sim.model.jnt_bodyid[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")]
    c = sim.data.subtree_com[root]
    np.testing.assert_allclose(w[:3], [0.0, 0.0, st.robot.mass * 9.81], atol=0.02 * st.robot.mass * 9.81)
    line = np.array([(c[2] * w[0] - w[4]) / w[2], (w[3] + c[2] * w[1]) / w[2]])
    np.testing.assert_allclose(line, c[:2], atol=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["talos-stand", "go2-stand"])
def test_a_standing_robot_with_every_link_com_off_holds_its_true_com(name):
    """Every link CoM 1 cm off in the model: without the estimate the true CoM sits ~1 cm off its reference
    (com_rms ≈ 9 mm: neither the encoders nor the observer see it); with the feet's measured wrench it is
    tracked within the scenario's 5 mm."""
    from osc.validation import scenarios

    sc = scenarios.get(name)
    res = sc({"com_error": "0.01", "observer": "30", "com_filter": "0.2"})
    assert res.passed, "\n" + res.table()
    blind = sc({"com_error": "0.01", "observer": "30"})
    assert blind.metrics["com_rms"].measured > 2 * res.metrics["com_rms"].measured
