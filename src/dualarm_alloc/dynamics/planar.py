"""The planar robot as a Pinocchio tree: a planar root at B, both arms below it.

Built from the robot's own geometry and :class:`~dualarm_alloc.model.LinkMasses`,
the same numbers the MuJoCo model reads (:class:`~dualarm_alloc.sim.planar.PlanarSim`):
at ``q = 0`` every link lies along the world's x axis and every frame is
world-aligned, so each joint's placement is the difference of two joint
positions of the walk; every joint turns its child about -z by the library's
angle (rooted at the vehicle, the clamping arm's angles add towards O with
the opposite sign, as the task arm's do outward). The root's velocity is
Pinocchio's planar joint's, ``(u, v, r)`` in B's frame (the platform link's
axes), and its configuration B's pose.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..kinematics import walk
from .tree import ClosedTree, InertialLoad

__all__ = ["planar_inertia", "planar_load", "planar_tree", "root_configuration"]


def planar_tree(robot: Any, pin: Any) -> ClosedTree:
    """The :class:`~.tree.ClosedTree` of a planar :class:`~dualarm_alloc.DualArm`."""
    c = robot.chain
    n, nc = robot.n_joints, robot.n_clamp
    xs, ys, x_e, x_b, _, _ = walk(c, [0.0] * n, math.cos, math.sin)
    pts = [np.array([xs[k], ys[k], 0.0]) for k in range(n)]
    B = np.array([x_b[0], x_b[1], 0.0])
    E = np.array([x_e[0], x_e[1], 0.0])
    clamp_point = np.zeros(3)  # O
    masses, box = robot.masses, robot.vehicle
    model = pin.Model()
    model.gravity = pin.Motion.Zero()  # neutral buoyancy: weight and buoyancy cancel
    root = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "vehicle")
    m_v, i_v = masses.hull(box)
    hull = np.array([0.0, box.offset, 0.0])  # the box centre, along the platform's left normal
    model.appendBodyToJoint(root, pin.Inertia(m_v, hull, np.diag([i_v] * 3)), pin.SE3.Identity())
    grav = robot.gravity
    weights: list[tuple[int, float, FloatArray]] = []
    if grav is not None:  # the hull's net weight: its density against the water's
        weights.append((root, m_v - grav.rho * box.width * box.length * box.height, hull))

    def point(mass: float, inertia: float, at: FloatArray) -> Any:
        return pin.Inertia(mass, at, np.diag([inertia] * 3))

    axis = np.array([0.0, 0.0, -1.0])
    idx_v = [0] * n
    parents: dict[str, tuple[int, FloatArray]] = {}

    def arm(ks: list[int], end: FloatArray, end_name: str) -> None:
        parent, origin = root, B
        for k in ks:
            j = c.order[k]
            jid = model.addJoint(
                parent, pin.JointModelRevoluteUnaligned(axis),
                pin.SE3(np.eye(3), pts[k] - origin), f"q{j}",
            )  # fmt: skip
            model.appendBodyToJoint(
                jid, point(masses.joint, masses.joint_inertia, np.zeros(3)), pin.SE3.Identity()
            )
            if grav is not None:
                weights.append((jid, grav.net_mass(f"joint{j}", masses.joint), np.zeros(3)))
            idx_v[j] = int(model.joints[jid].idx_v)
            parent, origin = jid, pts[k]
        # The hand: its mass at its midpoint, its end a frame.
        model.appendBodyToJoint(
            parent, point(masses.hand, masses.hand_inertia, 0.5 * (end - origin)),
            pin.SE3.Identity(),
        )  # fmt: skip
        if grav is not None:
            hand = "clamp_hand" if end_name == "O" else "task_hand"
            weights.append((parent, grav.net_mass(hand, masses.hand), 0.5 * (end - origin)))
        parents[end_name] = (parent, end - origin)

    arm(list(range(nc - 1, -1, -1)), clamp_point, "O")  # the clamping arm, from its shoulder to O
    arm(list(range(nc, n)), E, "E")  # the task arm, from its shoulder out to E
    frames = {}
    for name, (jid, at) in parents.items():
        frames[name] = model.addFrame(
            pin.Frame(name, jid, 0, pin.SE3(np.eye(3), at), pin.FrameType.OP_FRAME)
        )
    hyd = robot.hydrodynamics
    buoy = None
    if grav is not None and hyd is not None and hyd.buoyancy is not None:
        # The hull's buoyancy as given replaces the box's volume: its weight whole.
        weights[0] = (root, m_v, hull)
        buoy = (root, float(hyd.buoyancy), np.array([*hyd.centre_of_buoyancy[:2], 0.0]))
    g3 = None if grav is None else np.array([grav.vector[0], grav.vector[1], 0.0])
    return ClosedTree(pin, model, int(frames["O"]), np.zeros(3), idx_v, hyd,
                      weights=weights, buoyancy=buoy, gravity=g3)  # fmt: skip


def root_configuration(x_b: FloatArray, q: FloatArray, tree: ClosedTree) -> FloatArray:
    """Pinocchio's configuration: B's pose for the planar root, the library's angles after."""
    out = np.empty(tree.model.nq)
    out[:4] = x_b[0], x_b[1], math.cos(x_b[2]), math.sin(x_b[2])
    out[tree.iv + 1] = q  # the root takes four coordinates for its three rates
    return out


def planar_load(
    robot: Any, q: FloatArray, qd: FloatArray, qdd: FloatArray, water: FloatArray | None
) -> InertialLoad:
    """The inertial load of a planar robot at ``q`` (world axes), its tree built once."""
    tree = _tree_of(robot)
    x_b = walk(robot.chain, q.tolist(), math.cos, math.sin)[3]
    c, s = math.cos(x_b[2]), math.sin(x_b[2])
    w = None if water is None else np.array([c * water[0] + s * water[1],
                                              -s * water[0] + c * water[1]])  # fmt: skip
    load = tree.load(root_configuration(np.asarray(x_b), q, tree), qd, qdd, w)
    f = load.wrench_b  # B's axes -> world axes
    world = np.array([c * f[0] - s * f[1], s * f[0] + c * f[1], f[2]])
    return InertialLoad(load.tau, world, load.nu, load.nu_dot)


def _tree_of(robot: Any) -> ClosedTree:
    """The robot's tree, built once (kept in its declared cache slot)."""
    from ..spatial.urdf import pinocchio

    tree = robot._tree
    if tree is None:
        tree = planar_tree(robot, pinocchio())
        object.__setattr__(robot, "_tree", tree)
    return tree  # type: ignore[no-any-return]


def planar_inertia(robot: Any, q: FloatArray) -> FloatArray:
    """The closed chain's joint-space inertia of a planar robot at ``q``."""
    tree = _tree_of(robot)
    x_b = walk(robot.chain, q.tolist(), math.cos, math.sin)[3]
    return tree.inertia(root_configuration(np.asarray(x_b), q, tree))
