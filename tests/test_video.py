"""Videos of a simulation: MuJoCo's offscreen renderer, encoded by imageio-ffmpeg or Pillow."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from dualarm_alloc.exceptions import InputError
from dualarm_alloc.sim import simulate

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
PIL = pytest.importorskip("PIL.Image")


def _offscreen_gl() -> bool:
    """An OpenGL MuJoCo can render offscreen with (OSMesa or EGL, or a display)."""
    import ctypes.util

    return bool(
        os.environ.get("DISPLAY")
        or ctypes.util.find_library("OSMesa")
        or ctypes.util.find_library("EGL")
    )


needs_gl = pytest.mark.skipif(
    not _offscreen_gl(), reason="no offscreen OpenGL (Debian: apt-get install libosmesa6)"
)


@pytest.fixture(scope="module")
def run():
    return simulate(duration=0.4)


def _green(frame: np.ndarray) -> int:
    """Pixels of f_e's green arrow (nothing else in the scene is green)."""
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return int(((g > 90) & (g > 1.6 * r) & (g > 1.6 * b)).sum())


@needs_gl
def test_render_mp4(run, tmp_path) -> None:
    path = run.render(tmp_path / "run.mp4", fps=25, size=(320, 240), progress=False)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == (320, 240)
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(240, 320, 3) for f in reader]
    assert len(frames) == int(0.4 * 25) + 1  # a frame every 40 ms, the first at t = 0
    assert all(_green(f) > 20 for f in frames)  # the task wrench's arrow is drawn

    # The drift inset's cursor walks right with time: the red column moves.
    def cursor(f: np.ndarray) -> int:  # the column of the inset (top right) reddest top to bottom
        inset = f[24:60, 200:].astype(int)
        return int(((inset[..., 0] > 150) & (inset[..., 1] < 100)).sum(axis=0).argmax())

    assert np.all(np.diff([cursor(f) for f in frames]) > 0)


@needs_gl
def test_render_gif_and_progress(run, tmp_path) -> None:
    seen: list[tuple[int, int]] = []
    path = run.render(
        tmp_path / "run.gif", fps=10, size=(160, 120), progress=lambda *a: seen.append(a)
    )
    with PIL.open(path) as im:
        assert im.size == (160, 120) and im.n_frames == 5
    assert seen[-1] == (5, 5) and len(seen) == 5


def test_render_refuses(run, tmp_path) -> None:
    with pytest.raises(InputError, match="path"):
        run.render(tmp_path / "run.avi")
    with pytest.raises(InputError, match="size"):
        run.render(tmp_path / "run.mp4", size=(321, 240))
    with pytest.raises(InputError, match="size"):
        run.render(tmp_path / "run.mp4", size=(0, 240))
    with pytest.raises(InputError, match="fps"):
        run.render(tmp_path / "run.mp4", fps=0)
    with pytest.raises(InputError, match="no recorded poses"):
        dataclasses.replace(run, scene=None).render(tmp_path / "run.mp4")


