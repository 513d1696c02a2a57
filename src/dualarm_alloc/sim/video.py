"""A simulation as a video: :func:`render`, MuJoCo's offscreen renderer frame by frame.

Each frame poses the plant's model (its :class:`~dualarm_alloc.sim.scene.Scene`)
at a recorded row and draws, on top of MuJoCo's own scene:

- the robot: a capsule along every link, from each body to its children;
- the vehicle's hull (its box from the URDF or the planar plant), the fixed
  structure at O that the clamping hand holds, and the work piece: the path
  the tool's target follows (the arc, the plate's circle) and, with a
  frictional contact, the slab the tool presses;
- arrows at their points of application, the forces of the wrenches in world
  axes: the task's f_e (green) and the contact's w_e as MuJoCo measures it
  (red) at E, drawn to one scale so that a gap between them is the task
  missed, and the current's drag w_d (blue) at B, to its own scale;
- an inset of B's drift [mm] over the run with a cursor at the frame's time,
  and the method and the time.

OpenGL comes from :func:`~dualarm_alloc.sim.mujoco_tools.choose_gl` (EGL or
OSMesa, chosen before MuJoCo is imported). A frame is rendered on the calling
thread while the one before it is composed and encoded on another
(:class:`_Sink`: MuJoCo releases the GIL while OpenGL rasterises). Encoding
is by ``imageio-ffmpeg`` (the ffmpeg it ships: H.264 in ``.mp4`` and
``.mkv``, VP9 in ``.webm``) or, for a ``.gif``, Pillow. Both are the
``video`` extra: ``pip install 'dualarm_alloc[video]'``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..exceptions import ExtraNotInstalled, InputError, RenderingError
from .mujoco_tools import mujoco_module
from .scene import PosedRun, Scene, spatial_wrench

__all__ = ["VIDEO_FORMATS", "encoders", "render"]

#: A frame's pixels: (rows, columns, channels) bytes.
Pixels = NDArray[np.uint8]

#: The containers :func:`render` writes, with the codec ffmpeg is given (``None``: Pillow).
VIDEO_FORMATS = {".mp4": "libx264", ".mkv": "libx264", ".webm": "libvpx-vp9", ".gif": None}

#: Colours (RGBA) of the robot, the hull, the structure and the work piece.
ROBOT_RGBA = (0.85, 0.55, 0.15, 1.0)
HULL_RGBA = (0.95, 0.85, 0.2, 0.35)
STRUCTURE_RGBA = (0.45, 0.45, 0.5, 1.0)
PATH_RGBA = (0.2, 0.2, 0.2, 0.8)
WORKPIECE_RGBA = (0.7, 0.7, 0.75, 0.35)
#: The sea behind the scene (RGB, top and bottom of the frame): lit from above.
SEA = ((0.10, 0.19, 0.30), (0.04, 0.09, 0.21))
#: x264's options: its fastest preset, on one thread (the renderer has the other core; 2.0
#: against 2.7 ms of CPU a frame at 640 x 480, the same file).
_X264 = ["-preset", "ultrafast", "-threads", "1"]
#: Pillow's lookup table of the drawn pixels' mask: 0 (nothing drawn) 0, anything else 255.
_LIT = [0] + [255] * 255
#: The arrows' colours (RGBA): f_e, the measured w_e, the current's w_d.
ARROWS = {
    "f_e": (0.1, 0.75, 0.2, 0.9),
    "w_e": (0.9, 0.15, 0.1, 0.6),
    "w_d": (0.15, 0.35, 0.95, 0.9),
}
LABELS = {"f_e": "f_e task", "w_e": "w_e measured", "w_d": "w_d current at B"}
#: A new arrow's size, position and orientation, before mjv_connector sets them.
_ZERO, _EYE = np.zeros(3), np.eye(3).ravel()


def render(
    result: PosedRun,
    path: str | Path,
    *,
    fps: float = 25.0,
    size: tuple[int, int] = (640, 480),
    progress: bool | Callable[[int, int], None] = True,
) -> Path:
    """Render a simulation offscreen to a video file.

    Parameters
    ----------
    result : SimResult
        A run of :func:`~dualarm_alloc.sim.simulate` (it keeps the poses).
    path : str or Path
        The file: ``.mp4``, ``.mkv``, ``.webm`` (ffmpeg) or ``.gif`` (Pillow).
    fps : float
        Frames per second of simulated time (a frame shows the recorded row
        nearest its time; rows are 100 Hz by default).
    size : (int, int)
        Width and height [px], 16 to 4096 (even for ffmpeg's formats).
    progress : bool or callable
        A progress bar on stderr, or ``progress(done, total)`` per frame.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InputError
        An unknown format, a bad ``fps`` or ``size``, a result without poses.
    ExtraNotInstalled
        Without ``imageio-ffmpeg`` or Pillow (``pip install 'dualarm_alloc[video]'``).
    RenderingError
        Without an OpenGL context to render offscreen (the message says what
        to install: Debian's ``libosmesa6``).
    """
    path = Path(path)
    suffix, (Image, ImageDraw), encoder = encoders(path)
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps <= 240:
        raise InputError("fps", f"expected frames per second in (0, 240], got {fps!r}")
    w, h = _size(size, even=suffix != ".gif")
    scene, qpos, mocap = result.posed()
    mj = mujoco_module()
    model = visual_model(scene, w, h, path=_path(mocap[:, :3]))
    data = mj.MjData(model)
    rows = _rows(result.t, fps)
    bar = _bar(progress)
    draw = _Overlay(result, w, h, Image, ImageDraw)
    poses = result.frames()  # the poses of every row, once for the arrows and the camera
    arrows = _arrows(result, poses)
    cam = _camera(mj, poses, scene)
    path.parent.mkdir(parents=True, exist_ok=True)
    renderer = _renderer(mj, model, w, h)
    writer, sink = None, None
    try:
        if encoder is not None:
            writer = encoder.write_frames(
                str(path), (w, h), fps=fps, codec=VIDEO_FORMATS[suffix], quality=7,
                pix_fmt_out="yuv420p", macro_block_size=2, ffmpeg_log_level="error",
                output_params=_X264 if VIDEO_FORMATS[suffix] == "libx264" else None,
            )  # fmt: skip
            writer.send(None)
        sink = _Sink(lambda pixels, r: draw(renderer.image(pixels), r), writer)
        for i, r in enumerate(rows):
            data.qpos[:] = qpos[r]
            data.mocap_pos[0], data.mocap_quat[0] = mocap[r, :3], mocap[r, 3:]
            mj.mj_kinematics(model, data)
            renderer.update(data, cam)
            for start, vec, width, rgba in arrows(r):
                _arrow(mj, renderer.scene, start, vec, width, rgba)
            sink.put(renderer.render(), r)  # decoded, composed and encoded on the sink's thread
            if bar is not None:
                bar(i + 1, len(rows))
        frames = sink.close()
    finally:
        if sink is not None:
            sink.stop()
        renderer.close()
        if writer is not None:
            writer.close()
    if frames:
        frames[0].save(
            path, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0
        )
    return path


def visual_model(
    scene: Scene, width: int = 640, height: int = 480, path: FloatArray | None = None
) -> Any:
    """The plant's model with what the video draws: link capsules, the hull, the structure.

    ``path`` (points [m], world axes) is the tool target's path, drawn as one
    thin tube in the world (one mesh: OpenGL draws it in one call, where a
    line per segment cost a millisecond a frame). The geoms added are visual
    only (no contact, no mass: every body has its inertia given), so the
    model poses exactly as the simulated one.
    """
    mj = mujoco_module()
    spec = mj.MjSpec.from_string(scene.xml)
    spec.visual.quality.shadowsize = 0  # no shadow map, no multisampling: 3 ms a frame
    spec.visual.quality.offsamples = 0
    spec.visual.quality.numslices, spec.visual.quality.numstacks = 8, 4  # capsules ~10 px wide
    spec.visual.global_.offwidth, spec.visual.global_.offheight = width, height
    base = mj.MjModel.from_xml_string(scene.xml)
    d = mj.MjData(base)
    mj.mj_kinematics(base, d)
    extent = _extent(d.xpos[1:], d.site_xpos)
    radius = 0.012 * extent
    body = {b.name: b for b in spec.bodies}
    for i in range(1, base.nbody):
        b = base.body(i)
        if base.body_mocapid[i] >= 0:
            continue
        ends = [base.body_pos[c] for c in range(base.nbody) if base.body_parentid[c] == i]
        ends += [base.site_pos[s] for s in range(base.nsite) if base.site_bodyid[s] == i]
        ends = [e for e in ends if np.linalg.norm(e) > 1e-6]
        sb = body[b.name]
        for e in ends:
            sb.add_geom(type=mj.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, *e], size=[radius, 0, 0],
                        rgba=ROBOT_RGBA, contype=0, conaffinity=0, group=1)  # fmt: skip
        sb.add_geom(type=mj.mjtGeom.mjGEOM_SPHERE, size=[1.4 * radius, 0, 0],
                    rgba=ROBOT_RGBA, contype=0, conaffinity=0, group=1)  # fmt: skip
    if scene.workpiece is not None:  # seen through, so that the tool's arrows show
        spec.geom(scene.workpiece).rgba = WORKPIECE_RGBA
    if scene.hull is not None:
        half, centre, quat = scene.hull[:3], scene.hull[3:6], scene.hull[6:]
        if scene.planar:
            half = np.array([half[0], half[1], 0.15 * extent])
        body[scene.vehicle].add_geom(type=mj.mjtGeom.mjGEOM_BOX, size=half, pos=centre,
                                     quat=quat, rgba=HULL_RGBA, contype=0, conaffinity=0,
                                     group=1)  # fmt: skip
    spec.worldbody.add_geom(type=mj.mjtGeom.mjGEOM_BOX, size=[0.04 * extent] * 3,
                            rgba=STRUCTURE_RGBA, contype=0, conaffinity=0, group=1)  # fmt: skip
    if path is not None and len(path) > 1:
        vert, face = _tube(path, 0.3 * radius)
        spec.add_mesh(name="video_path", uservert=vert.ravel(), userface=face.ravel(),
                      inertia=mj.mjtMeshInertia.mjMESH_INERTIA_SHELL)  # fmt: skip
        spec.worldbody.add_geom(type=mj.mjtGeom.mjGEOM_MESH, meshname="video_path",
                                rgba=PATH_RGBA, contype=0, conaffinity=0, group=1)  # fmt: skip
    # No skybox: rasterising it in software cost twice the scene itself (10 of 16 ms a frame
    # at 640 x 480 under OSMesa); the sea is laid behind the scene by the overlay instead.
    return spec.compile()


def _extent(*points: FloatArray) -> float:
    """The size of the scene [m]: the largest side of the points' box (at least 0.1)."""
    p = np.vstack([np.atleast_2d(x) for x in points if len(x)])
    return float(max((p.max(axis=0) - p.min(axis=0)).max(), 0.1))


def _size(size: Any, *, even: bool) -> tuple[int, int]:
    """``size`` checked: two integers in [16, 4096], even for ffmpeg."""
    ok = (
        isinstance(size, tuple | list)
        and len(size) == 2
        and all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in size)
        and all(16 <= v <= 4096 for v in size)
    )
    if not ok or (even and any(v % 2 for v in size)):
        what = "even " if even else ""
        raise InputError("size", f"expected ({what}width, height) in 16..4096 px, got {size!r}")
    return int(size[0]), int(size[1])


def encoders(path: str | Path) -> tuple[str, tuple[Any, Any], Any]:
    """What writes ``path``: its suffix, Pillow's Image and ImageDraw, and imageio-ffmpeg.

    ``None`` for imageio-ffmpeg with a ``.gif`` (Pillow writes it).

    Raises
    ------
    InputError
        A suffix not in :data:`VIDEO_FORMATS`.
    ExtraNotInstalled
        Without the encoder the format needs.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise InputError(
            "path", f"expected one of {', '.join(VIDEO_FORMATS)}, got {Path(path).name!r}"
        )
    return suffix, _pillow(), None if VIDEO_FORMATS[suffix] is None else _ffmpeg()


def _pillow() -> tuple[Any, Any]:
    try:
        from PIL import Image, ImageDraw
    except ImportError as exc:
        raise ExtraNotInstalled("rendering a video", "pillow", "video") from exc
    return Image, ImageDraw


def _ffmpeg() -> Any:
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise ExtraNotInstalled("rendering a video", "imageio-ffmpeg", "video") from exc
    return imageio_ffmpeg


def _renderer(mj: Any, model: Any, w: int, h: int) -> _Offscreen:
    """MuJoCo's offscreen rendering, or :class:`RenderingError` saying what to install."""
    import os

    try:
        return _Offscreen(mj, model, w, h)
    except Exception as exc:
        gl = os.environ.get("MUJOCO_GL", "glfw (MuJoCo's default)")
        raise RenderingError(
            f"no OpenGL context to render offscreen with MUJOCO_GL={gl} ({exc}); install "
            "OSMesa (apt-get install libosmesa6) or EGL, or set MUJOCO_GL=osmesa|egl "
            "before mujoco is first imported"
        ) from None


class _Offscreen:
    """MuJoCo's offscreen framebuffer: a scene, its rendering, and the pixels read back.

    What :class:`mujoco.Renderer` does, from MuJoCo's public API, but read in
    the framebuffer's own byte order: glReadPixels in BGRA is a copy, where
    the RGB that ``mjr_readPixels`` asks for is converted pixel by pixel by
    software OpenGL (0.5 ms a frame at 640 x 480). Pillow flips the rows and
    reorders the bytes as it decodes them, on the encoder's thread
    (:meth:`image`). Without PyOpenGL (which MuJoCo's OSMesa and EGL contexts
    bring) it reads RGB through ``mjr_readPixels``.
    """

    def __init__(self, mj: Any, model: Any, w: int, h: int) -> None:
        self.mj, self.model, self.w, self.h = mj, model, w, h
        self.con = None
        self.gl = mj.GLContext(w, h)
        self.gl.make_current()  # rendered on this thread only, until close
        self.con = mj.MjrContext(model, mj.mjtFontScale.mjFONTSCALE_150)
        mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.scene = mj.MjvScene(model, maxgeom=1000)
        self.option = mj.MjvOption()
        self.rect = mj.MjrRect(0, 0, w, h)
        self.GL: Any = None
        try:
            from OpenGL import GL

            self.GL = GL
        except ImportError:  # pragma: no cover - MuJoCo's own contexts import it
            pass

    def update(self, data: Any, cam: Any) -> None:
        """The scene at ``data``'s pose, seen by ``cam``."""
        mj = self.mj
        mj.mjv_updateScene(self.model, data, self.option, None, cam, mj.mjtCatBit.mjCAT_ALL,
                           self.scene)  # fmt: skip

    def render(self) -> Pixels:
        """The scene rendered: the framebuffer's rows, bottom first (see :meth:`image`)."""
        self.mj.mjr_render(self.rect, self.scene, self.con)
        if self.GL is None:
            rgb = np.empty((self.h, self.w, 3), dtype=np.uint8)
            self.mj.mjr_readPixels(rgb, None, self.rect, self.con)
            return rgb
        out = np.empty((self.h, self.w, 4), dtype=np.uint8)
        self.GL.glReadPixels(0, 0, self.w, self.h, self.GL.GL_BGRA, self.GL.GL_UNSIGNED_BYTE, out)
        return out

    def image(self, pixels: Pixels) -> Any:
        """``render``'s pixels as a Pillow image, top row first.

        RGBA from OpenGL's BGRA (its alpha is zero exactly where nothing was
        drawn), else RGB.
        """
        from PIL import Image

        if pixels.shape[2] == 4:
            return Image.frombuffer("RGBA", (self.w, self.h), pixels, "raw", "BGRA", 0, -1)
        return Image.frombuffer("RGB", (self.w, self.h), pixels, "raw", "RGB", 0, -1)

    def close(self) -> None:
        """Free MuJoCo's GL resources, then the context."""
        if self.con is not None:
            with self.gl.as_current():
                self.con.free()
            self.con = None
        if self.gl is not None:
            self.gl.free()
            self.gl = None


def _rows(t: FloatArray, fps: float) -> FloatArray:
    """The recorded row nearest each frame's time."""
    times = np.arange(0.0, t[-1] - t[0] + 1e-9, 1.0 / fps) + t[0]
    i = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    nearer = np.where(times - t[i - 1] <= t[i] - times, i - 1, i)
    return nearer if len(t) > 1 else np.zeros(len(times), dtype=int)


def _bar(progress: bool | Callable[[int, int], None]) -> Callable[[int, int], None] | None:
    if progress is True:
        from ..cli.common import Progress

        return Progress("video", "frames")
    if progress is False or progress is None:
        return None
    if not callable(progress):
        raise InputError("progress", f"expected a bool or a callable, got {progress!r}")
    return progress


def _arrows(
    result: PosedRun, frames: dict[str, FloatArray]
) -> Callable[[int], list[tuple[FloatArray, FloatArray, float, Any]]]:
    """``arrows(row)``: each arrow's start, vector, width [m] and colour at a row."""
    points = [frames[k][:, :3] for k in ("vehicle", "E", "B")]
    extent = _extent(*points)
    f_e, w_e, w_d = (spatial_wrench(w)[:, :3] for w in (result.f_e, result.w_e, result.w_d))
    # Scaled to the run's 95th percentile, so that a contact's spike does not shrink the rest.
    peak_e = max(np.percentile(np.linalg.norm(np.vstack((f_e, w_e)), axis=1), 95), 1e-9)
    peak_d = max(np.percentile(np.linalg.norm(w_d, axis=1), 95), 1e-9)
    k_e, k_d = 0.35 * extent / peak_e, 0.35 * extent / peak_d  # [m/N]
    width = 0.02 * extent
    p_e, p_b = frames["E"][:, :3], frames["B"][:, :3]

    def at(r: int) -> list[tuple[FloatArray, FloatArray, float, Any]]:
        return [
            (p_e[r], k_e * f_e[r], width, ARROWS["f_e"]),
            (p_e[r], k_e * w_e[r], 1.6 * width, ARROWS["w_e"]),
            (p_b[r], k_d * w_d[r], width, ARROWS["w_d"]),
        ]

    return at


def _path(points: FloatArray, segments: int = 60) -> FloatArray:
    """The tool target's path thinned to at most ``segments`` (the work piece's surface)."""
    keep = np.unique(np.linspace(0, len(points) - 1, segments + 1).round().astype(int))
    pts = points[keep]
    moved = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6]
    out: FloatArray = pts[moved]
    return out


