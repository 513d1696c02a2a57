"""dualarm_alloc: joint-torque allocation for a dual-arm underwater robot.

One arm clamps a fixed structure, the other presses a tool on a work piece,
and the current pushes on the vehicle between them. :func:`allocate` decides
the joint torques; :func:`audit` says what any torque really delivers.
"""

from .allocate import allocate
from .exceptions import (
    AllocationError,
    BackendNotFound,
    ConvergenceError,
    GeometryError,
    InfeasibleError,
    InputError,
    LoopClosureError,
    SingularConfigurationError,
    SolverError,
    UnreachablePoseError,
)
from .kinematics import Kinematics
from .model import DualArm, VehicleBox
from .result import AllocationResult, Audit, LevelResidual, Residuals, Status
from .statics import audit, free_body_audit, move_wrench

__version__ = "0.1.0"

__all__ = [
    "AllocationError",
    "AllocationResult",
    "Audit",
    "BackendNotFound",
    "ConvergenceError",
    "DualArm",
    "GeometryError",
    "InfeasibleError",
    "InputError",
    "Kinematics",
    "LevelResidual",
    "LoopClosureError",
    "Residuals",
    "SingularConfigurationError",
    "SolverError",
    "Status",
    "UnreachablePoseError",
    "VehicleBox",
    "__version__",
    "allocate",
    "audit",
    "free_body_audit",
    "move_wrench",
]
