"""MuJoCo as an independent referee of the statics audit.

The chain is built in MuJoCo from the DualArm geometry, in the configuration
under test (so the two welds, clamp hand to the world at O and task hand to
the world at E, hold exactly there). Joint torques go into the hinge forces,
the platform wrench w_d + s into a force and torque at B. Equilibrium and the
grasp wrenches come from a hard-constraint KKT solve built from MuJoCo's mass
matrix and its constraint Jacobian ``efc_J``:

    [ M  -J^T ] [qacc  ]   [qfrc]
    [ J    0  ] [lambda] = [ 0  ]

(``mj_inverse`` cannot be used: it returns zero constraint force for soft
constraints.) The wrench of each weld on the robot follows from
``J_weld^T lambda_weld = J_site^T F``.
"""

from __future__ import annotations

import math

import numpy as np

mujoco = __import__("pytest").importorskip("mujoco")


def build(robot, q):
    """MJCF of ``robot`` with its reference configuration at ``q``."""
    c = robot.chain
    order, sign, lengths = np.array(c.order), np.array(c.sign), np.array(c.lengths)
    n, nc = robot.n_joints, robot.n_clamp
    phi = np.cumsum(sign * q[order])
    inertia = 'mass="1" diaginertia="0.01 0.01 0.01"'
    xml = [
        '<mujoco><option jacobian="dense" gravity="0 0 0"/><worldbody>',
        f'<body name="clamp_hand" pos="0 0 0"><freejoint/><inertial pos="0 0 0" {inertia}/>',
        '<site name="O" pos="0 0 0"/>',
    ]
    prev_angle = 0.0
    prev_pos = (0.0, robot.clamp_hand)  # first joint, in the clamp hand's frame
    for k in range(n):
        rel = phi[k] - prev_angle
        name = "platform" if k == nc - 1 else ("task_hand" if k == n - 1 else f"link{k}")
        com = robot.b_fraction * lengths[k] if k == nc - 1 else 0.5 * lengths[k]
        xml.append(
            f'<body name="{name}" pos="{prev_pos[0]:.17g} {prev_pos[1]:.17g} 0" '
            f'euler="0 0 {math.degrees(rel):.17g}">'
        )
        xml.append(f'<joint name="j{k}" type="hinge" axis="0 0 {sign[k]:.0f}"/>')
        xml.append(f'<inertial pos="{com:.17g} 0 0" {inertia}/>')
        prev_angle, prev_pos = phi[k], (lengths[k], 0.0)
    xml.append(f'<site name="E" pos="{lengths[n - 1]:.17g} 0 0"/>')
    xml.append("</body>" * (n + 1))
    xml.append(
        '</worldbody><equality><weld name="weld_O" body1="clamp_hand"/>'
        '<weld name="weld_E" body1="task_hand"/></equality></mujoco>'
    )
    return mujoco.MjModel.from_xml_string("".join(xml))


def referee(robot, q, tau, w_platform):
    """Equilibrium residual and the wrenches on E and O that MuJoCo finds.

    Parameters
    ----------
    w_platform : (3,)
        Total wrench on the platform at B (``w_d + s``).

    Returns
    -------
    qacc_norm : float
        Norm of the accelerations the KKT solve gives (zero at equilibrium).
    w_e, w_O : (3,) ndarray
        Wrench of the robot on the environment at E and on the clamp at O.
    kkt_residual : float
        How well the KKT system was solved.
    """
    m = build(robot, q)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    nv = m.nv
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    J = d.efc_J.reshape(d.nefc, nv).copy()
    qfrc = np.zeros(nv)
    order = np.array(robot.chain.order)
    for k in range(robot.n_joints):
        qfrc[m.jnt_dofadr[m.joint(f"j{k}").id]] = tau[order[k]]
    plat = m.body("platform").id
    B = d.xipos[plat].copy()
    mujoco.mj_applyFT(
        m,
        d,
        np.array([w_platform[0], w_platform[1], 0.0]),
        np.array([0.0, 0.0, w_platform[2]]),
        B,
        plat,
        qfrc,
    )
    K = np.block([[M, -J.T], [J, np.zeros((d.nefc, d.nefc))]])
    rhs = np.concatenate((qfrc, np.zeros(d.nefc)))
    sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    qacc, lam = sol[:nv], sol[nv:]
    out = []
    for weld, site in (("weld_E", "E"), ("weld_O", "O")):
        rows = d.efc_id[: d.nefc] == m.equality(weld).id
        gen = J[rows].T @ lam[rows]  # generalised force of this weld on the robot
        jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jacSite(m, d, jacp, jacr, m.site(site).id)
        F = np.linalg.lstsq(np.vstack((jacp, jacr)).T, gen, rcond=None)[0]
        out.append(-np.array([F[0], F[1], F[5]]))  # the robot's wrench on its support
    return float(np.linalg.norm(qacc)), out[0], out[1], float(np.linalg.norm(K @ sol - rhs))


