r"""The planar MuJoCo plant's control step in one compiled call.

:class:`~dualarm_alloc.sim.planar.PlanarSim` reads its state, finds the
current's drag on the hull and applies the command through :func:`disturbance`
and :func:`command`, the one copy of its per-step physics. Where the routing
table gives a compiled step for the allocator
(:func:`~dualarm_alloc.allocators.routes.loop_step`: the planar step kernel
from ``q``, the QP or a closed form), :func:`control_step` runs all of a
control step between two of MuJoCo's steps in one call: the state, the drag,
the allocation (:func:`.planar_step.step_kernel`), the command.

The packed arrays (:func:`pack_plant`, :func:`pack_reference`):

- ``iplant``: ``[n, m, medium, joint_qpos (n), joint_dof (n), vehicle_qpos (3),
  vehicle_dof (3), actuators (n)]``;
- ``fplant``: ``[k_d, k_1, k_2, offset, b0 (3), M_A (3 x 3), armature (3),
  B_u (3 x m, row-major)]``, the drag's
  :meth:`~dualarm_alloc.scenario.drag.Drag.coefficients`, the hull's offset
  from B, B's start pose, the hull's added mass (its frame, about B) and the
  armature the model gives the vehicle's coordinates;
- a reference row: ``[q (n), qd (n), f_e (3), water (2), target (3)]``, and
  with the dynamic feedforward the planned motion's inertial torque ``(n)``;
- the step's row (:func:`row_layout`): ``[status, tau (n), u (m), w_d (3),
  w_told (3), q (n), qd (n)]``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..scenario.drag import box_drag
from .fossen import relative_fluid_wrench
from .jit import jit, jitable
from .planar_step import step_kernel

__all__ = [
    "command",
    "control_step",
    "disturbance",
    "hull_inertia",
    "hull_water",
    "pack_plant",
    "pack_reference",
    "row_layout",
]

_box_drag = jitable(box_drag)


def hull_water(
    wx: float, wy: float, theta: float, vx: float, vy: float, w: float, offset: float
) -> tuple[float, float]:
    """The water's velocity relative to the hull's centre [m/s].

    ``(wx, wy)`` is the water's, ``(vx, vy, w)`` the vehicle's twist at B, the
    hull's centre ``offset`` from B along the platform's left normal at angle
    ``theta``.
    """
    rx, ry = -offset * math.sin(theta), offset * math.cos(theta)
    return wx - (vx - w * ry), wy - (vy + w * rx)


_hull_water = jitable(hull_water)


def pack_plant(
    joint_qpos: Any,
    joint_dof: Any,
    vehicle_qpos: Any,
    vehicle_dof: Any,
    actuators: Any,
    medium: bool,
    kd: float,
    drag: tuple[float, float],
    offset: float,
    b0: Any,
    B_u: FloatArray | None,
    added_mass: FloatArray | None = None,
    armature: FloatArray | None = None,
) -> tuple[Any, Any]:
    """``(iplant, fplant)`` of the module docstring (read-only)."""
    n = len(joint_qpos)
    Bu = np.zeros((3, 0)) if B_u is None else np.asarray(B_u, dtype=float)
    head = [n, Bu.shape[1], int(medium)]
    ints = (head, joint_qpos, joint_dof, vehicle_qpos, vehicle_dof, actuators)
    ipl = np.concatenate(ints).astype(np.int64)
    MA = np.zeros(9) if added_mass is None else np.ravel(added_mass)
    arm = np.zeros(3) if armature is None else np.asarray(armature, dtype=float)
    fpl = np.concatenate(([kd, drag[0], drag[1], offset], b0, MA, arm, np.ravel(Bu)))
    fpl = fpl.astype(float)
    for a in (ipl, fpl):
        a.setflags(write=False)
    return ipl, fpl


def pack_reference(
    q: FloatArray,
    qd: FloatArray,
    f_e: FloatArray,
    water: FloatArray,
    target: FloatArray,
    t_in: FloatArray | None = None,
) -> FloatArray:
    """The reference rows of the module docstring, one per control step (read-only)."""
    cols = (q, qd, f_e, water, target) + (() if t_in is None else (t_in,))
    out = np.ascontiguousarray(np.column_stack(cols), dtype=float)
    out.setflags(write=False)
    return out


def row_layout(n: int, m: int, d: int) -> dict[str, slice]:
    """Where the step's row keeps each field (the module docstring's order)."""
    sizes = (("status", 1), ("tau", n), ("u", m), ("w_d", d), ("w_told", d), ("q", n),
             ("qd", n))  # fmt: skip
    out, o = {}, 0
    for name, size in sizes:
        out[name] = slice(o, o + size)
        o += size
    out["all"] = slice(0, o)
    return out


@jit
def disturbance(
    iplant: Any, fplant: Any, qpos: Any, qvel: Any, fluid: Any, wind: Any, water: Any, w_d: Any
) -> None:
    """The current's wrench on the vehicle at B, into ``w_d`` [N, N, N·m].

    The drag model on the water relative to the hull (:func:`hull_water`,
    :func:`~dualarm_alloc.scenario.drag.box_drag`), or, in MuJoCo's medium,
    the medium's force of the last step (``fluid``); the medium's wind is then
    set to ``water`` for the next.
    """
    n = iplant[0]
    vq = iplant[3 + 2 * n : 6 + 2 * n]
    vd = iplant[6 + 2 * n : 9 + 2 * n]
    if iplant[2]:
        for i in range(3):
            w_d[i] = fluid[vd[i]]
        wind[0], wind[1] = water[0], water[1]
        return
    th = fplant[6] + qpos[vq[2]]
    ux, uy = _hull_water(water[0], water[1], th, qvel[vd[0]], qvel[vd[1]], qvel[vd[2]], fplant[3])
    w_d[0], w_d[1], w_d[2] = _box_drag(fplant[1], fplant[2], fplant[3], th, ux, uy)


@jit
def hull_inertia(iplant: Any, fplant: Any, qpos: Any, qvel: Any, qacc: Any, water: Any) -> Any:
    r"""The hull's added-mass force beyond its armature, on the vehicle's coordinates (3,).

    Fossen's full form :math:`\tau_A = M_A \dot\nu_r + C_A(\nu_r)\nu_r`
    (:func:`~dualarm_alloc.hydrodynamics.fluid_wrench`, planar) in the
    vehicle's frame, on the velocity relative to the ``water`` (world x, y),
    turned into world axes at B; the fluid pushes with :math:`-\tau_A`, of
    which the armature already gives :math:`-\text{arm}\,\ddot x`. The
    acceleration is the last step's (``qacc``), so a steady motion gets the
    full form exactly. In MuJoCo's medium (which applies its own velocity
    terms) the acceleration's share alone.
    """
    n = iplant[0]
    vq = iplant[3 + 2 * n : 6 + 2 * n]
    vd = iplant[6 + 2 * n : 9 + 2 * n]
    M = fplant[7:16].reshape(3, 3)
    th = fplant[6] + qpos[vq[2]]
    c, s = math.cos(th), math.sin(th)
    vx, vy, w = qvel[vd[0]], qvel[vd[1]], qvel[vd[2]]
    ax, ay, al = qacc[vd[0]], qacc[vd[1]], qacc[vd[2]]
    u, v = c * vx + s * vy, -s * vx + c * vy  # body axes
    nu = np.array((u, v, w))
    nu_dot = np.array((c * ax + s * ay + w * v, -s * ax + c * ay - w * u, al))
    cur = np.array((c * water[0] + s * water[1], -s * water[0] + c * water[1]))
    if iplant[2]:  # in the medium: the acceleration's share alone (it applies the rest)
        dn = nu_dot - np.array((w * cur[1], -w * cur[0], 0.0))
        t = M @ dn
    else:
        t = relative_fluid_wrench(M, nu, nu_dot, cur)
    arm = fplant[16:19]
    out = np.zeros(3)
    out[0] = -(c * t[0] - s * t[1]) + arm[0] * ax
    out[1] = -(s * t[0] + c * t[1]) + arm[1] * ay
    out[2] = -t[2] + arm[2] * al
    return out


@jit
def command(
    iplant: Any,
    fplant: Any,
    ref: Any,
    tau: Any,
    u: Any,
    w_d: Any,
    ctrl: Any,
    applied: Any,
    mocap_pos: Any,
    mocap_quat: Any,
    fluid: Any,
) -> None:
    """Apply one step: the servos on ``q_ref``, ``tau`` and the rate share, the vehicle's load.

    The joints get ``tau + k_d qd_ref`` (the servos' damping acts on ``qd``),
    the vehicle ``B_u u``, the hull's added-mass force beyond its armature
    (``fluid``, :func:`hull_inertia`) and, unless MuJoCo's medium applies it,
    ``w_d``; the tool's target moves to the reference's. Every other applied
    force is zero.
    """
    n, m, medium = iplant[0], iplant[1], iplant[2]
    jd = iplant[3 + n : 3 + 2 * n]
    vd = iplant[6 + 2 * n : 9 + 2 * n]
    act = iplant[9 + 2 * n : 9 + 3 * n]
    kd = fplant[0]
    applied[:] = 0.0
    for i in range(n):
        ctrl[act[i]] = ref[i]
        applied[jd[i]] = tau[i] + kd * ref[n + i]
    for r in range(3):
        f = fluid[r] if medium else w_d[r] + fluid[r]
        for c in range(m):
            f += fplant[19 + r * m + c] * u[c]
        applied[vd[r]] = f
    x, y, th = ref[2 * n + 5], ref[2 * n + 6], ref[2 * n + 7]
    mocap_pos[0], mocap_pos[1], mocap_pos[2] = x, y, 0.0
    mocap_quat[0], mocap_quat[1] = math.cos(0.5 * th), 0.0
    mocap_quat[2], mocap_quat[3] = 0.0, math.sin(0.5 * th)


@jit
def control_step(
    ipar: Any,
    fpar: Any,
    method: int,
    iplant: Any,
    fplant: Any,
    refs: Any,
    qpos: Any,
    qvel: Any,
    qacc: Any,
    fluid: Any,
    wind: Any,
    ctrl: Any,
    applied: Any,
    mocap_pos: Any,
    mocap_quat: Any,
    row: Any,
    k: int,
) -> int:
    """Control step ``k`` of the reference rows ``refs``: state, drag, allocation, command.

    ``ipar``, ``fpar``, ``method`` are the planar step kernel's
    (:func:`.planar_step.pack`); the MuJoCo arrays are ``data``'s (``wind``:
    ``model.opt.wind``; ``mocap_pos``, ``mocap_quat``: the target's row).
    Fills ``row`` (the module docstring's layout) and returns its status:
    0 where the step was applied; the step kernel's status otherwise (nothing
    applied: the general path then takes the step and raises its typed error).
    """
    n, m = iplant[0], iplant[1]
    ref = refs[k]
    t_in = ref[2 * n + 8 :]  # the planned motion's inertial torque (empty: static feedforward)
    jq = iplant[3 : 3 + n]
    jd = iplant[3 + n : 3 + 2 * n]
    o_u = 1 + n
    o_w = o_u + m
    o_q = o_w + 6
    q = row[o_q : o_q + n]
    qd = row[o_q + n : o_q + 2 * n]
    for i in range(n):
        q[i] = qpos[jq[i]]
        qd[i] = qvel[jd[i]]
    w_d = row[o_w : o_w + 3]
    disturbance(iplant, fplant, qpos, qvel, fluid, wind, ref[2 * n + 3 : 2 * n + 5], w_d)
    row[o_w + 3 : o_w + 6] = w_d
    res = step_kernel(ipar, fpar, q, ref[2 * n : 2 * n + 3], w_d, method, False, t_in)
    status = int(res[0])
    row[0] = status
    if status != 0:
        return status
    tau = row[1 : 1 + n]
    tau[:] = res[5 : 5 + n]
    u = row[o_u : o_u + m]
    u[:] = res[5 + n + 6 : 5 + n + 6 + m]
    inertia = hull_inertia(iplant, fplant, qpos, qvel, qacc, ref[2 * n + 3 : 2 * n + 5])
    command(iplant, fplant, ref, tau, u, w_d, ctrl, applied, mocap_pos, mocap_quat, inertia)
    return 0