def _tube(points: FloatArray, radius: float) -> tuple[FloatArray, Any]:
    """A polyline as a tube of triangular prisms: vertices (6 m, 3) and faces (8 m, 3).

    Each of the ``m`` segments is its own closed prism (three sides and two
    caps), wound counter-clockwise seen from outside, as OpenGL's face
    culling keeps them.
    """
    p = np.asarray(points, dtype=float)
    a, b = p[:-1], p[1:]
    axis = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    helper = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(axis, u)
    angle = 2 * np.pi * np.arange(3) / 3
    ring = radius * (np.cos(angle)[:, None] * u[:, None] + np.sin(angle)[:, None] * v[:, None])
    verts = np.concatenate((a[:, None] + ring, b[:, None] + ring), axis=1)  # (m, 6, 3)
    prism = [(0, 2, 1), (3, 4, 5)]  # the caps at a and b, then each side's two triangles
    for i, j in ((0, 1), (1, 2), (2, 0)):
        prism += [(i, j, 3 + i), (j, 3 + j, 3 + i)]
    faces = 6 * np.arange(len(a))[:, None, None] + np.array(prism)[None]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)


def _arrow(mj: Any, scn: Any, start: FloatArray, vec: FloatArray, width: float, rgba: Any) -> None:
    """An arrow from ``start`` along ``vec`` in MuJoCo's scene (none for a null vector)."""
    if scn.ngeom >= scn.maxgeom or np.linalg.norm(vec) < 1e-9:
        return
    g = scn.geoms[scn.ngeom]
    mj.mjv_initGeom(g, mj.mjtGeom.mjGEOM_ARROW, _ZERO, _ZERO, _EYE, np.asarray(rgba, np.float32))
    mj.mjv_connector(g, mj.mjtGeom.mjGEOM_ARROW, width, np.asarray(start, dtype=float),
                     np.asarray(start + vec, dtype=float))  # fmt: skip
    scn.ngeom += 1


