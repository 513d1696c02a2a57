r"""The MuJoCo model of a planar :class:`~dualarm_alloc.DualArm`, rooted at the vehicle.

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

Masses: the robot's own :class:`~dualarm_alloc.model.LinkMasses` (the numbers
the dynamics read; by default the hull at the sea-water density, neutrally
buoyant: the model has neither gravity nor buoyancy, which cancel; 2 kg lumped
at every joint and at each hand). The hull's added mass
(``robot.hydrodynamics``) is the armature of the vehicle's three coordinates,
the diagonal of :math:`M_A` turned into world axes at the start; the rest of
Fossen's full form, :math:`M_A \dot\nu_r + C_A(\nu_r)\nu_r` minus that
armature's share, is applied from the state every step, its acceleration
the last step's (:func:`~dualarm_alloc._fast.planar_sim.hull_inertia`; in
MuJoCo's medium, which applies its own velocity terms, the acceleration's
share alone). The links' drag is not modelled.

With ``contact="friction"`` the task hand is not welded: a sphere of radius
:data:`TIP` centred on E presses on a slab whose face touches it at the start,
normal to the hand, with Coulomb friction ``mu`` (MuJoCo's elliptic cone, its
friction made as stiff as the normal direction by ``impratio``: a soft
friction creeps under any tangential load); nothing else in the model collides.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from .._fast.planar_sim import (
    command,
    control_step,
    disturbance,
    hull_inertia,
    pack_plant,
    pack_reference,
)
from .._validate import FloatArray
from ..exceptions import InputError
from ..hydrodynamics import RHO_SEA
from ..kinematics import walk
from ..limits import Thrusters
from ..model import DualArm
from ..scenario.drag import Drag
from .mujoco_tools import WELD_SOLREF, WeldGauge, contact_forces, mujoco_module
from .plant import Reference
from .scene import Scene, yaw_quat

__all__ = ["PlanarSim"]

#: The welds at O and E: as stiff as the 1 ms step allows (MuJoCo's soft
#: constraints give way in proportion to the force they carry).
WELD = f'solref="{WELD_SOLREF[0]:g} {WELD_SOLREF[1]:g}" solimp="0.999 0.9999 0.001"'
#: Radius of the tool tip in a frictional contact [m].
TIP = 0.01


def _diag(inertia: float) -> str:
    """A body's ``diaginertia``: MuJoCo needs it positive (a point's tiny)."""
    v = max(inertia, 1e-9)
    return f"{v:.17g} {v:.17g} {v:.17g}"


def _world_added_mass(robot: DualArm, theta: float) -> FloatArray:
    """The hull's added mass in the vehicle's coordinates (world x, y at B, and the angle)."""
    hyd = robot.hydrodynamics
    if hyd is None:
        return np.zeros((3, 3))
    c, s = math.cos(theta), math.sin(theta)
    T = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out: FloatArray = T @ hyd.added_mass @ T.T
    return out


class PlanarSim:
    """A compiled MuJoCo model of ``robot`` in the configuration ``q0``: a :class:`~.plant.Plant`.

    With a ``reference`` (the run's plan on the control grid), the current's
    ``drag`` model (or MuJoCo's ``medium``) and the ``thrusters``, it is the
    plant :func:`~dualarm_alloc.sim.run.run_loop` runs.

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
        *,
        reference: Reference | None = None,
        drag: Drag | None = None,
        thrusters: Thrusters | None = None,
    ) -> None:
        mj = mujoco_module()
        c = robot.chain
        xs, ys, x_e, x_b, _, _ = walk(c, [float(v) for v in q0], math.cos, math.sin)
        n, nc = robot.n_joints, robot.n_clamp
        order = c.order  # paper index of the k-th joint from O
        pts = [(float(xs[k]), float(ys[k])) for k in range(n)]  # joint positions, from O
        bx, by, bth = (float(v) for v in x_b)
        box, masses = robot.vehicle, robot.masses
        m_v, iz = masses.hull(box)
        # The hull's centre: offset from B along the platform's left normal.
        cx, cy = -box.offset * math.sin(bth), box.offset * math.cos(bth)
        hull_box = np.concatenate(([box.width / 2, box.length / 2, box.height / 2, cx, cy, 0.0],
                                   yaw_quat(bth)))  # fmt: skip
        joint = f'mass="{masses.joint:.17g}" diaginertia="{_diag(masses.joint_inertia)}"'
        hand = f'mass="{masses.hand:.17g}" diaginertia="{_diag(masses.hand_inertia)}"'
        M_A = _world_added_mass(robot, bth)
        arm = np.diag(M_A).copy()
        self.reference_q0 = np.array(q0, dtype=float)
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
            f'<joint name="vx" type="slide" axis="1 0 0" armature="{arm[0]:.17g}"/>',
            f'<joint name="vy" type="slide" axis="0 1 0" armature="{arm[1]:.17g}"/>',
            f'<joint name="vth" type="hinge" axis="0 0 1" armature="{arm[2]:.17g}"/>',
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
                xml.append(f'<inertial pos="0 0 0" {joint}/>')
                prev = (px, py)
            xml.append(f'<body name="{end}" pos="0 0 0">')

        # Clamping arm: from the shoulder (k = nc - 1) down to the clamp joint (k = 0).
        chain(list(range(nc - 1, -1, -1)), "clamp_hand")
        ox, oy = -pts[0][0], -pts[0][1]
        xml.append(f'<inertial pos="{ox / 2:.17g} {oy / 2:.17g} 0" {hand}/>')
        xml.append(f'<site name="clamp" pos="{ox:.17g} {oy:.17g} 0" size="0.01"/>')
        xml.append("</body>" * (nc + 1))
        # Task arm: from its shoulder (k = nc) out to the last joint (k = n - 1).
        chain(list(range(nc, n)), "task_hand")
        ex, ey = float(x_e[0]) - pts[n - 1][0], float(x_e[1]) - pts[n - 1][1]
        xml.append(f'<inertial pos="{ex / 2:.17g} {ey / 2:.17g} 0" {hand}/>')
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
        weld = contact == "weld"
        self._weld = WeldGauge(mj, m, self.data, self.weld_e, self.task_hand) if weld else None
        self.contact = contact
        self.mj = mj
        self.robot, self.kp, self.kd, self.medium = robot, kp, kv, medium
        self.reference, self.drag, self.thrusters = reference, drag, thrusters
        self.vehicle_dofs = self.vehicle_dof
        if medium:
            self.model.opt.density = RHO_SEA
        m.opt.timestep = 1e-3 if reference is None else reference.dt
        self._tip0 = np.zeros(2)
        self._scene = Scene(
            xml=self.xml, vehicle="vehicle", clamp="clamp_hand", tool="task_hand",
            b_offset=np.concatenate(([0.0, 0.0, 0.0], yaw_quat(bth))),
            e_offset=np.concatenate(([ex, ey, 0.0], yaw_quat(float(x_e[2])))),
            target_offset=np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
            hull=hull_box,
            workpiece="workpiece" if contact == "friction" else None, planar=True,
            joint_names=tuple(f"q{j}" for j in range(n)),
        )  # fmt: skip
        self._weigh(robot)
        # MuJoCo's arrays as views, read once: each attribute read makes a new view.
        d = self.data
        self._qpos, self._qvel, self._qacc, self._ctrl = d.qpos, d.qvel, d.qacc, d.ctrl
        self._applied, self._fluid = d.qfrc_applied, d.qfrc_fluid
        self._mocap_pos, self._mocap_quat, self._wind = d.mocap_pos[0], d.mocap_quat[0], m.opt.wind
        th0 = float(x_e[2])
        self._tangent = (-math.sin(th0), math.cos(th0))  # along the work piece's face
        if reference is not None:  # the per-step physics, packed once (_fast.planar_sim)
            self._iplant, self._fplant = pack_plant(
                self.joint_qpos, self.joint_dof, self.vehicle_qpos, self.vehicle_dof,
                self.actuators, medium, kv, (drag or Drag()).coefficients(box), box.offset,
                self.b0, None if thrusters is None else thrusters.B_u,
                None if robot.hydrodynamics is None else robot.hydrodynamics.added_mass, arm,
            )  # fmt: skip
            self._refs = pack_reference(
                reference.q, reference.qd, reference.f_e, reference.water, reference.target,
                reference.t_in,
            )  # fmt: skip
            self._u0 = np.zeros(0 if thrusters is None else thrusters.m)

    def _weigh(self, robot: DualArm) -> None:
        """Every body's net weight in the water, ``(m - rho V) g`` at its centre: ``xfrc_applied``.

        The robot's :class:`~dualarm_alloc.hydrodynamics.Gravity` (none: neutral
        buoyancy, nothing applied): the hull's volume is the box's; the joints'
        and the hands' their ``volumes`` (neutral where not named). Constant in
        the world, MuJoCo applies them at the bodies' centres every step.
        """
        grav = robot.gravity
        if grav is None:
            return
        if robot.hydrodynamics is not None and robot.hydrodynamics.buoyancy is not None:
            raise InputError(
                "hydrodynamics", "the planar plant takes the hull's buoyancy from its box's "
                "volume: leave Hydrodynamics.buoyancy unset",
            )  # fmt: skip
        m, d, box = self.model, self.data, robot.vehicle
        g = np.array([grav.vector[0], grav.vector[1], 0.0])
        masses = robot.masses
        net = {"vehicle": masses.hull(box)[0] - grav.rho * box.width * box.length * box.height,
               "clamp_hand": grav.net_mass("clamp_hand", masses.hand),
               "task_hand": grav.net_mass("task_hand", masses.hand)}  # fmt: skip
        for j in range(robot.n_joints):
            net[f"j{j}"] = grav.net_mass(f"joint{j}", masses.joint)
        for name, mass in net.items():
            d.xfrc_applied[m.body(name).id, :3] = mass * g

    def scene(self) -> Scene:
        """The model and the library's frames on it, to pose the robot again (:mod:`.scene`)."""
        return self._scene

    # -- the Plant protocol (see .plant) -------------------------------------

    def start(self, qd0: FloatArray) -> None:
        """Start on the plan, moving with it: joint rates ``qd0`` and the vehicle's twist at B."""
        d, mj, m = self.data, self.mj, self.model
        d.qvel[self.joint_dof] = qd0
        d.qvel[self.vehicle_dof] = self.robot.kinematics(self.reference_q0).J_B @ qd0
        mj.mj_forward(m, d)
        self._tip0 = d.site_xpos[self.site_e][:2].copy()

    def joints(self) -> tuple[FloatArray, FloatArray]:
        """The joints and their rates, paper order [rad, rad/s]."""
        return self._qpos[self.joint_qpos], self._qvel[self.joint_dof]

    def disturbance(self, k: int) -> FloatArray:
        """The drag at B on the water relative to the hull's centre, or the medium's force."""
        w_d = np.empty(3)
        disturbance(self._iplant, self._fplant, self._qpos, self._qvel, self._fluid, self._wind,
                    self.reference.water[k], w_d)  # type: ignore[union-attr]  # fmt: skip
        return w_d

    def at_b(self, generalised: FloatArray) -> FloatArray:
        """The vehicle's slides and hinge at B: their generalised forces are the wrench."""
        out: FloatArray = generalised[self.vehicle_dof]
        return out

    def command(
        self, k: int, tau: FloatArray, u: FloatArray | None, w_d: FloatArray
    ) -> FloatArray:
        """Servos on the reference, ``tau`` plus the reference-rate share, the load at B."""
        ref = self._refs[k]
        n = self.robot.n_joints
        fluid = hull_inertia(self._iplant, self._fplant, self._qpos, self._qvel, self._qacc,
                             ref[2 * n + 3 : 2 * n + 5])  # fmt: skip
        command(self._iplant, self._fplant, ref, np.ascontiguousarray(tau, dtype=float),
                self._u0 if u is None else np.ascontiguousarray(u, dtype=float), w_d,
                self._ctrl, self._applied, self._mocap_pos, self._mocap_quat,
                fluid)  # fmt: skip
        known: FloatArray = self._applied.copy()
        if not self.medium:
            known[self.vehicle_dof] -= w_d  # the observer knows the thrust, not the drag
        return known

    def compiled(self, step: Any, row: FloatArray) -> Callable[[int], int]:
        """Control step ``k`` in one compiled call (:mod:`dualarm_alloc._fast.planar_sim`).

        ``step`` is the routing table's :class:`~dualarm_alloc.allocators.routes.LoopStep`;
        ``row`` receives the step (:func:`~dualarm_alloc._fast.planar_sim.row_layout`).
        The call returns 0 where the step was applied.
        """
        mj_arrays = (self._qpos, self._qvel, self._qacc, self._fluid, self._wind, self._ctrl,
                     self._applied, self._mocap_pos, self._mocap_quat)  # fmt: skip
        return partial(control_step, step.ipar, step.fpar, step.method, self._iplant,
                       self._fplant, self._refs, *mj_arrays, row)  # fmt: skip

    def measure(self) -> tuple[FloatArray, float | None]:
        """The robot's wrench on the work piece (the weld's, or the tip's contact force)."""
        mj, m, d = self.mj, self.model, self.data
        if self.contact == "weld":
            F = self._weld(d.site_xpos[self.site_e])  # type: ignore[misc]
            return -np.array([F[0], F[1], F[5]]), None
        # The tip's force on the piece; a point contact at E has no moment about E.
        f = sum((f for f, _ in contact_forces(mj, m, d, self.tip)), np.zeros(3))
        tip = d.site_xpos[self.site_e][:2] - self._tip0
        slip = float(abs(tip[0] * self._tangent[0] + tip[1] * self._tangent[1]))
        return np.array([f[0], f[1], 0.0]), slip

    def drift(self, k: int) -> tuple[float, float]:
        """B's distance from its plan [m], and the vehicle's angle from its plan [rad]."""
        b = self.b0 + self._qpos[self.vehicle_qpos]
        ref = self.reference.b[k]  # type: ignore[union-attr]
        return math.hypot(b[0] - ref[0], b[1] - ref[1]), float(b[2] - ref[2])
