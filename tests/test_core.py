"""The compiled tick (osc._core, osc/core.py) against the Python path it replaces.

Every supported stack is run in MuJoCo with the compiled controller; the logged states are
then replayed through a compiled and a Python-path controller side by side, which must give
the same torques, contact wrenches and task errors (the same QP, solved by the same ProxSuite
settings). Parameter changes (references, gains, weights, contact ramps) must reach the
compiled stack; bad input and failed ticks must get the Python path's errors and fallbacks.
"""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc import core as corelib
from osc.bench import record_closed_loop
from osc.scenarios import get

# tests/test_core_build.py fails instead, where the build is required (CI)
pytestmark = pytest.mark.skipif(corelib._core is None, reason=f"osc._core not built: {corelib._IMPORT_ERROR}")


def python_path(ctrl):
    """Make ``ctrl`` run every tick through the Python path (the reference implementation)."""
    ctrl._core.detach()
    ctrl._core = None
    return ctrl


# ----------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("com_terms", [True, False], ids=["computeAllTerms", "lean-pass"])
@pytest.mark.parametrize("name", ["panda", "ur5", "slider1d", "cartesian2d", "talos", "g1", "go2"])
def test_kinematics_match_pinocchio(name, com_terms):
    """The C++ pass gives pinocchio's M, h, placements, Jacobians and drifts, with or without the CoM
    and centroidal terms (the lean pass, used by stacks without CoM / momentum tasks)."""
    robot = robots.load(name)
    m = robot.model
    d = m.createData()
    kin = corelib.kinematics(m)
    assert kin.nframes == m.nframes
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = pin.randomConfiguration(m, robot.q_lower.min() * np.ones(m.nq), robot.q_upper.max() * np.ones(m.nq)) \
            if robot.floating_base else rng.uniform(robot.q_lower, robot.q_upper)
        q = pin.normalize(m, q)
        v = rng.normal(size=m.nv)
        pin.computeAllTerms(m, d, q, v)
        kin.compute(q, v, com_terms)
        np.testing.assert_allclose(kin.M, d.M, atol=1e-10)
        np.testing.assert_allclose(kin.h, d.nle + np.asarray(m.damping) * v, atol=1e-10)
        if com_terms:
            pin.centerOfMass(m, d, pin.KinematicLevel.ACCELERATION, False)
            np.testing.assert_allclose(kin.com(), d.com[0], atol=1e-12)
            np.testing.assert_allclose(kin.com_drift(), d.acom[0], atol=1e-10)
            np.testing.assert_allclose(kin.com_jacobian(), d.Jcom.reshape(3, -1), atol=1e-12)
        for fid in range(1, m.nframes, max(1, m.nframes // 7)):
            pin.updateFramePlacement(m, d, fid)
            R, p = kin.placement(fid)
            np.testing.assert_allclose(R, d.oMf[fid].rotation, atol=1e-12)
            np.testing.assert_allclose(p, d.oMf[fid].translation, atol=1e-12)
            J = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).reshape(6, -1)
            np.testing.assert_allclose(kin.jacobian(fid), J, atol=1e-12)
            a = pin.getFrameClassicalAcceleration(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).vector
            np.testing.assert_allclose(kin.drift(fid), a, atol=1e-10)


# ----------------------------------------------------------------------------- whole stacks
# every scenario whose stack is made of supported items (the others run the Python path)
COMPILED = ["s1", "s2", "s3", "panda-reach", "hold", "talos-stand", "g1-stand", "g1-push", "go2-stand", "go2-lift-leg",
            "panda-wipe", "panda-force-pi", "panda-push-free", "slider-force", "g1-wall-push", "fault-sensor",
            "fault-contact-loss", "fault-delay", "fault-push", "fault-stiff", "fault-mass", "panda-impedance",
            "slider-stiffness", "cartesian2d-slope"]


def _replay_both(name, duration, overrides=None):
    sc = get(name)
    p = sc.resolve(overrides)
    st, log, readings = record_closed_loop(sc, p, duration)
    assert st.controller.compiled, st.controller.core_status
    a, b = sc.setup(p, duration), sc.setup(p, duration)
    python_path(b.controller)
    worst = {"tau": 0.0, "lam": 0.0, "err": 0.0}
    for k in range(len(log.t)):
        q, v, t = log.q[k], log.v[k], float(log.t[k])
        reading = readings[k] if readings else None
        for s in (a, b):
            if s.hook is not None:
                s.hook(t, s.controller)
        tau_a, ra = a.controller.step(q, v, reading, t)
        tau_b, rb = b.controller.step(q, v, reading, t)
        assert ra.solved == rb.solved and ra.fallback == rb.fallback
        scale = 1.0 + np.abs(tau_b).max()
        worst["tau"] = max(worst["tau"], np.abs(tau_a - tau_b).max() / scale)
        if rb.lam.size:
            worst["lam"] = max(worst["lam"], np.abs(ra.lam - rb.lam).max() / (1.0 + np.abs(rb.lam).max()))
        assert ra.task_errors.keys() == rb.task_errors.keys()
        for key, e in rb.task_errors.items():
            if np.size(e):
                worst["err"] = max(worst["err"], float(np.abs(ra.task_errors[key] - e).max()))
    return worst


@pytest.mark.parametrize("name", COMPILED)
def test_compiled_tick_equals_python_path(name):
    worst = _replay_both(name, 0.4)
    assert worst["tau"] < 1e-6, worst
    assert worst["lam"] < 1e-6, worst
    assert worst["err"] < 1e-9, worst


def test_inertia_shaping_equals_python_path():
    worst = _replay_both("panda-impedance", 0.6, {"inertia_shaping": "1"})
    assert worst["tau"] < 1e-6 and worst["lam"] < 1e-6 and worst["err"] < 1e-9, worst


def test_joint_impedance_equals_python_path():
    panda = robots.load("panda")

    def make():
        return [tasks.JointImpedanceTask(stiffness=80.0, reference=panda.q_home + 0.05), tasks.TorqueLimit()]

    a, b = _pair(panda, make)
    rng = np.random.default_rng(5)
    for k in range(5):
        q = panda.q_home + rng.normal(scale=0.1, size=7)
        v = rng.normal(scale=0.3, size=7)
        _same(a, b, q, v, 0.001 * k)
    for c in (a, b):
        c.task("joint_impedance").set_reference(panda.q_home - 0.05, np.full(7, 0.1), np.full(7, -0.2))
    _same(a, b, q, v, 0.01)


@pytest.mark.slow
def test_contact_switching_reaches_the_compiled_stack():
    # go2-lift-leg over its whole run: force ramp down, lift, touch-down, ramp up (activate/deactivate)
    worst = _replay_both("go2-lift-leg", get("go2-lift-leg").default_duration)
    assert worst["tau"] < 1e-6 and worst["lam"] < 1e-6, worst


class _Unknown(tasks.PostureTask):
    """A user's task class (a subclass may compute other rows): never compiled."""

    def __init__(self):
        super().__init__(name="unknown")


def test_unsupported_stacks_run_the_python_path():
    panda = robots.load("panda")
    spring = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(),
                                    tasks.JointVelocityLimit(), _Unknown()])
    assert not spring.compiled and "_Unknown" in spring.core_status
    full = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask()], formulation="full")
    assert not full.compiled and "full" in full.core_status
    other = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask()], solver="daqp")
    assert not other.compiled and "daqp" in other.core_status
    ok = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask(), tasks.TorqueLimit()])
    assert ok.compiled and ok.core_status == "compiled"


