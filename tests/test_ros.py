"""ROS 2 bags out and in: written through rosbags, read back by rosbags and by mcap."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dualarm_alloc import Limits, Thrusters
from dualarm_alloc.exceptions import InputError
from dualarm_alloc.sim import simulate

rosbags = pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader  # noqa: E402

from dualarm_alloc.ros import TOPICS  # noqa: E402


@pytest.fixture(scope="module")
def planar_run():
    """A planar run with thrusters and a frictional contact: every topic the bag has."""
    return simulate(
        method="qp",
        duration=0.5,
        contact="friction",
        limits=Limits(60.0),
        thrusters=Thrusters.planar(300.0, 60.0),
    )


def _rot(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion, written out (not the code's scipy)."""
    w, x, y, z = q_wxyz / np.linalg.norm(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _read_rosbags(path: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([path]) as reader:
        for conn, ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ns, reader.deserialize(raw, conn.msgtype)))
    return out


def _read_mcap(path: Path) -> dict[str, list[tuple[int, object]]]:
    mcap_reader = pytest.importorskip("mcap.reader")
    decoder = pytest.importorskip("mcap_ros2.decoder")
    out: dict[str, list[tuple[int, object]]] = {}
    (file,) = path.glob("*.mcap")
    with file.open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[decoder.DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, msg))
    return out


def _wrench(msg) -> np.ndarray:
    f, m = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, m.x, m.y, m.z])


def _planar6(w: np.ndarray) -> np.ndarray:
    return np.array([w[0], w[1], 0.0, 0.0, 0.0, w[2]])


def _check_bag(result, messages: dict[str, list[tuple[int, object]]]) -> None:
    """Every message against the SimResult, its frames against the robot's own kinematics."""
    from dualarm_alloc import DualArm

    robot = DualArm.paper()
    N = len(result.t)
    expected = set(TOPICS)
    assert set(messages) == expected
    stamps = np.round(result.t * 1e9).astype(np.int64)
    for topic, rows in messages.items():
        assert len(rows) == N, topic
        assert [ns for ns, _ in rows] == stamps.tolist(), topic
    names = [f"q{j}" for j in range(robot.n_joints)]
    for r in range(N):
        js = messages["/joint_states"][r][1]
        assert list(js.name) == names
        assert js.header.stamp.sec * 10**9 + js.header.stamp.nanosec == stamps[r]
        np.testing.assert_array_equal(js.position, result.q[r])
        np.testing.assert_array_equal(js.velocity, result.qd[r])
        np.testing.assert_array_equal(js.effort, result.tau[r])
        pd = messages["/dualarm/pd_effort"][r][1]
        np.testing.assert_array_equal(pd.effort, result.tau_pd[r])
        np.testing.assert_array_equal(messages["/dualarm/thrust"][r][1].data, result.u[r])
        assert messages["/dualarm/drift"][r][1].data == result.drift[r]
        assert messages["/dualarm/slip"][r][1].data == result.slip[r]
        clock = messages["/clock"][r][1].clock
        assert clock.sec * 10**9 + clock.nanosec == stamps[r]
        tf = {t.child_frame_id: t for t in messages["/tf"][r][1].transforms}
        assert {t.header.frame_id for t in tf.values()} == {"world"}
        pose = {}
        for name, t in tf.items():
            tr, q = t.transform.translation, t.transform.rotation
            pose[name] = (np.array([tr.x, tr.y, tr.z]), _rot(np.array([q.w, q.x, q.y, q.z])))
        # The frames against the robot's kinematics at the recorded q (not MuJoCo's):
        # the tool's E and the vehicle's B where the closed chain puts them.
        kin = robot.kinematics(result.q[r])
        p_e, R_e = pose["tool"]
        give = 5e-5  # [m, rad]: the clamp's weld gives a little under its load
        np.testing.assert_allclose(p_e[:2], kin.x_e[:2], atol=give)
        assert p_e[2] == pytest.approx(0.0, abs=1e-9)
        turn = np.arctan2(R_e[1, 0], R_e[0, 0]) - kin.x_e[2]
        assert abs(np.angle(np.exp(1j * turn))) <= give
        p_b = pose["point_b"][0]
        np.testing.assert_allclose(p_b[:2], kin.x_b[:2], atol=give)
        np.testing.assert_allclose(pose["clamp"][0], 0.0, atol=0)
        # Wrenches: in their frame's axes; turned back to the world's, the result's own.
        for topic, field, frame in (
            ("/dualarm/task_wrench", result.f_e, "tool"),
            ("/dualarm/contact_wrench", result.w_e, "tool"),
            ("/dualarm/audit_wrench", result.w_e_audit, "tool"),
            ("/dualarm/disturbance", result.w_d, "point_b"),
            ("/dualarm/disturbance_estimate", result.w_d_estimate, "point_b"),
        ):
            msg = messages[topic][r][1]
            assert msg.header.frame_id == frame
            w, R = _wrench(msg), pose[frame][1]
            world = np.concatenate((R @ w[:3], R @ w[3:]))
            tol = 1e-9 * (1 + abs(field[r]).max())
            np.testing.assert_allclose(world, _planar6(field[r]), atol=tol)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_out_read_back_by_rosbags(planar_run, tmp_path, storage) -> None:
    path = planar_run.write_bag(tmp_path / "run", storage=storage)
    _check_bag(planar_run, _read_rosbags(path))


