"""MuJoCo's interactive viewer on a closed-loop run, paced to real time.

``osc validate NAME --view`` opens MuJoCo's passive viewer (``mujoco.viewer.launch_passive``) on the run's
simulation: the robot with its visual meshes, the same overlay as the video (task references, commanded and
contact forces, :mod:`osc.validation.overlay`) and the simulated time; the loop sleeps so that simulated time
follows the wall clock (a run slower than real time is shown as fast as it goes). Closing the window stops the
pacing; the run then finishes at full speed and its metrics are printed as usual. Mouse and keyboard are
MuJoCo's (drag to rotate, right-drag to move, scroll to zoom, double-click a body to select it). It needs a
display (``DISPLAY`` or ``WAYLAND_DISPLAY``); on macOS run it under ``mjpython``. Headless machines: use
``--video``.
"""

from __future__ import annotations

import os
import time

__all__ = ["Viewer", "check_display", "display_available"]

#: viewer refreshes per second of simulated time
FPS = 60


def display_available() -> bool:
    """Whether a window can be opened: an X11 or Wayland display is set (macOS and Windows: always)."""
    import sys

    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_display() -> None:
    """``RuntimeError`` (saying what to do instead) unless a window can be opened here: a display is set and
    GLFW initialises on it (MuJoCo's viewer would end the process instead of raising)."""
    import warnings

    if not display_available():
        raise RuntimeError("--view needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); on a headless "
                           "machine render the run with --video out.mp4 instead")
    try:
        import glfw
    except ImportError as exc:  # pragma: no cover - glfw comes with mujoco
        raise RuntimeError(f"MuJoCo's viewer needs glfw ({exc})") from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ok = glfw.init()
    if not ok:
        raise RuntimeError("--view: no window can be opened on this display (GLFW could not initialise: "
                           f"DISPLAY={os.environ.get('DISPLAY')!r}); render the run with --video out.mp4 instead")


class Viewer:
    """A ``record`` callback for :func:`~osc.validation.harness.run_closed_loop` that shows the run live.

    Args:
        sim: the :class:`~osc.validation.harness.Simulation` (built with ``visual=True`` for the meshes).
        controller: the run's controller (its references and commanded forces are drawn), or ``None``.
        inner: another ``record`` callback whose values are logged as before.
        realtime: pace the loop to the wall clock (``False``: as fast as it runs).

    Raises:
        RuntimeError: when no display is available, or MuJoCo's viewer cannot start (the message says why).
    """

    def __init__(self, sim, controller=None, inner=None, realtime: bool = True) -> None:
        check_display()
        import mujoco.viewer

        from .overlay import force_scale, scene_option

        self.sim, self.controller, self.inner, self.realtime = sim, controller, inner, realtime
        self._scale = force_scale(sim.robot)
        option = scene_option(sim.model, sim.robot)
        try:
            self.handle = mujoco.viewer.launch_passive(sim.model, sim.data, show_left_ui=False, show_right_ui=False)
        except Exception as exc:  # no OpenGL window (e.g. macOS without mjpython)
            raise RuntimeError(f"MuJoCo's viewer could not start ({exc}); on macOS run under `mjpython`, "
                               "headless use --video") from None
        with self.handle.lock():
            self.handle.opt.flags[:] = option.flags
        self._every = max(1, int(round(1.0 / (FPS * sim.dt))))
        self._k = 0
        self._t0 = None

    def __call__(self, sim, res) -> dict:
        out = self.inner(sim, res) if self.inner is not None else {}
        if self._k % self._every == 0 and self.handle.is_running():
            self._show()
        self._k += 1
        return out

    def _show(self) -> None:
        import mujoco

        from .overlay import add_overlay

        with self.handle.lock():
            scene = self.handle.user_scn
            scene.ngeom = 0
            if self.controller is not None:
                add_overlay(scene, self.controller, self._scale)
        self.handle.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                               "t", f"{self.sim.time:.2f} s"))  # (takes the viewer's lock itself)
        self.handle.sync()
        if self.realtime:
            now = time.perf_counter()
            if self._t0 is None:
                self._t0 = now - self.sim.time
            ahead = self._t0 + self.sim.time - now
            if ahead > 0:
                time.sleep(ahead)

    def close(self) -> None:
        """Close the window (if the user has not)."""
        self.handle.close()
