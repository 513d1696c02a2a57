"""A recorded motion run through an allocator and the statics audit: :func:`replay`.

A ROS 2 bag (rosbag2, sqlite3 or MCAP storage, read by ``rosbags``) holds a
robot's ``sensor_msgs/JointState`` and, optionally, the task's and the
disturbance's ``geometry_msgs/WrenchStamped``. :func:`read_recording` takes
them out for a robot, strictly:

- joints are matched by name (the message's order is free, extra joints are
  ignored and listed); a message without one of the robot's joints is refused;
- time is the header's stamp (the bag's receive time where a header has
  none); it must increase from message to message;
- a gap in the joint states over ``max_gap`` (default 1.5 times the median
  period: one dropped message) is refused;
- every joint state needs a wrench message within ``tolerance`` (default half
  the median period) on each wrench topic given.

Each refusal is an :class:`~dualarm_alloc.exceptions.InputError` of one line
that says where. :func:`replay` then allocates every sample in one batch
(:func:`~dualarm_alloc.batch.allocate_batch`, whose ``w_e`` and ``s`` are the
statics audit of the torques it returns) and :func:`write_replay_bag` writes
the torques back as a bag to lay over the recording.

Wrench frames: ``tool`` (E's axes, about E: what :func:`~dualarm_alloc.ros.write_bag`
writes) or ``world``/empty (world axes, about E) for the task; ``point_b``
(B's axes, about B) or ``world``/empty (world axes, about B) for the
disturbance. The planar robot reads ``(force.x, force.y, torque.z)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter
from typing import Any

import numpy as np
import numpy.typing as npt

from .._validate import FloatArray
from ..exceptions import InputError
from ..robot import Robot
from ._messages import Messages, rosbags_module, typestore

__all__ = ["Recording", "ReplayResult", "read_recording", "replay", "write_replay_bag"]

WORLD_FRAMES = ("", "world")


@dataclass(frozen=True, eq=False)
class Recording:
    """A recorded motion, sample by sample, in the robot's joint order.

    Attributes
    ----------
    t : (N,) ndarray
        Time from the first sample [s].
    stamps : (N,) ndarray of int64
        The samples' stamps [ns].
    q : (N, n) ndarray
        Joints [rad, m].
    qd : (N, n) ndarray or None
        Their rates, where every message had them [rad/s, m/s].
    f_e, w_d : (N, d) ndarray
        Task wrench at E and disturbance at B in world axes [N, N·m]:
        the topics' messages matched to each sample, or the constants given.
    ignored : tuple of str
        Joints of the messages the robot does not have.
    source : str
        Where the samples came from (the bag and the topics).
    """

    t: FloatArray
    stamps: npt.NDArray[np.int64]
    q: FloatArray
    qd: FloatArray | None
    f_e: FloatArray
    w_d: FloatArray
    ignored: tuple[str, ...] = ()
    source: str = ""


@dataclass(frozen=True, eq=False)
class ReplayResult:
    """The allocation and audit of every sample of a :class:`Recording`.

    ``tau`` (N, n) [N·m, N]; ``w_e`` and ``s`` (N, d): the statics audit's
    wrench at E and the platform wrench left for the vehicle; ``status`` per
    sample; ``limit`` the torque limits (or None); ``elapsed`` the wall time of
    the allocation and audit [s].
    """

    recording: Recording
    method: str
    tau: FloatArray
    w_e: FloatArray
    s: FloatArray
    status: Any
    limit: FloatArray | None
    elapsed: float
    feedforward: str = "static"
    options: dict[str, Any] = field(default_factory=dict)


def read_recording(
    robot: Robot,
    bag: str | Path,
    *,
    joint_topic: str = "/joint_states",
    wrench_topic: str | None = None,
    disturbance_topic: str | None = None,
    f_e: Any = None,
    w_d: Any = None,
    max_gap: float | None = None,
    tolerance: float | None = None,
) -> Recording:
    """The joint states (and wrenches) of a bag, checked sample by sample: see the module.

    ``f_e`` and ``w_d`` are constant wrenches (world axes) used where no topic
    is given; zeros by default.

    Raises
    ------
    ExtraNotInstalled
        Without ``rosbags``.
    InputError
        A bag that cannot be read, a missing topic or joint, time that does
        not increase, a gap, an unmatched wrench, an unknown frame.
    """
    rosbags_module()  # the pip hint, if it is missing
    from rosbags.highlevel import AnyReader

    path = Path(bag)
    if not path.exists():
        raise InputError("bag", f"{path} does not exist")
    names = list(robot_joint_names(robot))
    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as exc:  # rosbags' errors for a directory that is not a bag
        raise InputError("bag", f"{path}: not a rosbag2 ({type(exc).__name__}: {exc})") from None
    try:
        topics = {c.topic: c for c in reader.connections}
        states = _messages(reader, topics, joint_topic, "sensor_msgs/msg/JointState", path)
        stamps = np.array([_stamp(ns, m) for ns, m in states], dtype=np.int64)
        _check_time(stamps, joint_topic)
        period = float(np.median(np.diff(stamps))) if len(stamps) > 1 else 0.0
        gap = 1.5 * period * 1e-9 if max_gap is None else float(max_gap)
        if len(stamps) > 1 and gap > 0:
            big = np.flatnonzero(np.diff(stamps) * 1e-9 > gap)
            if len(big):
                k = int(big[0])
                raise InputError(
                    "bag",
                    f"{joint_topic}: {np.diff(stamps)[k] * 1e-9:.4g} s without a message after "
                    f"t = {(stamps[k] - stamps[0]) * 1e-9:.4g} s (the period is "
                    f"{period * 1e-9:.4g} s: a dropped message?); max_gap (--max-gap) accepts it",
                )
        q, qd, ignored = _joints(states, names, joint_topic, stamps)
        tol = 0.5 * period * 1e-9 if tolerance is None else float(tolerance)
        d = robot.dim
        wrenches: dict[str, tuple[FloatArray, npt.NDArray[np.bool_]]] = {}
        for label, topic, frames in (
            ("f_e", wrench_topic, ("tool", *WORLD_FRAMES)),
            ("w_d", disturbance_topic, ("point_b", *WORLD_FRAMES)),
        ):
            if topic is None:
                continue
            msgs = _messages(reader, topics, topic, "geometry_msgs/msg/WrenchStamped", path)
            wrenches[label] = _matched(msgs, stamps, tol, topic, frames)
    finally:
        reader.close()
    f, w = (_constant(name, v, d, len(stamps)) for name, v in (("f_e", f_e), ("w_d", w_d)))
    if wrenches:
        R_e, R_b = orientations(robot, q)
        if "f_e" in wrenches:
            f = _to_world(*wrenches["f_e"], R_e, d)
        if "w_d" in wrenches:
            w = _to_world(*wrenches["w_d"], R_b, d)
    source = f"{path} {joint_topic}" + "".join(
        f" {t}" for t in (wrench_topic, disturbance_topic) if t is not None
    )
    t = (stamps - stamps[0]) * 1e-9
    return Recording(t, stamps, q, qd, f, w, ignored, source)


def replay(
    robot: Robot,
    recording: Recording,
    method: str = "qp",
    *,
    feedforward: str = "static",
    **options: Any,
) -> ReplayResult:
    """Allocate every sample of ``recording`` with ``method`` and audit it.

    ``feedforward="dynamic"`` carries each sample's inertial load (the
    recorded rates, and accelerations by central differences of them): the
    robot in motion, as :func:`~dualarm_alloc.allocate` takes ``qd`` and ``qdd``.
    ``options`` go to :func:`~dualarm_alloc.batch.allocate_batch` (``limits``, ...).

    Raises
    ------
    InputError
        An unknown ``feedforward``; a dynamic one without recorded rates.
    SingularConfigurationError
        At a singular sample (``row`` names it).
    """
    from ..batch import allocate_batch

    if feedforward not in ("static", "dynamic"):
        raise InputError("feedforward", f"expected 'static' or 'dynamic', got {feedforward!r}")
    motion: dict[str, Any] = {}
    if feedforward == "dynamic":
        if recording.qd is None:
            raise InputError("feedforward", "'dynamic' needs the joint states' velocities")
        qdd = (
            np.gradient(recording.qd, recording.t, axis=0)
            if len(recording.t) > 1
            else np.zeros_like(recording.qd)
        )
        motion = {"qd": recording.qd, "qdd": qdd}
    t0 = perf_counter()
    res = allocate_batch(
        robot, recording.q, recording.f_e, recording.w_d, method, **motion, **options
    )
    elapsed = perf_counter() - t0
    limits = options.get("limits")
    limit = None if limits is None else np.broadcast_to(limits.tau_max, (robot_n(robot),))
    return ReplayResult(
        recording, method, res.tau, res.w_e, res.s, res.status, limit, elapsed, feedforward,
        {k: v for k, v in options.items() if k != "limits"},
    )  # fmt: skip


def write_replay_bag(result: ReplayResult, robot: Robot, path: str | Path,
                     storage: str = "mcap") -> Path:  # fmt: skip
    """The replay as a bag stamped like the recording, to lay over it in Foxglove.

    Topics: ``/dualarm/allocated_effort`` (``JointState``: the recorded q and the
    allocated torques), ``/dualarm/task_wrench`` and ``/dualarm/audit_wrench``
    (in ``tool``: f_e and the audit's w_e), ``/dualarm/platform_wrench`` (the
    vehicle's share s, in ``point_b``). ``path`` must not exist.
    """
    from ..sim.scene import spatial_wrench
    from .bag import STORAGES, to_frame

    rb = rosbags_module()
    if storage not in STORAGES:
        raise InputError("storage", f"expected one of {STORAGES}, got {storage!r}")
    path = Path(path)
    if path.exists():
        raise InputError("path", f"{path} exists")
    rec = result.recording
    R_e, R_b = orientations(robot, rec.q)
    local = {
        "/dualarm/task_wrench": ("tool", to_frame(spatial_wrench(rec.f_e), R_e)),
        "/dualarm/audit_wrench": ("tool", to_frame(spatial_wrench(result.w_e), R_e)),
        "/dualarm/platform_wrench": ("point_b", to_frame(spatial_wrench(result.s), R_b)),
    }
    store = typestore()
    M = Messages(store)
    names = list(robot_joint_names(robot))
    kind = {"/dualarm/allocated_effort": "sensor_msgs/msg/JointState"}
    kind.update({t: "geometry_msgs/msg/WrenchStamped" for t in local})
    plugin = getattr(rb.rosbag2.StoragePlugin, storage.upper())
    with rb.rosbag2.Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {t: writer.add_connection(t, k, typestore=store) for t, k in kind.items()}
        for r, ns in enumerate(rec.stamps.tolist()):
            js = M.JointState(
                header=M.header(ns, ""), name=names, position=np.asarray(rec.q[r], dtype=float),
                velocity=np.empty(0), effort=np.asarray(result.tau[r], dtype=float),
            )  # fmt: skip
            writer.write(conns["/dualarm/allocated_effort"], ns,
                         store.serialize_cdr(js, kind["/dualarm/allocated_effort"]))  # fmt: skip
            for topic, (frame, w) in local.items():
                msg = M.wrench(ns, frame, w[r])
                writer.write(conns[topic], ns, store.serialize_cdr(msg, kind[topic]))
    return path


def robot_joint_names(robot: Robot) -> tuple[str, ...]:
    """The robot's joint names: a URDF's, or ``q0 ... q{n-1}`` for the planar robot."""
    names = getattr(robot, "joint_names", None)
    if names is not None:
        return tuple(names)
    return tuple(f"q{j}" for j in range(robot_n(robot)))


def robot_n(robot: Robot) -> int:
    """The robot's number of joints."""
    from ..robot import as_robot

    return int(as_robot(robot).n_joints)


def orientations(robot: Robot, Q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """E's and B's rotation matrices ``(N, 3, 3)`` in the world at every row of ``Q``."""
    from scipy.spatial.transform import Rotation

    if robot.dim == 3:
        from ..batch import batch_kinematics

        kin = batch_kinematics(robot, Q, nullspace=False)
        rot = [Rotation.from_euler("z", kin[x][:, 2:3]).as_matrix() for x in ("x_e", "x_b")]
        return rot[0], rot[1]
    kins = [robot.kinematics(qk) for qk in Q]
    R_e = Rotation.from_rotvec(np.array([k.x_e[3:] for k in kins])).as_matrix()
    R_b = np.array([k.R_b for k in kins])  # type: ignore[attr-defined]
    return R_e, R_b


def _messages(reader: Any, topics: dict[str, Any], topic: str, msgtype: str,
              path: Path) -> list[tuple[int, Any]]:  # fmt: skip
    if topic not in topics:
        have = ", ".join(sorted(topics)) or "none"
        raise InputError("bag", f"{path} has no topic {topic} (its topics: {have})")
    conn = topics[topic]
    if conn.msgtype != msgtype:
        raise InputError("bag", f"{topic} carries {conn.msgtype}, expected {msgtype}")
    out = [(ns, reader.deserialize(raw, conn.msgtype)) for _, ns, raw in reader.messages([conn])]
    if not out:
        raise InputError("bag", f"{topic} has no messages")
    return out


def _stamp(ns: int, msg: Any) -> int:
    """A message's header stamp [ns], or the bag's receive time where it has none."""
    s = msg.header.stamp
    header = int(s.sec) * 1_000_000_000 + int(s.nanosec)
    return header if header else int(ns)


def _check_time(stamps: npt.NDArray[np.int64], topic: str) -> None:
    back = np.flatnonzero(np.diff(stamps) <= 0)
    if len(back):
        k = int(back[0]) + 1
        raise InputError(
            "bag",
            f"{topic}: time does not increase at message {k} ({stamps[k] * 1e-9:.9f} s after "
            f"{stamps[k - 1] * 1e-9:.9f} s)",
        )


def _joints(
    states: list[tuple[int, Any]], names: list[str], topic: str, stamps: npt.NDArray[np.int64]
) -> tuple[FloatArray, FloatArray | None, tuple[str, ...]]:
    N, n = len(states), len(names)
    q = np.empty((N, n))
    qd: FloatArray | None = np.empty((N, n))
    ignored: set[str] = set()
    order: dict[tuple[str, ...], list[int]] = {}
    for r, (_, msg) in enumerate(states):
        key = tuple(msg.name)
        idx = order.get(key)
        if idx is None:
            where = {nm: i for i, nm in enumerate(key)}
            missing = [nm for nm in names if nm not in where]
            if missing:
                raise InputError(
                    "bag",
                    f"{topic}: the message at t = {(stamps[r] - stamps[0]) * 1e-9:.4g} s lacks "
                    f"the robot's joints {', '.join(missing)} (it has {', '.join(key) or 'none'})",
                )
            idx = order[key] = [where[nm] for nm in names]
            ignored.update(nm for nm in key if nm not in set(names))
        pos = np.asarray(msg.position, dtype=float)
        if len(pos) != len(key):
            raise InputError(
                "bag", f"{topic}: message {r} has {len(key)} names, {len(pos)} positions"
            )
        q[r] = pos[idx]
        vel = np.asarray(msg.velocity, dtype=float)
        if qd is not None and len(vel) == len(key):
            qd[r] = vel[idx]
        else:
            qd = None
    if not np.all(np.isfinite(q)):
        r = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
        raise InputError("bag", f"{topic}: message {r} has a non-finite position")
    if qd is not None and not np.all(np.isfinite(qd)):
        qd = None
    return q, qd, tuple(sorted(ignored))


def _matched(msgs: list[tuple[int, Any]], stamps: npt.NDArray[np.int64], tol: float, topic: str,
             frames: tuple[str, ...]) -> tuple[FloatArray, npt.NDArray[np.bool_]]:  # fmt: skip
    """Each sample's nearest wrench message (within ``tol`` [s]) and whether it is local.

    Local: in ``frames[0]``'s axes (the others are world axes).
    """
    ws = np.array([_stamp(ns, m) for ns, m in msgs], dtype=np.int64)
    order = np.argsort(ws, kind="stable")
    ws = ws[order]
    i = np.clip(np.searchsorted(ws, stamps), 1, max(len(ws) - 1, 1))
    if len(ws) == 1:
        near = np.zeros(len(stamps), dtype=int)
    else:
        near = np.where(stamps - ws[i - 1] <= ws[i] - stamps, i - 1, i)
    off = np.abs(ws[near] - stamps) * 1e-9
    bad = np.flatnonzero(off > tol)
    if len(bad):
        k = int(bad[0])
        raise InputError(
            "bag",
            f"{topic}: no message within {tol * 1e3:.3g} ms of the joint state at t = "
            f"{(stamps[k] - stamps[0]) * 1e-9:.4g} s (the nearest is {off[k] * 1e3:.3g} ms away)",
        )
    chosen = [msgs[int(order[j])][1] for j in near]
    local = np.empty(len(chosen), dtype=bool)
    W = np.empty((len(chosen), 6))
    for r, m in enumerate(chosen):
        frame = m.header.frame_id
        if frame not in frames:
            raise InputError("bag", f"{topic}: frame {frame!r}, expected one of {frames}")
        local[r] = frame == frames[0]
        f, tq = m.wrench.force, m.wrench.torque
        W[r] = (f.x, f.y, f.z, tq.x, tq.y, tq.z)
    return W, local


def _to_world(W: FloatArray, local: npt.NDArray[np.bool_], R: FloatArray, d: int) -> FloatArray:
    """Wrenches (N, 6), those flagged ``local`` in the axes ``R`` (N, 3, 3), in world axes."""
    out = W.copy()
    out[local, :3] = np.einsum("nij,nj->ni", R[local], W[local, :3])
    out[local, 3:] = np.einsum("nij,nj->ni", R[local], W[local, 3:])
    planar: FloatArray = out[:, [0, 1, 5]]
    return out if d == 6 else planar


def _constant(name: str, value: Any, d: int, N: int) -> FloatArray:
    if value is None:
        return np.zeros((N, d))
    v = np.asarray(value, dtype=float)
    if v.shape != (d,) or not np.all(np.isfinite(v)):
        raise InputError(name, f"expected {d} finite numbers, got {value!r}")
    return np.tile(v, (N, 1))
