"""A simulation as a rosbag2: :func:`write_bag`, and the topics and frames it writes.

The bag is what a ROS 2 user opens in Foxglove, PlotJuggler or RViz: rosbag2
in MCAP storage (the default since ROS 2 Iron; sqlite3 on request), standard
messages only, one message per topic at every recorded row of the
:class:`~dualarm_alloc.sim.SimResult`, stamped with the simulated time.

Frames (REP 103: x forward, z up, metres, radians, right-handed; REP 105's
names where it has one):

=================  =====================================================
``world``          the fixed structure's frame: the clamp's frame O, the
                   library's world. The root of the tree.
``clamp``          O itself (the identity from ``world``): where the
                   clamping hand holds.
``base_link``      the vehicle's body (REP 105).
``point_b``        B, the point of the vehicle the disturbance acts at.
``tool``           E, the tool's frame.
``tool_target``    where the weld or the plan carries E.
=================  =====================================================

Every one is a child of ``world`` on ``/tf``, sent at every row. Topics:

- ``/clock`` (``rosgraph_msgs/Clock``): the simulated time;
- ``/joint_states`` (``sensor_msgs/JointState``): q [rad, m], qd [rad/s, m/s]
  and the torque applied [N·m, N]; ``/dualarm/pd_effort``: the PD's share;
- ``/dualarm/task_wrench``, ``/dualarm/contact_wrench``, ``/dualarm/audit_wrench``
  (``geometry_msgs/WrenchStamped`` in ``tool``): f_e, w_e as MuJoCo measures
  it, w_e as the statics audit finds it;
- ``/dualarm/disturbance``, ``/dualarm/disturbance_estimate`` (``WrenchStamped``
  in ``point_b``): the current's w_d at B, and what the allocator was told;
- ``/dualarm/thrust`` (``std_msgs/Float64MultiArray``): thrust per thruster [N],
  with thrusters;
- ``/dualarm/drift``, ``/dualarm/slip`` (``std_msgs/Float64``): B's distance from
  its plan, the tool's slide on the work piece (a frictional contact) [m];
- ``/tf`` (``tf2_msgs/TFMessage``): the frames above.

Wrenches are about their frame's origin and expressed in its axes, as ROS
reads a ``WrenchStamped`` (the library's own are in world axes: the bag turns
them). The planar robot's ``(fx, fy, mz)`` is the force ``(fx, fy, 0)`` and
the torque ``(0, 0, mz)`` in its x-y plane.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import InputError
from ..sim.scene import PosedRun, rotations, spatial_wrench
from ._messages import Messages, rosbags_module, stamp, typestore

__all__ = ["FRAME_NAMES", "TOPICS", "to_frame", "write_bag"]

#: The tf frame of each :data:`~dualarm_alloc.sim.scene.FRAMES`.
FRAME_NAMES = {
    "O": "clamp",
    "vehicle": "base_link",
    "B": "point_b",
    "E": "tool",
    "target": "tool_target",
}
#: The root of the tree.
WORLD = "world"

#: Every topic :func:`write_bag` may write, with its message type.
TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/dualarm/pd_effort": "sensor_msgs/msg/JointState",
    "/dualarm/task_wrench": "geometry_msgs/msg/WrenchStamped",
    "/dualarm/contact_wrench": "geometry_msgs/msg/WrenchStamped",
    "/dualarm/audit_wrench": "geometry_msgs/msg/WrenchStamped",
    "/dualarm/disturbance": "geometry_msgs/msg/WrenchStamped",
    "/dualarm/disturbance_estimate": "geometry_msgs/msg/WrenchStamped",
    "/dualarm/thrust": "std_msgs/msg/Float64MultiArray",
    "/dualarm/drift": "std_msgs/msg/Float64",
    "/dualarm/slip": "std_msgs/msg/Float64",
    "/tf": "tf2_msgs/msg/TFMessage",
}

STORAGES = ("mcap", "sqlite3")


def to_frame(w: FloatArray, R: FloatArray) -> FloatArray:
    """Wrenches in world axes ``(N, 6)`` expressed in the axes ``R`` (``(N, 3, 3)``)."""
    return np.hstack((np.einsum("nji,nj->ni", R, w[:, :3]), np.einsum("nji,nj->ni", R, w[:, 3:])))


def write_bag(
    result: PosedRun,
    path: str | Path,
    *,
    storage: str = "mcap",
    start: int = 0,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write a simulation as a rosbag2 directory: the topics and frames of this module.

    Parameters
    ----------
    result : SimResult
        A run of :func:`~dualarm_alloc.sim.simulate` (it keeps the poses the
        frames come from).
    path : str or Path
        The bag's directory; it must not exist (or ``overwrite``).
    storage : {"mcap", "sqlite3"}
        rosbag2's storage: MCAP (the default of ROS 2 since Iron, what Foxglove
        opens directly) or sqlite3.
    start : int
        The stamp of the run's time 0 [ns since the epoch]: 0 keeps the
        simulated time itself.
    overwrite : bool
        Replace an existing directory.
    progress : callable, optional
        ``progress(done, total)`` after each row.

    Returns
    -------
    Path
        The bag's directory.

    Raises
    ------
    ExtraNotInstalled
        Without ``rosbags`` (``pip install 'dualarm_alloc[ros]'``).
    InputError
        A result without poses, an unknown ``storage``, a negative ``start`` or
        an existing ``path``.
    """
    rb = rosbags_module()
    if storage not in STORAGES:
        raise InputError("storage", f"expected one of {STORAGES}, got {storage!r}")
    if isinstance(start, bool) or not isinstance(start, int | np.integer) or start < 0:
        raise InputError("start", f"expected a non-negative integer [ns], got {start!r}")
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise InputError("path", f"{path} exists (pass overwrite=True to replace it)")
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    frames = result.frames()
    scene = result.scene
    assert scene is not None  # frames() checked
    ns = stamp(result.t, int(start))
    R_e, R_b = rotations(frames["E"]), rotations(frames["B"])
    in_tool = {
        "/dualarm/task_wrench": to_frame(spatial_wrench(result.f_e), R_e),
        "/dualarm/contact_wrench": to_frame(spatial_wrench(result.w_e), R_e),
        "/dualarm/audit_wrench": to_frame(spatial_wrench(result.w_e_audit), R_e),
    }
    at_b = {
        "/dualarm/disturbance": to_frame(spatial_wrench(result.w_d), R_b),
        "/dualarm/disturbance_estimate": to_frame(spatial_wrench(result.w_d_estimate), R_b),
    }
    names = list(scene.joint_names)
    qd = result.qd if result.qd is not None else np.full_like(result.q, np.nan)
    store = typestore()
    M = Messages(store)
    plugin = getattr(rb.rosbag2.StoragePlugin, storage.upper())
    topics = [t for t in TOPICS if (t != "/dualarm/thrust" or result.u is not None)]
    topics = [t for t in topics if (t != "/dualarm/slip" or result.slip is not None)]
    N = len(ns)
    with rb.rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {t: writer.add_connection(t, TOPICS[t], typestore=store) for t in topics}

        def put(topic: str, msg: Any, when: int) -> None:
            writer.write(conns[topic], when, store.serialize_cdr(msg, TOPICS[topic]))

        for r in range(N):
            k = int(ns[r])
            put("/clock", M.Clock(clock=M.time(k)), k)
            put(
                "/joint_states",
                M.JointState(
                    header=M.header(k, ""),
                    name=names,
                    position=np.asarray(result.q[r], dtype=np.float64),
                    velocity=np.asarray(qd[r], dtype=np.float64),
                    effort=np.asarray(result.tau[r], dtype=np.float64),
                ),
                k,
            )
            put(
                "/dualarm/pd_effort",
                M.JointState(
                    header=M.header(k, ""),
                    name=names,
                    position=np.empty(0),
                    velocity=np.empty(0),
                    effort=np.asarray(result.tau_pd[r], dtype=np.float64),
                ),
                k,
            )
            for topic, w in in_tool.items():
                put(topic, M.wrench(k, FRAME_NAMES["E"], w[r]), k)
            for topic, w in at_b.items():
                put(topic, M.wrench(k, FRAME_NAMES["B"], w[r]), k)
            if result.u is not None:
                put("/dualarm/thrust", M.array(result.u[r], "thruster"), k)
            put("/dualarm/drift", M.Float64(data=float(result.drift[r])), k)
            if result.slip is not None:
                put("/dualarm/slip", M.Float64(data=float(result.slip[r])), k)
            tfs = [M.transform(k, WORLD, FRAME_NAMES[f], frames[f][r]) for f in FRAME_NAMES]
            put("/tf", M.TFMessage(transforms=tfs), k)
            if progress is not None:
                progress(r + 1, N)
    return path
