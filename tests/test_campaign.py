"""Campaigns: grid files, point rows checked against the per-step scenario, engines that agree,
resuming after an interruption, and a worker killed mid-run."""

from __future__ import annotations

import itertools
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
pd = pytest.importorskip("pandas")

from dualarm_alloc import ExtraNotInstalled, InputError  # noqa: E402
from dualarm_alloc.campaign import (  # noqa: E402
    CampaignInterrupted,
    Grid,
    GridError,
    evaluate_point,
    load_grid,
    read_results,
    run_campaign,
)
from dualarm_alloc.campaign.grid import estimate_seconds, parameters  # noqa: E402
from dualarm_alloc.campaign.store import parts  # noqa: E402
from dualarm_alloc.cli import main  # noqa: E402
from dualarm_alloc.kinematics import chain_points  # noqa: E402
from dualarm_alloc.scenario.run import (  # noqa: E402
    ScenarioConfig,
    motion,
    run_scenario,
    seed_spread,
)

#: A small static grid: 3 x 2 x 2 = 12 points of 21 steps, two points per chunk.
SMALL = {"kind": "scenario", "steps": 21, "chunk": 2,
         "grid": {"method": ["qp", "exact", "thrusters"], "seed": [0, 1],
                  "thrust_max": [0.0, 150.0]}}  # fmt: skip


def _frame(out: Path) -> pd.DataFrame:
    return read_results(out).sort_values("point_id").reset_index(drop=True)


# --- grids -------------------------------------------------------------------------------


def test_product_grid_in_file_order_with_defaults(tmp_path) -> None:
    f = tmp_path / "g.toml"
    f.write_text(
        'kind = "scenario"\nsteps = 11\n[grid]\n'
        "vehicle_dx = { start = -0.1, stop = 0.1, num = 3 }\nmethod = ['qp', 'paper']\n"
    )
    g = load_grid(f)
    assert len(g) == 6 and g.varied == ("vehicle_dx", "method")
    assert [(p["vehicle_dx"], p["method"]) for p in g.points[:3]] == [
        (-0.1, "qp"), (-0.1, "paper"), (0.0, "qp")
    ]  # fmt: skip
    assert all(p["steps"] == 11 and p["tau_max"] == 40.0 for p in g.points)
    assert g.chunk == 8 and len(set(g.ids)) == 6
    # A numpy array is a list of values too, and 40 and 40.0 are one value.
    a = Grid.product("scenario", {"tau_max": 40}, vehicle_dx=np.linspace(-0.1, 0.1, 3))
    b = Grid.product("scenario", {"tau_max": 40.0}, vehicle_dx=[-0.1, 0.0, 0.1])
    assert a.ids == b.ids
    assert Grid.from_dict(dict(SMALL)).ids == Grid.from_dict(dict(SMALL)).ids


def test_samples_are_seeded_and_cross_the_plain_lists() -> None:
    table = {"kind": "scenario", "samples": 5, "sample_seed": 3,
             "grid": {"current_speed": {"low": 0.2, "high": 1.0}, "method": ["qp", "exact"],
                      "tau_max": {"choice": [20.0, 40.0]}}}  # fmt: skip
    a, b = Grid.from_dict(table), Grid.from_dict(table)
    assert a.points == b.points and len(a) == 10
    speeds = [p["current_speed"] for p in a.points]
    assert all(0.2 <= v <= 1.0 for v in speeds) and len(set(speeds)) == 5
    # Each sample meets both methods with the same current, its index as seed.
    assert [p["seed"] for p in a.points] == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]
    assert speeds[0] == speeds[1] and {p["tau_max"] for p in a.points} <= {20.0, 40.0}
    other = Grid.from_dict({**table, "sample_seed": 4})
    assert [p["current_speed"] for p in other.points] != speeds


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"kind": "static"}, "kind"),
        ({"kind": "scenario", "spped": 1}, "unknown key"),
        ({"kind": "scenario", "grid": {"tau": [1.0]}}, "unknown parameter"),
        ({"kind": "scenario", "grid": {"tau_max": []}}, "empty"),
        ({"kind": "scenario", "grid": {"tau_max": [40.0, -1.0]}}, r"tau_max\[1\].*positive"),
        ({"kind": "scenario", "grid": {"method": ["qp", "best"]}}, "expected one of"),
        ({"kind": "scenario", "grid": {"seed": [0, 1.5]}}, "expected int"),
        ({"kind": "scenario", "grid": {"tau_max": [math.nan]}}, "finite"),
        ({"kind": "scenario", "tau_max": 40.0, "grid": {"tau_max": [20.0]}}, "both"),
        ({"kind": "scenario", "grid": {"seed": [1, 1]}}, "repeats"),
        ({"kind": "scenario", "chunk": 0}, "chunk"),
        ({"kind": "scenario", "sample_seed": 1}, "samples"),
        ({"kind": "scenario", "samples": 3, "grid": {"seed": {"low": 3, "high": 1}}}, "above"),
        ({"kind": "simulate", "grid": {"method": ["thrusters"]}}, "static"),
        ({"kind": "simulate", "grid": {"size_factor": [1.0]}}, "unknown parameter"),
        ({"kind": "scenario", "grid": {"vehicle_dx": {"start": 0, "stop": 1}}}, "num"),
    ],
)
def test_a_bad_grid_names_its_mistake(table, match) -> None:
    with pytest.raises(GridError, match=match):
        Grid.from_dict(table)