# -- spatial robots: MuJoCo loads the robot's own URDF ------------------------


def build_urdf(robot):
    """MuJoCo model of a :class:`SpatialDualArm` from its URDF text.

    The vehicle gets a free joint, the clamp and tool links are welded to the
    world, the joints off the two chains are held by joint equalities (the
    library locks them), meshes are dropped and gravity is off.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(robot.urdf)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", discardvisual="true", fusestatic="false")
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.worldbody.first_body().add_freejoint()
    weld, body = mujoco.mjtEq.mjEQ_WELD, mujoco.mjtObj.mjOBJ_BODY
    spec.add_equality(type=weld, name="weld_O", name1=robot.clamp, objtype=body)
    spec.add_equality(type=weld, name="weld_E", name1=robot.tool, objtype=body)
    chain = set(robot.joint_names)
    for j in spec.joints:
        if j.name and j.name not in chain and j.type != mujoco.mjtJoint.mjJNT_FREE:
            spec.add_equality(
                type=mujoco.mjtEq.mjEQ_JOINT, name1=j.name, objtype=mujoco.mjtObj.mjOBJ_JOINT
            )
    return spec.compile()


def _to_clamp_axes(R, w):
    return np.concatenate((R.T @ w[:3], R.T @ w[3:]))


def referee_urdf(robot, q, tau, w_platform, thrust_forces=()):
    """Equilibrium residual and the wrenches on E and O that MuJoCo finds (spatial).

    Parameters
    ----------
    w_platform : (6,)
        Wrench on the vehicle at B, in the library's world (clamp) axes.
    thrust_forces : sequence of (position, force)
        Extra forces on the vehicle, both in the vehicle frame (thrusters).

    Returns
    -------
    qacc_norm, w_e, w_O, kkt_residual, joint_axes
        As :func:`referee`, the wrenches in the clamp frame's axes (moments
        about E and O); ``joint_axes`` maps each chain joint to its world
        anchor and axis (clamp axes, relative to O), for a joint-by-joint
        balance.
    """
    m = build_urdf(robot)
    d = mujoco.MjData(m)
    for name, value in zip(robot.joint_names, q, strict=True):
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_forward(m, d)
    nv = m.nv
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    J = d.efc_J.reshape(d.nefc, nv).copy()
    qfrc = np.zeros(nv)
    for name, t in zip(robot.joint_names, tau, strict=True):
        qfrc[m.jnt_dofadr[m.joint(name).id]] = t
    clamp = m.body(robot.clamp).id
    Rc, pc = d.xmat[clamp].reshape(3, 3).copy(), d.xpos[clamp].copy()
    veh = m.body(robot.vehicle).id
    Rv, pv = d.xmat[veh].reshape(3, 3), d.xpos[veh]
    B = pv + Rv @ robot.point_b
    mujoco.mj_applyFT(m, d, Rc @ w_platform[:3], Rc @ w_platform[3:], B, veh, qfrc)
    for pos, force in thrust_forces:
        mujoco.mj_applyFT(m, d, Rv @ force, np.zeros(3), pv + Rv @ pos, veh, qfrc)
    K = np.block([[M, -J.T], [J, np.zeros((d.nefc, d.nefc))]])
    rhs = np.concatenate((qfrc, np.zeros(d.nefc)))
    sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    qacc, lam = sol[:nv], sol[nv:]
    out = []
    for weld, name in (("weld_E", robot.tool), ("weld_O", robot.clamp)):
        rows = d.efc_id[: d.nefc] == m.equality(weld).id
        gen = J[rows].T @ lam[rows]
        bid = m.body(name).id
        jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jac(m, d, jacp, jacr, d.xpos[bid], bid)
        F = np.linalg.lstsq(np.vstack((jacp, jacr)).T, gen, rcond=None)[0]
        out.append(-_to_clamp_axes(Rc, F))  # the robot's wrench on its support
    axes = {}
    for name in robot.joint_names:
        jid = m.joint(name).id
        axes[name] = (
            Rc.T @ (d.xanchor[jid] - pc),
            Rc.T @ d.xaxis[jid],
            int(m.jnt_type[jid]) == int(mujoco.mjtJoint.mjJNT_SLIDE),
        )
    return float(np.linalg.norm(qacc)), out[0], out[1], float(np.linalg.norm(K @ sol - rhs)), axes


# -- the robot in motion: inverse dynamics of the closed chain ----------------


def fossen_fluid(M_A, nu, nu_dot):
    """``M_A nu_dot + C_A(nu) nu`` with Fossen's matrix C_A (2011, eq. 6.43), built whole."""
    if M_A.shape[0] == 3:  # planar (u, v, r) inside the 6-D form
        idx = [0, 1, 5]
        M6 = np.zeros((6, 6))
        M6[np.ix_(idx, idx)] = M_A
        n6, a6 = np.zeros(6), np.zeros(6)
        n6[idx], a6[idx] = nu, nu_dot
        return fossen_fluid(M6, n6, a6)[idx]

    def S(x):
        return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])

    A11, A12, A21, A22 = M_A[:3, :3], M_A[:3, 3:], M_A[3:, :3], M_A[3:, 3:]
    v, w = nu[:3], nu[3:]
    a = A11 @ v + A12 @ w
    b = A21 @ v + A22 @ w
    C = np.block([[np.zeros((3, 3)), -S(a)], [-S(a), -S(b)]])
    return M_A @ nu_dot + C @ nu


