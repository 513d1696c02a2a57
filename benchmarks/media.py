"""The media goals of one run: render a simulation, write and read its bag, replay a recording.

``python -m benchmarks.media [--out DIR] [--quick]`` writes ``media.md`` and
``media.json``: each goal of the videos, bags and replay against its peer timed
in the same run.

- Rendering: a 10 s planar simulation at 1 kHz, then its video at 25 fps,
  640 x 480 (MuJoCo offscreen, H.264 by imageio-ffmpeg); the render's wall time
  over the simulation's own (goal <= 3x), each the best of five, interleaved.
- Bags: that run written as a rosbag2 (MCAP), read back by rosbags and by
  mcap; every message's stamp and values against the SimResult (goal: equal).
- Replay: a 60 s, 100 Hz joint-state bag of the UVMS (written by rosbags'
  own writer) replayed with the QP (the URDF's effort limits) and the audit;
  the wall time against the recording's length (goal < 6 s, 10x faster) and
  against the allocation of the same arrays without the bag (the reading's
  cost).
"""

from __future__ import annotations

import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["main", "media_goals"]


def _render(quick: bool, tmp: Path) -> dict[str, Any]:
    from dualarm_alloc.sim import simulate

    duration = 2.0 if quick else 10.0
    repeats = 1 if quick else 5
    simulate(duration=0.05)  # warm: MuJoCo's model, the compiled step
    sims, renders = [], []
    for _ in range(repeats):  # interleaved; the best of each (the machine's speed varies)
        t0 = time.perf_counter()
        run = simulate(duration=duration)
        sims.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        path = run.render(tmp / "run.mp4", fps=25, size=(640, 480), progress=False)
        renders.append(time.perf_counter() - t0)
    sim_wall, render_wall = min(sims), min(renders)
    frames = int(duration * 25) + 1
    return {
        "duration_s": duration,
        "repeats": repeats,
        "sim_walls_s": sims,
        "render_walls_s": renders,
        "sim_wall_s": sim_wall,
        "render_wall_s": render_wall,
        "frames": frames,
        "ms_per_frame": 1e3 * render_wall / frames,
        "render_over_sim": render_wall / sim_wall,
        "video_bytes": path.stat().st_size,
        "run": run,
    }


def _bag(run: Any, tmp: Path) -> dict[str, Any]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    t0 = time.perf_counter()
    path = run.write_bag(tmp / "bag")
    write_wall = time.perf_counter() - t0
    stamps = np.round(run.t * 1e9).astype(np.int64)
    checks = {}
    t0 = time.perf_counter()
    with AnyReader([path]) as reader:
        js = [(ns, reader.deserialize(raw, c.msgtype)) for c, ns, raw in reader.messages()
              if c.topic == "/joint_states"]  # fmt: skip
    checks["rosbags"] = _equal(js, run, stamps)
    read_rosbags = time.perf_counter() - t0
    t0 = time.perf_counter()
    (file,) = path.glob("*.mcap")
    with file.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        js = [(m.log_time, msg) for _, ch, m, msg in reader.iter_decoded_messages()
              if ch.topic == "/joint_states"]  # fmt: skip
    checks["mcap"] = _equal(js, run, stamps)
    read_mcap = time.perf_counter() - t0
    return {
        "messages_per_topic": len(stamps),
        "write_wall_s": write_wall,
        "read_rosbags_s": read_rosbags,
        "read_mcap_s": read_mcap,
        "equal_rosbags": checks["rosbags"],
        "equal_mcap": checks["mcap"],
    }


def _equal(js: list[tuple[int, Any]], run: Any, stamps: Any) -> bool:
    """Every joint state's stamp, q, qd and tau equal to the run's, bit for bit."""
    return len(js) == len(stamps) and all(
        ns == stamps[r]
        and np.array_equal(m.position, run.q[r])
        and np.array_equal(m.velocity, run.qd[r])
        and np.array_equal(m.effort, run.tau[r])
        for r, (ns, m) in enumerate(js)
    )