def test_a_file_that_is_not_toml(tmp_path) -> None:
    f = tmp_path / "g.toml"
    f.write_text("kind = scenario\n")
    with pytest.raises(GridError, match="not valid TOML"):
        load_grid(f)
    with pytest.raises(GridError, match="cannot read"):
        load_grid(tmp_path / "missing.toml")


# --- rows against an independent computation ----------------------------------------------


def test_a_point_row_matches_the_per_step_scenario() -> None:
    """The campaign's batch metrics against run_scenario's per-step allocate-and-audit rows."""
    steps = 41
    res = run_scenario(ScenarioConfig(steps=steps, tau_max=30.0))
    for method in ("paper", "exact", "qp", "none"):
        point = Grid.product("scenario", {"steps": steps, "tau_max": 30.0, "method": method})
        row = evaluate_point("scenario", point.points[0])
        assert row["status"] == "ok"
        tau = np.array(
            [[r[f"tau_{i}"] for i in range(6)] for r in res.rows if r["method"] == method]
        )
        s = np.column_stack([res.column(method, f"s_{c}") for c in "xym"])
        w_e = np.column_stack([res.column(method, f"w_e_{c}") for c in "xy"])
        f_e = np.column_stack([res.column(method, f"f_e_{c}") for c in "xy"])
        assert row["tau_peak"] == pytest.approx(np.max(np.abs(tau)), rel=1e-9)
        assert row["added_tau_peak"] == pytest.approx(
            np.max(res.column(method, "added_tau_max_abs")), rel=1e-9, abs=1e-9
        )
        assert row["s_r_force_peak"] == pytest.approx(
            np.max(np.hypot(s[:, 0], s[:, 1])), rel=1e-8, abs=1e-8
        )
        assert row["task_error_peak"] == pytest.approx(
            np.max(np.linalg.norm(w_e - f_e, axis=1)), rel=1e-8, abs=1e-8
        )
        assert row["disturbance_peak"] == pytest.approx(201.07, rel=1e-6)
        within = np.max(np.abs(tau), axis=1) <= 30.0 * (1 + 1e-9)
        assert row["within_limits_fraction"] == pytest.approx(np.mean(within))
    assert row["compensated_fraction"] == 0.0  # "none" leaves the whole drag to the vehicle


def test_parked_vehicle_stays_put_and_the_loop_closes() -> None:
    cfg = ScenarioConfig(steps=31, vehicle_offset=(0.0, -0.2), park_vehicle=True)
    path = motion(cfg)
    nominal = chain_points(path.robot.chain, np.asarray(cfg.q0))[2]
    for q, pose in zip(path.q, path.poses, strict=True):
        kin = path.robot.kinematics(q)  # the full kinematics, not the campaign's walk
        assert np.allclose(kin.x_b, nominal + np.array([0.0, -0.2, 0.0]), atol=1e-10)
        assert np.allclose(kin.x_e[:2], pose[:2], atol=1e-10)