def test_bag_out_read_back_by_mcap(planar_run, tmp_path) -> None:
    path = planar_run.write_bag(tmp_path / "run")
    _check_bag(planar_run, _read_mcap(path))


def test_bag_out_refuses(planar_run, tmp_path) -> None:
    path = planar_run.write_bag(tmp_path / "run")
    with pytest.raises(InputError, match="exists"):
        planar_run.write_bag(path)
    planar_run.write_bag(path, overwrite=True)  # replaced
    with pytest.raises(InputError, match="storage"):
        planar_run.write_bag(tmp_path / "other", storage="bag")
    with pytest.raises(InputError, match="start"):
        planar_run.write_bag(tmp_path / "other", start=-1)


def test_bag_out_uvms_frames(tmp_path) -> None:
    """The UVMS's bag: its joint names, and E and B where Pinocchio puts them at the recorded q."""
    pytest.importorskip("pinocchio")
    from dualarm_alloc.spatial import SpatialDualArm

    robot = SpatialDualArm.uvms()
    result = simulate(robot, duration=0.2)
    messages = _read_rosbags(result.write_bag(tmp_path / "uvms"))
    assert "/dualarm/thrust" not in messages and "/dualarm/slip" not in messages
    for r in (0, len(result.t) - 1):
        js = messages["/joint_states"][r][1]
        assert list(js.name) == list(robot.joint_names)
        kin = robot.kinematics(result.q[r])
        tf = {t.child_frame_id: t.transform for t in messages["/tf"][r][1].transforms}
        for frame, x in (("tool", kin.x_e), ("point_b", kin.x_b)):
            tr = tf[frame].translation
            np.testing.assert_allclose([tr.x, tr.y, tr.z], x[:3], atol=2e-4)  # the welds' give
        w = _wrench(messages["/dualarm/task_wrench"][r][1])
        q = tf["tool"].rotation
        R = _rot(np.array([q.w, q.x, q.y, q.z]))
        world = np.concatenate((R @ w[:3], R @ w[3:]))
        np.testing.assert_allclose(world, result.f_e[r], atol=1e-8)


# --- Bags in: recordings written by rosbags itself, replayed -----------------------------


