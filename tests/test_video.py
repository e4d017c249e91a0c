"""``osc validate NAME --video``: a real MP4 (read back: size, frame count at 30 fps) and GIF of a closed-loop run
rendered offscreen with the robot's visual meshes, and the refusals of bad options. Run in a subprocess: MuJoCo
picks its OpenGL platform (EGL) when first imported."""

import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _osc(*args):
    env = dict(os.environ, MUJOCO_GL="egl")
    return subprocess.run([sys.executable, "-m", "osc.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=300)


def _egl_works() -> bool:
    code = "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 16, 16).render()"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, env=dict(os.environ, MUJOCO_GL="egl"))
    return r.returncode == 0


needs_egl = pytest.mark.skipif(not _egl_works(), reason="no headless OpenGL (EGL) on this machine")


@needs_egl
def test_a_run_is_rendered_to_an_mp4(tmp_path):
    import imageio_ffmpeg

    path = tmp_path / "hold.mp4"
    r = _osc("validate", "hold", "--duration", "1.0", "--video", str(path), "--video-size", "320x240")
    assert r.returncode == 0, r.stderr
    assert f"video written to {path}" in r.stdout
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    assert tuple(meta["size"]) == (320, 240) and meta["fps"] == 30
    images = [np.frombuffer(f, dtype=np.uint8) for f in frames]
    assert 29 <= len(images) <= 31  # 30 frames a simulated second
    assert images[0].reshape(240, 320, 3).std() > 5  # the robot is drawn, not a blank frame


@needs_egl
def test_a_gif_too(tmp_path):
    from PIL import Image

    path = tmp_path / "reach.gif"
    r = _osc("validate", "panda-reach", "--duration", "1.1", "--video", str(path), "--video-size", "160x120",
             "--camera", "90,-10,2.5")
    assert r.returncode == 0, r.stderr
    with Image.open(path) as im:  # (a GIF at half the size; Pillow merges frames that do not change)
        assert im.n_frames >= 10 and im.size == (80, 60)


@pytest.mark.parametrize("args,message", [
    (["--video", "out.avi"], "--video must name a .mp4 or .gif file, got 'out.avi'"),
    (["--video", "out.mp4", "--video-size", "big"], "--video-size must be WIDTHxHEIGHT (e.g. 1280x720), got 'big'"),
    (["--video", "out.mp4", "--camera", "1"], "--camera must be AZIMUTH,ELEVATION[,DISTANCE]"),
])
def test_bad_video_options_are_refused(args, message):
    r = _osc("validate", "hold", "--duration", "0.1", *args)
    assert r.returncode == 2 and message in r.stderr