def test_an_unreachable_point_gets_its_status_not_an_exception() -> None:
    g = Grid.product("scenario", {"steps": 11, "park_vehicle": True}, vehicle_dx=[0.3])
    row = evaluate_point("scenario", g.points[0])
    assert row["status"] == "unreachable" and "cannot hold the vehicle" in row["error"]
    assert math.isnan(row["tau_peak"]) and row["version"]


def test_thrusters_share_the_load_within_their_capacity() -> None:
    g = Grid.product("scenario", {"steps": 41, "thrust_max": 60.0}, method=["thrusters", "qp"])
    alone, qp = (evaluate_point("scenario", p) for p in g.points)
    assert alone["thrust_peak"] <= 60.0 * math.sqrt(2) + 1e-9
    assert alone["added_tau_peak"] == 0.0 and alone["compensated_fraction"] < 1.0
    assert qp["tau_peak"] <= 40.0 + 1e-9 and qp["compensated_fraction"] == 1.0
    assert qp["thrust_peak"] < alone["thrust_peak"]  # the arms take their share


# --- engines, resuming, a worker killed ---------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
        silence_logs=50,
    ) as c:  # fmt: skip
        yield c


def test_engines_write_identical_rows(tmp_path, cluster) -> None:
    g = Grid.from_dict(SMALL)
    a = run_campaign(g, tmp_path / "serial", engine="serial")
    b = run_campaign(g, tmp_path / "cluster", engine="dask", scheduler=cluster.scheduler_address)
    c = run_campaign(g, tmp_path / "local", engine="local", workers=1)
    assert a.computed == b.computed == c.computed == len(g) == 12 and a.not_ok == 0
    assert a.startup == 0.0 < b.startup < b.elapsed and 0.0 < c.startup < c.elapsed
    assert a.rate > 0 and b.rate > 0
    ref = _frame(tmp_path / "serial")
    assert len(ref) == 12 and set(ref["point_id"]) == set(g.ids)
    pd.testing.assert_frame_equal(ref, _frame(tmp_path / "cluster"), check_exact=True)
    pd.testing.assert_frame_equal(ref, _frame(tmp_path / "local"), check_exact=True)


def test_simulations_on_the_cluster_match_this_process(tmp_path, cluster) -> None:
    pytest.importorskip("mujoco")
    g = Grid.product("simulate", {"duration": 0.05}, method=["exact", "qp"], seed=[0, 1])
    run_campaign(g, tmp_path / "serial", engine="serial")
    run_campaign(g, tmp_path / "cluster", engine="dask", scheduler=cluster.scheduler_address)
    ref = _frame(tmp_path / "serial")
    assert (ref["status"] == "ok").all() and len(ref) == 4
    pd.testing.assert_frame_equal(ref, _frame(tmp_path / "cluster"), check_exact=True)


def test_a_killed_worker_costs_a_retry_not_the_campaign(tmp_path, cluster) -> None:
    distributed = pytest.importorskip("distributed")
    g = Grid.product("scenario", {"steps": 201, "chunk": 2, "method": "qp"},
                     seed=list(range(16)))  # fmt: skip
    with distributed.Client(cluster.scheduler_address) as client:
        before = set(client.run(os.getpid).values())
    killed: list[int] = []

    def progress(done: int, total: int) -> None:
        if done > 0 and not killed:  # a chunk is written; the workers hold others
            pid = sorted(before)[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    summary = run_campaign(
        g, tmp_path, engine="dask", scheduler=cluster.scheduler_address, progress=progress
    )
    assert killed and summary.computed == 16
    df = read_results(tmp_path)
    assert sorted(df["point_id"]) == sorted(g.ids) and (df["status"] == "ok").all()
    with distributed.Client(cluster.scheduler_address) as client:
        deadline = time.monotonic() + 30
        while len(client.scheduler_info()["workers"]) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        after = set(client.run(os.getpid).values())
    assert killed[0] not in after  # it really died (the nanny started another)


@pytest.mark.parametrize(
    ("engine", "how"), [("serial", "SIGTERM"), ("local", "Ctrl-C")], ids=["serial", "local"]
)
def test_interrupted_campaign_resumes_without_recomputing(tmp_path, engine, how) -> None:
    grid = tmp_path / "g.toml"
    grid.write_text('kind = "scenario"\nsteps = 201\nchunk = 1\n[grid]\nseed = '
                    f"{list(range(80))}\n")  # fmt: skip
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "dualarm_alloc",
        "sweep",
        "--grid",
        str(grid),
        "--out",
        str(out),
        "--engine",
        engine,
    ] + (["--workers", "1"] if engine == "local" else [])
    # Its own process group, as a terminal's job: Ctrl-C reaches the workers too. SIGINT
    # restored to its default, as a terminal has it: a test run in the background (a CI job
    # started with `&`) ignores it, and a child inherits that, so Python would not raise
    # KeyboardInterrupt.
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while len(parts(out) if out.exists() else []) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    # Once, and again if the run has not stopped 3 s later (as a user presses Ctrl-C again):
    # a signal that lands while Dask swaps its own handlers in or out can be lost.
    err = ""
    for _ in range(10):
        if how == "SIGTERM":
            proc.send_signal(signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=3)
            break
        except subprocess.TimeoutExpired:
            continue
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "Traceback" not in err
    assert not list(out.glob(".*.tmp"))  # only complete files
    first = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in parts(out)}
    n_first = len(read_results(out))
    assert 3 <= n_first < 80
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"done: 80 points ({n_first} reused)" in done.stdout
    for p in parts(out):  # the reused points were not written again
        if p.name in first:
            assert (p.stat().st_mtime_ns, p.read_bytes()) == first[p.name]
    df = read_results(out)
    assert len(df) == 80 and df["point_id"].is_unique and sorted(df["seed"]) == list(range(80))


