"""Floating-base whole-body control: the base Newton–Euler rows of the formulation, posture and
limits on the joints only, and the closed-loop stand scenarios (the CoM, momentum and contact rows
against finite differences are in tests/test_task_rows.py)."""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc.validation import scenarios


@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


def _state(robot, seed=0):
    rng = np.random.default_rng(seed)
    q = robot.q_home.copy()
    q[robot.q_joints] += rng.uniform(-0.1, 0.1, robot.na)
    q[robot.q_joints] = np.clip(q[robot.q_joints], robot.q_lower, robot.q_upper)
    return q, rng.normal(scale=0.5, size=robot.nv)


def _balance(robot):
    p = scenarios.get("talos-stand").resolve()
    from osc.validation.scenarios.whole_body import balance_stack

    *_, stack = balance_stack(robot, p)
    return stack


@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_floating_base_dynamics_hold(talos, formulation):
    """The solution satisfies the whole M q̈ + h = Sᵀ τ + J_cᵀ λ, base rows included, and the
    feet do not accelerate (rigid contacts), for both formulations."""
    ctrl = osc.Controller(talos, _balance(talos), formulation=formulation)
    data = talos.model.createData()
    for seed in range(3):
        q, v = _state(talos, seed)
        v *= 0.1
        tau, res = ctrl.step(q, v)
        assert res.solved, res.solver_status
        rhs = talos.selection.T @ tau
        for c in ctrl.contacts:
            rhs += c.jacobian(ctrl.rd).T @ res.lam[c.lam_slice]
        lhs = pin.rnea(talos.model, data, q, v, res.qdd) + talos.model.damping * v
        np.testing.assert_allclose(lhs, rhs, atol=1e-5)
        for task in ctrl.tasks:
            if task.name.endswith(":motion"):
                np.testing.assert_allclose(task.A_qdd @ res.qdd, task.b, atol=1e-6)


@pytest.mark.parametrize("solver,tol", [("daqp", 1e-5), ("proxsuite", 1e-2)])
def test_reduced_and_full_agree_on_a_floating_base(talos, solver, tol):
    """Same optimum (the ε‖x‖² regularisation differs: full has τ in x, so ε is made negligible).

    An active-set solve (daqp) agrees to 3e-7; ProxSuite at eps_abs = 1e-7 (a residual in its
    equilibrated space) lands within 3e-3 rad/s² of that optimum on this stack.
    """
    a = osc.Controller(talos, _balance(talos), formulation="reduced", regularization=1e-12, solver=solver)
    b = osc.Controller(talos, _balance(talos), formulation="full", regularization=1e-12, solver=solver)
    q, v = _state(talos, 9)
    ta, ra = a.step(q, 0.1 * v)
    tb, rb = b.step(q, 0.1 * v)
    assert ra.solved and rb.solved
    np.testing.assert_allclose(ra.qdd, rb.qdd, atol=tol)
    np.testing.assert_allclose(ta, tb, atol=tol * np.max(np.abs(ta)))


def test_posture_and_limits_act_on_the_joints_only(talos):
    posture = tasks.PostureTask(kp=4.0)
    limit = tasks.JointPositionLimit()
    ctrl = osc.Controller(talos, [posture, limit, tasks.TorqueLimit()])
    assert posture.dim == limit.dim == talos.na
    np.testing.assert_array_equal(posture.A_qdd[:, :6], 0.0)
    q, v = _state(talos, 2)
    ctrl.step(q, v)
    np.testing.assert_allclose(posture.error, talos.q_home[7:] - q[7:])
    # the reference may be the whole configuration, the joints alone, or a dict
    posture.set_reference(talos.q_home)
    posture.set_reference(talos.q_home[7:])
    posture.set_reference({"torso_1_joint": 0.1})
    assert posture.q_ref[talos.joint_index("torso_1_joint")] == 0.1
    with pytest.raises(ValueError, match="shape"):
        posture.set_reference(np.zeros(5))