def _rosbags_bag(
    path, storage, *, names, Q, stamps, wrenches=None, frame="world", wstamps=None, headers=None
):
    """A bag of JointState (and WrenchStamped) written with rosbags' own Writer and types.

    ``stamps`` are the bag's receive times, ``headers`` the messages' stamps (the same
    by default).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    JointState, Header, Time = (
        T["sensor_msgs/msg/JointState"], T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    )  # fmt: skip
    WrenchStamped, Wrench, Vector3 = (
        T["geometry_msgs/msg/WrenchStamped"], T["geometry_msgs/msg/Wrench"],
        T["geometry_msgs/msg/Vector3"],
    )  # fmt: skip
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=8, storage_plugin=plugin) as w:
        c = w.add_connection("/arm/joint_states", JointState.__msgtype__, typestore=ts)
        heads = stamps if headers is None else headers
        for ns, hs, q in zip(stamps, heads, Q, strict=True):
            hdr = Header(stamp=Time(sec=int(hs // 10**9), nanosec=int(hs % 10**9)), frame_id="")
            msg = JointState(header=hdr, name=list(names), position=np.asarray(q, float),
                             velocity=np.zeros(len(names)), effort=np.empty(0))  # fmt: skip
            w.write(c, int(ns), ts.serialize_cdr(msg, JointState.__msgtype__))
        if wrenches is not None:
            c = w.add_connection("/task_wrench", WrenchStamped.__msgtype__, typestore=ts)
            for ns, f in zip(wstamps if wstamps is not None else stamps, wrenches, strict=True):
                hdr = Header(stamp=Time(sec=int(ns // 10**9), nanosec=int(ns % 10**9)),
                             frame_id=frame)  # fmt: skip
                wr = Wrench(force=Vector3(x=f[0], y=f[1], z=f[2]),
                            torque=Vector3(x=f[3], y=f[4], z=f[5]))  # fmt: skip
                msg = WrenchStamped(header=hdr, wrench=wr)
                w.write(c, int(ns), ts.serialize_cdr(msg, WrenchStamped.__msgtype__))
    return path


@pytest.fixture(scope="module")
def uvms_motion():
    """The UVMS swaying about its home for 1 s at 100 Hz, a camera joint it does not know."""
    pytest.importorskip("pinocchio")
    from dualarm_alloc.spatial import SpatialDualArm, uvms

    robot = SpatialDualArm.uvms()
    t = np.arange(100) * 0.01
    sway = 0.05 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.linspace(1, -1, robot.n_joints)
    Q = np.asarray(uvms.HOME)[None, :] + sway
    names = [*robot.joint_names[::-1], "camera/tilt"]  # another order, and one more joint
    Qbag = np.column_stack((Q[:, ::-1], np.full(len(t), 0.3)))
    F = np.column_stack((20 + 10 * t, -5 * t, 80 + 0 * t, 0 * t, 2 * t, 0 * t))
    stamps = 1_700_000_000 * 10**9 + np.round(t * 1e9).astype(np.int64)
    return robot, Q, names, Qbag, F, stamps


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_replay_reads_rosbags_own_bags(uvms_motion, tmp_path, storage) -> None:
    from dualarm_alloc import Limits
    from dualarm_alloc.batch import allocate_batch
    from dualarm_alloc.ros.replay import read_recording, replay, write_replay_bag

    robot, Q, names, Qbag, F, stamps = uvms_motion
    bag = _rosbags_bag(tmp_path / "rec", storage, names=names, Q=Qbag, stamps=stamps, wrenches=F)
    rec = read_recording(robot, bag, joint_topic="/arm/joint_states", wrench_topic="/task_wrench")
    np.testing.assert_array_equal(rec.q, Q)  # matched by name, not by place
    np.testing.assert_array_equal(rec.f_e, F)
    np.testing.assert_array_equal(rec.stamps, stamps)
    assert rec.ignored == ("camera/tilt",)
    limits = Limits.from_urdf(robot)
    res = replay(robot, rec, "qp", limits=limits)
    direct = allocate_batch(robot, Q, F, np.zeros_like(F), "qp", limits=limits)
    np.testing.assert_allclose(res.tau, direct.tau, atol=1e-9)
    assert np.all(np.abs(res.tau) <= np.asarray(limits.tau_max) * (1 + 1e-9))
    # The audit: at every sample the torques' wrench at E, by a link-by-link balance
    # (the closed chain's statics through Pinocchio's Jacobians, one row at a time).
    from dualarm_alloc import audit

    for r in (0, 50, 99):
        a = audit(robot, Q[r], res.tau[r], np.zeros(6))
        np.testing.assert_allclose(res.w_e[r], a.w_e, atol=1e-8 * (1 + abs(a.w_e).max()))
    out = write_replay_bag(res, robot, tmp_path / "out")
    with AnyReader([out]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/dualarm/allocated_effort")
        got = [
            (ns, reader.deserialize(raw, conn.msgtype)) for _, ns, raw in reader.messages([conn])
        ]
    assert [ns for ns, _ in got] == stamps.tolist()
    np.testing.assert_array_equal(np.array([m.effort for _, m in got]), res.tau)


def test_replay_of_a_simulation_bag_recovers_its_wrenches(planar_run, tmp_path) -> None:
    """The library's own bag: f_e and w_d in their frames, turned back to world axes."""
    from dualarm_alloc import DualArm
    from dualarm_alloc.ros.replay import read_recording

    bag = planar_run.write_bag(tmp_path / "sim", storage="sqlite3")
    rec = read_recording(DualArm.paper(), bag, wrench_topic="/dualarm/task_wrench",
                         disturbance_topic="/dualarm/disturbance")  # fmt: skip
    np.testing.assert_array_equal(rec.q, planar_run.q)
    np.testing.assert_allclose(rec.t, planar_run.t - planar_run.t[0], atol=1e-9)
    # The bag's frames are MuJoCo's poses, the replay's the kinematics at q: they differ by
    # the clamp weld's give (5e-5 rad), which turns a wrench by as much.
    for got, want in ((rec.f_e, planar_run.f_e), (rec.w_d, planar_run.w_d)):
        np.testing.assert_allclose(got, want, atol=1e-4 * (1 + abs(want).max()))


def _refused(robot, bag, match, **kw) -> None:
    from dualarm_alloc.ros.replay import read_recording

    with pytest.raises(InputError, match=match):
        read_recording(robot, bag, joint_topic="/arm/joint_states", **kw)


