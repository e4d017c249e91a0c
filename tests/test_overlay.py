"""What a rendered frame and a plot show: each task's reference and tracked quantity (logged every tick, checked
against the task's own error and against pinocchio's forward kinematics), the overlay's markers and arrows
placed where the references and force tasks are, the time stamp, the phases of a run, and ``--view``'s refusal
without a display."""

from __future__ import annotations

import os
import subprocess
import sys

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import osc
import robots
import tasks
from osc.validation.harness import Log, Simulation, run_closed_loop, task_references
from osc.validation.overlay import FORCE_RGBA, REFERENCE_RGBA, add_overlay, force_scale
from osc.validation.plots import CONTACT_FORCE, phases
from osc.validation.video import stamp_time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def reach_log():
    panda = robots.load("panda")
    tool = tasks.FrameTask("panda_hand_tcp", kp=100.0)
    ctrl = osc.Controller(panda, [tool, tasks.PostureTask(), tasks.TorqueLimit()])
    start = tool.reference

    def move(t, _c):
        tool.set_position_reference(start.translation + [0.0, 0.03 * t, 0.0], [0.0, 0.03, 0.0])

    return panda, tool, run_closed_loop(Simulation(panda), ctrl, 0.3, hook=move)


def test_logged_reference_minus_measured_is_the_task_error(reach_log):
    _, tool, log = reach_log
    ref, meas = log.references[tool.name], log.measured[tool.name]
    np.testing.assert_allclose(ref - meas, log.task_errors[tool.name][:, :3], atol=1e-12)
    assert np.ptp(ref[:, 1]) > 0.008  # the reference moved (0.03 m/s for 0.3 s)


def test_logged_measured_position_is_pinocchio_forward_kinematics(reach_log):
    panda, tool, log = reach_log
    data = panda.model.createData()
    fid = panda.frame_id(tool.frame)
    for k in (0, 150, len(log.t) - 1):
        pin.framesForwardKinematics(panda.model, data, log.q[k])
        np.testing.assert_allclose(log.measured[tool.name][k], data.oMf[fid].translation, atol=1e-10)


def test_references_survive_save_and_load(reach_log, tmp_path):
    _, tool, log = reach_log
    log.save(str(tmp_path / "log.npz"))
    back = Log.load(str(tmp_path / "log.npz"))
    np.testing.assert_array_equal(back.references[tool.name], log.references[tool.name])
    np.testing.assert_array_equal(back.measured[tool.name], log.measured[tool.name])


def test_hybrid_and_com_references():
    panda = robots.load("panda")
    wipe = tasks.HybridTask("panda_hand_tcp", force_axis=2, f_d=10.0)
    ctrl = osc.Controller(panda, [wipe, tasks.PostureTask()])
    wipe.set_reference(np.asarray(wipe.reference) + [0.0, 0.0, 0.05])  # along the force axis: not a reference
    refs = task_references(ctrl)
    ref, meas = refs[wipe.name]
    assert abs(ref[2] - meas[2]) < 1e-12 and f"{wipe.name}:force" in refs
    g1 = robots.load("g1")
    com = tasks.CoMTask()
    c = osc.Controller(g1, [com, tasks.PostureTask()])
    c.step(g1.q_home, np.zeros(g1.nv))
    ref, meas = task_references(c)[com.name]
    np.testing.assert_allclose(meas, pin.centerOfMass(g1.model, g1.model.createData(), g1.q_home), atol=1e-9)


def test_overlay_puts_a_marker_at_each_reference_and_an_arrow_per_force_task():
    panda = robots.load("panda")
    tool = tasks.PositionTask("panda_hand_tcp")
    wipe = tasks.HybridTask("panda_link7", f_d=10.0, force_axis=2)
    ctrl = osc.Controller(panda, [tool, wipe, tasks.PostureTask()])
    ctrl.step(panda.q_home, np.zeros(7), {"wrench": np.zeros(6)})
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    scene = mujoco.MjvScene(model, maxgeom=10)
    add_overlay(scene, ctrl, force_scale(panda))
    assert scene.ngeom == 3  # two position references, one commanded force
    markers = [scene.geoms[i] for i in range(2)]
    np.testing.assert_allclose(markers[0].pos, tool.reference.translation, atol=1e-6)
    assert all(np.allclose(g.rgba, REFERENCE_RGBA) for g in markers)
    arrow = scene.geoms[2]
    assert arrow.type == mujoco.mjtGeom.mjGEOM_ARROW and np.allclose(arrow.rgba, FORCE_RGBA)
    assert arrow.size[2] == pytest.approx(force_scale(panda) * 10.0, rel=1e-6)  # 10 N → 10 cm
    full = mujoco.MjvScene(model, maxgeom=1)  # a full scene takes what fits and stops
    add_overlay(full, ctrl, 0.01)
    assert full.ngeom == 1


def test_time_stamp_is_written_in_the_corner():
    img = stamp_time(np.zeros((240, 320, 3), np.uint8), 1.25)
    assert img[:40, :120].max() > 200 and img[120:, :].max() == 0


class _Log:
    def __init__(self, t, force, ref):
        self.t, self.surface_force, self.references, self.fallback = t, force, {"tool": ref}, np.zeros(len(t), int)


def test_phases_name_approach_contact_and_motion():
    t = np.arange(3000) * 1e-3
    force = np.where(t >= 1.0, 10.0, 0.0)[:, None]
    ref = np.zeros((len(t), 3))
    ref[:, 1] = np.clip(t - 2.0, 0.0, None) * 0.05  # moves from t = 2 s
    runs = phases(_Log(t, force, ref))
    assert [r[2] for r in runs] == ["approach", "contact", "contact + motion"]
    assert runs[0][1] == pytest.approx(1.0, abs=2e-3) and runs[2][0] == pytest.approx(2.0, abs=2e-3)
    assert CONTACT_FORCE < 10.0
    no_surface = phases(_Log(t, np.zeros((len(t), 0)), ref))
    assert [r[2] for r in no_surface] == ["motion"]


def test_view_without_a_display_is_refused_with_exit_2():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "osc.cli", "validate", "hold", "--view", "--duration", "0.1"],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert r.returncode == 2 and "--view needs a display" in r.stderr and "--video" in r.stderr