class DynamicReferee:
    """MuJoCo's inverse dynamics of a closed chain, with Fossen's added mass on the hull.

    The chain is a tree on a free vehicle (MuJoCo's), its constraints off: the
    vehicle's velocity and acceleration come from the clamp's zero velocity and
    zero acceleration (``mj_jac``, ``mj_jacDot``), ``mj_inverse`` gives the
    generalised forces ``Q`` of the motion, and the hull's ``M_A nu_r_dot +
    C_A(nu_r) nu_r`` joins them. The balance of the tree,

        Q = S^T tau + J_B^T (w_d + s) - J_O^T w_O - J_E^T w_e,

    is solved for ``(w_e, s, w_O)`` by :meth:`solve`.
    """

    def __init__(self, m, d, joint_dof, vehicle_dof, points, rows, to_world, fluid_force):
        self.buoyancy = lambda: ()  # (body, force, point) in world axes, set with gravity
        self.m, self.d = m, d
        self.joint_dof, self.vehicle_dof = np.asarray(joint_dof), np.asarray(vehicle_dof)
        self.points, self.rows, self.to_world = points, rows, to_world
        self.fluid_force = fluid_force

    def jac(self, name):
        m, d = self.m, self.d
        point, body = self.points[name]()
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jp, jr, point, body)
        return self.to_world(np.vstack((jp, jr)))[self.rows]

    def jac_dot(self, name):
        m, d = self.m, self.d
        point, body = self.points[name]()
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacDot(m, d, jp, jr, point, body)
        return self.to_world(np.vstack((jp, jr)))[self.rows]

    def move(self, qd, qdd, water=None):
        """Set the motion; return the generalised forces it needs (the fluid's included)."""
        m, d = self.m, self.d
        iv, ij = self.vehicle_dof, self.joint_dof
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_forward(m, d)
        J = self.jac("O")
        d.qvel[ij] = qd
        d.qvel[iv] = -np.linalg.solve(J[:, iv], J[:, ij] @ qd)
        mujoco.mj_forward(m, d)
        Jd = self.jac_dot("O")
        d.qacc[:] = 0.0  # mj_forward wrote the constrained accelerations: the locked joints rest
        d.qacc[ij] = qdd
        d.qacc[iv] = -np.linalg.solve(J[:, iv], J[:, ij] @ qdd + Jd @ d.qvel)
        self.acc_check = float(np.linalg.norm(J @ d.qacc + Jd @ d.qvel))
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        mujoco.mj_inverse(m, d)
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        Q = d.qfrc_inverse.copy()  # MuJoCo's gravity (where set) in it: every body's weight
        Q += self.fluid_force(water)
        for body, force, point in self.buoyancy():  # the water's lift helps: less to supply
            lift = np.zeros(m.nv)
            mujoco.mj_applyFT(m, d, force, np.zeros(3), point, body, lift)
            Q -= lift
        self.Q = Q
        return Q

    def solve(self, tau, w_d):
        """``(w_e, s, w_O)`` of the balance, and its residual."""
        nv = self.m.nv
        used = np.concatenate((self.vehicle_dof, self.joint_dof))
        rhs = self.Q.copy()
        rhs[self.joint_dof] -= tau
        JB, JO, JE = self.jac("B"), self.jac("O"), self.jac("E")
        rhs -= JB.T @ w_d
        A = np.hstack((-JE.T, JB.T, -JO.T))[used]
        x = np.linalg.lstsq(A, rhs[used], rcond=None)[0]
        k = len(w_d)
        res = float(np.linalg.norm(A @ x - rhs[used]))
        assert nv >= len(used)
        return x[:k], x[k : 2 * k], x[2 * k :], res

    def inertia(self):
        """The closed chain's joint-space inertia ``G^T (M + M_A) G`` from MuJoCo's M."""
        m, d = self.m, self.d
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        iv, ij = self.vehicle_dof, self.joint_dof
        M[np.ix_(iv, iv)] += self.added_mass_world()
        J = self.jac("O")
        G = np.zeros((m.nv, len(ij)))
        G[iv] = -np.linalg.solve(J[:, iv], J[:, ij])
        G[ij, np.arange(len(ij))] = 1.0
        return G.T @ M @ G