def test_rebuild_and_solver_switch():
    panda = robots.load("panda")
    ee = tasks.FrameTask("panda_hand_tcp", name="ee")
    a = osc.Controller(panda, [ee, tasks.PostureTask(), tasks.TorqueLimit()])
    b = python_path(osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp", name="ee"), tasks.PostureTask(),
                                           tasks.TorqueLimit()]))
    q, v = panda.q_home + 0.02, np.full(7, 0.05)
    _same(a, b, q, v, 0.0)
    for c in (a, b):  # hard/soft changes the QP's structure: rebuild, compiled again
        c.task("ee").configure("hard")
        c.rebuild()
    assert a.compiled and a.qp_size["equalities"] == 6
    b._core.detach()
    b._core = None
    _same(a, b, q, v, 0.001)
    a.solver = "daqp"  # another solver: the Python path
    assert not a.compiled and "daqp" in a.core_status
    a.solver = "proxsuite"
    assert a.compiled and a.cold_retries == 0


def test_disabled_by_environment(monkeypatch):
    monkeypatch.setenv("QPOSC_CORE", "0")
    ctrl = osc.Controller(robots.load("panda"), [tasks.PostureTask()])
    assert not ctrl.compiled and "QPOSC_CORE" in ctrl.core_status


# ----------------------------------------------------------------------------- parameters
def _pair(robot, make):
    a = osc.Controller(robot, make())
    b = python_path(osc.Controller(robot, make()))
    assert a.compiled
    return a, b


