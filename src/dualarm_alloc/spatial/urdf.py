"""Reading a dual arm from a URDF, through Pinocchio (the extra ``urdf``).

The URDF's tree holds the vehicle and, below it, the two arms. The loop is
made of the joints on the vehicle -> clamp and vehicle -> tool chains; every
other movable joint (fingers, a camera tilt, any joint above the vehicle) is
locked at its neutral value and fixed joints are merged, so the vehicle is
the fixed base of the model Pinocchio builds; its six coordinates are then
eliminated through the held clamp (:mod:`dualarm_alloc.spatial.model`). Only
the kinematic model is built: ``<visual>`` and ``<collision>`` meshes are
never opened.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import ExtraNotInstalled, URDFError

__all__ = ["LoadedURDF", "load", "pinocchio"]

#: Pinocchio joint models the loop can take: one rate each, revolute or prismatic.
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_CONTINUOUS = (
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
)
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def pinocchio() -> Any:
    """The ``pinocchio`` module, or :class:`ExtraNotInstalled` with the pip hint."""
    try:
        import pinocchio as pin
    except ImportError as exc:  # pragma: no cover - the test environment installs it
        raise ExtraNotInstalled("reading a URDF", "pin", "urdf") from exc
    return pin


def read_source(source: str | os.PathLike[str]) -> str:
    """The URDF text of ``source``: an XML string, or a path to a file.

    Raises
    ------
    FileNotFoundError
        For a path that does not exist (an :class:`OSError`).
    URDFError
        For anything that is not well-formed XML with a ``<robot>`` root.
    """
    if isinstance(source, str) and source.lstrip().startswith("<"):
        text = source
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if path.is_dir():
            raise URDFError(f"{path} is a directory, not a URDF file")
        if not path.is_file():
            raise FileNotFoundError(f"URDF file not found: {path}")
        text = path.read_text(encoding="utf-8")
    else:
        raise URDFError(f"expected a path or an XML string, got {type(source).__name__}")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(f"malformed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"the root element is <{root.tag}>, not <robot>")
    return text


@contextlib.contextmanager
def _native_stderr(lines: list[str]) -> Iterator[None]:
    """Collect what C++ code writes to file descriptor 2 (urdfdom's errors) into ``lines``."""
    try:
        saved = os.dup(2)
    except OSError:  # pragma: no cover - no file descriptor 2 to redirect
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        sys.stderr.flush()
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(tmp.read().decode(errors="replace").splitlines())


@dataclass(frozen=True)
class LoadedURDF:
    """The reduced Pinocchio model and how the library's joint order maps onto it."""

    name: str
    model: Any  # pinocchio.Model: fixed at the vehicle, the two chains' joints only
    joint_names: tuple[str, ...]  # tool chain (vehicle -> tool), then clamp chain
    n_task: int
    continuous: tuple[bool, ...]
    prismatic: tuple[bool, ...]
    idx_q: tuple[int, ...]  # each joint's first coordinate in Pinocchio's q
    idx_v: tuple[int, ...]  # its column in Pinocchio's Jacobians
    frame_clamp: int
    frame_tool: int
    frame_b: int
    text: str


def _frame(model: Any, name: str, role: str) -> int:
    if not isinstance(name, str) or not model.existFrame(name):
        links = sorted({f.name for f in model.frames if str(f.type) == "BODY"})
        shown = ", ".join(links[:12]) + (" ..." if len(links) > 12 else "")
        raise URDFError(f"{role} frame {name!r} is not in the URDF (links: {shown})")
    return int(model.getFrameId(name))


def _chain(model: Any, joint: int, top: int, role: str, name: str) -> list[int]:
    """Joints from ``joint`` up to (not including) ``top``, nearest ``top`` first."""
    out = []
    j = joint
    while j != top:
        if j == 0:
            raise URDFError(
                f"{role} frame {name!r} is not below the vehicle (the vehicle is not on "
                "its path to the URDF's root)"
            )
        out.append(j)
        j = int(model.parents[j])
    return out[::-1]


def check_joints(text: str) -> set[str]:
    """Every joint read strictly: its axis, its effort, its child's one parent; the mimics.

    Returns the names of the ``<mimic>`` joints (:func:`load` refuses one on a
    chain: a coupled coordinate the library does not model; off the chains it
    is locked like every other).

    Raises
    ------
    URDFError
        Naming the joint: a zero (or near-zero) axis, a negative or non-numeric
        effort, or a link that two joints have as their child.
    """
    root = ET.fromstring(text)
    parents: dict[str, str] = {}
    mimics: set[str] = set()
    for joint in root.iter("joint"):
        name, kind = joint.get("name", "?"), joint.get("type", "")
        child = joint.find("child")
        link = None if child is None else child.get("link")
        if link is not None:
            if link in parents:
                raise URDFError(
                    f"link {link!r} has two parents, the joints {parents[link]!r} and {name!r}: "
                    "a URDF is a tree"
                )
            parents[link] = name
        if kind == "fixed" or kind == "floating":
            continue
        if joint.find("mimic") is not None:
            mimics.add(name)
        axis = joint.find("axis")
        if axis is not None:
            try:
                a = np.array([float(v) for v in axis.get("xyz", "1 0 0").split()])
            except ValueError:
                raise URDFError(f"joint {name!r}: its axis is not three numbers") from None
            if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
                raise URDFError(f"joint {name!r}: its axis {axis.get('xyz')!r} is not a direction")
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            raw = limit.get("effort", "")
            try:
                effort = float(raw)
            except ValueError:
                raise URDFError(f"joint {name!r}: effort limit {raw!r} is not a number") from None
            if not effort >= 0:
                raise URDFError(f"joint {name!r}: effort limit must be non-negative, got {raw}")
    return mimics


def check_inertials(text: str) -> None:
    """Every link's mass non-negative and, with mass, an inertia positive definite and physical.

    A massless link may have a zero inertia (a frame); the dynamics need the
    rest physical.

    Raises
    ------
    URDFError
        Naming the first link whose mass or inertia is not.
    """
    root = ET.fromstring(text)
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        try:
            mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
            keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            i = {k: float(inertia_el.get(k, "0")) if inertia_el is not None else 0.0 for k in keys}
        except ValueError as exc:
            raise URDFError(f"link {name!r}: its inertial is not a number ({exc})") from None
        inertia = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                            [i["ixz"], i["iyz"], i["izz"]]])  # fmt: skip
        if not (np.isfinite(mass) and np.all(np.isfinite(inertia))):
            raise URDFError(f"link {name!r}: its mass or inertia is not finite")
        if mass < 0:
            raise URDFError(f"link {name!r}: its mass must be non-negative, got {mass}")
        eig = np.linalg.eigvalsh(inertia)
        if mass > 0 and eig.min() <= 0:
            raise URDFError(
                f"link {name!r}: its inertia is not positive definite "
                f"(eigenvalues {np.round(eig, 9).tolist()})"
            )
        if mass > 0:
            a, b, c = np.sort(eig)
            if a + b < c * (1.0 - 1e-9):
                raise URDFError(
                    f"link {name!r}: its principal moments {a:.6g}, {b:.6g}, {c:.6g} break the "
                    "triangle inequality (no body has this inertia)"
                )