def test_keyboard_interrupt_raises_with_what_was_written(tmp_path, monkeypatch) -> None:
    from dualarm_alloc.campaign import engine

    g = Grid.from_dict(SMALL)
    calls = []

    def progress(done: int, total: int) -> None:
        calls.append(done)
        if done >= 4:
            raise KeyboardInterrupt

    with pytest.raises(CampaignInterrupted, match="interrupted: 4 of 12") as info:
        run_campaign(g, tmp_path, engine="serial", progress=progress)
    assert info.value.summary.computed == 4 and len(read_results(tmp_path)) == 4
    import dualarm_alloc

    monkeypatch.setattr(dualarm_alloc, "__version__", "9.9.9")  # an upgrade between the runs
    resumed = engine.run_campaign(g, tmp_path, engine="serial")
    assert resumed.reused == 4 and resumed.other_versions == {"0.1.0": 4}
    assert "4 of them written by version 0.1.0" in str(resumed)
    assert set(read_results(tmp_path)["version"]) == {"0.1.0", "9.9.9"}


def test_bad_campaign_calls(tmp_path, monkeypatch) -> None:
    g = Grid.from_dict(SMALL)
    with pytest.raises(InputError, match="engine"):
        run_campaign(g, tmp_path, engine="slurm")
    with pytest.raises(InputError, match="scheduler"):
        run_campaign(g, tmp_path, engine="dask")
    with pytest.raises(InputError, match="workers"):
        run_campaign(g, tmp_path, workers=0)
    with pytest.raises(InputError, match="for engine 'local'"):
        run_campaign(g, tmp_path, engine="serial", workers=2)
    run_campaign(Grid.product("scenario", {"steps": 5}), tmp_path, engine="serial")
    sim = Grid.product("simulate", {"duration": 0.01})
    with pytest.raises(InputError, match="holds a 'scenario' campaign"):
        run_campaign(sim, tmp_path, engine="serial")
    with pytest.raises(InputError, match="cannot reach"):
        run_campaign(g, tmp_path / "y", engine="dask", scheduler="nonsense")
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ExtraNotInstalled, match=r"dualarm_alloc\[campaign\]"):
        run_campaign(g, tmp_path / "x", engine="local")


# --- simulate points, the CLI and the figures ---------------------------------------------


def test_a_simulate_point_measures_drift_and_contact() -> None:
    pytest.importorskip("mujoco")
    g = Grid.product("simulate", {"duration": 0.6}, method=["exact", "none"])
    exact, none = (evaluate_point("simulate", p) for p in g.points)
    assert exact["status"] == none["status"] == "ok"
    assert exact["drift_peak"] < 1e-3 and none["drift_peak"] > 5 * exact["drift_peak"]
    assert exact["contact_error_peak"] < 0.05 * (50.0 + exact["disturbance_peak"])
    assert math.isnan(exact["slip_peak"])


