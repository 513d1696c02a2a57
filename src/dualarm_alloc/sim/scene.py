"""The simulated robot posed again after a run: :class:`Scene` and the frames it gives.

A :class:`~dualarm_alloc.sim.SimResult` keeps MuJoCo's whole ``qpos`` and the
tool target's pose at every recorded row, and the plant's :class:`Scene`: its
model as MJCF and where the library's frames sit on its bodies. From them
:meth:`Scene.frames` gives the poses of the frames a user looks at (the
vehicle, B, O, E and the tool's target) in the world, the video
(:mod:`dualarm_alloc.sim.video`) draws the robot, and the rosbag writer
(:mod:`dualarm_alloc.ros`) sends them as ``tf2_msgs/TFMessage``.

The world is the library's: the clamp's frame O at the origin, x forward,
z up (REP 103); the planar robot lives in its x-y plane.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .._validate import FloatArray

__all__ = ["FRAMES", "PosedRun", "Scene", "rotations", "spatial_wrench"]

#: The frames :meth:`Scene.frames` gives, in this order: the vehicle's body, B on it,
#: O (the clamp's frame, the world's origin), E (the tool's frame) and the tool's
#: target (where the weld or the plan carries E).
FRAMES = ("vehicle", "B", "O", "E", "target")


@dataclass(frozen=True, eq=False)
class Scene:
    """What it takes to pose a simulated robot again from its recorded ``qpos``.

    Attributes
    ----------
    xml : str
        The plant's MuJoCo model (MJCF).
    vehicle, clamp, tool : str
        The bodies of the vehicle, the clamping hand and the task hand.
    b_offset, e_offset : (7,) ndarray
        B on the vehicle's body and E on the task hand's: position [m] and
        quaternion ``(w, x, y, z)`` in the body's frame.
    target_offset : (7,) ndarray
        E's frame on the target's mocap body (the identity but for the planar
        target, whose body carries E's angle itself).
    hull : (10,) ndarray or None
        The hull's box in the vehicle's frame: half sizes and centre [m], then
        its quaternion ``(w, x, y, z)``.
    workpiece : str or None
        The work piece's geom (a frictional contact's), if the model has one.
    planar : bool
        The planar robot (its wrenches are ``(fx, fy, mz)``).
    joint_names : tuple of str
        The library's joints, in its order.
    """

    xml: str
    vehicle: str
    clamp: str
    tool: str
    b_offset: FloatArray
    e_offset: FloatArray
    target_offset: FloatArray
    hull: FloatArray | None
    workpiece: str | None
    planar: bool
    joint_names: tuple[str, ...]

    def model(self) -> Any:
        """The model, compiled from :attr:`xml`."""
        from .mujoco_tools import mujoco_module

        mj = mujoco_module()
        return mj.MjModel.from_xml_string(self.xml)

    def frames(self, qpos: FloatArray, mocap: FloatArray) -> dict[str, FloatArray]:
        """Every :data:`FRAMES` pose at every row: ``(N, 7)`` position and ``(w, x, y, z)``.

        ``qpos`` is ``(N, nq)`` and ``mocap`` ``(N, 7)``, as
        :class:`~dualarm_alloc.sim.SimResult` records them.
        """
        from .mujoco_tools import mujoco_module

        mj = mujoco_module()
        m = self.model()
        d = mj.MjData(m)
        vb, tb = m.body(self.vehicle).id, m.body(self.tool).id
        N = qpos.shape[0]
        vehicle, tool = np.empty((N, 7)), np.empty((N, 7))
        for r in range(N):
            d.qpos[:] = qpos[r]
            mj.mj_kinematics(m, d)
            vehicle[r, :3], vehicle[r, 3:] = d.xpos[vb], d.xquat[vb]
            tool[r, :3], tool[r, 3:] = d.xpos[tb], d.xquat[tb]
        return {
            "vehicle": vehicle,
            "B": compose(vehicle, self.b_offset),
            "O": np.tile((0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0), (N, 1)),
            "E": compose(tool, self.e_offset),
            "target": compose(mocap, self.target_offset),
        }


def compose(pose: FloatArray, offset: FloatArray) -> FloatArray:
    """The pose ``offset`` (position, ``(w, x, y, z)``) of bodies at ``pose``, both ``(..., 7)``.

    Row by row: ``p + R(q) o_p`` and the Hamilton product ``q o_q``.
    """
    p, (w, x, y, z) = pose[..., :3], np.moveaxis(pose[..., 3:], -1, 0)
    o, (ow, ox, oy, oz) = offset[:3], offset[3:]
    # R(q) o, as v + 2 w (u x v) + 2 u x (u x v) with u the quaternion's vector part
    u = pose[..., 4:]
    c = np.cross(u, o)
    out = np.empty(np.broadcast_shapes(pose.shape, offset.shape))
    out[..., :3] = p + o + 2.0 * (w[..., None] * c + np.cross(u, c))
    out[..., 3] = w * ow - x * ox - y * oy - z * oz
    out[..., 4] = w * ox + x * ow + y * oz - z * oy
    out[..., 5] = w * oy - x * oz + y * ow + z * ox
    out[..., 6] = w * oz + x * oy - y * ox + z * ow
    return out


def urdf_box(urdf: str, link: str) -> FloatArray | None:
    """The first box of ``link`` in a URDF (collision, else visual) as :attr:`Scene.hull`."""
    import xml.etree.ElementTree as ET

    from scipy.spatial.transform import Rotation

    root = ET.fromstring(urdf)
    for el in root.iter("link"):
        if el.get("name") != link:
            continue
        for tag in ("collision", "visual"):
            for shape in el.findall(tag):
                box = shape.find("geometry/box")
                if box is None:
                    continue
                size = np.array([float(v) for v in (box.get("size") or "0 0 0").split()]) / 2
                origin = shape.find("origin")
                xyz = [0.0, 0.0, 0.0] if origin is None else origin.get("xyz", "0 0 0").split()
                rpy = [0.0, 0.0, 0.0] if origin is None else origin.get("rpy", "0 0 0").split()
                x, y, z, w = Rotation.from_euler("xyz", [float(v) for v in rpy]).as_quat()
                return np.concatenate((size, [float(v) for v in xyz], [w, x, y, z]))
    return None


def spatial_wrench(w: FloatArray) -> FloatArray:
    """``(N, 6)`` spatial wrenches ``(f, m)`` of planar ``(N, 3)`` or spatial ``(N, 6)`` ones.

    The planar robot's ``(fx, fy, mz)`` is the force ``(fx, fy, 0)`` and the torque
    ``(0, 0, mz)`` in its x-y plane; a single wrench gives one row.
    """
    w = np.atleast_2d(w)
    if w.shape[1] == 6:
        return w
    out = np.zeros((w.shape[0], 6))
    out[:, :2], out[:, 5] = w[:, :2], w[:, 2]
    return out


def rotations(poses: FloatArray) -> FloatArray:
    """The rotation matrices ``(N, 3, 3)`` of poses ``(N, 7)`` (position, ``(w, x, y, z)``)."""
    from scipy.spatial.transform import Rotation

    out: FloatArray = Rotation.from_quat(poses[:, [4, 5, 6, 3]]).as_matrix()  # scipy: x, y, z, w
    return out


def yaw_quat(theta: float) -> FloatArray:
    """The quaternion ``(w, x, y, z)`` of a turn by ``theta`` about z [rad]."""
    return np.array([np.cos(theta / 2), 0.0, 0.0, np.sin(theta / 2)])


class PosedRun(Protocol):
    """What the video and the bag read of a run: :class:`~dualarm_alloc.sim.SimResult`'s series.

    (A protocol, so that they need not import the result that calls them; its
    series are documented there.)
    """

    @property
    def t(self) -> FloatArray: ...  # noqa: D102

    @property
    def drift(self) -> FloatArray: ...  # noqa: D102

    @property
    def w_e(self) -> FloatArray: ...  # noqa: D102

    @property
    def f_e(self) -> FloatArray: ...  # noqa: D102

    @property
    def w_e_audit(self) -> FloatArray: ...  # noqa: D102

    @property
    def w_d(self) -> FloatArray: ...  # noqa: D102

    @property
    def w_d_estimate(self) -> FloatArray: ...  # noqa: D102

    @property
    def tau(self) -> FloatArray: ...  # noqa: D102

    @property
    def tau_pd(self) -> FloatArray: ...  # noqa: D102

    @property
    def q(self) -> FloatArray: ...  # noqa: D102

    @property
    def qd(self) -> FloatArray | None: ...  # noqa: D102

    @property
    def slip(self) -> FloatArray | None: ...  # noqa: D102

    @property
    def u(self) -> FloatArray | None: ...  # noqa: D102

    @property
    def method(self) -> str: ...  # noqa: D102

    @property
    def scene(self) -> Scene | None: ...  # noqa: D102

    def frames(self) -> dict[str, FloatArray]:
        """The poses of :data:`FRAMES` at every row."""
        ...

    def posed(self) -> tuple[Scene, FloatArray, FloatArray]:
        """The scene, ``qpos`` and ``mocap``, or an InputError if the run has none."""
        ...