def test_no_opengl_is_one_clear_error(tmp_path) -> None:
    """Without an offscreen OpenGL (GLFW and no display) the error names the apt package."""
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["MUJOCO_GL"] = "glfw"
    code = (
        "from dualarm_alloc.sim import simulate\n"
        "from dualarm_alloc.exceptions import RenderingError\n"
        "r = simulate(duration=0.05)\n"
        "try:\n"
        f"    r.render({str(tmp_path / 'x.gif')!r}, progress=False)\n"
        "except RenderingError as e:\n"
        "    print('RenderingError:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "RenderingError:" in out.stdout, out.stderr
    assert "apt-get install libosmesa6" in out.stdout


@needs_gl
def test_cli_video_and_bag(tmp_path) -> None:
    pytest.importorskip("rosbags")
    from dualarm_alloc.cli import main

    video, bag = tmp_path / "v.gif", tmp_path / "bag"
    argv = ["simulate", "--method", "exact", "--duration", "0.2", "--no-figures"]
    code = main([*argv, "--video", str(video), "--bag", str(bag), "--out", str(tmp_path / "o")])
    assert code == 0 and video.stat().st_size > 0
    assert (bag / "metadata.yaml").exists() and list(bag.glob("*.mcap"))
    assert "v.gif" in (tmp_path / "o" / "report.md").read_text()


@needs_gl
def test_the_background_is_the_sea_and_the_scene_is_kept(run, tmp_path) -> None:
    """No skybox: the renderer's black background gets the sea, the scene's pixels stay.

    On a frame drawn by hand (the overlay alone), then on a rendered GIF.
    """
    from dualarm_alloc.sim.video import SEA, _Overlay

    w, h = 320, 240
    scene = np.zeros((h, w, 3), dtype=np.uint8)
    scene[100:140, 50:90] = (200, 120, 30)  # a lit body
    scene[150, 60] = (1, 1, 1)  # the darkest lit pixel is kept too
    from PIL import ImageDraw

    out = np.asarray(_Overlay(run, w, h, PIL, ImageDraw)(scene.copy(), 0))
    np.testing.assert_array_equal(out[100:140, 50:90], scene[100:140, 50:90])
    assert tuple(out[150, 60]) == (1, 1, 1)
    top, bottom = (np.round(255 * np.array(c)) for c in SEA)
    np.testing.assert_allclose(out[-1, w // 2], bottom, atol=1)  # under the time's label
    np.testing.assert_allclose(out[h // 2, 5], (top + bottom) / 2, atol=2)
    # In a rendered frame no pixel is left black: the background is the sea.
    path = run.render(tmp_path / "run.gif", fps=10, size=(w, h), progress=False)
    frame = np.asarray(PIL.open(path).convert("RGB"))
    assert not (frame.max(axis=2) == 0).any()
    assert _green(frame) > 20


def test_compose_is_mujocos_pose_product() -> None:
    """The batched pose product against MuJoCo's own quaternion functions, row by row."""
    import mujoco

    from dualarm_alloc.sim.scene import compose

    rng = np.random.default_rng(3)
    pose = rng.normal(size=(20, 7))
    pose[:, 3:] /= np.linalg.norm(pose[:, 3:], axis=1, keepdims=True)
    offset = rng.normal(size=7)
    offset[3:] /= np.linalg.norm(offset[3:])
    got = compose(pose, offset)
    for row, g in zip(pose, got, strict=True):
        R, q = np.empty(9), np.empty(4)
        mujoco.mju_quat2Mat(R, row[3:])
        mujoco.mju_mulQuat(q, row[3:], offset[3:])
        np.testing.assert_allclose(g[:3], row[:3] + R.reshape(3, 3) @ offset[:3], atol=1e-12)
        np.testing.assert_allclose(g[3:], q, atol=1e-12)
    np.testing.assert_allclose(compose(pose[0], offset), got[0], atol=0)  # one pose: (7,)


def test_the_path_tube_is_closed_and_faces_out() -> None:
    """Each prism of the tube is closed (every edge in two faces, opposite ways) and its
    faces point away from its centre (a prism is convex), as OpenGL's back-face culling
    needs."""
    from dualarm_alloc.sim.video import _tube

    t = np.linspace(0, 1.5, 9)
    pts = np.column_stack((np.cos(t), np.sin(t), 0.2 * t))
    vert, face = _tube(pts, 0.01)
    assert vert.shape == (6 * 8, 3) and face.shape == (8 * 8, 3)
    edges = [(int(f[i]), int(f[(i + 1) % 3])) for f in face for i in range(3)]
    assert sorted(edges) == sorted((b, a) for a, b in edges)  # closed, consistently wound
    for k, f in enumerate(face):
        mid = (pts[k // 8] + pts[k // 8 + 1]) / 2
        p = vert[f]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        assert np.dot(n, p.mean(axis=0) - mid) > 1e-9 * np.linalg.norm(n)


@needs_gl
def test_an_error_while_encoding_reaches_the_caller(run, tmp_path, monkeypatch) -> None:
    """The overlay and the encoder run on their own thread: an error there is raised by
    render (not lost, not a hang), and the renderer and ffmpeg are closed."""
    from dualarm_alloc.sim import video

    calls = []

    def broken(self, frame, r):
        calls.append(r)
        if len(calls) == 3:
            raise ZeroDivisionError("in the overlay")
        return frame

    monkeypatch.setattr(video._Overlay, "__call__", broken)
    with pytest.raises(ZeroDivisionError, match="in the overlay"):
        run.render(tmp_path / "run.mp4", fps=25, size=(64, 48), progress=False)
    assert len(calls) == 3  # nothing composed after the error


def test_opengls_alpha_says_what_was_drawn(run) -> None:
    """From OpenGL's BGRA (rows bottom first), a drawn black pixel stays black and an
    undrawn one gets the sea: the mask is the alpha, not the colour."""
    from PIL import ImageDraw

    from dualarm_alloc.sim.video import SEA, _Offscreen, _Overlay

    w, h = 320, 240
    gl = np.zeros((h, w, 4), dtype=np.uint8)  # OpenGL's rows: bottom first
    gl[h - 140 : h - 100, 50:90] = (30, 120, 200, 255)  # a lit body (B, G, R, A)
    gl[h - 1 - 150, 60] = (0, 0, 0, 255)  # drawn, and black
    reader = object.__new__(_Offscreen)
    reader.w, reader.h = w, h
    out = np.asarray(_Overlay(run, w, h, PIL, ImageDraw)(reader.image(gl), 0))
    np.testing.assert_array_equal(
        out[100:140, 50:90], np.broadcast_to((200, 120, 30), (40, 40, 3))
    )
    assert tuple(out[150, 60]) == (0, 0, 0)
    top, bottom = (np.round(255 * np.array(c)) for c in SEA)
    np.testing.assert_allclose(out[h // 2, 5], (top + bottom) / 2, atol=2)