def _replay(quick: bool, tmp: Path) -> dict[str, Any]:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from dualarm_alloc import Limits
    from dualarm_alloc.batch import allocate_batch
    from dualarm_alloc.ros.replay import read_recording, replay
    from dualarm_alloc.spatial import SpatialDualArm, uvms

    robot = SpatialDualArm.uvms()
    seconds = 6.0 if quick else 60.0
    t = np.arange(int(seconds * 100)) * 0.01
    sway = 0.05 * np.sin(2 * np.pi * 0.2 * t)[:, None] * np.linspace(1, -1, robot.n_joints)
    Q = np.asarray(uvms.HOME)[None, :] + sway
    ts = get_typestore(Stores.ROS2_HUMBLE)
    JS, H, T = (ts.types[k] for k in ("sensor_msgs/msg/JointState", "std_msgs/msg/Header",
                                      "builtin_interfaces/msg/Time"))  # fmt: skip
    path = tmp / "recording"
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/joint_states", JS.__msgtype__, typestore=ts)
        for k, q in enumerate(Q):
            ns = 10_000_000 * k
            msg = JS(header=H(stamp=T(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
                     name=list(robot.joint_names), position=q, velocity=np.zeros(len(q)),
                     effort=np.empty(0))  # fmt: skip
            w.write(c, ns, ts.serialize_cdr(msg, JS.__msgtype__))
    limits = Limits.from_urdf(robot)
    f_e = np.array([0.0, 0.0, -100.0, 0.0, 0.0, 0.0])
    replay(robot, read_recording(robot, path), "qp", limits=limits)  # warm
    t0 = time.perf_counter()
    rec = read_recording(robot, path, f_e=f_e)
    read_wall = time.perf_counter() - t0
    res = replay(robot, rec, "qp", limits=limits)
    total = time.perf_counter() - t0
    t0 = time.perf_counter()
    allocate_batch(robot, Q, np.tile(f_e, (len(Q), 1)), np.zeros((len(Q), 6)), "qp",
                   limits=limits)  # fmt: skip
    peer = time.perf_counter() - t0
    return {
        "recording_s": seconds,
        "samples": len(t),
        "read_wall_s": read_wall,
        "allocate_audit_wall_s": res.elapsed,
        "replay_wall_s": total,
        "x_faster_than_recording": seconds / total,
        "peer_allocate_batch_s": peer,
        "replay_over_peer": total / peer,
    }


def media_goals(quick: bool = False) -> dict[str, Any]:
    """Every media goal measured in one run (see the module)."""
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        render = _render(quick, tmp)
        bag = _bag(render.pop("run"), tmp)
        rep = _replay(quick, tmp)
    return {"render": render, "bag": bag, "replay": rep, "quick": quick}


def report(m: dict[str, Any]) -> str:
    """The Goals table of the media run (Markdown)."""
    r, b, p = m["render"], m["bag"], m["replay"]
    ok = "met" if r["render_over_sim"] <= 3 else "missed"
    rows = [
        "# Media benchmark: videos, bags, replay",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `python -m benchmarks.media"
        + (" --quick" if m["quick"] else "")
        + f"`. {platform.processor() or platform.machine()}, Python {platform.python_version()}.",
        "",
        "| goal | target | measured | peer (same run) | verdict |",
        "|---|---|---|---|---|",
        f"| render a {r['duration_s']:g} s planar run at 25 fps, 640x480 (best of "
        f"{r.get('repeats', 1)}, interleaved with the simulation) | <= 3x the "
        f"simulation's wall time | {r['render_wall_s']:.2f} s ({r['ms_per_frame']:.1f} ms a "
        f"frame, {r['frames']} frames) | simulation {r['sim_wall_s']:.2f} s: "
        f"{r['render_over_sim']:.2f}x | {ok} |",
        f"| its bag read back by rosbags | every stamp and value equal | "
        f"{'equal' if b['equal_rosbags'] else 'NOT equal'} ({b['messages_per_topic']} "
        f"messages a topic, read in {b['read_rosbags_s']:.2f} s) | written in "
        f"{b['write_wall_s']:.2f} s | {'met' if b['equal_rosbags'] else 'missed'} |",
        f"| its bag read back by mcap | every stamp and value equal | "
        f"{'equal' if b['equal_mcap'] else 'NOT equal'} (read in {b['read_mcap_s']:.2f} s) "
        f"| | {'met' if b['equal_mcap'] else 'missed'} |",
        f"| replay a {p['recording_s']:g} s, 100 Hz UVMS joint-state bag with the QP and "
        f"the audit | < {p['recording_s'] / 10:g} s (10x faster) | {p['replay_wall_s']:.2f} s "
        f"({p['x_faster_than_recording']:.0f}x; reading {p['read_wall_s']:.2f} s) | "
        f"allocate_batch on the arrays {p['peer_allocate_batch_s']:.2f} s: "
        f"{p['replay_over_peer']:.2f}x | "
        f"{'met' if p['x_faster_than_recording'] >= 10 else 'missed'} |",
        "",
        "The explorer's update latency is measured in the browser by "
        "`tests/test_explore.py` (headless Chromium, software WebGL) and printed there.",
        "",
    ]
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """Run the media goals; write media.md and media.json into --out."""
    from benchmarks.goals import parser, write_goals

    p = parser("media", __doc__)
    p.add_argument("--quick", action="store_true", help="a 2 s render and a 6 s replay")
    args = p.parse_args(argv)
    return write_goals(args.out, "media", media_goals(args.quick), report)


if __name__ == "__main__":
    sys.exit(main())
