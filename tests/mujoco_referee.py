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