def _same(a, b, q, v, t):
    tau_a, ra = a.step(q, v, t=t)
    tau_b, rb = b.step(q, v, t=t)
    np.testing.assert_allclose(tau_a, tau_b, rtol=1e-7, atol=1e-7)
    return ra, rb


def test_parameter_changes_reach_the_compiled_stack():
    panda = robots.load("panda")
    q, v = panda.q_home + 0.05, np.full(7, 0.1)

    def make():
        return [tasks.FrameTask("panda_hand_tcp", name="ee"), tasks.PositionTask("panda_link6", name="elbow", weight=0.1),
                tasks.PostureTask(), tasks.JointPositionLimit(), tasks.JointVelocityLimit(), tasks.TorqueLimit()]

    a, b = _pair(panda, make)
    _same(a, b, q, v, 0.0)
    target = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.4, 0.1, 0.5]))
    for c in (a, b):  # every setter, each followed by a tick
        c.task("ee").set_reference(target, velocity=np.arange(6.0) * 0.1, acceleration=np.ones(6))
    _same(a, b, q, v, 0.001)
    for c in (a, b):
        c.task("ee").set_position_reference(np.array([0.45, 0.0, 0.4]), np.array([0.1, 0.0, 0.0]),
                                            np.array([0.0, 0.2, 0.0]))
    _same(a, b, q, v, 0.002)
    for c in (a, b):
        c.task("ee").set_orientation_reference(pin.Quaternion(1.0, 0.0, 0.0, 0.0), np.ones(3) * 0.1)
    _same(a, b, q, v, 0.003)
    for c in (a, b):
        c.task("ee").set_gains(np.arange(1.0, 7.0) * 20.0, kd=5.0)
        c.task("elbow").weight = 3.0
        c.task("posture").weight = 0.5
    _same(a, b, q, v, 0.004)
    for c in (a, b):
        c.task("posture").set_reference(panda.q_home + 0.1, np.full(7, 0.2), np.full(7, -0.1))
        c.task("posture").set_gains(30.0)
    _same(a, b, q, v, 0.005)
    for c in (a, b):
        c.task("posture").set_reference({"panda_joint2": 0.2})
    _same(a, b, q, v, 0.006)


def test_bad_references_raise_the_python_errors():
    panda = robots.load("panda")
    ee, post = tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask()
    ctrl = osc.Controller(panda, [ee, post])
    assert ctrl.compiled
    with pytest.raises(ValueError, match="must be finite"):
        ee.set_position_reference(np.array([0.1, np.nan, 0.2]))
    with pytest.raises(ValueError, match="outside the joint limits: panda_joint1"):
        post.set_reference(np.r_[10.0, panda.q_home[1:]])
    with pytest.raises(ValueError, match=r"must have shape \(7,\)"):
        post.set_reference(np.zeros(6))
    # nothing of the refused values reached the compiled stack
    a = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask()])
    q, v = panda.q_home, np.zeros(7)
    np.testing.assert_allclose(ctrl.step(q, v)[0], a.step(q, v)[0], atol=1e-9)


