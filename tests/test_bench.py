"""The benchmark suite's smoke run: it runs, and its files keep their schema."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from benchmarks.report import shifted_geometric_mean
from benchmarks.runner import COLUMNS, run_benchmark

pytest.importorskip("cvxpy")
pytest.importorskip("daqp")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    rows = run_benchmark(quick=True, out=out, log=lambda _m: None)
    return out, rows


def test_latest_csv_schema(quick) -> None:
    out, rows = quick
    with (out / "latest.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames or ()) == COLUMNS
        data = list(reader)
    assert len(data) == len(rows) > 100
    sets = {r["scenario"] for r in data}
    assert {
        "paper_trajectory",
        "random_inactive",
        "bind_compensation",
        "bind_task",
        "near_singular",
        "thrusters",
        "batch",
        "uvms",
        "sim",
        "campaign",
    } <= sets
    for r in data:
        assert r["success"] in ("True", "False")
        t = float(r["runtime_us"])
        assert t > 0 or (math.isnan(t) and r["found"] == "False")  # nan only for a crash
    methods = {r["method"] for r in data}
    assert {
        "paper",
        "exact",
        "qp",
        "cvxpy_cascade",
        "qpsolvers_cascade",
        "daqp_hierarchy",
        "cvxpy_weighted",
        "daqp_raw_cascade",
        "pinocchio_daqp",
        "sim_planar_qp",
        "campaign_local_2w",
    } <= methods


def test_default_qp_is_exact_where_the_reference_is(quick) -> None:
    _, rows = quick
    mine = [
        r
        for r in rows
        if r["method"] == "qp"
        and r["backend"] == "default"
        and r["statics"] == "loop"
        and r["scenario"] != "batch"
    ]
    assert mine and all(r["success"] for r in mine)
    assert max(r["bound_violation"] for r in mine) <= 1e-9


def test_report_names_the_machine_and_the_goals(quick) -> None:
    out, _ = quick
    text = (out / "report.md").read_text()
    for needle in (
        "CPU:",
        "numpy",
        "daqp",
        "## Goals",
        "cvxpy_cascade",
        "Batch API",
        "points per second",
    ):
        assert needle in text


def test_shifted_geometric_mean() -> None:
    assert shifted_geometric_mean([10.0, 10.0]) == pytest.approx(10.0)
    v = [1.0, 100.0]
    expected = math.exp(np.mean(np.log(np.array(v) + 10.0))) - 10.0
    assert shifted_geometric_mean(v) == pytest.approx(expected)


# -- python -m benchmarks ------------------------------------------------------


def test_the_library_ships_no_benchmark_code() -> None:
    import importlib.util

    assert importlib.util.find_spec("dualarm_alloc.bench") is None
    from dualarm_alloc.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench"])


def test_without_out_the_committed_results_are_left_alone(tmp_path, monkeypatch) -> None:
    """The default output is a fresh folder, never benchmarks/results/."""
    import benchmarks.runner as runner
    from benchmarks.__main__ import main

    committed = tmp_path / "benchmarks" / "results"
    committed.mkdir(parents=True)
    (committed / "latest.csv").write_text("committed\n")
    written = []

    def fake_run_benchmark(quick, out, seed, log, sets):
        written.append(out)
        (out / "latest.csv").write_text("new\n")
        return []

    monkeypatch.setattr(runner, "run_benchmark", fake_run_benchmark)
    monkeypatch.chdir(tmp_path)
    assert main(["--quick"]) == 0
    assert main(["--quick"]) == 0
    assert (committed / "latest.csv").read_text() == "committed\n"
    assert len(written) == 2 and written[0] != written[1]
    for out in written:
        assert out.resolve().parent == tmp_path.resolve() and out.name.startswith("bench-")
        assert (out / "latest.csv").read_text() == "new\n"


@pytest.mark.parametrize("bad", ["/dev/null/x", "AFILE"])
def test_out_is_checked_before_the_work(bad, tmp_path, monkeypatch, capsys) -> None:
    import benchmarks.runner as runner
    from benchmarks.__main__ import main

    def must_not_run(**_kwargs):
        raise AssertionError("the benchmark ran before --out was checked")

    monkeypatch.setattr(runner, "run_benchmark", must_not_run)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "AFILE").write_text("a file")
    assert main(["--out", bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--sets", "nope"], "unknown"),
        (["--sets", ","], "unknown"),
        (["--sets", "thrusters", "--out", "COMMITTED"], "committed"),
    ],
)
def test_sets_are_checked_before_the_work(args, says, monkeypatch, capsys) -> None:
    """An unknown set, or a focused run into the committed results: one line, exit code 2."""
    import benchmarks.runner as runner
    from benchmarks.__main__ import COMMITTED, main

    def must_not_run(**_kwargs):
        raise AssertionError("the benchmark ran before --sets was checked")

    monkeypatch.setattr(runner, "run_benchmark", must_not_run)
    args = [str(COMMITTED) if a == "COMMITTED" else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--sets" in err[0] and says in err[0]


def test_a_focused_run_times_only_its_sets(tmp_path) -> None:
    rows = run_benchmark(quick=True, out=tmp_path, log=lambda _m: None, sets=["thrusters"])
    assert {r["scenario"] for r in rows} == {"thrusters"}
    assert (tmp_path / "report.md").exists() and not (tmp_path / "long_run.json").exists()
    assert any(r["method"] == "daqp_raw_cascade" for r in rows)
