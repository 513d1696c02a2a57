"""What both MuJoCo plants use: the module, divergence, and the wrenches MuJoCo carries."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import ExtraNotInstalled

__all__ = [
    "WELD_LEAD",
    "WELD_SOLREF",
    "WeldGauge",
    "choose_gl",
    "contact_forces",
    "diverged",
    "divergence_counter",
    "mujoco_module",
]

#: Both plants' welds: MuJoCo's ``solref`` (time constant [s], damping ratio), as
#: stiff as the 1 ms step allows (soft constraints give way in proportion to the
#: force they carry).
WELD_SOLREF = (0.002, 1.0)
#: How far ahead of the plan the tool's target is carried [s]. A soft weld aims at
#: ``-b v - k r`` with the target at rest (a mocap body has no velocity), so it
#: follows a moving target ``b / k = 2 * timeconst * dampratio`` late; carrying the
#: target that far ahead holds the tool on the plan itself (what matters at speed:
#: 1.2 mm at 0.3 m/s).
WELD_LEAD = 2.0 * WELD_SOLREF[0] * WELD_SOLREF[1]


def choose_gl() -> str | None:
    """Choose MuJoCo's OpenGL for offscreen rendering, before ``mujoco`` is first imported.

    MuJoCo reads ``MUJOCO_GL`` once, when it is imported. Where the user has
    not set it, on Linux without a display: EGL on a GPU (a ``/dev/dri`` render
    node and ``libEGL``), else OSMesa (``libOSMesa``, Debian's ``libosmesa6``)
    where it is installed, else EGL's software path. Returns what ``MUJOCO_GL``
    is (``None``: MuJoCo's own default, GLFW on a display).
    """
    import ctypes.util
    import glob
    import os
    import sys

    if "MUJOCO_GL" in os.environ or "mujoco" in sys.modules:
        return os.environ.get("MUJOCO_GL")
    if not sys.platform.startswith("linux") or os.environ.get("DISPLAY"):
        return None
    egl = ctypes.util.find_library("EGL") is not None
    if egl and glob.glob("/dev/dri/renderD*"):
        choice = "egl"
    elif ctypes.util.find_library("OSMesa") is not None:
        choice = "osmesa"
    elif egl:
        choice = "egl"
    else:
        return None
    os.environ["MUJOCO_GL"] = choice
    return choice


def mujoco_module() -> Any:
    """The ``mujoco`` module, or :class:`ExtraNotInstalled` with the pip hint.

    The first call chooses the offscreen OpenGL (:func:`choose_gl`).
    """
    choose_gl()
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
    return bool(divergence_counter(mj, d).number)


def divergence_counter(mj: Any, d: Any) -> Any:
    """``d``'s counter of ``mjWARN_BADQACC``: a live view, read once and kept by a loop."""
    return d.warning[int(mj.mjtWarning.mjWARN_BADQACC)]


class WeldGauge:
    r"""The wrench a weld exerts on its body, read from MuJoCo's constraint force.

    The weld's generalised force :math:`J^T \lambda` (its rows of ``efc_J``
    and ``efc_force``) written as a wrench at a point through the point's
    Jacobian (:func:`dualarm_alloc._fast.weld.weld_wrench`). Made once per
    model: the constants and the Jacobian's buffers are kept.
    """

    def __init__(self, mj: Any, m: Any, d: Any, eq_id: int, body: int) -> None:
        from .._fast.weld import weld_wrench as kernel

        self.mj, self.m, self.d, self.eq_id, self.body = mj, m, d, eq_id, body
        self._kernel = kernel
        self._equality = int(mj.mjtConstraint.mjCNSTR_EQUALITY)
        self._jacp, self._jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))

    def __call__(self, point: FloatArray) -> FloatArray:
        """``(f, m)`` on the body at ``point`` (world axes) [N, N·m]: after ``mj_forward``."""
        mj, m, d = self.mj, self.m, self.d
        n = d.nefc
        if mj.mj_isSparse(m):
            J = np.zeros((n, m.nv))
            mj.mju_sparse2dense(J, d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind)
            efc_J = J.ravel()
        else:
            efc_J = d.efc_J
        mj.mj_jac(m, d, self._jacp, self._jacr, point, self.body)
        efc = (d.efc_id[:n], d.efc_type[:n], efc_J, d.efc_force[:n])
        out: FloatArray = self._kernel(*efc, self.eq_id, self._equality, self._jacp, self._jacr)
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
