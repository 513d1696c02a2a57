"""What a simulation measured: :class:`SimResult`, and the record the loop writes it into."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from time import perf_counter
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..exceptions import InputError
from ..robot import Robot
from .plant import Reference
from .scene import Scene

__all__ = ["SimResult"]


@dataclass(frozen=True, eq=False)
class SimResult:
    """What :func:`simulate` measured, sampled every ``record_every`` control steps.

    Attributes
    ----------
    t : (N,) ndarray
        Time [s].
    drift : (N,) ndarray
        Distance of B from its planned position [m].
    drift_angle : (N,) ndarray
        The vehicle's angle from its planned one [rad].
    w_e : (N, 3) ndarray
        Wrench the robot exerts on the work piece at E, from MuJoCo's constraint
        force on the task-hand weld [N, N, N·m].
    f_e : (N, 3) ndarray
        The commanded task wrench.
    w_e_audit : (N, 3) ndarray
        The audit's prediction of ``w_e`` for the torque applied (allocator
        plus PD) and the disturbance, at the measured configuration: with the
        dynamic feedforward the dynamic audit on the planned motion's load,
        with the static one the static audit.
    w_d : (N, d) ndarray
        The disturbance on the vehicle at B.
    w_d_estimate : (N, d) ndarray
        What the allocator was told of it: ``w_d`` itself (``estimator="ideal"``)
        or the observer's estimate.
    tau : (N, n) ndarray
        Joint torques applied [N·m].
    tau_pd : (N, n) ndarray
        The PD's share of them: how hard the PD fights.
    q : (N, n) ndarray
        The joints, as simulated [rad, m].
    qd : (N, n) ndarray or None
        Their rates [rad/s, m/s].
    slip : (N,) ndarray or None
        With ``contact="friction"``: how far the tool tip has slid along the
        work piece from where it started [m] (``None`` with a weld).
    u : (N, m) ndarray or None
        Thrust commands.
    realtime_factor : float
        Simulated time over wall-clock time.
    loop_cost : float
        Wall-clock time of the run over the time MuJoCo's ``mj_step`` took in it:
        what a control step costs in units of the physics step of the same model
        on the same states (1 would be a loop that costs nothing).
    method : str
        The allocator.
    routes : dict
        How many control steps each route answered: the routing table's
        (``AllocationResult.route``), or a compiled loop step's
        (``"<route> (compiled loop step)"``, see :func:`run_loop`).
    feedforward : str
        ``"dynamic"`` (the allocation carried the planned motion's inertial
        load) or ``"static"``.
    qpos : (N, nq) ndarray or None
        MuJoCo's whole configuration at every row (the vehicle's pose included).
    mocap : (N, 7) ndarray or None
        The tool's target at every row: position [m], quaternion ``(w, x, y, z)``.
    scene : Scene or None
        The plant's model and the library's frames on it
        (:class:`~dualarm_alloc.sim.scene.Scene`): with ``qpos``, what
        :meth:`frames`, :meth:`render` and :meth:`write_bag` pose the robot from.
    """

    t: FloatArray
    drift: FloatArray
    drift_angle: FloatArray
    w_e: FloatArray
    f_e: FloatArray
    w_e_audit: FloatArray
    w_d: FloatArray
    w_d_estimate: FloatArray
    tau: FloatArray
    tau_pd: FloatArray
    q: FloatArray
    slip: FloatArray | None
    u: FloatArray | None
    realtime_factor: float
    loop_cost: float
    method: str
    routes: dict[str, int] = field(default_factory=dict)
    feedforward: str = "static"
    qd: FloatArray | None = None
    qpos: FloatArray | None = None
    mocap: FloatArray | None = None
    scene: Scene | None = None

    def posed(self) -> tuple[Scene, FloatArray, FloatArray]:
        """The scene, ``qpos`` and ``mocap``, or an InputError if this run has none."""
        if self.scene is None or self.qpos is None or self.mocap is None:
            raise InputError("result", "this SimResult has no recorded poses (qpos, scene)")
        return self.scene, self.qpos, self.mocap

    def frames(self) -> dict[str, FloatArray]:
        """The poses of the vehicle, B, O, E and the tool's target at every row.

        ``{name: (N, 7)}``: position [m] and quaternion ``(w, x, y, z)`` in the
        world (:data:`~dualarm_alloc.sim.scene.FRAMES`).
        """
        scene, qpos, mocap = self.posed()
        return scene.frames(qpos, mocap)

    def render(
        self,
        path: str | Path,
        *,
        fps: float = 25.0,
        size: tuple[int, int] = (640, 480),
        progress: bool | Callable[[int, int], None] = True,
    ) -> Path:
        """Render the run offscreen to a video (``.mp4``, ``.webm``, ...) or a ``.gif``.

        See :func:`dualarm_alloc.sim.video.render`, which this calls.
        """
        from .video import render

        return render(self, path, fps=fps, size=size, progress=progress)

    def write_bag(self, path: str | Path, **options: Any) -> Path:
        """Write the run as a rosbag2 (MCAP storage): see :func:`dualarm_alloc.ros.write_bag`."""
        from ..ros import write_bag

        return write_bag(self, path, **options)


class _Record:
    """A simulation's record: a row of each :class:`SimResult` series every few steps."""

    def __init__(
        self, N: int, dim: int, n: int, m: int | None, dt: float = 0.0, nq: int = 0
    ) -> None:
        self.N, self.r, self.dt = N, 0, dt
        self.qpos, self.mocap = np.empty((N, nq)), np.empty((N, 7))
        self.t, self.drift, self.drift_angle, self.slip = (np.zeros(N) for _ in range(4))
        self.w_e, self.f_e, self.w_d, self.w_d_estimate = (np.empty((N, dim)) for _ in range(4))
        self.tau, self.tau_pd, self.q, self.qd = (np.empty((N, n)) for _ in range(4))
        self.u = None if m is None else np.empty((N, m))
        self.k = np.zeros(N, dtype=np.int64)  # the control step of each row

    def add(
        self,
        t: float,
        drift: tuple[float, float],
        measured: tuple[FloatArray, float | None],
        f_e: FloatArray,
        w_d: FloatArray,
        w_told: FloatArray,
        tau: FloatArray,
        tau_pd: FloatArray,
        q: FloatArray,
        u: FloatArray | None,
        pose: tuple[FloatArray, FloatArray, FloatArray] | None = None,
        qd: FloatArray | None = None,
    ) -> None:
        """One row; ``tau`` is the torque applied (the allocation's and the PD's).

        ``pose`` is MuJoCo's ``qpos`` and the target's ``mocap_pos`` and ``mocap_quat``.
        """
        r = self.r
        if pose is not None:
            self.qpos[r], self.mocap[r, :3], self.mocap[r, 3:] = pose
        if qd is not None:
            self.qd[r] = qd
        self.k[r] = round(t / self.dt) if self.dt else 0
        self.t[r], (self.drift[r], self.drift_angle[r]) = t, drift
        self.w_e[r], slip = measured
        if slip is not None:
            self.slip[r] = slip
        self.f_e[r], self.w_d[r], self.w_d_estimate[r] = f_e, w_d, w_told
        self.tau[r], self.tau_pd[r], self.q[r] = tau, tau_pd, q
        if self.u is not None and u is not None:
            self.u[r] = u
        self.r = r + 1

    def result(
        self,
        robot: Robot,
        friction: bool,
        simulated: float,
        wall: float,
        stepping: float,
        method: str,
        routes: dict[str, int],
        reference: Reference | None = None,
        scene: Scene | None = None,
    ) -> SimResult:
        """The rows written, as a :class:`SimResult`, with the audit of every torque applied.

        ``simulated`` and ``wall`` are the simulated and the wall-clock time,
        ``stepping`` the wall-clock time in MuJoCo's ``mj_step`` [s]; the
        ``reference``'s planned loads (the dynamic feedforward) make the audit
        the dynamic one.
        """
        from ..batch import audit_batch

        r = self.r
        t0 = perf_counter()
        loaded = reference is not None and reference.t_in is not None
        dynamic = reference is not None and reference.dynamic
        loads = None
        if loaded:
            assert reference is not None and reference.t_in is not None  # for mypy
            assert reference.wrench_b is not None
            ks = self.k[:r]
            loads = (reference.t_in[ks], reference.wrench_b[ks])
        w_e_audit = audit_batch(robot, self.q[:r], self.tau[:r], self.w_d[:r], loads)[0]
        wall += perf_counter() - t0  # the audit is part of the run's cost
        return SimResult(
            t=self.t[:r],
            drift=self.drift[:r],
            drift_angle=self.drift_angle[:r],
            w_e=self.w_e[:r],
            f_e=self.f_e[:r],
            w_e_audit=w_e_audit,
            w_d=self.w_d[:r],
            w_d_estimate=self.w_d_estimate[:r],
            tau=self.tau[:r],
            tau_pd=self.tau_pd[:r],
            q=self.q[:r],
            slip=self.slip[:r] if friction else None,
            u=None if self.u is None else self.u[:r],
            realtime_factor=simulated / wall if wall > 0 else math.inf,
            loop_cost=wall / stepping if stepping > 0 else math.inf,
            method=method,
            routes=routes,
            feedforward="dynamic" if dynamic else "static",
            qd=self.qd[:r],
            qpos=self.qpos[:r] if scene is not None else None,
            mocap=self.mocap[:r] if scene is not None else None,
            scene=scene,
        )
