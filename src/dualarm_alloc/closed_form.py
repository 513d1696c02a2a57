r"""The two closed-form allocators: the paper's Eq. (10) and the exact torque.

Eq. (10), with the corrected torque projector and an optional SPD metric
:math:`A` (the torque cost :math:`\tau^T A \tau`; :math:`A = M^{-1}` gives the
inertia-weighted, dynamically consistent inverse the paper asks for):

.. math::

    \tau_b &= A^{-1}\Gamma\,(\Gamma^T A^{-1} \Gamma)^{-1} J_b^T (-w_d)
           \quad\text{(the $A$-least-norm solution of Eq. 8)} \\
    N_A &= I - J_e^T (J_e A J_e^T)^{-1} J_e A \\
    \tau &= J_e^T f_e + N_A \tau_b

With :math:`A = I` this is :math:`(\Gamma^T)^+ J_b^T(-w_d)` and
:math:`I - J_e^T (J_e^T)^+`. The exact torque (docs/design.md, Sect. 3, fact 2) is
:math:`\tau^* = J_e^T f_e - J_B^T w_d`: the unique torque with
:math:`w_e = f_e` and :math:`s = 0`.
"""

from __future__ import annotations

import numpy as np

from ._validate import FloatArray
from .kinematics import Kinematics

__all__ = ["exact_torque", "paper_torque"]


def paper_torque(
    kin: Kinematics, f_e: FloatArray, w_d: FloatArray, weight: FloatArray | None = None
) -> FloatArray:
    """Eq. (10): task torque plus the null-space compensation torque.

    Parameters
    ----------
    kin : Kinematics
        Prepared kinematics.
    f_e : (3,) ndarray
        Task wrench on the environment at E [N, N, N·m].
    w_d : (3,) ndarray
        Disturbance wrench on the platform at B [N, N, N·m].
    weight : (n, n) ndarray, optional
        SPD torque metric ``A``; ``None`` is the identity.

    Returns
    -------
    (n,) ndarray
        Joint torques [N·m].
    """
    J_e, Gamma = kin.J_e, kin.Gamma
    rhs = kin.J_b.T @ (-w_d)
    if weight is None:
        # Least-norm solution of Gamma^T tau = rhs through a QR of Gamma, not
        # the normal equations: Gamma^T Gamma squares a condition that G_v^-1
        # G_u can already make large.
        Q, R = np.linalg.qr(Gamma)
        tau_b = Q @ np.linalg.solve(R.T, rhs)
        proj = tau_b - J_e.T @ np.linalg.solve(J_e @ J_e.T, J_e @ tau_b)
    else:
        # With A = L L^T the A-least-norm solution is L^-T pinv((L^-1 Gamma)^T) rhs.
        L = np.linalg.cholesky(weight)
        Q, R = np.linalg.qr(np.linalg.solve(L, Gamma))
        tau_b = np.linalg.solve(L.T, Q @ np.linalg.solve(R.T, rhs))
        proj = tau_b - J_e.T @ np.linalg.solve(J_e @ weight @ J_e.T, J_e @ (weight @ tau_b))
    result: FloatArray = J_e.T @ f_e + proj
    return result


def exact_torque(kin: Kinematics, f_e: FloatArray, w_d: FloatArray) -> FloatArray:
    """The torque that delivers exactly ``f_e`` at E with the platform balanced.

    Returns
    -------
    (n,) ndarray
        :math:`J_e^T f_e - J_B^T w_d` [N·m].
    """
    result: FloatArray = kin.J_e.T @ f_e - kin.J_B.T @ w_d
    return result