def _camera(mj: Any, frames: dict[str, FloatArray], scene: Scene) -> Any:
    """A fixed camera on the whole run: the planar robot from above, the UVMS from its side."""
    p = np.vstack([frames[k][:, :3] for k in ("vehicle", "E", "B", "O", "target")])
    if scene.hull is not None:  # the hull's corners, at the first row
        from scipy.spatial.transform import Rotation

        half, centre, quat = scene.hull[:3], scene.hull[3:6], scene.hull[6:]
        corners = centre + Rotation.from_quat(quat[[1, 2, 3, 0]]).apply(
            half * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        )
        v = frames["vehicle"][0]
        p = np.vstack((p, v[:3] + Rotation.from_quat(v[[4, 5, 6, 3]]).apply(corners)))
    lo, hi = p.min(axis=0), p.max(axis=0)
    cam = mj.MjvCamera()
    cam.type = mj.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (lo + hi) / 2
    extent = _extent(p)
    if scene.planar:
        cam.azimuth, cam.elevation, cam.distance = 90.0, -70.0, 1.9 * extent
    else:
        cam.azimuth, cam.elevation, cam.distance = 205.0, -30.0, 2.0 * extent
    return cam


class _Sink:
    """The second stage of the render: the overlay and the encoder, on their own thread.

    MuJoCo releases the GIL while OpenGL rasterises, so the frame before is
    composed and piped to ffmpeg (or quantised for Pillow's GIF) while the next
    one renders. Frames keep their order (one worker, a first-in-first-out
    queue of two); an error on the worker is raised by the next :meth:`put` or
    by :meth:`close`.
    """

    def __init__(self, draw: Callable[[Pixels, int], Any], writer: Any) -> None:
        import queue
        import threading

        self.draw, self.writer = draw, writer
        self.frames: list[Any] = []
        self.error: BaseException | None = None
        self.queue: queue.Queue[tuple[Pixels, int] | None] = queue.Queue(maxsize=2)
        self.thread = threading.Thread(target=self._work, name="video-encoder", daemon=True)
        self.thread.start()

    def _work(self) -> None:
        while (item := self.queue.get()) is not None:
            if self.error is not None:
                continue  # drain, so that put never blocks on a dead worker
            try:
                frame = self.draw(*item)  # a Pillow image
                if self.writer is not None:
                    self.writer.send(frame.tobytes())
                else:
                    self.frames.append(frame.quantize(colors=128))
            except BaseException as exc:  # raised on the caller's thread
                self.error = exc

    def put(self, frame: Pixels, row: int) -> None:
        """Queue a rendered frame (the renderer's own copy) and its recorded row."""
        self._raise()
        self.queue.put((frame, row))

    def close(self) -> list[Any]:
        """Wait for the frames queued; the GIF's frames (none for ffmpeg)."""
        self.stop()
        self._raise()
        return self.frames

    def stop(self) -> None:
        """Wait for the frames queued, raising nothing (after an error elsewhere)."""
        if self.thread.is_alive():
            self.queue.put(None)
            self.thread.join()

    def _raise(self) -> None:
        if self.error is not None:
            error, self.error = self.error, None
            raise error