def test_sole_axes_come_from_the_foot(talos):
    """A sole's CoP bounds use the foot's own x axis: Talos' soles point along world x."""
    c = tasks.SurfaceContact("leg_left_sole_fix_joint", 0.1, 0.065, mu=0.3)
    c.bind(talos, 1e-3)
    np.testing.assert_allclose(c.basis[:, 0], [1.0, 0.0, 0.0], atol=1e-6)
    G = c.cone_rows()
    upper = np.zeros(len(G))
    upper[c.normal_row_index + 1] = 1e4
    ok = np.array([0, 0, 100.0, 6.0, -9.0, 0])     # CoP (9 cm ahead, 6 cm aside) inside 10 × 6.5 cm
    bad = np.array([0, 0, 100.0, 9.0, -6.0, 0])    # CoP 9 cm aside: outside
    assert np.all(G @ ok <= upper + 1e-9)
    assert np.any(G @ bad > upper + 1e-9)


def test_joint_impedance_refuses_a_floating_base(talos):
    with pytest.raises(NotImplementedError, match="floating base"):
        osc.Controller(talos, [tasks.JointImpedanceTask()])


# ----------------------------------------------------------------- closed loop (issue 4)
# (name, overrides, regression bounds {metric: (measured today, bound)} at about 2–3× today's values); specs:
# com_rms 5 mm, foot_slip 1 mm, friction_ok 0.3 (where 0.1 or less today), max_torque_ratio 1; s3: com_err_at_2s
# 2 cm (com_err_max_1to2s, 9 mm, is within 3× of its spec)
STANDS = [
    ("talos-stand", {}, {"com_rms": (7.59e-4, 2e-3), "foot_slip": (6.03e-5, 2e-4), "max_torque_ratio": (0.313, 0.8)}),
    ("talos-stand", {"amplitude": "0.02", "frequency": "0.25", "formulation": "full"},
     {"com_rms": (5.19e-4, 1.5e-3), "foot_slip": (1.12e-5, 3e-5), "friction_ok": (3.59e-2, 0.1),
      "max_torque_ratio": (0.263, 0.7)}),
    ("g1-stand", {}, {"com_rms": (1.15e-3, 3e-3), "foot_slip": (8.37e-5, 2.5e-4), "friction_ok": (8.35e-2, 0.2),
                      "max_torque_ratio": (0.169, 0.5)}),
    ("g1-stand", {"amplitude": "0.02", "kp_com": "20"},
     {"com_rms": (6.87e-4, 2e-3), "foot_slip": (4.75e-5, 1.2e-4), "friction_ok": (4.03e-2, 0.12),
      "max_torque_ratio": (0.146, 0.4)}),
    ("go2-stand", {}, {"com_rms": (1.47e-3, 4e-3), "foot_slip": (1.15e-4, 3e-4), "friction_ok": (4.77e-2, 0.12),
                       "max_torque_ratio": (0.18, 0.5)}),
    ("go2-stand", {"amplitude": "0.02", "frequency": "1.0"},
     {"com_rms": (9.88e-4, 2.5e-3), "foot_slip": (1.64e-4, 5e-4), "max_torque_ratio": (0.186, 0.5)}),
    ("s3", {}, {"com_err_at_2s": (8.98e-4, 2.5e-3), "foot_slip": (2.47e-5, 7e-5), "max_torque_ratio": (0.277, 0.7)}),
]


@pytest.mark.slow
@pytest.mark.parametrize("name,overrides,bounds", STANDS, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(STANDS)])
def test_stand_scenarios(name, overrides, bounds):
    from test_scenarios import _inside_the_limits_before_the_clamp, _near_today

    r = scenarios.get(name)(overrides)
    assert r.passed, "\n" + r.table()
    assert r.info["all_solved"]
    _inside_the_limits_before_the_clamp(r)
    _near_today(r, bounds)


@pytest.mark.slow
def test_talos_stand_fails_when_it_should():
    """A 2 Hz sway asks for c̈ ≈ 4.7 m/s², whose ZMP (c − h c̈ / g ≈ 0.4 m off) leaves the feet: the
    CoP bounds make the CoM task unreachable and com_rms must FAIL."""
    r = scenarios.get("talos-stand")({"frequency": "2.0"}, duration=2.5)
    assert not r.metrics["com_rms"].passed
