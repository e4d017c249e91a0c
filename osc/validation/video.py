"""Video of a closed-loop run: MuJoCo's offscreen renderer, headless on CPU, frames written by imageio-ffmpeg
(``.mp4``) or Pillow (``.gif``).

``osc validate NAME --video out.mp4`` (``--video-size 1280x720``, ``--camera azimuth,elevation,distance``) renders
the robot with its visual meshes (``Simulation(robot, visual=True)``) at 30 frames per simulated second, the
camera on the robot (its root body, followed for a floating base), the simulated time in the top-left corner,
task references as green markers, commanded forces as orange arrows and MuJoCo's contact forces as blue ones
(:mod:`osc.validation.overlay`). Headless rendering needs an OpenGL that works without a display: EGL (``MUJOCO_GL=egl``, the default
here; Debian/Ubuntu: ``libegl1``) or OSMesa (``MUJOCO_GL=osmesa``; ``libosmesa6``).
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["VideoRecorder", "parse_size", "parse_camera", "stamp_time"]

FPS = 30


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` → (1280, 720); ``ValueError`` naming the value otherwise."""
    try:
        w, h = (int(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise ValueError(f"--video-size must be WIDTHxHEIGHT (e.g. 1280x720), got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ValueError(f"--video-size must be between 16x16 and 4096x4096 pixels, got {text!r}")
    return w, h


def parse_camera(text: str | None) -> tuple[float, float, float | None]:
    """``"azimuth,elevation[,distance]"`` [deg, deg, m] → a tuple; ``None`` → the default (135, −20, auto)."""
    if text is None:
        return 135.0, -20.0, None
    try:
        parts = [float(x) for x in str(text).split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3) or not all(np.isfinite(parts)):
        raise ValueError(f"--camera must be AZIMUTH,ELEVATION[,DISTANCE] (degrees, degrees, metres), got {text!r}")
    return parts[0], parts[1], parts[2] if len(parts) == 3 else None


def stamp_time(img: np.ndarray, t: float) -> np.ndarray:
    """``img`` (height × width × 3, uint8) with ``t = …s`` [simulated time] written in its top-left corner
    (white on a black outline, readable on any background; Pillow's default font at 1/24 of the height)."""
    from PIL import Image, ImageDraw, ImageFont

    height = img.shape[0]
    im = Image.fromarray(img)
    font = ImageFont.load_default(size=max(12, height // 24))
    ImageDraw.Draw(im).text((height // 40, height // 40), f"t = {t:5.2f} s", fill=(255, 255, 255), font=font,
                            stroke_width=2, stroke_fill=(0, 0, 0))
    return np.asarray(im)


class VideoRecorder:
    """A ``record`` callback for :func:`~osc.validation.harness.run_closed_loop` that renders every ``1/FPS`` s
    of simulated time and writes ``path`` on :meth:`close`.

    Args:
        sim: the :class:`~osc.validation.harness.Simulation` (built with ``visual=True`` for the meshes).
        path: the output file, ``.mp4`` (imageio-ffmpeg, H.264) or ``.gif`` (Pillow, half size).
        size: ``(width, height)`` [pixels].
        camera: ``(azimuth, elevation, distance)`` [deg, deg, m]; distance ``None``: 0.8 × the model's extent.
        inner: another ``record`` callback whose values are logged as before.
        controller: the controller of the run: its references and commanded forces are drawn (``None``: not).
    """

    def __init__(self, sim, path: str, size: tuple[int, int] = (1280, 720),
                 camera: tuple[float, float, float | None] = (135.0, -20.0, None), inner=None, controller=None) -> None:
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco

        from .overlay import force_scale, scene_option

        self.sim, self.path, self.inner, self.controller = sim, path, inner, controller
        self.width, self.height = size
        model = sim.model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        model.vis.headlight.ambient[:] = 0.45
        model.vis.headlight.diffuse[:] = 0.6
        try:
            self._renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as exc:  # no OpenGL platform: MUJOCO_GL must be set before mujoco is imported
            raise RuntimeError(f"MuJoCo's offscreen renderer could not start ({exc}); set MUJOCO_GL=egl (or osmesa) "
                               "before mujoco is first imported, with libEGL (libegl1) or OSMesa installed") from None
        self._option = scene_option(model, sim.robot)
        self._scale = force_scale(sim.robot)
        self._cam = mujoco.MjvCamera()
        self._cam.azimuth, self._cam.elevation = camera[0], camera[1]
        self._cam.distance = camera[2] if camera[2] is not None else 0.8 * float(model.stat.extent)
        root = 0
        if sim.robot.floating_base:
            root = int(model.jnt_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint")])
        self._root = root
        self._every = max(1, int(round(1.0 / (FPS * sim.dt))))
        self._k = 0
        self.frames = 0
        self._gif = path.lower().endswith(".gif")
        self._images = []
        self._writer = None
        if not self._gif:
            import imageio_ffmpeg

            self._writer = imageio_ffmpeg.write_frames(path, (self.width, self.height), fps=FPS, quality=7,
                                                       macro_block_size=8)
            self._writer.send(None)

    def _frame(self) -> np.ndarray:
        from .overlay import add_overlay

        d = self.sim.data
        self._cam.lookat[:] = d.xpos[self._root] if self._root else self.sim.model.stat.center
        self._renderer.update_scene(d, self._cam, scene_option=self._option)
        if self.controller is not None:
            add_overlay(self._renderer.scene, self.controller, self._scale)
        return stamp_time(self._renderer.render(), self.sim.time)

    def __call__(self, sim, res) -> dict:
        out = self.inner(sim, res) if self.inner is not None else {}
        if self._k % self._every == 0:
            img = self._frame()
            if self._gif:
                self._images.append(img[::2, ::2].copy())  # (a GIF at half the size)
            else:
                self._writer.send(np.ascontiguousarray(img))
            self.frames += 1
        self._k += 1
        return out

    def close(self) -> str:
        if self._gif:
            from PIL import Image

            frames = [Image.fromarray(f) for f in self._images]
            if frames:
                frames[0].save(self.path, save_all=True, append_images=frames[1:], duration=int(1000 / FPS), loop=0)
        elif self._writer is not None:
            self._writer.close()
        self._renderer.close()
        return self.path
