"""An explorer in the browser: the allocation and its audit, live, as sliders move.

``dualarm-alloc explore`` (or :func:`serve`) starts a local page served by
``viser`` (``pip install 'dualarm_alloc[explore]'``; it ships its own web
client, nothing here is a hand-written front end). The page shows

- the robot in 3-D: its links from the clamp at O to the tool at E, the
  vehicle's hull, and arrows at their points: the task's f_e (green) and the
  audit's w_e (red) at E, the current's w_d (blue) and the platform wrench
  left to the vehicle s (orange) at B;
- a bar per joint: ``|tau| / limit`` (red past the limit), and a table of the
  torques, the audit's task error and the platform wrench left.

Its controls set the current's speed and direction, the torque limit (of
``qp``; the closed forms see no limit, their bars show by how much they
exceed it), the method and the vehicle's offset from its nominal pose along
the world's x (both hands stay where they are: the loop closes again).

Every state is :meth:`Explorer.evaluate` of the settings: the library's own
:func:`~dualarm_alloc.allocate` and the statics audit, no other arithmetic,
so that what the page shows is what the library computes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validate import FloatArray
from .exceptions import ConvergenceError, ExtraNotInstalled, InputError

__all__ = ["Explorer", "Settings", "State", "serve"]

METHODS = ("exact", "paper", "none", "qp")


@dataclass(frozen=True)
class Settings:
    """What the page's controls set.

    ``speed`` [m/s] and ``direction`` [deg, from the world's x] of the current;
    ``tau_max`` the torque limit [N·m] (``qp``); ``method``; ``offset`` the
    vehicle's displacement along the world's x from its nominal pose [m].
    """

    speed: float = 0.5
    direction: float = 0.0
    tau_max: float = 60.0
    method: str = "qp"
    offset: float = 0.0


@dataclass(frozen=True, eq=False)
class State:
    """One evaluation: the configuration, the allocation and its audit."""

    settings: Settings
    q: FloatArray
    tau: FloatArray
    limit: FloatArray
    f_e: FloatArray
    w_d: FloatArray
    w_e: FloatArray
    s: FloatArray
    status: str
    points: list[FloatArray] = field(default_factory=list)  # polylines of the links (k, 3)
    p_e: FloatArray = field(default_factory=lambda: np.zeros(3))
    p_b: FloatArray = field(default_factory=lambda: np.zeros(3))
    elapsed: float = 0.0

    def table(self, names: tuple[str, ...]) -> str:
        """The torques and the audit as the page's Markdown."""
        rows = [
            "| joint | tau [N·m] | limit | tau / limit |",
            "|---|---|---|---|",
        ]
        for nm, t, lim in zip(names, self.tau, self.limit, strict=True):
            rows.append(f"| {nm} | {t:.3f} | {lim:g} | {abs(t) / lim:.2f} |")
        err = float(np.linalg.norm(self.w_e - self.f_e))
        rows += [
            "",
            f"**{self.settings.method}**: {self.status}, {1e3 * self.elapsed:.2f} ms",
            "",
            f"task error abs(w_e - f_e) (audit): {err:.3g}",
            "",
            "platform wrench left s: " + ", ".join(f"{v:.3g}" for v in self.s),
            "",
            "current's drag w_d at B: " + ", ".join(f"{v:.3g}" for v in self.w_d),
        ]
        return "\n".join(rows)


class Explorer:
    """The robot, its nominal pose and task, and :meth:`evaluate` of the page's settings.

    Parameters
    ----------
    robot : {"paper", "uvms"}
        The paper's planar robot at the worked example, or the shipped UVMS at
        its home pressing 100 N along the tool's axis.
    """

    def __init__(self, robot: str = "paper") -> None:
        if robot not in ("paper", "uvms"):
            raise InputError("robot", f"expected 'paper' or 'uvms', got {robot!r}")
        self.kind = robot
        if robot == "paper":
            from .cli.common import EXAMPLE_F_E, EXAMPLE_Q
            from .model import DualArm

            self.robot: Any = DualArm.paper()
            self.q0 = np.array(EXAMPLE_Q)
            self.f_e = np.array(EXAMPLE_F_E)
            self.names = tuple(f"q{j}" for j in range(self.robot.n_joints))
            self.offset_range = 0.05
        else:
            from .spatial import SpatialDualArm, uvms

            self.robot = SpatialDualArm.uvms()
            self.q0 = np.array(uvms.HOME, dtype=float)
            kin = self.robot.kinematics(self.q0)
            from scipy.spatial.transform import Rotation

            axis = Rotation.from_rotvec(kin.x_e[3:]).as_matrix()[:, 0]
            self.f_e = np.concatenate((100.0 * axis, np.zeros(3)))
            self.names = tuple(self.robot.joint_names)
            self.offset_range = 0.2
        kin = self.robot.kinematics(self.q0)
        self.x_e0, self.x_b0 = np.array(kin.x_e), np.array(kin.x_b)
        self._q_cache: dict[float, FloatArray] = {0.0: self.q0}

    def configuration(self, offset: float) -> FloatArray:
        """The joints with the vehicle ``offset`` [m] along x and both hands held.

        From the nearest configuration solved before: the planar robot by the
        scenario's :func:`~dualarm_alloc.scenario.task.vehicle_step`, the UVMS by
        the library's Newton on the stacked pose errors of E and B with the
        stacked held Jacobians ``[J_e; J_B]``.

        Raises
        ------
        ConvergenceError
            Where the arms cannot reach (the offset is too large).
        """
        key = round(float(offset), 6)
        if key in self._q_cache:
            cached: FloatArray = self._q_cache[key]
            return cached
        near = self._q_cache[min(self._q_cache, key=lambda k: abs(k - key))]
        x_b = self.x_b0.copy()
        x_b[0] += key
        if self.robot.dim == 3:
            from .scenario.task import vehicle_step

            q = vehicle_step(self.robot, near, self.x_e0, x_b)
        else:
            q = self._spatial_step(near, x_b, key)
        self._q_cache[key] = q
        return q

    def _spatial_step(self, q0: FloatArray, x_b: FloatArray, key: float) -> FloatArray:
        """The UVMS's configuration with E held and B at ``x_b`` (see :meth:`configuration`)."""
        from scipy.spatial.transform import Rotation

        from ._newton import newton

        def error(want: FloatArray, have: FloatArray) -> FloatArray:
            turn = Rotation.from_rotvec(want[3:]) * Rotation.from_rotvec(have[3:]).inv()
            return np.concatenate((have[:3] - want[:3], -turn.as_rotvec()))

        def g(q: FloatArray) -> FloatArray:
            kin = self.robot.kinematics(q)
            return np.concatenate((error(self.x_e0, kin.x_e), error(x_b, kin.x_b)))

        def jacobian(q: FloatArray) -> FloatArray:
            kin = self.robot.kinematics(q)
            return np.vstack((kin.J_e, kin.J_B))

        q, r, iterations = newton(g, jacobian, q0, tol=1e-10, max_iter=50)
        if float(np.abs(r).max()) <= 1e-10:
            return q
        raise ConvergenceError(
            f"the vehicle cannot be offset {key:g} m with both hands held (no closed "
            "configuration found)",
            float(np.linalg.norm(r)),
            iterations,
        )

    def disturbance(self, settings: Settings, q: FloatArray) -> FloatArray:
        """The current's drag on the hull at B: the library's drag model of each robot."""
        a = math.radians(settings.direction)
        kin = self.robot.kinematics(q)
        if self.robot.dim == 3:
            from .scenario.drag import Drag

            return Drag().wrench_at_b(self.robot.vehicle, kin.x_b, settings.speed, a)
        from .scenario.spatial.drag import FossenDamping

        water = settings.speed * np.array([math.cos(a), math.sin(a), 0.0])
        return FossenDamping.rexrov().wrench_at_b(kin.R_b, self.robot.point_b, water)

    def evaluate(self, settings: Settings) -> State:
        """The allocation of ``settings`` and its audit (:func:`~dualarm_alloc.allocate`)."""
        from . import allocate
        from .limits import Limits

        if settings.method not in METHODS:
            raise InputError("method", f"expected one of {METHODS}, got {settings.method!r}")
        q = self.configuration(settings.offset)
        w_d = self.disturbance(settings, q)
        opts: dict[str, Any] = {}
        if settings.method == "qp":
            opts["limits"] = Limits(settings.tau_max)
        t0 = time.perf_counter()
        res = allocate(self.robot, q, self.f_e, w_d, settings.method, **opts)
        elapsed = time.perf_counter() - t0
        kin = self.robot.kinematics(q)
        return State(
            settings=settings, q=q, tau=np.asarray(res.tau),
            limit=np.full(len(res.tau), float(settings.tau_max)), f_e=self.f_e, w_d=w_d,
            w_e=np.asarray(res.audit.w_e), s=np.asarray(res.audit.s), status=str(res.status.value),
            points=self._links(q, kin), p_e=_xyz(kin.p_e), p_b=_xyz(kin.p_b), elapsed=elapsed,
        )  # fmt: skip

    def _links(self, q: FloatArray, kin: Any) -> list[FloatArray]:
        """The links as polylines in 3-D: clamp to tool (planar), or each arm from B (UVMS)."""
        if self.robot.dim == 3:
            from .kinematics import chain_points

            pts, _, _ = chain_points(self.robot.chain, q)
            return [np.column_stack((pts, np.zeros(len(pts))))]
        j, nt = np.asarray(kin.joints), self.robot.n_task
        p_b = np.asarray(kin.p_b)
        return [
            np.vstack((p_b, j[:nt], kin.p_e)),
            np.vstack((p_b, j[nt:], np.zeros(3))),
        ]


def _xyz(p: Any) -> FloatArray:
    p = np.asarray(p, dtype=float)
    return p if p.shape == (3,) else np.array([p[0], p[1], 0.0])


def _forces(w: FloatArray) -> FloatArray:
    """The force of a planar or spatial wrench, in 3-D."""
    from .sim.scene import spatial_wrench

    out: FloatArray = spatial_wrench(w)[0, :3]
    return out


def serve(robot: str = "paper", host: str = "127.0.0.1", port: int = 8080,
          block: bool = True) -> Any:  # fmt: skip
    """Serve the explorer at ``http://host:port``; returns the viser server (``block=False``).

    Raises
    ------
    ExtraNotInstalled
        Without ``viser`` (``pip install 'dualarm_alloc[explore]'``).
    """
    try:
        import viser
    except ImportError as exc:
        raise ExtraNotInstalled("the explorer", "viser", "explore") from exc
    ex = Explorer(robot)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.gui.configure_theme(control_width="large")
    g = server.gui
    method = g.add_dropdown("method", METHODS, initial_value="qp")
    speed = g.add_slider("current speed [m/s]", 0.0, 2.0, 0.05, 0.5)
    direction = g.add_slider("current direction [deg]", -180.0, 180.0, 5.0, 0.0)
    tau_max = g.add_slider("torque limit [N·m]", 5.0, 300.0 if robot == "paper" else 5000.0,
                           5.0, 60.0 if robot == "paper" else 1000.0)  # fmt: skip
    offset = g.add_slider("vehicle offset x [m]", -ex.offset_range, ex.offset_range,
                          ex.offset_range / 20, 0.0)  # fmt: skip
    g.add_markdown("**|tau| / limit** per joint (red: past the limit)")
    bars = [g.add_progress_bar(0.0, color="green") for _ in ex.names]
    table = g.add_markdown("")
    extent = 1.0 if robot == "paper" else 3.0
    server.scene.add_grid("/grid", width=2 * extent, height=2 * extent, cell_size=extent / 10)
    server.scene.add_frame("/O", axes_length=0.1 * extent, axes_radius=0.004 * extent)
    server.scene.set_up_direction("+z")  # REP 103: z up
    first = ex.evaluate(Settings(method="exact"))
    centre = np.mean(np.vstack(first.points), axis=0)
    server.initial_camera.look_at = tuple(centre)
    server.initial_camera.position = tuple(centre + extent * np.array([-0.4, -1.2, 1.3]))

    def update(_: Any = None) -> None:
        s = Settings(speed=float(speed.value), direction=float(direction.value),
                     tau_max=float(tau_max.value), method=str(method.value),
                     offset=float(offset.value))  # fmt: skip
        try:
            st = ex.evaluate(s)
        except (ConvergenceError, InputError) as exc:
            table.content = f"**cannot evaluate**: {exc}"
            return
        for bar, t, lim in zip(bars, st.tau, st.limit, strict=True):
            ratio = abs(float(t)) / lim
            bar.value = min(100.0, 100.0 * ratio)
            bar.color = "red" if ratio > 1 + 1e-9 else "green"
        table.content = st.table(ex.names)
        scale = 0.4 * extent / max(float(np.linalg.norm(_forces(st.f_e))), 1e-9)
        dscale = 0.4 * extent / max(float(np.linalg.norm(_forces(st.w_d))), 1.0)
        arrows = {
            "f_e": (st.p_e, scale * _forces(st.f_e), (30, 190, 50)),
            "w_e": (st.p_e, scale * _forces(st.w_e), (230, 40, 30)),
            "w_d": (st.p_b, dscale * _forces(st.w_d), (40, 90, 240)),
            "s": (st.p_b, dscale * _forces(st.s), (250, 150, 20)),
        }
        # Created once, then moved: a changed node is a small message, a new one a rebuild.
        for k, pts in enumerate(st.points):
            segs = np.stack((pts[:-1], pts[1:]), axis=1)
            if k in links:
                links[k].points = segs
            else:
                links[k] = server.scene.add_line_segments(
                    f"/links/{k}", segs, (200, 130, 40), thickness=0.012 * extent
                )
        for name, (p, v, colour) in arrows.items():
            ends = np.array([[p, p + v]])
            if name in heads:
                heads[name].points = ends
            else:
                heads[name] = server.scene.add_arrows(
                    f"/arrows/{name}", ends, colour, shaft_radius=0.006 * extent,
                    head_radius=0.015 * extent, head_length=0.04 * extent,
                )  # fmt: skip

    links: dict[int, Any] = {}
    heads: dict[str, Any] = {}
    for control in (method, speed, direction, tau_max, offset):
        control.on_update(update)
    update()
    server.explorer = ex
    if block:
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            server.stop()
    return server
