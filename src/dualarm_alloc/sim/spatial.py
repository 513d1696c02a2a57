r"""The allocator in the loop for a spatial robot: MuJoCo loads the robot's own URDF.

The vehicle gets a free joint; the clamp link is welded to the world where
it starts (the world is the clamp frame, as in the library); the tool link is
welded to a mocap frame that runs the plate circle of the spatial scenario
(:mod:`dualarm_alloc.scenario.spatial`); the joints off the two chains are held
by joint equalities (the library locks them). Every control step the
vehicle's Fossen damping in the 3-D current is applied at B and handed to
the allocator, whose torque is the feedforward of a joint PD on the planned
path (position servos, integrated implicitly, as for the planar robot).
Gravity and buoyancy cancel (neutral buoyancy): the model has neither.

The hull's added mass (``robot.hydrodynamics``, about the vehicle's origin) is
the armature of the free joint's six coordinates, the diagonal of :math:`M_A`
in them at the start; the rest of Fossen's full form,
:math:`M_A \dot\nu_r + C_A(\nu_r)\nu_r` on the velocity relative to the
water, minus the armature's share, is applied from the state every step, its
acceleration the last step's (:meth:`SpatialSim.hull_inertia`; in MuJoCo's
medium, which applies its own velocity terms, the acceleration's share alone).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

import numpy as np

from .._fast.small import cross
from .._validate import FloatArray
from .mujoco_tools import WELD_SOLREF, WeldGauge, contact_forces, mujoco_module
from .plant import Reference
from .scene import Scene, urdf_box

if TYPE_CHECKING:
    from ..limits import Thrusters
    from ..scenario.spatial.drag import FossenDamping
    from ..spatial.model import SpatialDualArm

__all__ = ["SpatialSim"]

#: Radius of the tool tip in a frictional contact [m].
TIP = 0.01
#: The welds, as stiff as the 1 ms step allows.
WELD_REF = WELD_SOLREF
WELD_IMP = (0.999, 0.9999, 0.001, 0.5, 2.0)


def _quat(R: FloatArray) -> FloatArray:
    """The unit quaternion ``(w, x, y, z)`` of a rotation matrix."""
    mj = mujoco_module()
    q = np.zeros(4)
    mj.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


class SpatialSim:
    """A compiled MuJoCo model of a spatial robot in the configuration ``q0``: a plant.

    With a ``reference`` (the run's plan on the control grid), the hull's
    ``damping`` in the current (or MuJoCo's medium, with ``hull``) and the
    ``thrusters``, it is the plant :func:`~dualarm_alloc.sim.run.run_loop` runs.

    Attributes
    ----------
    model, data
        MuJoCo's model and data.
    joint_qpos, joint_dof, actuators : (n,) ndarray of int
        The chain joints (``robot.joint_names`` order) in ``qpos``/``qvel``, and their servos.
    free_qpos, free_dof : int
        Start addresses of the vehicle's free joint.
    """

    def __init__(
        self,
        robot: SpatialDualArm,
        q0: FloatArray,
        kp: float,
        kv: float,
        contact: str = "weld",
        mu: float = 0.8,
        hull: tuple[float, float, float] | None = None,
        *,
        reference: Reference | None = None,
        damping: FossenDamping | None = None,
        thrusters: Thrusters | None = None,
    ) -> None:
        mj = mujoco_module()
        root = ET.fromstring(robot.urdf)
        for link in root.iter("link"):
            for tag in ("visual", "collision"):
                for e in link.findall(tag):
                    link.remove(e)
        ext = ET.SubElement(root, "mujoco")
        ET.SubElement(ext, "compiler", discardvisual="true", fusestatic="false")
        spec = mj.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
        spec.option.gravity = [0.0, 0.0, 0.0]
        spec.option.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
        kin = robot.kinematics(q0)
        # The vehicle's start pose in the world (= the clamp frame).
        R_v = kin.R_b
        p_v = kin.p_b - R_v @ robot.point_b
        spec.body(robot.vehicle).add_freejoint()
        if hull is not None:  # the hull in MuJoCo's medium: an ellipsoid fluid shape
            g = spec.body(robot.vehicle).add_geom()
            g.type = mj.mjtGeom.mjGEOM_BOX
            g.size = [hull[0] / 2, hull[1] / 2, hull[2] / 2]
            g.contype, g.conaffinity, g.mass = 0, 0, 0.0
            g.fluid_ellipsoid = 1.0
        names = set(robot.joint_names)
        X0 = kin.X_e
        if contact == "friction":
            # The tip: a sphere centred on E; the plate: a slab whose face touches it,
            # normal to the tool's x axis (the plate the spatial scenario presses).
            tip = spec.body(robot.tool).add_geom()
            tip.name, tip.type, tip.size = "__tip__", mj.mjtGeom.mjGEOM_SPHERE, [TIP, 0, 0]
            tip.friction = [mu, 0.005, 0.0001]
            tip.condim, tip.mass = 3, 0.01
            tip.solref, tip.solimp = [0.002, 1.0], [0.999, 0.9999, 0.001, 0.5, 2.0]
            plate = spec.worldbody.add_geom()
            plate.name, plate.type = "__plate__", mj.mjtGeom.mjGEOM_BOX
            plate.size = [0.05, 0.5, 0.5]
            plate.pos = X0[:3, 3] + X0[:3, 0] * (TIP + 0.05)
            plate.quat = _quat(X0[:3, :3])
            plate.friction = [mu, 0.005, 0.0001]
            plate.condim = 3
            spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC
            spec.option.impratio = 100.0
        target = spec.worldbody.add_body(name="__target__", mocap=True)
        target.pos = kin.X_e[:3, 3]
        target.quat = _quat(kin.X_e[:3, :3])
        weld = mj.mjtEq.mjEQ_WELD
        body = mj.mjtObj.mjOBJ_BODY
        welds: dict[str, tuple[str, str | None]] = {"weld_O": (robot.clamp, None)}
        if contact == "weld":
            welds["weld_E"] = (robot.tool, "__target__")
        for name, (b1, b2) in welds.items():
            eq = spec.add_equality(type=weld, name=name, name1=b1, objtype=body)
            if b2 is not None:
                eq.name2 = b2
            eq.solref = WELD_REF
            eq.solimp = WELD_IMP
            # Hold body1 on body2 exactly (the clamp on the world's origin, the tool on
            # its target): anchor 0, relative pose the identity, torque scale 1.
            eq.data[:11] = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1]
        for j in list(spec.joints):
            if j.name and j.name not in names and j.type != mj.mjtJoint.mjJNT_FREE:
                spec.add_equality(
                    type=mj.mjtEq.mjEQ_JOINT, name1=j.name, objtype=mj.mjtObj.mjOBJ_JOINT
                )
        for jn in robot.joint_names:
            act = spec.add_actuator(name=f"pd:{jn}", target=jn, trntype=mj.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp, kv=kv)
        self.model = spec.compile()
        self.data = mj.MjData(self.model)
        ident = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        self._scene = Scene(
            xml=spec.to_xml(), vehicle=robot.vehicle, clamp=robot.clamp, tool=robot.tool,
            b_offset=np.concatenate((robot.point_b, [1.0, 0.0, 0.0, 0.0])), e_offset=ident,
            target_offset=ident, hull=urdf_box(robot.urdf, robot.vehicle),
            workpiece="__plate__" if contact == "friction" else None, planar=False,
            joint_names=tuple(robot.joint_names),
        )  # fmt: skip
        m = self.model
        hyd = robot.hydrodynamics
        self._added_mass = None if hyd is None else hyd.added_mass
        # MuJoCo reads the URDF's effort limits as each joint's actuator force range, which
        # would clip the servos' damping while its reference-rate share (applied) is not:
        # at speed the two stop cancelling. The PD is ideal; the allocator keeps the limits.
        m.jnt_actfrclimited[:] = 0
        self.joint_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in robot.joint_names])
        self.joint_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in robot.joint_names])
        self.actuators = np.array([m.actuator(f"pd:{n}").id for n in robot.joint_names])
        fj = next(i for i in range(m.njnt) if m.jnt_type[i] == mj.mjtJoint.mjJNT_FREE)
        self.free_qpos, self.free_dof = int(m.jnt_qposadr[fj]), int(m.jnt_dofadr[fj])
        self._armature = np.zeros(6)
        if self._added_mass is not None:  # the free joint's (v_world, w_body): H = diag(R^T, I)
            H = np.eye(6)
            H[:3, :3] = R_v.T
            self._armature = np.diag(H.T @ self._added_mass @ H).copy()
            m.dof_armature[self.free_dof : self.free_dof + 6] += self._armature
        self.vehicle = m.body(robot.vehicle).id
        self.tool = m.body(robot.tool).id
        self.weld_e = m.equality("weld_E").id if contact == "weld" else -1
        weld = contact == "weld"
        self._weld = WeldGauge(mj, m, self.data, self.weld_e, self.tool) if weld else None
        self.tip = m.geom("__tip__").id if contact == "friction" else -1
        self.contact = contact
        self.mj = mj
        # Start in q0 with the clamp on the world's origin (the library's world).
        d = self.data
        d.qpos[self.joint_qpos] = q0
        d.qpos[self.free_qpos : self.free_qpos + 3] = p_v
        d.qpos[self.free_qpos + 3 : self.free_qpos + 7] = _quat(R_v)
        d.ctrl[self.actuators] = q0
        mj.mj_forward(m, d)
        self.robot, self.kp, self.kd, self.medium = robot, kp, kv, hull is not None
        self.reference, self.damping, self.thrusters = reference, damping, thrusters
        fv = self.free_dof
        self.vehicle_dofs = np.arange(fv, fv + 6)
        if self.medium:
            from ..scenario.drag import RHO_SEA

            m.opt.density = RHO_SEA
        m.opt.timestep = 1e-3 if reference is None else reference.dt
        self._tip0 = d.xpos[self.tool].copy()
        self._buoyancy = self._weigh(robot)
        self._normal = X0[:3, 0].copy()  # the plate's normal: the tool's x axis at the start
        self._target = X0.copy()
        self._b = np.zeros(3)
        self._R = np.eye(3)
        self._hull_share = np.zeros(6)

    def scene(self) -> Scene:
        """The model and the library's frames on it, to pose the robot again (:mod:`.scene`)."""
        return self._scene

    # -- the Plant protocol (see .plant) -------------------------------------

    def start(self, qd0: FloatArray) -> None:
        """Start on the plan, moving with it: joint rates ``qd0`` and the vehicle's twist.

        The twist is the closed chain's at the start (``J_B q̇``, the clamp at
        rest), in the free joint's coordinates: the origin's world velocity and
        the body-axes angular velocity.
        """
        d, fv = self.data, self.free_dof
        d.qvel[self.joint_dof] = qd0
        _, R, _, _ = self.vehicle_state()
        twist = self.robot.kinematics(d.qpos[self.joint_qpos]).J_B @ qd0  # at B, world axes
        v_b, w = twist[:3], twist[3:]
        d.qvel[fv : fv + 3] = v_b - cross(w, R @ self.robot.point_b)  # at the origin
        d.qvel[fv + 3 : fv + 6] = R.T @ w
        self.mj.mj_forward(self.model, d)

    def joints(self) -> tuple[FloatArray, FloatArray]:
        """The chain joints and their rates, in ``robot.joint_names`` order [rad, m, 1/s]."""
        d = self.data
        return d.qpos[self.joint_qpos], d.qvel[self.joint_dof]

    def disturbance(self, k: int) -> FloatArray:
        """The hull's Fossen damping at B, or MuJoCo's medium force of the last step."""
        p_o, R_v, v_o, w_v = self.vehicle_state()
        b = p_o + R_v @ self.robot.point_b
        self._b, self._R = b, R_v  # the state of this step: B, and the vehicle's axes
        water = self.reference.water[k]  # type: ignore[union-attr]
        if self.medium:
            fv = self.free_dof
            self.model.opt.wind[:] = water
            return self.wrench_at(self.data.qfrc_fluid[fv : fv + 6], b)
        v_b = v_o + cross(w_v, b - p_o)
        return self.damping.wrench_at_b(  # type: ignore[union-attr]
            R_v, self.robot.point_b, water, np.concatenate((v_b, w_v))
        )

    def at_b(self, generalised: FloatArray) -> FloatArray:
        """The free joint's generalised force as a wrench at B (world axes)."""
        fv = self.free_dof
        return self.wrench_at(generalised[fv : fv + 6], self._b)

    def command(
        self, k: int, tau: FloatArray, u: FloatArray | None, w_d: FloatArray
    ) -> FloatArray:
        """Servos on the reference, ``tau`` plus the reference-rate share, the load at B."""
        ref, d = self.reference, self.data
        assert ref is not None  # for mypy: a plant runs with its reference
        d.ctrl[self.actuators] = ref.q[k]
        qfrc = np.zeros(self.model.nv)
        qfrc[self.joint_dof] = tau + self.kd * ref.qd[k]
        known: FloatArray = qfrc.copy()
        push = np.zeros(6) if self.medium else w_d.copy()  # the medium acts by itself
        fv = self.free_dof
        self._hull_share = self.hull_inertia(ref.water[k])  # the last step's acceleration
        qfrc[fv : fv + 6] += self._hull_share
        if self._buoyancy is not None:  # the vehicle's buoyancy at its centre of buoyancy
            B, cob = self._buoyancy
            p_o, R_v, _, _ = self.vehicle_state()
            self.mj.mj_applyFT(self.model, self.data, -B * self._g_unit, np.zeros(3),
                               p_o + R_v @ cob, self.vehicle, qfrc)  # fmt: skip
        known[fv : fv + 6] = qfrc[fv : fv + 6]
        if u is not None and self.thrusters is not None:
            R, B = self._R, self.thrusters.B_u
            thrust = B @ u if self.thrusters.frame == "world" else np.concatenate(
                (R @ (B[:3] @ u), R @ (B[3:] @ u))
            )  # fmt: skip
            push += thrust
            self.apply_at(known, thrust, self._b)
        self.apply_at(qfrc, push, self._b)
        d.qfrc_applied[:] = qfrc
        self._target[:3, 3] = ref.target[k]
        self.set_target(self._target)
        if self._added_mass is not None:
            # The hull's added mass beyond its armature at this step's acceleration: one
            # fixed-point pass (MuJoCo's forward dynamics with the last step's share, then the
            # share again). With the last step's alone, its lag jerked the UVMS's weld by 1 %
            # of the task wrench at 5x speed.
            last = self._hull_share
            self.mj.mj_forward(self.model, d)
            self._hull_share = self.hull_inertia(ref.water[k])
            d.qfrc_applied[fv : fv + 6] += self._hull_share - last
            known[fv : fv + 6] += self._hull_share - last
        return known

    def _weigh(self, robot: SpatialDualArm) -> tuple[float, FloatArray] | None:
        """Every link's net weight in the water at its centre (``xfrc_applied``), constant.

        The robot's :class:`~dualarm_alloc.hydrodynamics.Gravity` (none: neutral
        buoyancy, nothing applied), links by their URDF names. Where the
        vehicle's :class:`~dualarm_alloc.hydrodynamics.Hydrodynamics` gives its
        buoyancy, the vehicle's weight is applied whole and the buoyancy
        ``(force, centre in the vehicle frame)`` is returned, applied each step
        at the centre of buoyancy (:meth:`command`).
        """
        grav = robot.gravity
        if grav is None:
            return None
        m, d = self.model, self.data
        g = np.asarray(grav.vector, dtype=float)
        hyd = robot.hydrodynamics
        lift = None if hyd is None or hyd.buoyancy is None else (
            float(hyd.buoyancy), np.asarray(hyd.centre_of_buoyancy, dtype=float)
        )  # fmt: skip
        for b in range(1, m.nbody):
            name, mass = m.body(b).name, float(m.body_mass[b])
            net = mass if (name == robot.vehicle and lift is not None) else grav.net_mass(
                name, mass
            )  # fmt: skip
            d.xfrc_applied[b, :3] = net * g
        self._g_unit = g / max(float(np.linalg.norm(g)), 1e-300)
        return lift

    def hull_inertia(self, water: FloatArray) -> FloatArray:
        r"""The hull's added-mass force beyond its armature, on the free joint's coordinates.

        :math:`-\tau_A` (:func:`~dualarm_alloc.hydrodynamics.fluid_wrench` on the
        velocity relative to ``water``, world axes [m/s]) in the free joint's
        ``(v_world, w_body)`` coordinates, plus the armature's share back, at the
        acceleration in ``data.qacc`` (:meth:`command` evaluates it at the last
        step's, runs MuJoCo's forward dynamics with it, and evaluates it again).
        """
        M_A = self._added_mass
        if M_A is None:
            return np.zeros(6)
        from .._fast.closed_tree import root_fluid

        d, fv = self.data, self.free_dof
        _, R, v_w, _ = self.vehicle_state()
        w_b = d.qvel[fv + 3 : fv + 6]
        a = d.qacc[fv : fv + 6]
        v_b, c_b = R.T @ v_w, R.T @ np.asarray(water, dtype=float)
        nu = np.concatenate((v_b, w_b))
        nu_dot = np.concatenate((R.T @ a[:3] - cross(w_b, v_b), a[3:]))  # body axes
        if self.medium:  # the acceleration's share alone, relative to the water
            tau = M_A @ (nu_dot + np.concatenate((cross(w_b, c_b), np.zeros(3))))
        else:
            tau = root_fluid(M_A, nu, nu_dot, c_b)
        out: FloatArray = -np.concatenate((R @ tau[:3], tau[3:])) + self._armature * a
        return out

    def measure(self) -> tuple[FloatArray, float | None]:
        """The robot's wrench on the work piece, and how far the tip slid on the plate."""
        if self.contact == "weld":
            return self.tool_wrench(), None
        dp = self.data.xpos[self.tool] - self._tip0
        n = self._normal
        return self.contact_wrench(), float(np.linalg.norm(dp - (dp @ n) * n))

    def drift(self, k: int) -> tuple[float, float]:
        """B's distance from its plan [m], and the vehicle's rotation from its plan [rad]."""
        ref = self.reference
        assert ref is not None and ref.b_rotation is not None  # for mypy: set by the run
        b_plan = ref.b[k]
        dist = float(np.linalg.norm(self._b - b_plan))
        return dist, rotation_angle(self._R @ ref.b_rotation[k].T)

    def vehicle_state(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The vehicle's origin, axes, linear and angular velocity, all in world axes."""
        d, i = self.data, self.free_qpos
        p = d.qpos[i : i + 3].copy()
        R = np.zeros(9)
        self.mj.mju_quat2Mat(R, d.qpos[i + 3 : i + 7])
        R3 = R.reshape(3, 3)
        v = d.qvel[self.free_dof : self.free_dof + 3].copy()
        w_local = d.qvel[self.free_dof + 3 : self.free_dof + 6]
        return p, R3, v, R3 @ w_local

    def tool_wrench(self) -> FloatArray:
        """The robot's wrench on the work piece at the tool frame's origin, from the weld."""
        d = self.data
        out: FloatArray = -self._weld(d.xpos[self.tool])  # type: ignore[misc]
        return out

    def contact_wrench(self) -> FloatArray:
        """The tip's wrench on the plate, world axes, moment about the tool frame's origin."""
        e = self.data.xpos[self.tool]
        out = np.zeros(6)
        for f, point in contact_forces(self.mj, self.model, self.data, self.tip):
            out[:3] += f
            out[3:] += cross(point - e, f)
        return out

    def wrench_at(self, g: FloatArray, point: FloatArray) -> FloatArray:
        """The free joint's generalised force ``g`` as a wrench at ``point``, world axes.

        ``g`` is MuJoCo's: the force, then the torque about the body's origin in body axes.
        """
        p_o, R, _, _ = self.vehicle_state()
        f = g[:3]
        return np.concatenate((f, R @ g[3:] + cross(p_o - point, f)))

    def set_target(self, X: FloatArray) -> None:
        """Move the tool's mocap frame to the pose ``X`` (4 x 4, world)."""
        self.data.mocap_pos[0] = X[:3, 3]
        self.data.mocap_quat[0] = _quat(X[:3, :3])

    def apply_at(self, qfrc: FloatArray, wrench: FloatArray, point: FloatArray) -> None:
        """Add a wrench (world axes, moment about ``point``) on the vehicle to ``qfrc``."""
        self.mj.mj_applyFT(
            self.model, self.data, wrench[:3], wrench[3:], point, self.vehicle, qfrc
        )


def rotation_angle(R: FloatArray) -> float:
    """The angle of a rotation matrix [rad]."""
    return math.acos(max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0))))