class _Overlay:
    """What is drawn on each frame: the drift's inset with its cursor, the legend, the time."""

    def __init__(self, result: PosedRun, w: int, h: int, Image: Any, ImageDraw: Any) -> None:
        self.Image = Image
        self.t = result.t
        iw, ih = int(0.34 * w), int(0.24 * h)
        self.box = (w - iw - 8, 8, w - 8, 8 + ih)  # left, top, right, bottom
        x0, y0, x1, y1 = self.box
        self.plot = (x0 + 6, y0 + 16, x1 - 6, y1 - 6)
        px0, py0, px1, py1 = self.plot
        drift = 1e3 * result.drift  # [mm]
        top = max(float(drift.max()), 1e-6)
        span = max(float(self.t[-1] - self.t[0]), 1e-9)
        self.xs = px0 + (self.t - self.t[0]) / span * (px1 - px0)
        ys = py1 - drift / top * (py1 - py0)
        top_c, bottom_c = np.array(SEA[0]), np.array(SEA[1])
        rows = np.linspace(0.0, 1.0, h)[:, None]
        sea = np.round(255 * ((1 - rows) * top_c + rows * bottom_c)).astype(np.uint8)
        self.sea = Image.fromarray(
            np.ascontiguousarray(np.broadcast_to(sea[:, None, :], (h, w, 3)))
        )
        base = Image.new("RGB", (w, h))
        pen = ImageDraw.Draw(base)
        pen.rectangle(self.box, fill=(255, 255, 255), outline=(90, 90, 90))
        pen.line(list(zip(self.xs.tolist(), ys.tolist(), strict=True)), fill=(40, 40, 40), width=1)
        pen.text((x0 + 4, y0 + 2), f"drift of B, max {top:.3g} mm", fill=(0, 0, 0))
        y = 8
        for key, rgba in ARROWS.items():
            colour = tuple(int(255 * c) for c in rgba[:3])
            pen.rectangle((8, y + 2, 22, y + 10), fill=colour)
            pen.text((28, y), LABELS[key], fill=(255, 255, 255))
            y += 14
        drawn = np.asarray(base)
        # the inset's box, opaque; the legend's glyphs, over the scene
        self.inset = Image.fromarray(drawn[y0 : y1 + 1, x0 : x1 + 1])
        legend = drawn[8:y, 8:140]
        self.legend = Image.fromarray(legend)
        self.legend_mask = Image.fromarray(np.where(legend.any(axis=2), 255, 0).astype(np.uint8))
        self.label = _Label(f"{result.method}   t = ", Image, ImageDraw)
        self.h = h

    def __call__(self, frame: Any, r: int) -> Any:
        """``frame`` (RGB, an array or a Pillow image) on the sea, with the inset and the time.

        The scene is rendered on black (no skybox): its pixels left undrawn are
        the background, and get the sea's gradient. They are those of alpha zero
        in an RGBA frame (OpenGL's), and the black ones in an RGB frame (every
        colour of the scene is lit, so none of its own pixels is black). Pillow
        composes it within the box of the drawn pixels (outside it all is sea),
        then pastes the inset, the legend, the cursor and the time on it: the frame,
        an RGB Pillow image, is never copied out to an array.
        """
        Image = self.Image
        img = frame if isinstance(frame, Image.Image) else Image.fromarray(frame)
        out = self.sea.copy()
        if (box := img.getbbox()) is not None:
            lit = img.crop(box)
            drawn = lit.getchannel("A") if lit.mode == "RGBA" else lit.convert("L")
            out.paste(lit, box[:2], drawn.point(_LIT))
        out.paste(self.inset, self.box[:2])
        out.paste(self.legend, (8, 8), self.legend_mask)
        x = round(self.xs[r])
        _, py0, _, py1 = self.plot
        out.paste((220, 30, 30), (max(x - 1, 0), py0, x + 1, py1 + 1))
        self.label.paste(out, (8, self.h - 18), f"{self.t[r]:6.2f} s")
        return out


