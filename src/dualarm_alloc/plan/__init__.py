"""Plan the self-motion: the closed chain's free motion spent on the least torque.

With the clamp held at O and the tool on its path, the closed chain keeps
``n - 3`` degrees of freedom at every instant (the planar paper robot: 3,
where the vehicle sits). :func:`plan_motion` chooses them along the whole task
so as to minimise an objective of the allocation, under the same current, with
the loop closed at every knot and the vehicle's speed and acceleration bounded.

It plans the planar paper robot (a
:class:`~dualarm_alloc.scenario.ScenarioConfig`) with the objectives
``"peak_torque"``, ``"capability"`` and ``"effort"``, with the whole current
known or on a receding horizon under its forecast (see
:mod:`dualarm_alloc.plan.planar`), and the shipped UVMS's plate circle (a
:class:`~dualarm_alloc.scenario.spatial.SpatialConfig`) for the peak thrust
of its eight thrusters, the peak torque or the effort (see
:mod:`dualarm_alloc.plan.spatial`). A plan runs in the scenario
(``run_scenario(config, path=plan.as_motion())``, ``reproduce --motion planned``), in
MuJoCo (``simulate(motion=plan)``) and in campaigns (the ``motion`` parameter).
"""

from __future__ import annotations

from .motion import plan_motion
from .planar import KNOTS, MOTIONS, OBJECTIVES, PlannedMotion, resample

__all__ = ["KNOTS", "MOTIONS", "OBJECTIVES", "PlannedMotion", "plan_motion", "resample"]