def test_cli_sweep_and_figures(tmp_path, capsys) -> None:
    grid = tmp_path / "g.toml"
    grid.write_text(
        'kind = "scenario"\nsteps = 11\nmethod = "qp"\n[grid]\nvehicle_dx = [-0.1, 0.0]\n'
        "vehicle_dy = [-0.1, 0.0]\ncurrent_direction = [0.0, 1.5]\n"
    )
    out = tmp_path / "out"
    assert main(["sweep", "--grid", str(grid), "--out", str(out), "--engine", "serial"]) == 0
    assert "done: 8 points (0 reused)" in capsys.readouterr().out
    assert main(["sweep-figures", str(out)]) == 0
    assert (out / "_figures" / "capability_map.png").stat().st_size > 10_000
    assert len(pd.read_parquet(out)) == 8  # the figures do not spoil the dataset


def test_cli_lists_the_parameters(capsys) -> None:
    from dualarm_alloc.campaign import PARAMETERS

    assert main(["sweep", "--parameters"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in PARAMETERS) and "[m/s]" in out
    assert main(["sweep", "--grid", "capability"]) == 2  # --out missing: one line
    assert "needs --grid and --out" in capsys.readouterr().err


def test_fig7_bands_from_a_seed_grid(tmp_path) -> None:
    from dualarm_alloc.campaign.figures import fig7_bands

    g = Grid.product("scenario", {"steps": 11}, method=["paper", "exact"],
                     size_factor=[0.5, 1.0, 2.0], seed=[0, 1, 2])  # fmt: skip
    run_campaign(g, tmp_path, engine="serial")
    df = read_results(tmp_path)
    fig = fig7_bands(df, path=tmp_path / "bands.png")
    assert (tmp_path / "bands.png").stat().st_size > 10_000
    paper = fig.axes[0].lines[0]  # the paper's median of the largest added torque
    med = df[df.method == "paper"].groupby("size_factor")["added_tau_peak"].median()
    assert np.allclose(paper.get_ydata(), med.to_numpy())
    # The same numbers as the scenario's own seed spread (Fig. 7 per seed), and its trend.
    spread = seed_spread(ScenarioConfig(steps=11), seeds=[0, 1, 2], factors=[0.5, 1.0, 2.0])
    for r in spread:
        row = df[
            (df.method == "paper") & (df.seed == r["seed"]) & (df.size_factor == r["size_factor"])
        ]
        assert row["added_tau_peak"].item() == pytest.approx(r["paper_added_max"], rel=1e-12)
        assert row["added_tau_mean"].item() == pytest.approx(r["paper_added_mean"], rel=1e-12)
    assert med.iloc[0] < med.iloc[1] < med.iloc[2]  # Fig. 7: it grows with the arms' size


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["sweep", "--grid", "nosuch", "--out", "OUT"], "shipped grid"),
        (["sweep", "--grid", "capability", "--out", "OUT", "--engine", "dask"], "--scheduler"),
        (["sweep", "--grid", "capability", "--out", "OUT", "--scheduler", "tcp://x:1"], "dask"),
        (
            [
                "sweep",
                "--grid",
                "capability",
                "--out",
                "OUT",
                "--engine",
                "serial",
                "--workers",
                "2",
            ],
            "--workers",
        ),
        (["sweep", "--grid", "BAD", "--out", "OUT"], "unknown key"),
        (["sweep-figures", "NOWHERE"], "no campaign rows"),
    ],
)
def test_cli_mistakes_are_one_line(args, needle, tmp_path, capsys) -> None:
    (tmp_path / "bad.toml").write_text('kind = "scenario"\nspeed = 1\n')
    args = [a.replace("OUT", str(tmp_path / "o")).replace("BAD", str(tmp_path / "bad.toml"))
            .replace("NOWHERE", str(tmp_path / "none")) for a in args]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_rows_written_where_this_machine_cannot_see_are_an_error(tmp_path, monkeypatch) -> None:
    """A cluster whose workers do not share the output folder: stop, do not count the points."""
    from dualarm_alloc.campaign import CampaignError, store

    elsewhere = tmp_path / "worker_disk"
    elsewhere.mkdir()
    real = store.write_rows
    monkeypatch.setattr(store, "write_rows", lambda out, kind, rows: real(elsewhere, kind, rows))
    with pytest.raises(CampaignError, match="filesystem the cluster's workers share"):
        run_campaign(Grid.from_dict(SMALL), tmp_path / "out", engine="serial")


