"""The benchmark suite's smoke run: it runs, and its files keep their schema."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from dualarm_alloc.bench.report import shifted_geometric_mean
from dualarm_alloc.bench.runner import COLUMNS, run_benchmark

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
    for needle in ("CPU:", "numpy", "daqp", "## Goals", "cvxpy_cascade", "Batch API"):
        assert needle in text


def test_shifted_geometric_mean() -> None:
    assert shifted_geometric_mean([10.0, 10.0]) == pytest.approx(10.0)
    v = [1.0, 100.0]
    expected = math.exp(np.mean(np.log(np.array(v) + 10.0))) - 10.0
    assert shifted_geometric_mean(v) == pytest.approx(expected)
