"""Status codes and tolerances shared by the compiled kernels (:mod:`.primal`, :mod:`.dual`).

The tolerances are relative: to the row's bound, the point's size or the
largest multiplier, as each one's comment says. They are named once, here.
"""

import numpy as np

__all__ = [
    "CLOSED_FORMS",
    "DUAL_TOL",
    "EXACT",
    "FEAS_TOL",
    "INFEASIBLE",
    "INFEAS_TOL",
    "ITERATIONS_PER_SIZE",
    "ITERATION_LIMIT",
    "NONE",
    "NO_MOTION",
    "NUMERICAL",
    "OPTIMAL",
    "PAPER",
    "PAPER_WEIGHTED",
    "QP",
    "RANK_TOL",
    "STEP_TOL",
    "iterations",
]

#: What a kernel computes (:func:`.loop_statics.closed_torque`, :func:`.planar_step.step_kernel`):
#: the QP, or a closed form's torque (``paper`` with a metric: ``PAPER_WEIGHTED``).
QP, NONE, EXACT, PAPER, PAPER_WEIGHTED = 0, 1, 2, 3, 4
#: The closed forms' codes by method name, unweighted (``+ 1`` for ``paper`` with a metric).
CLOSED_FORMS = {"none": NONE, "exact": EXACT, "paper": PAPER}

#: The inertial torque of a robot at rest, as the kernels take it: empty (they add nothing).
NO_MOTION = np.zeros(0)
NO_MOTION.setflags(write=False)

#: Status codes of the kernels.
OPTIMAL, INFEASIBLE, ITERATION_LIMIT, NUMERICAL = 0, 1, 2, 3

#: Diagonal entries of a QR below this fraction of the largest count as zero
#: (rank decisions: dependent rows of a level, dependent working-set rows).
RANK_TOL = 1e-9
#: A step shorter than this (relative to the point) counts as zero.
STEP_TOL = 1e-13
#: A multiplier of the wrong sign up to this much (relative) counts as zero.
DUAL_TOL = 1e-11
#: A hard row violated by at most this (relative to max(1, |bound|)) holds.
FEAS_TOL = 1e-11
#: Phase 1 declares the hard rows contradictory above this slack (relative).
INFEAS_TOL = 1e-9
#: Active-set iterations allowed per level, per variable and row.
ITERATIONS_PER_SIZE = 10


def iterations(size: int) -> int:
    """The iteration limit per level of a problem with ``size`` variables and rows."""
    return ITERATIONS_PER_SIZE * size + 20