def test_the_speed_grid_maps_static_against_dynamic(tmp_path) -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("pinocchio")
    from importlib.resources import files

    from dualarm_alloc.campaign.figures import speed_map

    fixed = {"duration": 0.9, "method": "exact", "current_speed": 0.6}
    g = Grid.product("simulate", fixed, task_duration=[1.0], feedforward=["dynamic", "static"])
    dyn, sta = (evaluate_point("simulate", p) for p in g.points)
    assert dyn["status"] == sta["status"] == "ok"
    assert sta["drift_peak"] > 5.0 * dyn["drift_peak"]
    assert sta["contact_error_peak"] > 2.0 * dyn["contact_error_peak"]
    shipped = load_grid(files("dualarm_alloc") / "data" / "grids" / "speed.toml")
    assert len(shipped) == 24 and set(shipped.varied) == {
        "task_duration", "current_speed", "feedforward"
    }  # fmt: skip
    df = pd.DataFrame([dyn, sta])
    speed_map(df, path=tmp_path / "speed.png")
    assert (tmp_path / "speed.png").stat().st_size > 10_000
    # A static point in motion: the same path in 1 s, every allocation with its load.
    rest = evaluate_point(
        "scenario", Grid.product("scenario", {"steps": 21, "method": "exact"}).points[0]
    )
    moving = evaluate_point(
        "scenario",
        Grid.product("scenario", {"steps": 21, "method": "exact", "task_duration": 1.0}).points[0],
    )
    assert rest["status"] == moving["status"] == "ok"
    assert moving["tau_peak"] != rest["tau_peak"]


# --- a store that proves its rows; one folder, one campaign -------------------------------


def _small(tmp_path, **grid):
    g = Grid.product("scenario", {"steps": 5, "method": "exact"},
                     **(grid or {"current_direction": [0.0, 1.0, 2.0]}))  # fmt: skip
    out = tmp_path / "c"
    run_campaign(g, out, engine="serial")
    return g, out