def test_whole_body_parameters_and_ramps():
    talos = robots.load("talos")
    feet = [tasks.SurfaceContact(f.frame, f.half_length, f.half_width, mu=0.3, f_min=5.0, kp=10.0)
            for f in talos.feet]

    def make():
        cs = [tasks.SurfaceContact(f.frame, f.half_length, f.half_width, mu=0.3, f_min=5.0, kp=10.0)
              for f in talos.feet]
        return [*cs, *(tasks.ContactForceTask(c, weight=1e-5) for c in cs), tasks.CoMTask(),
                tasks.PostureTask(weight=1e-2), tasks.TorqueLimit()]

    del feet
    a, b = _pair(talos, make)
    q, v = talos.q_home, np.zeros(talos.nv)
    ra, rb = _same(a, b, q, v, 0.0)
    np.testing.assert_allclose(ra.lam, rb.lam, atol=1e-6)
    for c in (a, b):
        c.task("com").set_reference(c.task("com").c_ref + np.array([0.0, 0.01, 0.0]), np.array([0.0, 0.05, 0.0]))
        for k, f in enumerate(t for t in c.tasks if isinstance(t, tasks.ContactForceTask)):
            f.set_reference(np.array([0.0, 0.0, 400.0 + 50 * k, 0.0, 0.0, 0.0]))
        c.contacts[1].deactivate(0.001, duration=0.1)
    for k in range(1, 30):
        ra, rb = _same(a, b, q, v, 0.001 * k)
        np.testing.assert_allclose(ra.lam, rb.lam, atol=1e-5)
    for c in (a, b):
        c.contacts[1].activate(0.03, duration=0.05)
    for k in range(30, 60):
        ra, rb = _same(a, b, q, v, 0.001 * k)
        np.testing.assert_allclose(ra.lam, rb.lam, atol=1e-5)


# ----------------------------------------------------------------------------- input and failures
def test_bad_state_is_refused_like_the_python_path():
    panda = robots.load("panda")
    ctrl = osc.Controller(panda, [tasks.FrameTask("panda_hand_tcp"), tasks.PostureTask()])
    assert ctrl.compiled
    q = panda.q_home.copy()
    q[3] = np.nan
    with pytest.raises(ValueError, match=r"state is not finite: q\[3\]=nan"):
        ctrl.step(q, np.zeros(7))
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        ctrl.step(np.zeros(6), np.zeros(7))
    tau, res = ctrl.step(list(panda.q_home), [0.0] * 7)  # lists are converted, as on the Python path
    assert res.solved and tau.shape == (7,)


def test_failed_tick_gets_the_python_failure_policy():
    # the torque limits cannot hold the arm against gravity: the nominal QP is infeasible
    panda = robots.load("panda")

    def make():
        return [tasks.FrameTask("panda_hand_tcp", hard=True), tasks.PostureTask(), tasks.TorqueLimit(scale=0.01)]

    a, b = _pair(panda, make)
    q, v = panda.q_home, np.zeros(7)
    tau_a, ra = a.step(q, v)
    tau_b, rb = b.step(q, v)
    assert not ra.solved and ra.fallback is not None
    assert ra.fallback == rb.fallback
    np.testing.assert_allclose(tau_a, tau_b, atol=1e-6)
    assert np.all(np.abs(tau_a) <= a.tau_max + 1e-12)


def test_robot_data_follows_compiled_ticks():
    talos = robots.load("talos")
    ctrl = osc.Controller(talos, [tasks.CoMTask(), tasks.PostureTask()])
    assert ctrl.compiled
    q = talos.q_home.copy()
    q[7:] += 0.05
    v = np.full(talos.nv, 0.1)
    ctrl.step(q, v)
    d = talos.model.createData()
    pin.crba(talos.model, d, q)
    np.testing.assert_allclose(np.triu(ctrl.rd.M), np.triu(d.M), atol=1e-10)
    np.testing.assert_array_equal(ctrl.rd.q, q)


