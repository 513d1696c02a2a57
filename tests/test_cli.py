"""The command line: a user's mistake gets one line and a non-zero exit, never a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dualarm_alloc import __version__
from dualarm_alloc.cli import main


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dualarm_alloc", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


MISTAKES = [
    (("reproduce", "--out", "/dev/null/x"), "--out"),
    (("reproduce", "--out", "AFILE"), "--out"),
    (("reproduce", "--steps", "0"), "--steps"),
    (("reproduce", "--steps", "1"), "--steps"),
    (("reproduce", "--steps", "-3"), "--steps"),
    (("reproduce", "--steps", "many"), "--steps"),
    (("reproduce", "--seeds", "-2"), "--seeds"),
    (("reproduce", "--backend", "nosuch"), "--backend"),
    (("allocate", "--tau-max", "-5"), "--tau-max"),
    (("allocate", "--tau-max", "0"), "--tau-max"),
    (("allocate", "--size", "0"), "--size"),
    (("allocate", "--size", "nan"), "--size"),
    (("allocate", "--backend", "nosuch"), "--backend"),
    (("allocate", "--tau-max", "20", "--backend", "nosuch"), "--backend"),
    (("allocate", "--q", "1,2,3"), "--q"),
    (("allocate", "--q=-1.1,x,1,1,1,1"), "--q"),
    (("allocate", "--f-e", "1,inf,0"), "--f-e"),
    (("allocate", "--q", "0,0,0,0,0,0"), "G_v"),  # a singular configuration
    (("nosuchcommand",), "COMMAND"),
    (("reproduce", "--robot", "mars"), "--robot"),
    (("allocate", "--robot", "missing.urdf", "--vehicle", "v", "--clamp", "c", "--tool", "t"),
     "missing.urdf"),
    (("allocate", "--robot", "AFILE", "--vehicle", "v", "--clamp", "c", "--tool", "t"),
     "malformed"),
    (("allocate", "--robot", "some.urdf"), "--vehicle"),
    (("allocate", "--robot", "uvms", "--clamp", "x"), "--vehicle"),
    (("allocate", "--robot", "uvms", "--q", "1,2"), "--q"),
    (("allocate", "--robot", "uvms", "--f-e", "1,2,3"), "--f-e"),
    (("allocate", "--robot", "uvms", "--size", "2"), "--size"),
    (("allocate", "--urdf-limits"), "--urdf-limits"),
    (("allocate", "--robot", "uvms", "--urdf-limits", "--tau-max", "3"), "--tau-max"),
    (("allocate", "--vehicle", "base_link"), "--robot"),
    (("simulate", "--robot", "mars"), "--robot"),
    (("simulate", "--method", "qp"), "--tau-max"),
    (("simulate", "--method", "magic"), "--method"),
    (("simulate", "--dt", "0"), "--dt"),
    (("simulate", "--duration", "inf"), "--duration"),
    (("simulate", "--out", "AFILE"), "--out"),
    (("simulate", "--dt", "1", "--duration", "5"), "dt"),
    (("simulate", "--duration", "1e9"), "GiB"),
    (("allocate", "--robot", ".", "--vehicle", "v", "--clamp", "c", "--tool", "t"), "directory"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "names"), MISTAKES, ids=lambda a: " ".join(a))
def test_a_mistake_is_one_line_without_traceback(args, names, tmp_path) -> None:
    (tmp_path / "AFILE").write_text("not a folder")
    proc = _run(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr  # a user's mistake: 2, as argparse's own
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and lines[0].startswith("dualarm-alloc")
    assert names in lines[0]
    assert not list(tmp_path.glob("*.csv"))  # nothing was run before the check


def test_version_and_help(tmp_path) -> None:
    proc = _run("--version", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == f"dualarm-alloc {__version__}"
    text = _run("allocate", "--help", cwd=tmp_path).stdout
    assert "--q=-1.1" in text and "[rad, m]" in text and "default:" in text
    text = _run("reproduce", "--help", cwd=tmp_path).stdout
    assert "1001" in text and "201 for uvms" in text and "default: 20" in text


def test_simulate_command(tmp_path, capsys) -> None:
    pytest.importorskip("mujoco")
    code = main(["simulate", "--duration", "0.3", "--method", "exact,qp", "--tau-max", "40",
                 "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    rows = (tmp_path / "sim.csv").read_text().strip().splitlines()
    assert rows[0].startswith("t,method,drift") and len(rows) == 1 + 2 * 31
    report = (tmp_path / "report.md").read_text()
    assert "| exact |" in report and "| qp |" in report
    assert {p.name for p in tmp_path.glob("*.png")} == {
        "sim_drift.png",
        "sim_contact.png",
        "sim_torques.png",
    }


def test_spatial_commands(tmp_path, capsys) -> None:
    pytest.importorskip("pinocchio")
    code = main(["reproduce", "--robot", "uvms", "--steps", "5", "--no-figures",
                 "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    rows = (tmp_path / "spatial.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 5 * 5 and rows[0].startswith("step,t,method")
    assert "qp_thrusters" in (tmp_path / "report.md").read_text()
    capsys.readouterr()
    assert main(["allocate", "--robot", "uvms", "--f-e", "0,0,-100,0,0,0",
                 "--w-d", "200,50,0,0,0,10", "--urdf-limits"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "left_arm/azimuth" in out and "method qp" in out
    from dualarm_alloc.spatial import uvms

    path = tmp_path / "uvms.urdf"
    path.write_text(uvms.URDF_PATH.read_text())
    frames = ["--vehicle", uvms.VEHICLE, "--clamp", uvms.CLAMP, "--tool", uvms.TOOL]
    q = "--q=" + ",".join(["0.3"] * 12)
    assert main(["allocate", "--robot", str(path), *frames, q]) == 0
    assert "method exact" in capsys.readouterr().out


def test_a_value_with_a_leading_minus_as_documented(capsys) -> None:
    assert main(["allocate", "--q=-1.1,-1.3,1.0,0.9708,-1.2,-0.9", "--tau-max", "20"]) == 0
    out = capsys.readouterr().out
    assert "method qp" in out and "-1.1000" in out


def test_simulate_feedforward_and_the_speed_study(tmp_path, capsys) -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("pinocchio")
    code = main(["simulate", "--duration", "0.6", "--method", "exact", "--task-duration", "0.6",
                 "--feedforward", "both", "--speeds", "0.6", "--no-figures",
                 "--out", str(tmp_path)])  # fmt: skip
    assert code == 0
    report = (tmp_path / "report.md").read_text()
    assert "| exact | dynamic |" in report and "| exact (static) | static |" in report
    assert "Static against dynamic feedforward" in report and "--speeds 0.6" in report
    rows = (tmp_path / "speed.csv").read_text().strip().splitlines()
    assert rows[0].startswith("task_duration,speed,feedforward") and len(rows) == 3
    capsys.readouterr()
    assert main(["simulate", "--speeds", "1,x", "--out", str(tmp_path)]) == 2
    assert "--speeds 1,x" in capsys.readouterr().err
    assert main(["reproduce", "--robot", "uvms", "--task-duration", "1",
                 "--out", str(tmp_path)]) == 2  # fmt: skip
    assert "--task-duration" in capsys.readouterr().err


def test_warmup_compiles_every_shape(capsys) -> None:
    assert main(["warmup"]) == 0
    captured = capsys.readouterr()
    assert "warm: every kernel compiled" in captured.out
    for name in ("planar QP (3 + 3)", "planar QP with thrusters", "QP of the 4 + 5 robot"):
        assert name in captured.err


WARMED = """
import importlib, os, pkgutil
import dualarm_alloc._fast as F
from dualarm_alloc._fast.jit import OneShape
from dualarm_alloc.cli import main
assert main(["warmup"]) == 0
cold = []
for m in pkgutil.iter_modules(F.__path__):
    mod = importlib.import_module("dualarm_alloc._fast." + m.name)
    for name, k in vars(mod).items():
        if isinstance(k, OneShape) and k.__module__ == mod.__name__:
            if not os.path.exists(k._cache._cache_file._index_path):  # numba's cache index
                cold.append(mod.__name__ + "." + name)
print("cold:", cold)
"""


def test_warmup_reaches_every_kernel() -> None:
    """After ``warmup`` (a fresh process), every kernel of ``_fast`` is in numba's disk cache.

    A kernel it misses would be compiled at a user's first call, and announced
    at every import until then (``root_fluid``, the UVMS simulation's, once was).
    """
    import subprocess
    import sys

    pytest.importorskip("numba")
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    out = subprocess.run([sys.executable, "-c", WARMED], capture_output=True, text=True,
                         timeout=900, check=True).stdout  # fmt: skip
    assert "cold: []" in out, out
