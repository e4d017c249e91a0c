"""A user's own Python task inside the compiled tick (tasks.Task / tasks.Constraint subclasses).

Each user task below re-implements rows a library task or the physics also gives, so the check is
independent: the same torque from the user's rows as from the library's, bounds that MuJoCo-free
dynamics confirm, and clear errors (naming the task) for wrong shapes, a compute that raises and
rows that are not finite.
"""

import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc import _core


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


class UserPosition(tasks.Task):
    """PositionTask's rows written in numpy: J q̈ + J̇ v = K_P (p_r − p) − K_D J v."""

    def __init__(self, frame, target, kp=100.0, name="user-position"):
        super().__init__(name=name, weight=1.0)
        self.frame, self.target, self.kp, self.kd = frame, np.asarray(target, dtype=float), kp, 2.0 * np.sqrt(kp)
        self.dim = 3

    def bind(self, robot, dt):
        self.fid = robot.frame_id(self.frame)
        self.A_qdd = np.zeros((3, robot.nv))
        self.b = np.zeros(3)
        self.error = np.zeros(3)

    def compute(self, rd):
        J = rd.frame_jacobian(self.fid)[:3]
        p = rd.frame_placement(self.fid).translation
        self.error = self.target - p
        self.A_qdd = J
        self.b = self.kp * self.error - self.kd * (J @ rd.v) - rd.frame_drift(self.fid)[:3]


class UserTorqueBound(tasks.Constraint):
    """|τ| ≤ scale · τ_max through A_tau rows (the reduced formulation eliminates τ: the rows land on q̈, λ)."""

    def __init__(self, scale):
        super().__init__(name="user-torque")
        self.scale = scale

    def bind(self, robot, dt):
        self.dim = robot.na
        self.A_tau = np.eye(robot.na)
        self.upper = self.scale * robot.effort_limit
        self.lower = -self.upper

    def compute(self, rd):
        pass