def test_replay_refuses_bad_recordings(uvms_motion, tmp_path) -> None:
    robot, _, names, Qbag, F, stamps = uvms_motion
    ok = {"names": names, "Q": Qbag, "stamps": stamps}
    # A joint the robot needs is not in the messages.
    bag = _rosbags_bag(tmp_path / "a", "mcap", names=names[1:], Q=Qbag[:, 1:], stamps=stamps)
    _refused(robot, bag, "lacks the robot's joints " + names[0])
    # A dropped message: 20 ms between two joint states of a 10 ms period.
    keep = np.r_[0:40, 41:100]
    bag = _rosbags_bag(tmp_path / "b", "sqlite3", names=names, Q=Qbag[keep], stamps=stamps[keep])
    _refused(robot, bag, "dropped message")
    _refused(robot, bag, "no topic /nope", wrench_topic="/nope", max_gap=0.05)  # gap accepted
    # Time that goes back: stamped out of order, received in order.
    back = stamps.copy()
    back[[30, 31]] = back[[31, 30]]
    bag = _rosbags_bag(tmp_path / "c", "mcap", names=names, Q=Qbag, stamps=stamps, headers=back)
    _refused(robot, bag, "does not increase at message 31")
    # A wrench message dropped: the joint state at 0.5 s has none within half a period.
    wk = np.r_[0:50, 51:100]
    bag = _rosbags_bag(tmp_path / "d", "mcap", **ok, wrenches=F[wk], wstamps=stamps[wk])
    _refused(
        robot,
        bag,
        "no message within 5 ms of the joint state at t = 0.5",
        wrench_topic="/task_wrench",
    )
    # A frame the replay cannot place.
    bag = _rosbags_bag(tmp_path / "e", "mcap", **ok, wrenches=F, frame="camera")
    _refused(robot, bag, "frame 'camera'", wrench_topic="/task_wrench")
    # Not a bag at all.
    (tmp_path / "f").mkdir()
    _refused(robot, tmp_path / "f", "not a rosbag2")


def test_replay_cli(uvms_motion, tmp_path, capsys) -> None:
    from dualarm_alloc.cli import main

    _, _, names, Qbag, F, stamps = uvms_motion
    bag = _rosbags_bag(tmp_path / "rec", "mcap", names=names, Q=Qbag, stamps=stamps, wrenches=F)
    out = tmp_path / "out"
    argv = ["replay", str(bag), "--joint-topic", "/arm/joint_states", "--out", str(out)]
    assert main([*argv, "--wrench-topic", "/task_wrench", "--no-figures"]) == 0
    assert (out / "replay.csv").read_text().count("\n") == 101
    assert "camera/tilt" in (out / "report.md").read_text()
    assert list((out / "replay_bag").glob("*.mcap"))
    capsys.readouterr()
    bad = _rosbags_bag(tmp_path / "bad", "mcap", names=names[1:], Q=Qbag[:, 1:], stamps=stamps)
    assert main(["replay", str(bad), "--joint-topic", "/arm/joint_states",
                 "--out", str(tmp_path / "o2")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lacks the robot's joints" in err


def test_replay_dynamic_feedforward_carries_the_motions_load(uvms_motion, tmp_path) -> None:
    """With the recorded rates, each sample's torques carry the inertial load of the motion."""
    from dualarm_alloc import Limits
    from dualarm_alloc.batch import allocate_batch
    from dualarm_alloc.ros.replay import Recording, replay

    robot, Q, *_ = uvms_motion
    t = np.arange(len(Q)) * 0.01
    qd = np.gradient(Q, t, axis=0)
    rec = Recording(t, np.round(t * 1e9).astype(np.int64), Q, qd, np.zeros((len(t), 6)),
                    np.zeros((len(t), 6)))  # fmt: skip
    limits = Limits.from_urdf(robot)
    dyn = replay(robot, rec, "qp", feedforward="dynamic", limits=limits)
    still = replay(robot, rec, "qp", limits=limits)
    want = allocate_batch(robot, Q, rec.f_e, rec.w_d, "qp", limits=limits, qd=qd,
                          qdd=np.gradient(qd, t, axis=0))  # fmt: skip
    np.testing.assert_allclose(dyn.tau, want.tau, atol=1e-9)
    assert np.abs(dyn.tau - still.tau).max() > 1e-3  # the motion's load is not nothing
    with pytest.raises(InputError, match="velocities"):
        replay(robot, Recording(t, rec.stamps, Q, None, rec.f_e, rec.w_d), "qp",
               feedforward="dynamic", limits=limits)  # fmt: skip


def test_bag_start_stamp(planar_run, tmp_path) -> None:
    start = 1_700_000_000 * 10**9
    messages = _read_rosbags(planar_run.write_bag(tmp_path / "run", start=start))
    stamps = [ns for ns, _ in messages["/joint_states"]]
    assert stamps[0] == start + round(planar_run.t[0] * 1e9)
    assert stamps[-1] == start + round(planar_run.t[-1] * 1e9)