def _damage(f: Path, how: str) -> None:
    data = f.read_bytes()
    if how == "truncated":
        f.write_bytes(data[: len(data) // 2])
    elif how == "flipped":  # bytes inside the body: the footer still reads
        mid = len(data) // 3
        f.write_bytes(
            data[:mid] + bytes(b ^ 0xFF for b in data[mid : mid + 16]) + data[mid + 16 :]
        )
    elif how == "empty":
        f.write_bytes(b"")
    elif how == "foreign":  # a valid Parquet file of another program, no record of ours
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({"point_id": ["x"], "a": [1.0]}), f)
        f.with_name("_" + f.name.removesuffix(".parquet") + ".json").unlink()


@pytest.mark.parametrize("how", ["truncated", "flipped", "empty", "foreign"])
def test_a_damaged_chunk_is_found_moved_aside_and_recomputed(tmp_path, how) -> None:
    g, out = _small(tmp_path)
    chunk = parts(out)[0]
    _damage(chunk, how)
    with pytest.raises(InputError, match=chunk.name):
        read_results(out)  # never a partial table
    s = run_campaign(g, out, engine="serial")
    assert len(s.damaged) == 1 and s.damaged[0][0] == chunk.name
    assert s.computed == 3 - s.reused and s.reused < 3
    assert (out / "_damaged" / chunk.name).exists()
    df = read_results(out)
    assert sorted(df.point_id) == sorted(g.ids)
    assert len(pd.read_parquet(out)) == 3  # the readers skip the records and _damaged/


def test_one_folder_holds_one_campaign(tmp_path, capsys) -> None:
    _, out = _small(tmp_path)
    other = Grid.product("scenario", {"steps": 5, "method": "qp"},
                         current_direction=[0.0, 1.0, 2.0])  # fmt: skip
    with pytest.raises(InputError, match=r"another campaign.*method"):
        run_campaign(other, out, engine="serial")
    more = Grid.product("scenario", {"steps": 5, "method": "exact"},
                        current_direction=[0.0, 1.0, 2.0, 3.0])  # fmt: skip
    with pytest.raises(InputError, match="another campaign"):
        run_campaign(more, out, engine="serial")
    s = run_campaign(more, out, engine="serial", extend=True)
    assert s.reused == 3 and s.computed == 1
    with pytest.raises(InputError, match="superset"):
        run_campaign(other, out, engine="serial", extend=True)
    assert len(read_results(out)) == 4
    # The CLI: one line, exit code 2.
    grid = tmp_path / "g.toml"
    grid.write_text(
        'kind = "scenario"\nsteps = 5\nmethod = "qp"\n[grid]\ncurrent_direction = [0.0]\n'
    )
    assert main(["sweep", "--grid", str(grid), "--out", str(out), "--engine", "serial"]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error" in line]
    assert len(errors) == 1 and "another campaign" in errors[0] and "Traceback" not in err


def test_a_scheduler_address_that_answers_http_is_one_line(tmp_path) -> None:
    pytest.importorskip("distributed")
    import http.server
    import threading

    server = http.server.HTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        g = Grid.product("scenario", {"steps": 5}, current_direction=[0.0])
        addr = f"tcp://127.0.0.1:{server.server_address[1]}"
        with pytest.raises(InputError, match="scheduler") as info:
            run_campaign(g, tmp_path / "c", engine="dask", scheduler=addr)
        assert len(str(info.value).splitlines()) == 1
    finally:
        server.shutdown()


def test_a_huge_grid_is_refused_before_it_is_made(capsys, tmp_path) -> None:
    table = {"kind": "scenario", "grid": {"current_direction": {"start": 0.0, "stop": 1.0,
             "num": 10_000}, "seed": list(range(1000))}}  # fmt: skip
    with pytest.raises(GridError, match="10,000,000 points"):
        Grid.from_dict(table)
    assert len(Grid.from_dict({"kind": "scenario", "samples": 10}, max_points=10)) == 10
    with pytest.raises(GridError, match="limit"):
        Grid.from_dict({"kind": "scenario", "samples": 11}, max_points=10)
    with pytest.raises(GridError, match="at most"):
        Grid.from_dict({"kind": "scenario", "current_direction": 1e300})
    grid = tmp_path / "g.toml"
    grid.write_text(
        'kind = "scenario"\n[grid]\nseed = [0, 1]\n'
        "current_direction = { start = 0.0, stop = 1.0, num = 2000000 }\n"
    )
    assert main(["sweep", "--grid", str(grid), "--out", str(tmp_path / "o")]) == 2
    assert "points, over the" in capsys.readouterr().err


def test_the_points_are_the_product_of_the_lists_made_when_asked() -> None:
    lists = {"vehicle_dx": [-0.1, 0.0, 0.1], "method": ["qp", "exact"], "seed": [4, 5, 6, 7]}
    g = Grid.product("scenario", {"steps": 21}, **lists)
    base = {n: p.default for n, p in parameters("scenario").items()} | {"steps": 21}
    made = [base | dict(zip(lists, c, strict=True)) for c in itertools.product(*lists.values())]
    assert len(g.points) == len(made) == 24 and list(g.points) == made
    assert [g.points[i] for i in (0, 5, 23, -1, -24)] == [made[i] for i in (0, 5, 23, -1, -24)]
    assert g.points[3:9:2] == made[3:9:2]
    with pytest.raises(IndexError):
        g.points[24]
    # Walked with some lists slowest: the same points, in that order.
    slow = list(g.points.ordered(("seed",)))
    assert sorted(map(str, slow)) == sorted(map(str, made)) and slow[1]["seed"] == 4
    assert made[7] in g.points and {**made[7], "seed": 8} not in g.points
    # The work estimate over the lists' combinations, against the sum point by point.
    mixed = Grid.product("simulate", {"duration": 0.5}, robot=["paper", "uvms"],
                         dt=[1e-3, 2e-3], method=["qp", "exact", "none"],
                         motion=["min_change", "planned"],
                         feedforward=["static", "dynamic"])  # fmt: skip
    by_point = sum(estimate_seconds("simulate", p) for p in mixed.points)
    assert mixed.work() == pytest.approx(by_point)
    # A planned point pays its robot's planning (with its feedforward): the UVMS's plan costs
    # far more, and a plan of the robot in motion more than one of the statics.
    cost = {(p["robot"], p["motion"], p["feedforward"]): estimate_seconds("simulate", p)
            for p in mixed.points if p["dt"] == 1e-3 and p["method"] == "qp"}  # fmt: skip
    plan = {(r, f): cost[r, "planned", f] - cost[r, "min_change", f]
            for r in ("paper", "uvms") for f in ("static", "dynamic")}  # fmt: skip
    assert plan["uvms", "static"] > 10 * plan["paper", "static"] > 0
    assert all(plan[r, "dynamic"] > plan[r, "static"] for r in ("paper", "uvms"))
    sampled = Grid.from_dict({"kind": "simulate", "samples": 7, "grid": {
        "duration": {"low": 0.1, "high": 1.0}, "robot": ["paper", "uvms"]}})  # fmt: skip
    assert sampled.work() == pytest.approx(
        sum(estimate_seconds("simulate", p) for p in list(sampled.points))
    )
    assert sampled.points[5] in sampled.points and made[0] not in sampled.points


def test_a_grid_of_ten_million_points_holds_its_lists_not_its_points(tmp_path) -> None:
    table = {"kind": "scenario", "steps": 2, "grid": {"seed": list(range(10_000)),
             "current_direction": {"start": -3.0, "stop": 3.0, "num": 1000}}}  # fmt: skip
    evaluate_point("scenario", Grid.product("scenario", {"steps": 2}).points[0])  # the imports
    tracemalloc.start()
    try:
        g = Grid.from_dict(table, max_points=None)
        assert len(g) == 10_000_000 and g.points[-1]["seed"] == 9999
        assert g.work() == pytest.approx(10_000_000 * 2 * 1.5e-3)
        seen: list[int] = []

        def stop_after_two(done: int, total: int) -> None:
            seen.append(total)
            if done >= 2 * g.chunk:
                raise KeyboardInterrupt

        with pytest.raises(CampaignInterrupted) as info:
            run_campaign(g, tmp_path / "big", engine="serial", progress=stop_after_two)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert info.value.summary.computed == 2 * g.chunk and seen[0] == 10_000_000
    assert peak < 16 * 2**20, f"{peak / 2**20:.0f} MiB"  # the points alone would be > 10 GiB
    rows = read_results(tmp_path / "big")
    assert len(rows) == 16 and rows["point_id"].is_unique


def test_rows_of_another_schema_are_looked_for_among_the_points(tmp_path, monkeypatch) -> None:
    import json

    from dualarm_alloc.campaign import engine

    g = Grid.product("scenario", {"steps": 2}, seed=[0, 1, 2, 3])
    out = tmp_path / "out"
    assert run_campaign(g, out, engine="serial").computed == 4
    again = run_campaign(g, out, engine="serial")  # the same schema: the rows counted
    assert (again.reused, again.computed) == (4, 0)
    record = out / "_campaign.json"
    table = json.loads(record.read_text())
    record.write_text(json.dumps({**table, "id_schema": "an older one"}))
    older = run_campaign(g, out, engine="serial")  # each point's id looked for: all there
    assert (older.reused, older.computed) == (4, 0)
    # Had the ids changed with the schema (a parameter added), none would be there.
    record.write_text(json.dumps({**table, "id_schema": "an older one"}))
    monkeypatch.setattr(engine, "point_id", lambda kind, p: "new-" + str(p["seed"]))
    changed = run_campaign(g, out, engine="serial")
    assert (changed.reused, changed.computed) == (0, 4)


def test_a_campaign_states_its_work_first_and_a_day_of_it_needs_yes(tmp_path, capsys) -> None:
    g = Grid.product("scenario", {"steps": 101}, seed=[0, 1])
    assert g.work() == pytest.approx(2 * 101 * 1.5e-3)
    grid = tmp_path / "g.toml"
    grid.write_text('kind = "simulate"\nduration = 100.0\nrobot = "uvms"\nsamples = 3000\n')
    assert main(["sweep", "--grid", str(grid), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "h of one worker's time: --yes" in err and len(err.strip().splitlines()) == 1
    small = tmp_path / "s.toml"
    small.write_text('kind = "scenario"\nsteps = 5\n[grid]\nseed = [0]\n')
    assert main(["sweep", "--grid", str(small), "--out", str(tmp_path / "s"), "--engine",
                 "serial"]) == 0  # fmt: skip
    assert "of one worker's time (a rough estimate)" in capsys.readouterr().err
