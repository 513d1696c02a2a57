"""Every method, shape and option gives what it gave when the record was made.

``tests/data/behaviour.npz`` was written by ``python tests/behaviour.py`` from the
library before the house was rebuilt around its routing table (issue 23). Each
case is computed again here and compared with it: to the bit where the route
and its formulas are the same, within :data:`MERGED_TOL` (relative to
``max(1, |x|)``) where two copies of a formula were merged into one, as listed
in :data:`MERGED`.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import behaviour

#: Relative tolerance of a merged formula (rounding of a different order of operations).
MERGED_TOL = 1e-12

#: Formulas merged with another copy since the record: (cases, fields) as regular
#: expressions, the relative tolerance, and why. Everything else must be the same
#: to the bit.
MERGED: list[tuple[str, str, float, str]] = [
    (
        r"(45|uvms)/qp/thrusters.*",
        "tau|u|w_O|s_r",
        1e-10,
        "not a merge: the thrusters' cascade multiplies through numpy's BLAS, and OpenBLAS "
        "picks its kernels by CPU, so the last bits differ between machines (the record's "
        "own commit gives up to 4e-11 on another CPU, amplified by the cascade's tolerance)",
    ),
    (
        ".*",
        "w_e|s|w_O|s_r",
        MERGED_TOL,
        "one audit: the block-triangular solve of (S) for 3 + 3 and 6 + 6 alike (it was "
        "float inverses for 3 + 3), one w_O through the transport matrices (issue 23)",
    ),
    (
        r"33/qp/(default|asym|no_skip|rate)/.*|33/batch/qp",
        "tau|s_r",
        MERGED_TOL,
        "one box least squares: every active set's candidate from free_minimiser, the "
        "scalar and the batch loop alike (issue 23)",
    ),
    (
        r".*/qp/paper_statics/.*",
        "tau|u",
        MERGED_TOL,
        "one Gamma for every robot: -G_v^-1 G_u by numpy's solve (it was float "
        "inverses on the planar robot), which paper statics reads (issue 23)",
    ),
    (
        r".*/(none|exact|paper|paper_weighted)/.*|.*/batch/(none|exact|paper)",
        "tau|s",
        1e-11,
        "closed forms written once, on the rows of (S) (floats, columns and compiled "
        "alike; the Cholesky solve of the paper's weighted inverse): tau within 1e-13, "
        "the audited loop force s carries it through the audit's condition (UVMS, "
        "about 30) (issue 23)",
    ),
    (
        r".*/qp/paper_statics/backend=qpsolvers",
        ".*",
        1e-10,
        "the same Gamma, through DAQP behind qpsolvers level by level: its answer is "
        "defined to its own tolerance (1e-10), which amplifies a change in the last bit",
    ),
]


def _tolerance(key: str) -> float:
    """The relative tolerance of ``key``'s field: 0 unless a merged formula computes it."""
    case, field = key.split(":")
    tols = [
        tol
        for cases, fields, tol, _ in MERGED
        if re.fullmatch(cases, case) and re.fullmatch(fields, field)
    ]
    return max(tols, default=0.0)


@pytest.fixture(scope="module")
def record() -> dict[str, np.ndarray]:
    with np.load(behaviour.RECORD, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def now() -> dict[str, np.ndarray]:
    return behaviour.compute()


def test_the_record_covers_every_case(record, now) -> None:
    assert set(now) == set(record)
    names = {k.split(":")[0] for k in record}
    # Every shape, method, option family, named backend and the batch are in it.
    needles = ("33/", "45/", "uvms/", "/exact/", "/paper/", "/none/", "/qp/thrusters/",
               "/qp/band/", "/qp/clamp_box/", "/qp/rate/", "backend=daqp",
               "/batch/qp")  # fmt: skip
    for needle in needles:
        assert any(needle in n for n in names), needle


def test_every_case_gives_what_it_gave(record, now) -> None:
    changed = []
    for key, old in record.items():
        new = now[key]
        if old.dtype.kind in "US":
            if not np.array_equal(old, new):
                changed.append(f"{key}: {old.tolist()} -> {new.tolist()}")
            continue
        if old.shape != new.shape:
            changed.append(f"{key}: shape {old.shape} -> {new.shape}")
            continue
        tol = _tolerance(key)
        if tol:
            scale = np.maximum(1.0, np.abs(old))
            ok = np.allclose(new / scale, old / scale, rtol=0.0, atol=tol, equal_nan=True)
        else:
            ok = np.array_equal(old, new, equal_nan=True)
        if not ok:
            diff = np.nanmax(np.abs(new - old) / np.maximum(1.0, np.abs(old)))
            changed.append(f"{key}: relative change {diff:.3g}")
    assert not changed, "\n".join(changed[:40])
