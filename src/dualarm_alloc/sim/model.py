"""The MuJoCo model of a planar :class:`~dualarm_alloc.DualArm`, rooted at the vehicle.

The vehicle (the platform link with its hull) is the root body, free in the
plane: two world-aligned slides and a hinge at B, so that the generalised
forces of its three coordinates are exactly a planar wrench ``(f_x, f_y, m)``
at B. The clamping arm hangs from it down to the clamp hand, welded to the
world at O; the task arm out to the task hand, welded to a mocap body that
carries the task frame along the path (``contact="weld"``).

Every hinge turns about -z with its angle equal to the library's joint angle
(``ref`` holds the start configuration), so ``qfrc`` on a hinge is the torque
``tau`` of that joint. The model is built in the start configuration, where
the welds hold exactly.

Masses: the hull box at the sea-water density (neutrally buoyant: the model has
neither gravity nor buoyancy, which cancel); 2 kg lumped at every joint and
at each hand. Added mass and the links' drag are not modelled.

With ``contact="friction"`` the task hand is not welded: a sphere of radius
:data:`TIP` centred on E presses on a slab whose face touches it at the start,
normal to the hand, with Coulomb friction ``mu`` (MuJoCo's elliptic cone, its
friction made as stiff as the normal direction by ``impratio``: a soft
friction creeps under any tangential load); nothing else in the model collides.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import ExtraNotInstalled
from ..kinematics import walk
from ..model import DualArm
from ..scenario.drag import RHO_SEA

__all__ = ["PlanarSim", "contact_forces", "diverged", "mujoco_module", "weld_wrench"]

#: The welds at O and E: as stiff as the 1 ms step allows (MuJoCo's soft
#: constraints give way in proportion to the force they carry).
WELD = 'solref="0.002 1" solimp="0.999 0.9999 0.001"'
#: Radius of the tool tip in a frictional contact [m].
TIP = 0.01
#: Mass lumped at every joint and at each hand [kg].
JOINT_MASS = 2.0


def mujoco_module() -> Any:
    """The ``mujoco`` module, or :class:`ExtraNotInstalled` with the pip hint."""
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - the test environment installs it
        raise ExtraNotInstalled("the simulation", "mujoco", "sim") from exc
    return mujoco


def diverged(mj: Any, d: Any) -> bool:
    """Whether MuJoCo met NaN, Inf or huge accelerations (``mjWARN_BADQACC``) in ``d``.

    MuJoCo then resets the state and carries on, so a run that does not look would
    record a robot that jumped back to its start.
    """
    return bool(d.warning[int(mj.mjtWarning.mjWARN_BADQACC)].number)


def weld_wrench(mj: Any, m: Any, d: Any, eq_id: int, point: FloatArray, body: int) -> FloatArray:
    r"""The wrench a weld exerts on its body, at ``point`` (world axes): ``(f, m)``.

    The weld's generalised force :math:`J^T \lambda` (its rows of ``efc_J``
    and ``efc_force``) written as a wrench through the point's Jacobian.
    """
    rows = (d.efc_id[: d.nefc] == eq_id) & (
        d.efc_type[: d.nefc] == mj.mjtConstraint.mjCNSTR_EQUALITY
    )
    J = d.efc_J.reshape(d.nefc, m.nv)
    gen = J[rows].T @ d.efc_force[: d.nefc][rows]
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mj.mj_jac(m, d, jacp, jacr, point, body)
    out: FloatArray = np.linalg.lstsq(np.vstack((jacp, jacr)).T, gen, rcond=None)[0]
    return out


def contact_forces(mj: Any, m: Any, d: Any, geom: int) -> list[tuple[FloatArray, FloatArray]]:
    """``(force, point)`` of every contact of ``geom``, world axes.

    The force is the one ``geom`` exerts on the other geom of the contact.
    """
    f6 = np.zeros(6)
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        if geom not in (c.geom1, c.geom2):
            continue
        mj.mj_contactForce(m, d, i, f6)
        on_geom2 = np.asarray(c.frame).reshape(3, 3).T @ f6[:3]  # geom1 on geom2, world axes
        out.append((on_geom2 if c.geom2 != geom else -on_geom2, np.asarray(c.pos).copy()))
    return out


class PlanarSim:
    """A compiled MuJoCo model of ``robot`` in the configuration ``q0``, and its index maps.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    joint_qpos, joint_dof : (n,) ndarray of int
        Addresses of the library's joints (paper order) in ``qpos`` and ``qvel``.
    vehicle_qpos, vehicle_dof : (3,) ndarray of int
        The vehicle's ``(x, y, theta)`` at B.
    b0 : (3,) ndarray
        B's pose at the start [m, m, rad].
    """

    def __init__(
        self,
        robot: DualArm,
        q0: FloatArray,
        kp: float = 400.0,
        kv: float = 40.0,
        contact: str = "weld",
        mu: float = 0.8,
        medium: bool = False,
    ) -> None:
        mj = mujoco_module()
        c = robot.chain
        xs, ys, x_e, x_b, _, _ = walk(c, [float(v) for v in q0], math.cos, math.sin)
        n, nc = robot.n_joints, robot.n_clamp
        order = c.order  # paper index of the k-th joint from O
        pts = [(float(xs[k]), float(ys[k])) for k in range(n)]  # joint positions, from O
        bx, by, bth = (float(v) for v in x_b)
        box = robot.vehicle
        vol = box.width * box.length * box.height
        m_v = RHO_SEA * vol
        # The hull's centre: offset from B along the platform's left normal.
        cx, cy = -box.offset * math.sin(bth), box.offset * math.cos(bth)
        iz = m_v * (box.width**2 + box.length**2) / 12.0
        xml = [
            '<mujoco model="dualarm_planar">',
            '<compiler angle="radian"/>',
            '<option timestep="0.001" gravity="0 0 0" integrator="implicitfast"'
            ' cone="elliptic" impratio="100"/>',
            "<worldbody>",
            '<site name="O" pos="0 0 0" size="0.01"/>',
            f'<body name="target" mocap="true" pos="{x_e[0]:.17g} {x_e[1]:.17g} 0"'
            f' euler="0 0 {float(x_e[2]):.17g}"/>',
            f'<body name="vehicle" pos="{bx:.17g} {by:.17g} 0">',
            '<joint name="vx" type="slide" axis="1 0 0"/>',
            '<joint name="vy" type="slide" axis="0 1 0"/>',
            '<joint name="vth" type="hinge" axis="0 0 1"/>',
            f'<inertial pos="{cx:.17g} {cy:.17g} 0" mass="{m_v:.17g}"'
            f' diaginertia="{iz:.17g} {iz:.17g} {iz:.17g}"/>',
            '<site name="B" pos="0 0 0" size="0.01"/>',
        ]
        if medium:  # the hull in MuJoCo's medium: an ellipsoid fluid shape, no collisions
            xml.append(
                f'<geom name="hull" type="box" size="{box.width / 2:.17g} {box.length / 2:.17g}'
                f' {box.height / 2:.17g}" pos="{cx:.17g} {cy:.17g} 0" euler="0 0 {bth:.17g}"'
                ' contype="0" conaffinity="0" mass="0" fluidshape="ellipsoid"/>'
            )

        def chain(ks: list[int], end: str) -> None:
            # Bodies along the joints ks (from the vehicle out), world-aligned at the start.
            prev = (bx, by)
            for k in ks:
                j = order[k]
                px, py = pts[k]
                xml.append(
                    f'<body name="j{j}" pos="{px - prev[0]:.17g} {py - prev[1]:.17g} 0">'
                    f'<joint name="q{j}" type="hinge" axis="0 0 -1" ref="{float(q0[j]):.17g}"/>'
                )
                xml.append(
                    f'<inertial pos="0 0 0" mass="{JOINT_MASS}" diaginertia="1e-2 1e-2 1e-2"/>'
                )
                prev = (px, py)
            xml.append(f'<body name="{end}" pos="0 0 0">')

        # Clamping arm: from the shoulder (k = nc - 1) down to the clamp joint (k = 0).
        chain(list(range(nc - 1, -1, -1)), "clamp_hand")
        ox, oy = -pts[0][0], -pts[0][1]
        xml.append(f'<inertial pos="{ox / 2:.17g} {oy / 2:.17g} 0" mass="{JOINT_MASS}"'
                   ' diaginertia="1e-2 1e-2 1e-2"/>')  # fmt: skip
        xml.append(f'<site name="clamp" pos="{ox:.17g} {oy:.17g} 0" size="0.01"/>')
        xml.append("</body>" * (nc + 1))
        # Task arm: from its shoulder (k = nc) out to the last joint (k = n - 1).
        chain(list(range(nc, n)), "task_hand")
        ex, ey = float(x_e[0]) - pts[n - 1][0], float(x_e[1]) - pts[n - 1][1]
        xml.append(f'<inertial pos="{ex / 2:.17g} {ey / 2:.17g} 0" mass="{JOINT_MASS}"'
                   ' diaginertia="1e-2 1e-2 1e-2"/>')  # fmt: skip
        xml.append(f'<site name="E" pos="{ex:.17g} {ey:.17g} 0" size="0.01"/>')
        if contact == "friction":  # the tool tip: a small sphere centred on E
            xml.append(
                f'<geom name="tip" type="sphere" size="{TIP:.17g}" pos="{ex:.17g} {ey:.17g} 0"'
                f' friction="{mu:.17g} 0.005 0.0001" condim="3" solref="0.002 1"'
                ' solimp="0.999 0.9999 0.001" mass="0.01"/>'
            )
        xml.append("</body>" * (n - nc + 1))
        xml.append("</body>")
        if contact == "friction":
            # The work piece: a slab whose face touches the tip at E, normal to the hand.
            th = float(x_e[2])
            into = (-math.cos(th), -math.sin(th))  # from the hand into the surface
            cx = float(x_e[0]) + into[0] * (TIP + 0.05)
            cy = float(x_e[1]) + into[1] * (TIP + 0.05)
            xml.append(
                f'<geom name="workpiece" type="box" size="0.05 0.5 0.2"'
                f' pos="{cx:.17g} {cy:.17g} 0"'
                f' euler="0 0 {th:.17g}" friction="{mu:.17g} 0.005 0.0001" condim="3"/>'
            )
        xml.append("</worldbody>")
        weld_e = f'<weld name="weld_E" body1="task_hand" body2="target" {WELD}/>'
        xml.append(
            f'<equality><weld name="weld_O" body1="clamp_hand" {WELD}/>'
            f"{weld_e if contact == 'weld' else ''}</equality>"
        )
        # The joint PD as position servos: MuJoCo integrates their damping implicitly.
        xml.append("<actuator>")
        for j in range(n):
            xml.append(f'<position name="pd{j}" joint="q{j}" kp="{kp:.17g}" kv="{kv:.17g}"/>')
        xml.append("</actuator>")
        xml.append("</mujoco>")
        self.xml = "".join(xml)
        self.model = mj.MjModel.from_xml_string(self.xml)
        self.data = mj.MjData(self.model)
        m = self.model
        self.joint_qpos = np.array([m.jnt_qposadr[m.joint(f"q{j}").id] for j in range(n)])
        self.joint_dof = np.array([m.jnt_dofadr[m.joint(f"q{j}").id] for j in range(n)])
        self.vehicle_qpos = np.array([m.jnt_qposadr[m.joint(v).id] for v in ("vx", "vy", "vth")])
        self.vehicle_dof = np.array([m.jnt_dofadr[m.joint(v).id] for v in ("vx", "vy", "vth")])
        self.actuators = np.array([m.actuator(f"pd{j}").id for j in range(n)])
        self.b0 = np.array([bx, by, bth])
        self.weld_e = m.equality("weld_E").id if contact == "weld" else -1
        self.tip = m.geom("tip").id if contact == "friction" else -1
        self.site_e = m.site("E").id
        self.task_hand = m.body("task_hand").id
        self.contact = contact
        self.mj = mj