def planar_dynamic_referee(robot, q):
    """The referee of a planar :class:`DualArm` at ``q``: the simulation's MuJoCo model."""
    from dualarm_alloc.sim.planar import PlanarSim

    sim = PlanarSim(robot, np.asarray(q, dtype=float))
    m, d = sim.model, sim.data
    m.dof_armature[:] = 0.0  # the rigid bodies alone: Fossen's added mass is added whole below
    th = float(sim.b0[2])
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    veh, clamp, hand = m.body("vehicle").id, m.body("clamp_hand").id, m.body("task_hand").id
    points = {
        "O": lambda: (d.site_xpos[m.site("clamp").id].copy(), clamp),
        "E": lambda: (d.site_xpos[m.site("E").id].copy(), hand),
        "B": lambda: (d.xpos[veh].copy(), veh),
    }
    iv = sim.vehicle_dof
    hyd = robot.hydrodynamics
    M_A = hyd.added_mass if hyd is not None else np.zeros((len(iv), len(iv)))

    def body_velocity():
        v, w = d.qvel[iv[:2]], d.qvel[iv[2]]
        a, al = d.qacc[iv[:2]], d.qacc[iv[2]]
        nb = R.T @ v
        nb_dot = R.T @ a + w * np.array([nb[1], -nb[0]])
        return np.array([*nb, w]), np.array([*nb_dot, al]), w

    def fluid_force(water):
        nu, nu_dot, w = body_velocity()
        if water is not None:
            c = R.T @ np.asarray(water, dtype=float)
            nu = nu - np.array([*c, 0.0])
            nu_dot = nu_dot - w * np.array([c[1], -c[0], 0.0])
        f = fossen_fluid(M_A, nu, nu_dot)
        out = np.zeros(m.nv)
        out[iv[:2]] = R @ f[:2]
        out[iv[2]] = f[2]
        return out

    ref = DynamicReferee(m, d, sim.joint_dof, iv, points, [0, 1, 5], lambda J: J, fluid_force)
    T = np.eye(3)
    T[:2, :2] = R
    ref.added_mass_world = lambda: T @ M_A @ T.T
    return ref


