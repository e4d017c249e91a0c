"""What a rendered frame shows beside the robot: task references as markers, forces as arrows.

Shared by the video (:mod:`osc.validation.video`) and the interactive viewer (:mod:`osc.validation.viewer`):

* **references** — a green sphere at the position reference of every frame-like task (``FrameTask``,
  ``PositionTask``, ``HybridTask``, ``ImpedanceTask``, ``StiffnessTask``: their ``reference``) and at the
  ``CoMTask`` reference (``c_ref``);
* **commanded forces** — a thin orange arrow from the frame of every force task (a ``ForceTask``, or a
  ``HybridTask``'s force axis) along the force the robot is to apply (``f_d`` along its push direction);
* **contact forces** — MuJoCo's own contact-force arrows (``mjVIS_CONTACTFORCE``, wide and translucent blue),
  the forces the metrics measure: for a tool on a surface, the force the tool applies, so in steady contact
  the orange arrow lies inside the blue one, of the same length.

One scale for every arrow (:func:`force_scale`): 1 cm per N for a fixed-base robot (10 N → 10 cm), the
robot's weight as 0.5 m for a floating base.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["REFERENCE_RGBA", "FORCE_RGBA", "force_scale", "scene_option", "reference_points", "commanded_forces",
           "add_overlay"]

#: colour of the reference markers (RGBA)
REFERENCE_RGBA = np.array([0.1, 0.8, 0.2, 0.6], dtype=np.float32)
#: colour of the commanded-force arrows (RGBA)
FORCE_RGBA = np.array([1.0, 0.55, 0.0, 0.9], dtype=np.float32)
MARKER_RADIUS = 0.012  # [m]
ARROW_WIDTH = 0.005  # [m]


def force_scale(robot) -> float:
    """Arrow length per newton [m/N]: 0.01 for a fixed-base robot, ``0.5 / (m g)`` for a floating base."""
    return 0.5 / (robot.mass * 9.81) if robot.floating_base else 0.01


def scene_option(model: mujoco.MjModel, robot) -> mujoco.MjvOption:
    """A visual option with MuJoCo's contact-force arrows on, scaled by :func:`force_scale` (set on ``model``)."""
    opt = mujoco.MjvOption()
    opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = 1
    model.vis.map.force = force_scale(robot) * float(model.stat.meanmass)
    model.vis.scale.forcewidth = 0.06
    model.vis.rgba.contactforce[:] = (0.2, 0.4, 1.0, 0.45)
    return opt


def reference_points(controller) -> list[np.ndarray]:
    """The world position [m] of each task's position reference
    (:func:`~osc.validation.harness.task_references`)."""
    from .harness import task_references

    return [np.asarray(r) for r, _ in task_references(controller).values() if np.ndim(r) == 1]


def commanded_forces(controller) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(point, force)`` [m, N] of each force task: its frame's origin and ``f_d`` along its push direction."""
    from .harness import force_tasks

    rd = controller.rd
    return [(np.array(rd.frame_placement(controller.robot.frame_id(force.frame)).translation),
             float(force.f_d) * np.asarray(force.direction, dtype=float)) for _, force in force_tasks(controller)]


def _add(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return geom


def add_overlay(scene: mujoco.MjvScene, controller, scale: float) -> None:
    """Append the reference markers and commanded-force arrows to ``scene`` (after ``mjv_updateScene``)."""
    for p in reference_points(controller):
        geom = _add(scene)
        if geom is None:
            return
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, MARKER_RADIUS), p, np.eye(3).ravel(),
                            REFERENCE_RGBA)
    for point, f in commanded_forces(controller):
        if not np.linalg.norm(f) > 0:
            continue
        geom = _add(scene)
        if geom is None:
            return
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            FORCE_RGBA)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH, point, point + scale * f)
