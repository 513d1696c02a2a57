"""A URDF robot as a Pinocchio tree on a free flyer: the URDF's own masses and inertias.

The same URDF the kinematics read, built with a free-flyer root at the URDF's
root link and the same joints locked (every movable joint off the two
chains); the library's world is the clamp frame, so world vectors are turned
into the root's axes by the clamp's rotation at the instant. The vehicle's
hydrodynamics are given in the vehicle frame about its origin; where the
vehicle is not the URDF's root (it is below locked joints), they are moved to
the root through the vehicle's fixed placement in it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import FloatArray
from .tree import ClosedTree, InertialLoad

__all__ = ["SpatialTree"]


class SpatialTree:
    """The free-flyer tree of a :class:`~dualarm_alloc.SpatialDualArm` and its joint map."""

    def __init__(self, robot: Any, pin: Any) -> None:
        full = pin.buildModelFromXML(robot.urdf, pin.JointModelFreeFlyer())
        names = set(robot.joint_names)
        lock = [j for j in range(2, full.njoints) if full.names[j] not in names]
        model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        model.gravity = pin.Motion.Zero()  # neutral buoyancy: weight and buoyancy cancel
        data = model.createData()
        q0 = pin.neutral(model)
        pin.framesForwardKinematics(model, data, q0)
        fv = model.getFrameId(robot.vehicle)
        Mv = data.oMf[fv]  # the vehicle frame in the root's, fixed (the root at the identity)
        R, p = np.asarray(Mv.rotation), np.asarray(Mv.translation)
        point_b = p + R @ np.asarray(robot.point_b)
        joints = [model.joints[model.getJointId(n)] for n in robot.joint_names]
        self.idx_v = np.array([j.idx_v for j in joints], dtype=np.int64)
        cont = np.array([j.nq == 2 for j in joints])
        iq = np.array([j.idx_q for j in joints], dtype=np.int64)
        k = np.arange(len(joints))
        self.plain = np.ascontiguousarray(np.column_stack((k[~cont], iq[~cont])), dtype=np.int64)
        self.cont = np.ascontiguousarray(np.column_stack((k[cont], iq[cont])), dtype=np.int64)
        self.q0 = np.ascontiguousarray(q0, dtype=float)
        self.fc = int(model.getFrameId(robot.clamp))
        hyd = robot.hydrodynamics
        placed = None if np.allclose(R, np.eye(3)) and np.allclose(p, 0.0) else (R, p)
        grav = getattr(robot, "gravity", None)
        weights, buoy = [], None
        if grav is not None:
            for name, mass, com in _inertials(robot.urdf):
                if not model.existFrame(name):
                    continue
                fr = model.frames[model.getFrameId(name)]
                c = np.asarray(fr.placement.rotation) @ com + np.asarray(fr.placement.translation)
                net = grav.net_mass(name, mass)
                if name == robot.vehicle and hyd is not None and hyd.buoyancy is not None:
                    net = mass  # its weight whole; its buoyancy as given, below
                weights.append((int(fr.parentJoint), net, c))
            if hyd is not None and hyd.buoyancy is not None:
                jv = int(model.frames[fv].parentJoint)
                buoy = (jv, float(hyd.buoyancy), p + R @ np.asarray(hyd.centre_of_buoyancy))
        self.tree = ClosedTree(pin, model, self.fc, point_b, self.idx_v, hyd, vehicle=placed,
                               world_axes=True, weights=weights, buoyancy=buoy,
                               gravity=None if grav is None else grav.vector)  # fmt: skip
        # Where the joints sit in Pinocchio's configuration in order, one slice writes them.
        n, k0 = len(joints), int(iq[0]) if len(joints) else 0
        in_order = not len(self.cont) and np.array_equal(iq, np.arange(k0, k0 + n))
        self._slice = slice(k0, k0 + n) if in_order else None
        from .._fast.held import to_pinocchio  # the kinematics' own map, compiled

        self._to_pinocchio = to_pinocchio

    def configuration(self, q: FloatArray) -> FloatArray:
        """Pinocchio's configuration of the library's ``q`` (the root at the identity)."""
        if self._slice is not None:
            out: FloatArray = self.q0.copy()
            out[self._slice] = q
            return out
        return self._to_pinocchio(q, self.q0, self.plain, self.cont)  # type: ignore[no-any-return]

    def load(
        self, q: FloatArray, qd: FloatArray, qdd: FloatArray, water: FloatArray | None
    ) -> InertialLoad:
        """The inertial load at the library's ``q`` (checked), world (clamp) axes."""
        return self.tree.load(self.configuration(q), qd, qdd, water)


def _inertials(urdf: str) -> list[tuple[str, float, FloatArray]]:
    """Every URDF link's ``(name, mass, centre of mass in its frame)``, massless ones left out."""
    import xml.etree.ElementTree as ET

    out = []
    for link in ET.fromstring(urdf).iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el, origin = inertial.find("mass"), inertial.find("origin")
        mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
        xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
        if mass > 0.0:
            out.append((link.get("name", ""), mass, np.array([float(v) for v in xyz.split()])))
    return out