def load(
    source: str | os.PathLike[str],
    vehicle: str,
    clamp: str,
    tool: str,
    point_b: FloatArray,
) -> LoadedURDF:
    """Parse ``source``, find the two chains, lock every other joint, add the frame of B.

    Raises
    ------
    URDFError
        Malformed XML or URDF, unknown frames, a frame not below the vehicle,
        the clamp and the tool on one chain, a chain without joints, or a
        joint on a chain that is not revolute, continuous or prismatic.
    FileNotFoundError
        For a missing file.
    ExtraNotInstalled
        Without Pinocchio.
    """
    text = read_source(source)
    check_inertials(text)
    mimics = check_joints(text)
    pin = pinocchio()
    said: list[str] = []
    try:
        with _native_stderr(said):
            full = pin.buildModelFromXML(text)
    except (ValueError, RuntimeError) as exc:
        why = [s[len("Error:") :].strip() for s in map(str.strip, said) if s.startswith("Error:")]
        first = why[0] if why else (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise URDFError(f"Pinocchio cannot build a model from this URDF: {first}") from None
    if said:  # warnings of a URDF that loaded: pass them on
        print("\n".join(said), file=sys.stderr)
    fv = _frame(full, vehicle, "vehicle")
    fc = _frame(full, clamp, "clamp")
    ft = _frame(full, tool, "tool")
    jv = int(full.frames[fv].parentJoint)
    tool_chain = _chain(full, int(full.frames[ft].parentJoint), jv, "tool", tool)
    clamp_chain = _chain(full, int(full.frames[fc].parentJoint), jv, "clamp", clamp)
    shared = set(tool_chain) & set(clamp_chain)
    if shared:
        names = ", ".join(full.names[j] for j in sorted(shared))
        raise URDFError(
            f"the clamp {clamp!r} and the tool {tool!r} are on the same chain "
            f"(they share the joint(s) {names}); each needs its own arm from the vehicle"
        )
    for role, chain, name in (("tool", tool_chain, tool), ("clamp", clamp_chain, clamp)):
        if not chain:
            raise URDFError(f"no joint between the vehicle {vehicle!r} and the {role} {name!r}")
        for j in chain:
            if str(full.names[j]) in mimics:
                raise URDFError(
                    f"joint {full.names[j]!r} on the {role} chain mimics another (<mimic>): a "
                    "coupled coordinate is not modelled; make it independent or fixed"
                )
            kind = full.joints[j].shortname()
            if kind not in _REVOLUTE + _CONTINUOUS + _PRISMATIC:
                raise URDFError(
                    f"joint {full.names[j]!r} on the {role} chain is a {kind}: the loop takes "
                    "revolute, continuous and prismatic joints only"
                )
    keep = {*tool_chain, *clamp_chain}
    lock = [j for j in range(1, full.njoints) if j not in keep]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    # The frame of B: the vehicle frame moved by point_b (in the vehicle frame).
    fv_r = int(model.getFrameId(vehicle))
    vf = model.frames[fv_r]
    placement = vf.placement * pin.SE3(np.eye(3), np.asarray(point_b, dtype=float))
    fb = int(
        model.addFrame(
            pin.Frame("__dualarm_B__", vf.parentJoint, fv_r, placement, pin.FrameType.OP_FRAME)
        )
    )
    joint_names = [str(full.names[j]) for j in tool_chain + clamp_chain]
    ids = [int(model.getJointId(n)) for n in joint_names]
    kinds = [model.joints[j].shortname() for j in ids]
    return LoadedURDF(
        name=str(full.name),
        model=model,
        joint_names=tuple(joint_names),
        n_task=len(tool_chain),
        continuous=tuple(k in _CONTINUOUS for k in kinds),
        prismatic=tuple(k in _PRISMATIC for k in kinds),
        idx_q=tuple(int(model.joints[j].idx_q) for j in ids),
        idx_v=tuple(int(model.joints[j].idx_v) for j in ids),
        frame_clamp=int(model.getFrameId(clamp)),
        frame_tool=int(model.getFrameId(tool)),
        frame_b=fb,
        text=text,
    )


def effort_limits(text: str, joint_names: tuple[str, ...]) -> FloatArray:
    """The ``<limit effort>`` of every named joint, in that order [N·m or N].

    Raises
    ------
    URDFError
        For a joint without an effort limit, or with one that is not positive.
    """
    root = ET.fromstring(text)
    by_name = {j.get("name"): j for j in root.iter("joint")}
    out = []
    for name in joint_names:
        limit = by_name[name].find("limit")
        raw = None if limit is None else limit.get("effort")
        if raw is None:
            raise URDFError(f"joint {name!r} has no effort limit in the URDF (<limit effort=...>)")
        try:
            value = float(raw)
        except ValueError:
            raise URDFError(f"joint {name!r}: effort limit {raw!r} is not a number") from None
        if not np.isfinite(value) or value <= 0.0:
            raise URDFError(f"joint {name!r}: effort limit must be positive, got {raw}")
        out.append(value)
    return np.array(out)
