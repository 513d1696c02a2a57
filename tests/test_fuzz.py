"""A fuzz harness: random malformed grids, URDFs and command lines.

Every outcome must be a typed error (a grid's ``GridError``, a URDF's
``URDFError``/``GeometryError``/``InputError``, the CLI's exit code 2 with one
line on stderr) or a valid result: never a traceback, a hang or a partial
output file. The default runs a small number of cases per target; set
``FUZZ_PROFILE=stress`` for a long run (``FUZZ_CASES`` sets the count).
"""

from __future__ import annotations

import contextlib
import io
import os
import random

import numpy as np
import pytest

from dualarm_alloc import GeometryError, InputError, URDFError
from dualarm_alloc.campaign import PARAMETERS, Grid, GridError
from dualarm_alloc.cli import main
from urdf_gen import generic_urdf

CASES = int(os.environ.get("FUZZ_CASES", 3000 if os.environ.get("FUZZ_PROFILE") == "stress"
                           else 60))  # fmt: skip

#: Values a hostile user types.
JUNK = [0, 1, -1, 2.5, 1e300, -1e300, float("nan"), float("inf"), "x", "", True, None, [],
        [1, 2], [1.0, "a"], {"start": 0.0, "stop": 1.0, "num": 3}, {"low": 0, "high": 1},
        {"choice": [1, 2]}, {"start": 1.0}, {"num": -2, "start": 0, "stop": 1},
        10**12]  # fmt: skip


def _junk(rng: random.Random) -> object:
    return rng.choice(JUNK)


def test_random_grid_tables_are_a_grid_or_a_grid_error() -> None:
    rng = random.Random(0)
    names = [*PARAMETERS, "kind", "samples", "sample_seed", "chunk", "name", "bogus"]
    for _ in range(CASES):
        table: dict[str, object] = {"kind": rng.choice(["scenario", "simulate", "static", 3])}
        for key in rng.sample(names, rng.randint(0, 5)):
            table[key] = _junk(rng)
        if rng.random() < 0.7:
            table["grid"] = {k: _junk(rng) for k in rng.sample(names, rng.randint(0, 3))}
        try:
            g = Grid.from_dict(table, max_points=10_000)
        except GridError:
            continue
        assert len(g) >= 1 and len(set(g.ids)) == len(g)


_GARBAGE = ["", "x", "nan", "-1", "1e400", "0 0 0", "1 2", "-5", "inf inf inf"]


def _mutate(text: str, rng: random.Random) -> str:
    """One random damage of a URDF's text: an attribute, an element, or the text cut."""
    how = rng.choice(["attribute", "attribute", "element", "duplicate", "cut"])
    if how == "cut":
        return text[: rng.randint(0, len(text))]
    starts = [i for i in range(len(text) - 1) if text[i] == "<" and text[i + 1] not in "/?!"]
    if not starts:
        return text
    i = rng.choice(starts)
    j = text.find(">", i)
    if j < 0:
        return text[:i]
    tag = text[i : j + 1]
    if how == "attribute" and '="' in tag:
        k = rng.choice([m for m in range(len(tag)) if tag.startswith('="', m)])
        end = tag.find('"', k + 2)
        if end < 0:
            return text
        return text[:i] + tag[: k + 2] + rng.choice(_GARBAGE) + tag[end:] + text[j + 1 :]
    if tag.endswith("/>"):  # an empty element: delete or repeat it
        return text[:i] + (tag * 2 if how == "duplicate" else "") + text[j + 1 :]
    name = tag[1:].split()[0].rstrip(">")
    close = text.find(f"</{name}>", j)
    if close < 0:
        return text
    whole = text[i : close + len(name) + 3]
    return text[:i] + (whole * 2 if how == "duplicate" else "") + text[close + len(name) + 3 :]


def test_random_damaged_urdfs_are_a_robot_or_a_typed_error() -> None:
    pytest.importorskip("pinocchio")
    from dualarm_alloc.spatial import SpatialDualArm

    rng = random.Random(1)
    base = generic_urdf(3)
    typed = (URDFError, GeometryError, InputError)
    for _ in range(CASES):
        text = base
        for _ in range(rng.randint(1, 3)):
            text = _mutate(text, rng)
        try:
            robot = SpatialDualArm.from_urdf(text, vehicle="vehicle", clamp="clamp", tool="tool")
        except typed:
            continue
        assert robot.n_joints >= 12  # a robot that loads is whole: its kinematics at zero too
        try:
            robot.kinematics(np.zeros(robot.n_joints))
        except typed:
            pass


#: The command lines a hostile user types: words, flags and values, mixed at random.
WORDS = ["allocate", "sweep", "sweep-figures", "simulate", "reproduce", "warmup", "--robot",
         "paper", "uvms", "mars", "--q", "1,,2", "0,0,0,0,0,0", "--f-e", "1,2", "--w-d",
         "nan,1,2", "--tau-max", "-1", "0", "20", "--size", "1e300", "--backend", "nosuch",
         "--grid", "nosuch.toml", "capability", "--out", "--seed", "1.5", "-3", "--method",
         "magic", "exact,qp", "--duration", "1e9", "inf", "--dt", "5", "--steps", "1",
         "--parameters", "--engine", "dask", "--scheduler", "http://x", "--workers", "0",
         "--vehicle", "base_link", "--urdf-limits", "--speeds", "1,x", "--task-duration",
         "-2", "--feedforward", "sideways", "--contact", "glue", "--yes", "--extend"]  # fmt: skip


def test_random_command_lines_exit_0_or_2_in_one_line(tmp_path) -> None:
    rng = random.Random(2)
    out = tmp_path / "out"
    for _ in range(CASES):
        argv = [rng.choice(WORDS) for _ in range(rng.randint(1, 6))]
        argv = [str(out) if (i and argv[i - 1] == "--out") else a for i, a in enumerate(argv)]
        if "simulate" in argv or "reproduce" in argv or "warmup" in argv:
            argv += ["--duration", "1e9"]  # never a long run: these must refuse up front
            if "reproduce" in argv or "warmup" in argv:
                continue  # their valid runs are the slow path the other tests take
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's own refusals
                code = int(exc.code or 0)
        text = err.getvalue()
        assert code in (0, 2), (argv, code, text)
        assert "Traceback" not in text, (argv, text)
        if code == 2:
            lines = [line for line in text.strip().splitlines() if "error" in line]
            assert len(lines) == 1, (argv, text)
        if out.exists():  # no partial output file, whatever the outcome
            assert not list(out.rglob("*.tmp")), argv
