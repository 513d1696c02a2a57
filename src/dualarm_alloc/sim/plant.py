r"""The small protocol the simulation loop runs on, and the reference it follows.

:func:`~dualarm_alloc.sim.simulate` has one loop (:func:`~dualarm_alloc.sim.run.run_loop`)
for every robot. Each control step it asks the :class:`Plant` (a MuJoCo model
of the robot: the planar :class:`~dualarm_alloc.sim.planar.PlanarSim`, the
spatial :class:`~dualarm_alloc.sim.spatial.SpatialSim`) for the joints and the
disturbance on the vehicle, hands the allocator's torque back to it with the
reference of that step, and, on the steps it records, for what MuJoCo measured.
A plant may also offer ``compiled(step, row)``: the whole control step in one
compiled call for the routing table's
:class:`~dualarm_alloc.allocators.routes.LoopStep` (the planar plant does).
The :class:`Reference` is the plan on the control grid: joints and their rates,
the task wrench, the water, the tool's target and the vehicle's planned pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .._validate import FloatArray

__all__ = ["Plant", "Reference"]


@dataclass(frozen=True, eq=False)
class Reference:
    """The plan of a run on the control grid, one row per control step (``steps + 1``).

    Attributes
    ----------
    q, qd : (K, n) ndarray
        Joints and their rates [rad, rad/s] (rates zero after the task ends).
    f_e : (K, d) ndarray
        The task wrench at E [N, N·m].
    water : (K, 2) or (K, 3) ndarray
        The water velocity in world axes [m/s].
    target : (K, 3) ndarray
        Where the tool's frame is carried: planar ``(x, y, theta)`` [m, m, rad],
        spatial the position [m] (its attitude held at the start's).
    b : (K, 3) ndarray
        The vehicle's planned pose at B: planar ``(x, y, theta)``, spatial the
        position [m].
    b_rotation : (K, 3, 3) ndarray or None
        The vehicle's planned axes (spatial).
    dt : float
        The control step [s].
    qdd : (K, n) ndarray or None
        The joints' accelerations [rad/s²].
    t_in, wrench_b : (K, n) and (K, d) ndarray, or None
        With the dynamic feedforward: the planned motion's inertial load at
        every step (:class:`~dualarm_alloc.dynamics.InertialLoad`'s ``tau`` and
        ``wrench_b``), found once along the plan; with the static one, the
        robot's weight in the water at rest where it has a
        :class:`~dualarm_alloc.hydrodynamics.Gravity`; ``None``: neither.
    dynamic : bool
        The loads are the planned motion's (the dynamic feedforward).
    """

    q: FloatArray
    qd: FloatArray
    f_e: FloatArray
    water: FloatArray
    target: FloatArray
    b: FloatArray
    b_rotation: FloatArray | None
    dt: float
    qdd: FloatArray | None = None
    t_in: FloatArray | None = None
    wrench_b: FloatArray | None = None
    dynamic: bool = False

    def load(self, k: int) -> Any:
        """Step ``k``'s planned inertial load, or ``None`` (the static feedforward)."""
        if self.t_in is None or self.wrench_b is None:
            return None
        from ..dynamics import InertialLoad

        z = np.zeros(self.wrench_b.shape[1])
        return InertialLoad(self.t_in[k], self.wrench_b[k], z, z)

    @property
    def steps(self) -> int:
        """Control steps of the run (the reference has one more row: the start)."""
        return int(self.q.shape[0]) - 1


class Plant(Protocol):
    """What the simulation loop needs of a MuJoCo model of the robot.

    Attributes
    ----------
    mj, model, data
        The ``mujoco`` module, the model and its data.
    vehicle_dofs : ndarray of int
        The vehicle's degrees of freedom (the disturbance observer reads them).
    joint_dof : ndarray of int
        The joints' degrees of freedom, in the library's order.
    kp, kd : float
        The joint PD's gains [N·m/rad, N·m·s/rad].
    """

    mj: Any
    model: Any
    data: Any
    vehicle_dofs: Any
    joint_dof: Any
    kp: float
    kd: float

    def joints(self) -> tuple[FloatArray, FloatArray]:
        """The joints and their rates, in the library's order (copies) [rad, rad/s]."""
        ...

    def disturbance(self, k: int) -> FloatArray:
        """The current's wrench on the vehicle at B at step ``k`` (world axes) [N, N·m].

        The library's drag model on the water velocity relative to the hull, or
        MuJoCo's medium force of the last step (which then acts by itself).
        """
        ...

    def at_b(self, generalised: FloatArray) -> FloatArray:
        """The vehicle's generalised force (all of MuJoCo's dofs) as a wrench at B."""
        ...

    def command(
        self, k: int, tau: FloatArray, u: FloatArray | None, w_d: FloatArray
    ) -> FloatArray:
        """Apply the step's torque, the PD's reference and the vehicle's load; the applied forces.

        ``tau`` goes on the joints with the PD's reference-rate share, the
        servos get the reference joints, the vehicle gets ``w_d`` (unless the
        medium applies it) and the thrust of ``u``; the tool's target moves.
        Returns what of ``qfrc_applied`` a disturbance observer knows.
        """
        ...

    def measure(self) -> tuple[FloatArray, float | None]:
        """After ``mj_forward``: the wrench on the work piece at E, and how far the tip slid."""
        ...

    def drift(self, k: int) -> tuple[float, float]:
        """How far B is from its plan at step ``k`` [m], and by how much it turned [rad]."""
        ...

    def scene(self) -> Any:
        """The model and the library's frames on it (a :class:`~.scene.Scene`)."""
        ...