def urdf_dynamic_referee(robot, q):
    """The referee of a :class:`SpatialDualArm` at ``q``: MuJoCo loads the robot's URDF."""
    m = build_urdf(robot)
    d = mujoco.MjData(m)
    for name, value in zip(robot.joint_names, q, strict=True):
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_forward(m, d)
    clamp, tool, veh = m.body(robot.clamp).id, m.body(robot.tool).id, m.body(robot.vehicle).id
    Rc = d.xmat[clamp].reshape(3, 3).copy()
    Rv = d.xmat[veh].reshape(3, 3).copy()
    pb = np.asarray(robot.point_b)
    points = {
        "O": lambda: (d.xpos[clamp].copy(), clamp),
        "E": lambda: (d.xpos[tool].copy(), tool),
        "B": lambda: (d.xpos[veh] + d.xmat[veh].reshape(3, 3) @ pb, veh),
    }
    free = m.body_dofadr[veh]
    assert m.body_dofnum[veh] == 6
    iv = np.arange(free, free + 6)
    ij = np.array([m.jnt_dofadr[m.joint(n).id] for n in robot.joint_names])
    W = np.zeros((6, 6))
    W[:3, :3], W[3:, 3:] = Rc.T, Rc.T
    hyd = robot.hydrodynamics
    M_A = hyd.added_mass if hyd is not None else np.zeros((len(iv), len(iv)))

    def fluid_force(water):
        # MuJoCo's free joint: the origin's world velocity, the body's local angular velocity.
        v_w, w_b = d.qvel[iv[:3]], d.qvel[iv[3:]]
        a_w, al_b = d.qacc[iv[:3]], d.qacc[iv[3:]]
        v_b = Rv.T @ v_w
        nu = np.concatenate((v_b, w_b))
        nu_dot = np.concatenate((Rv.T @ a_w - np.cross(w_b, v_b), al_b))
        if water is not None:
            c = Rv.T @ (Rc @ np.asarray(water, dtype=float))  # clamp axes -> body axes
            nu = nu - np.concatenate((c, np.zeros(3)))
            nu_dot = nu_dot + np.concatenate((np.cross(w_b, c), np.zeros(3)))
        f = fossen_fluid(M_A, nu, nu_dot)
        out = np.zeros(m.nv)
        mujoco.mj_applyFT(m, d, Rv @ f[:3], Rv @ f[3:], d.xpos[veh].copy(), veh, out)
        return out

    ref = DynamicReferee(m, d, ij, iv, points, slice(None), lambda J: W @ J, fluid_force)

    def added_mass_world():
        # Generalised (free-joint) coordinates: (v_w, w_b); body twist = (Rv^T v_w, w_b).
        H = np.eye(6)
        H[:3, :3] = Rv.T
        return H.T @ M_A @ H

    ref.added_mass_world = added_mass_world
    return ref


def with_gravity(ref, g_mj, volumes, rho, extra=()):
    """The referee with MuJoCo's gravity ``g_mj`` (its world axes) and each body's buoyancy.

    ``volumes`` maps a MuJoCo body's name to its displaced volume [m³]; a body not
    named is neutrally buoyant (its buoyancy cancels its weight). ``extra`` adds
    ``(body name, force [N], point in the body frame)`` lifts (a vehicle's buoyancy
    at its centre of buoyancy).
    """
    m, d = ref.m, ref.d
    m.opt.gravity[:] = g_mj

    def buoyancy():
        out = []
        for b in range(1, m.nbody):
            name = m.body(b).name
            V = volumes.get(name, m.body_mass[b] / rho)
            if name in {e[0] for e in extra}:
                V = 0.0  # its lift is given whole
            out.append((b, -rho * V * np.asarray(g_mj), d.xipos[b].copy()))
        for name, force, point in extra:
            b = m.body(name).id
            out.append((b, force, d.xpos[b] + d.xmat[b].reshape(3, 3) @ point))
        return out

    ref.buoyancy = buoyancy
    return ref