# ----------------------------------------------------------------------------- per-tick entry points
def test_fast_setters_take_float64_arrays_and_leave_the_rest_to_the_checked_path():
    panda = robots.load("panda")

    def make():
        contact = tasks.PointContact(panda.tool_frame, normal=(0.0, 0.0, 1.0), mu=0.5, rigid=True, name="c")
        return [contact, tasks.ContactForceTask(contact, name="f"), tasks.OrientationTask(panda.tool_frame),
                tasks.PostureTask()]

    a, b = _pair(panda, make)
    q, v = panda.q_home, np.zeros(7)
    post_a, post_b = a.task("posture"), b.task("posture")
    force_a = a.task("f")
    qr = panda.q_home + 0.05
    strided = np.zeros(14)
    strided[::2] = qr  # a float64 view with a stride: the fast path reads it
    for value in (qr, strided[::2], list(qr), qr.astype(np.float32)):
        post_a.set_reference(value, None, list(np.full(7, 0.1)))
        post_b.set_reference(value, None, list(np.full(7, 0.1)))
        _same(a, b, q, v, 0.0)
        np.testing.assert_allclose(post_a.q_ref, np.asarray(value, dtype=float), atol=1e-7)
        np.testing.assert_array_equal(post_a.v_ref, np.zeros(7))
        np.testing.assert_allclose(post_a.a_ref, 0.1)
    # the task keeps its own copy of the values (the caller's array may change afterwards)
    qr2 = panda.q_home + 0.02
    post_a.set_reference(qr2)
    qr2[0] = 1.0
    assert post_a.q_ref[0] == pytest.approx(panda.q_home[0] + 0.02)
    w = np.array([0.0, 0.0, 12.0])
    force_a.set_reference(w)
    w[2] = -5.0
    np.testing.assert_array_equal(force_a.reference, [0.0, 0.0, 12.0])
    np.testing.assert_array_equal(force_a.b, [0.0, 0.0, 12.0])
    force_a.set_reference([1.0, 2.0, 3.0])  # a list: the checked path converts it
    np.testing.assert_array_equal(force_a.reference, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"f reference must have shape \(3,\)"):
        force_a.set_reference(np.zeros(4))
    # a rebuild keeps the references the compiled stack held
    post_a.set_reference(panda.q_home + 0.03)
    force_a.set_reference(np.array([0.0, 0.0, 7.0]))
    a.rebuild()
    np.testing.assert_allclose(post_a.q_ref, panda.q_home + 0.03)
    np.testing.assert_array_equal(force_a.reference, [0.0, 0.0, 7.0])


def test_the_compiled_step_updates_the_tasks_contacts_and_robot_data():
    panda = robots.load("panda")
    contact = tasks.PointContact(panda.tool_frame, normal=(0.0, 0.0, 1.0), mu=0.5, rigid=True, name="c")
    ori, post = tasks.OrientationTask(panda.tool_frame), tasks.PostureTask()
    ctrl = osc.Controller(panda, [contact, tasks.ContactForceTask(contact, name="f"), ori, post])
    assert ctrl.compiled
    q = panda.q_home + 0.01
    v = np.full(7, 0.02)
    tau, res = ctrl.step(q, v, t=0.25)
    assert res.solved and res.fallback is None and res.status == "PROXQP_SOLVED"
    assert res.tau is tau and res.t_total >= res.t_assembly + res.t_solve > 0.0
    assert {"f", ori.name, "posture", "c:motion"} == set(res.task_errors)  # with the rigid contact's motion rows
    assert res.task_errors["posture"] is post.error
    np.testing.assert_allclose(post.error, post.q_ref - q)
    np.testing.assert_array_equal(contact.last_lambda, res.lam[contact.lam_slice])
    assert ctrl.rd.t == 0.25
    np.testing.assert_array_equal(ctrl.rd.q, q)
    _, res2 = ctrl.step(q, v)  # the default time: the previous tick's plus dt
    assert ctrl.rd.t == pytest.approx(0.25 + ctrl.dt)
    assert res2.task_errors["posture"] is not res.task_errors["posture"]  # fresh arrays every tick