class _Label:
    """A line of text on a frame, a fixed prefix then a varying tail, from glyphs drawn once.

    Pillow draws each character of the tail once, at its advance, with the mask of
    its lit pixels; a frame's label is their pastes side by side (drawing the text
    anew cost 0.5 ms a frame).
    """

    def __init__(self, prefix: str, Image: Any, ImageDraw: Any, height: int = 14) -> None:
        pen = ImageDraw.Draw(Image.new("RGB", (1, 1)))
        self.height = height
        self.prefix = self._drawn(prefix, round(pen.textlength(prefix)), Image, ImageDraw)
        self.glyphs = {}
        for c in "0123456789.-+e s":  # what a time's format writes
            self.glyphs[c] = self._drawn(c, round(pen.textlength(c)), Image, ImageDraw)

    def _drawn(self, text: str, width: int, Image: Any, ImageDraw: Any) -> tuple[Any, Any]:
        """``text`` drawn in white on black, and the mask of its lit pixels."""
        img = Image.new("RGB", (max(width, 1), self.height))
        ImageDraw.Draw(img).text((0, 0), text, fill=(255, 255, 255))
        return img, img.convert("L").point(_LIT)

    def paste(self, image: Any, at: tuple[int, int], tail: str) -> None:
        """The prefix and ``tail`` written on ``image`` from ``at`` (its lit pixels; clipped)."""
        x, y = at
        for glyph, mask in (self.prefix, *(self.glyphs.get(c, self.glyphs[" "]) for c in tail)):
            image.paste(glyph, (x, y), mask)
            x += glyph.width
