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