def _states(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield robot.q_home + rng.uniform(-0.2, 0.2, robot.nq), rng.normal(scale=0.3, size=robot.nv)


def test_user_rows_give_the_library_task_torque(panda):
    """A numpy PositionTask as a user task gives the compiled PositionTask's torque, to solver precision,
    and its error and rows reach StepResult and the QP."""
    target = np.array([0.45, 0.05, 0.4])
    lib = tasks.PositionTask(panda.tool_frame, kp=100.0, name="lib")
    a = osc.Controller(panda, [lib, tasks.PostureTask(), tasks.TorqueLimit()])
    lib.set_reference(pin.SE3(np.eye(3), target))
    user = UserPosition(panda.tool_frame, target)
    b = osc.Controller(panda, [user, tasks.PostureTask(), tasks.TorqueLimit()])
    for q, v in _states(panda, 5):
        ta, ra = a.step(q, v)
        tb, rb = b.step(q, v)
        assert ra.solved and rb.solved
        np.testing.assert_allclose(tb, ta, atol=1e-6)
        np.testing.assert_allclose(rb.task_errors["user-position"], ra.task_errors["lib"], atol=1e-12)
        np.testing.assert_allclose(user.A_qdd, lib.A_qdd, atol=1e-12)  # the rows each wrote this tick
        np.testing.assert_allclose(user.b, lib.b, atol=1e-9)


def test_user_constraint_on_tau_holds_without_the_clamp(panda):
    """A user constraint on τ (A_tau rows) bounds the QP's torque itself: nothing is left to the final clamp."""
    ee = tasks.FrameTask(panda.tool_frame, kp=2000.0)
    ctrl = osc.Controller(panda, [ee, tasks.PostureTask(), UserTorqueBound(0.2)])
    lim = 0.2 * panda.effort_limit
    ref = ee.reference
    ee.set_reference(pin.SE3(ref.rotation, ref.translation + [0.2, 0.2, -0.2]))
    active = 0
    for q, v in _states(panda, 6, seed=3):
        tau, res = ctrl.step(q, v)
        assert res.solved and not res.clipped
        assert np.all(np.abs(tau) <= lim + 1e-6)
        active += np.any(np.abs(tau) > lim - 1e-3)
    assert active > 0


def test_a_library_subclass_that_overrides_nothing_stays_compiled(panda):
    class MyFrame(tasks.FrameTask):
        def describe(self):
            return f"frame task on {self.frame}"

    t = MyFrame(panda.tool_frame)
    osc.Controller(panda, [t, tasks.PostureTask()])
    assert type(t._impl) is _core.FrameTask  # the compiled rows, no trampoline
    assert not isinstance(t._impl, _core.PyTask)
    user = UserPosition(panda.tool_frame, np.zeros(3))
    assert isinstance(user._impl, _core.PyTask)


def test_a_library_subclass_cannot_override_compute(panda):
    class Patched(tasks.PostureTask):
        def compute(self, rd):
            super().compute(rd)

    with pytest.raises(TypeError, match="Patched 'posture' overrides compute"):
        osc.Controller(panda, [Patched()])


class _Configurable(tasks.Task):
    def __init__(self, make_rows, **kw):
        super().__init__(name=kw.pop("name", "bad"), weight=1.0)
        self.make_rows = make_rows
        self.dim = 1

    def bind(self, robot, dt):
        self.nv = robot.nv
        self.A_qdd = np.zeros((1, robot.nv))
        self.b = np.zeros(1)

    def compute(self, rd):
        self.make_rows(self)


@pytest.mark.parametrize("rows,match", [
    (lambda t: setattr(t, "A_qdd", np.zeros((2, t.nv))), r"task 'bad' \(_Configurable\): A_qdd must have shape \(1, 7\), got \(2, 7\)"),
    (lambda t: setattr(t, "b", np.zeros(3)), r"task 'bad' \(_Configurable\): b must have shape \(1,\), got \(3,\)"),
    (lambda t: setattr(t, "b", None), r"task 'bad' \(_Configurable\): b must have shape \(1,\)"),
])
def test_rows_of_the_wrong_shape_are_named(panda, rows, match):
    ctrl = osc.Controller(panda, [_Configurable(rows), tasks.PostureTask()])
    with pytest.raises(ValueError, match=match):
        ctrl.step(panda.q_home, np.zeros(7))


def test_a_compute_that_raises_names_the_task(panda):
    def boom(t):
        raise ZeroDivisionError("division by zero in my task")

    ctrl = osc.Controller(panda, [_Configurable(boom, name="boom"), tasks.PostureTask()])
    with pytest.raises(RuntimeError, match=r"task 'boom' \(_Configurable\): compute\(rd\) raised") as info:
        ctrl.step(panda.q_home, np.zeros(7))
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    # the controller is still usable: the next tick with good rows solves
    ctrl.task("boom").make_rows = lambda t: None
    _, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.solved


def test_rows_that_are_not_finite_give_the_hold(panda):
    def nan(t):
        t.b[0] = np.nan

    ctrl = osc.Controller(panda, [_Configurable(nan, name="nan"), tasks.PostureTask(), tasks.TorqueLimit()])
    v = np.full(7, 0.1)
    tau, res = ctrl.step(panda.q_home, v)
    assert res.status == osc.Status.HOLD and not res.solved
    assert res.fallback == "hold: task 'nan' (_Configurable) wrote non-finite rows (b)"
    rd = ctrl.rd
    np.testing.assert_allclose(tau, np.clip(rd.h - rd.M @ (ctrl.HOLD_DAMPING * v), -ctrl.tau_max, ctrl.tau_max))


def test_user_task_weight_and_hard_reach_the_next_tick(panda):
    target = np.array([0.45, 0.05, 0.4])
    user = UserPosition(panda.tool_frame, target, kp=50.0)
    ctrl = osc.Controller(panda, [user, tasks.PostureTask(kp=30.0, weight=1.0)])
    q, v = panda.q_home, np.zeros(7)
    _, r1 = ctrl.step(q, v)
    res1 = np.linalg.norm(user.A_qdd @ r1.qdd - user.b)
    user.weight = 1000.0
    _, r2 = ctrl.step(q, v)
    res2 = np.linalg.norm(user.A_qdd @ r2.qdd - user.b)
    assert res2 < 0.1 * res1  # a heavier user task wins over the posture
    user.configure("hard")  # re-layouts the QP: an equality now
    assert ctrl.qp_size["equalities"] == 3
    _, r3 = ctrl.step(q, v)
    np.testing.assert_allclose(user.A_qdd @ r3.qdd, user.b, atol=1e-6)


def test_user_task_on_a_contact_wrench(panda):
    """lam_blocks: a user task pulling a contact's λ towards 8 N along z acts like ContactForceTask."""

    class NormalForce(tasks.Task):
        def __init__(self, contact):
            super().__init__(name="user-normal-force", weight=1.0)
            self.contact, self.dim = contact, 1

        def bind(self, robot, dt):
            self.lam_blocks = [(self.contact, np.array([[0.0, 0.0, 1.0]]))]
            self.b = np.array([8.0])

        def compute(self, rd):
            self.error = self.b - self.contact.last_lambda[2:]

    contact = tasks.PointContact(panda.tool_frame, normal=(0, 0, 1), mu=0.5, rigid=True, kp=100.0)
    ctrl = osc.Controller(panda, [contact, NormalForce(contact), tasks.PostureTask(), tasks.TorqueLimit()])
    _, res = ctrl.step(panda.q_home, np.zeros(7))
    assert res.solved
    assert res.lam[contact.lam_slice][2] == pytest.approx(8.0, abs=1e-4)


def test_the_controller_imports_without_mujoco_matplotlib_mink_tqdm():
    """A robot's control PC: build and step a controller with the simulation-side packages unimportable."""
    import subprocess
    import sys

    code = """
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split('.')[0] in ('mujoco', 'matplotlib', 'mink', 'tqdm'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import numpy as np, pinocchio as pin, osc, robots, tasks
r = robots.load('panda')
c = osc.Controller(r, [tasks.FrameTask('panda_hand_tcp'), tasks.PostureTask(), tasks.TorqueLimit()])
tau, res = c.step(r.q_home, np.zeros(7))
assert res.solved and np.all(np.isfinite(tau))
m = pin.buildSampleModelManipulator()
c2 = osc.Controller(m, [tasks.PostureTask(), tasks.TorqueLimit()])
tau2, res2 = c2.step(pin.neutral(m), np.zeros(m.nv))
assert res2.solved
print('ok', sorted(k for k in sys.modules if k.split('.')[0] in ('mujoco', 'matplotlib', 'mink', 'tqdm')))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok []"
