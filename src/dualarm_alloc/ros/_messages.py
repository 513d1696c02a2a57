"""The ROS 2 side of a bag: the typestore, stamps and the standard messages the library writes.

Everything here goes through ``rosbags`` (pure Python, no ROS install): its
typestore builds the messages and serialises them to CDR, its writer and
reader keep the rosbag2 format. Nothing is written by hand.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .._validate import FloatArray
from ..exceptions import ExtraNotInstalled

__all__ = ["rosbags_module", "stamp", "typestore"]

#: The distribution whose message definitions the bags carry (an LTS: ``JointState``,
#: ``WrenchStamped``, ``TFMessage``, ``Clock`` and ``Float64MultiArray`` are the
#: same in every ROS 2 release).
DISTRO = "ROS2_JAZZY"


def rosbags_module() -> Any:
    """The ``rosbags`` package, or :class:`ExtraNotInstalled` with the pip hint."""
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError as exc:
        raise ExtraNotInstalled("ROS 2 bags", "rosbags", "ros") from exc
    return rosbags


_STORE: Any = None


def typestore() -> Any:
    """The ``rosbags`` typestore of :data:`DISTRO` (built once)."""
    global _STORE
    if _STORE is None:
        rb = rosbags_module()
        _STORE = rb.typesys.get_typestore(getattr(rb.typesys.Stores, DISTRO))
    return _STORE


class Messages:
    """The message classes of a typestore, by their short names."""

    def __init__(self, store: Any) -> None:
        t = store.types
        self.Time = t["builtin_interfaces/msg/Time"]
        self.Header = t["std_msgs/msg/Header"]
        self.JointState = t["sensor_msgs/msg/JointState"]
        self.Vector3 = t["geometry_msgs/msg/Vector3"]
        self.Quaternion = t["geometry_msgs/msg/Quaternion"]
        self.Wrench = t["geometry_msgs/msg/Wrench"]
        self.WrenchStamped = t["geometry_msgs/msg/WrenchStamped"]
        self.Transform = t["geometry_msgs/msg/Transform"]
        self.TransformStamped = t["geometry_msgs/msg/TransformStamped"]
        self.TFMessage = t["tf2_msgs/msg/TFMessage"]
        self.Clock = t["rosgraph_msgs/msg/Clock"]
        self.Float64 = t["std_msgs/msg/Float64"]
        self.Float64MultiArray = t["std_msgs/msg/Float64MultiArray"]
        self.MultiArrayLayout = t["std_msgs/msg/MultiArrayLayout"]
        self.MultiArrayDimension = t["std_msgs/msg/MultiArrayDimension"]

    def header(self, ns: int, frame: str) -> Any:
        """A header stamped ``ns`` nanoseconds in ``frame``."""
        return self.Header(stamp=self.time(ns), frame_id=frame)

    def time(self, ns: int) -> Any:
        """``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
        return self.Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))

    def wrench(self, ns: int, frame: str, w: FloatArray) -> Any:
        """``WrenchStamped`` of a spatial wrench ``(f, m)`` expressed in ``frame``."""
        return self.WrenchStamped(
            header=self.header(ns, frame),
            wrench=self.Wrench(
                force=self.Vector3(x=float(w[0]), y=float(w[1]), z=float(w[2])),
                torque=self.Vector3(x=float(w[3]), y=float(w[4]), z=float(w[5])),
            ),
        )

    def transform(self, ns: int, parent: str, child: str, pose: FloatArray) -> Any:
        """``TransformStamped``: ``child`` at ``pose`` (position, ``(w, x, y, z)``)."""
        p, (qw, qx, qy, qz) = pose[:3], pose[3:].tolist()
        return self.TransformStamped(
            header=self.header(ns, parent),
            child_frame_id=child,
            transform=self.Transform(
                translation=self.Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                rotation=self.Quaternion(x=qx, y=qy, z=qz, w=qw),
            ),
        )

    def array(self, values: FloatArray, label: str) -> Any:
        """``Float64MultiArray`` of a vector, its one dimension labelled ``label``."""
        dim = self.MultiArrayDimension(label=label, size=len(values), stride=len(values))
        return self.Float64MultiArray(
            layout=self.MultiArrayLayout(dim=[dim], data_offset=0),
            data=np.asarray(values, dtype=np.float64),
        )


def stamp(t: FloatArray, start: int = 0) -> npt.NDArray[np.int64]:
    """Times ``t`` [s] as integer nanoseconds after ``start`` [ns]."""
    ns: npt.NDArray[np.int64] = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    ns += np.int64(start)
    return ns
