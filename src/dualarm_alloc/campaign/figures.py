"""A campaign's figures: the capability map, the Monte Carlo Fig. 7, the speed map.

Both take the DataFrame of :func:`~dualarm_alloc.campaign.read_results` and
return a Matplotlib figure (written to ``path`` when given).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ExtraNotInstalled, InputError

__all__ = ["capability_map", "fig7_bands", "speed_map"]

#: Units of the columns the figures label.
UNITS = {
    "vehicle_dx": "m",
    "vehicle_dy": "m",
    "current_direction": "rad",
    "current_speed": "m/s",
    "tau_max": "N·m",
    "thrust_max": "N",
    "size_factor": "",
    "s_r_force_peak": "N",
    "s_r_moment_peak": "N·m",
    "added_tau_peak": "N·m",
    "added_tau_mean": "N·m",
    "tau_peak": "N·m",
    "task_duration": "s",
    "drift_peak": "m",
    "contact_error_peak": "N",
}


def _plt() -> Any:
    try:
        import matplotlib
    except ImportError as exc:
        raise ExtraNotInstalled("campaign figures", "matplotlib", "figures") from exc
    import sys

    if "matplotlib.pyplot" not in sys.modules:  # a script: no display; a notebook keeps its own
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(name: str) -> str:
    unit = UNITS.get(name, "")
    return f"{name} [{unit}]" if unit else name


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (half-way between them, a unit cell for one)."""
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate(([2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]))


def _one(df: Any, column: str, value: Any, what: str) -> Any:
    """``df`` restricted to ``column == value``; with ``value`` None the column must be single."""
    if value is None:
        values = sorted(df[column].dropna().unique())
        if len(values) > 1:
            raise InputError(column, f"the campaign has several {what} {values}: choose one")
        return df
    out = df[df[column] == value]
    if out.empty:
        raise InputError(column, f"no rows with {column} = {value!r}")
    return out


def capability_map(
    df: Any,
    *,
    x: str = "vehicle_dx",
    y: str = "vehicle_dy",
    facet: str | None = "current_direction",
    tau_max: float | None = None,
    method: str | None = None,
    value: str = "s_r_force_peak",
    path: str | Path | None = None,
    dpi: int = 110,
) -> Any:
    """Where the arms compensate the current within their limits, and what they leave.

    One panel per value of ``facet`` (for instance the current's direction),
    one cell per ``(x, y)`` (for instance the vehicle's position): its colour
    is the largest ``value`` (the platform force left for the vehicle,
    ``|s_r|``) over the cell's rows (seeds), a hatched cell is one that is not
    *capable* at every step of every seed (compensated and within the torque
    limit), a grey cell is out of the arms' reach.

    Parameters
    ----------
    df : pandas.DataFrame
        A ``"scenario"`` campaign's rows.
    x, y, facet : str
        The columns of the axes and of the panels (``facet=None``: one panel).
    tau_max, method : optional
        The torque limit and method to draw; needed when the campaign has several.
    value : str
        The metric of the colour.
    path : str or Path, optional
        Write the figure there (PNG).
    """
    plt = _plt()
    for column in (x, y, value) + ((facet,) if facet else ()):
        if column not in df.columns:
            raise InputError("df", f"no column {column!r} in the campaign's rows")
    df = _one(_one(df, "tau_max", tau_max, "torque limits"), "method", method, "methods")
    panels = sorted(df[facet].dropna().unique()) if facet else [None]
    xs, ys = np.sort(df[x].unique()), np.sort(df[y].unique())
    ex, ey = _edges(xs), _edges(ys)
    cols = min(len(panels), 4)
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.2 * cols + 1.8, 3.2 * rows + 0.4), squeeze=False, sharex=True,
        sharey=True, layout="constrained",
    )  # fmt: skip
    ok = df["status"] == "ok"
    vmax = float(np.nanmax(df.loc[ok, value])) if ok.any() else 1.0
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")
    mesh = None
    for ax, panel in zip(axes.flat, panels, strict=False):
        sub = df if panel is None else df[df[facet] == panel]
        grid = np.full((ys.size, xs.size), np.nan)
        capable = np.zeros_like(grid, dtype=bool)
        for (yv, xv), cell in sub.groupby([y, x]):
            i, j = int(np.searchsorted(ys, yv)), int(np.searchsorted(xs, xv))
            good = cell[cell["status"] == "ok"]
            if len(good) == len(cell) and len(good):
                grid[i, j] = good[value].max()
                capable[i, j] = bool((good["capable_fraction"] >= 1.0).all())
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(grid), cmap=cmap, vmin=0, vmax=vmax)
        for i in range(ys.size):
            for j in range(xs.size):
                if np.isfinite(grid[i, j]) and not capable[i, j]:
                    ax.add_patch(
                        plt.Rectangle(
                            (ex[j], ey[i]), ex[j + 1] - ex[j], ey[i + 1] - ey[i],
                            fill=False, hatch="///", edgecolor="white", linewidth=0,
                        )
                    )  # fmt: skip
        title = "" if panel is None else f"{facet} = {panel:.3g} {UNITS.get(str(facet), '')}"
        ax.set_title(title, fontsize=9)
        if UNITS.get(x) == UNITS.get(y) == "m":
            ax.set_aspect("equal")
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(_label(x))
    for ax in axes[:, 0]:
        ax.set_ylabel(_label(y))
    m = df["method"].iloc[0]
    lim = df["tau_max"].iloc[0]
    fig.suptitle(
        f"Capability of {m} within {lim:g} N·m: colour the largest {value} over the task;\n"
        "hatched: not compensated within the limit at every step; grey: out of reach",
        fontsize=9,
    )
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, label=_label(value), shrink=0.9)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def fig7_bands(
    df: Any,
    *,
    methods: tuple[str, ...] = ("paper", "exact", "qp"),
    band: tuple[float, float] = (5.0, 95.0),
    path: str | Path | None = None,
    dpi: int = 110,
) -> Any:
    """The paper's Fig. 7 over many current seeds: added torque against size, as bands.

    For each method, the median over seeds of the largest and of the mean
    added torque (against the task torque alone) at each size factor, with the
    ``band`` percentiles shaded and the extremes dotted.

    Parameters
    ----------
    df : pandas.DataFrame
        A ``"scenario"`` campaign's rows over ``size_factor`` and ``seed``.
    methods : tuple of str
        The methods to draw, those present.
    band : (float, float)
        Lower and upper percentiles of the shaded band.
    path : str or Path, optional
        Write the figure there (PNG).
    """
    plt = _plt()
    for column in ("size_factor", "seed", "added_tau_peak", "added_tau_mean"):
        if column not in df.columns:
            raise InputError("df", f"no column {column!r} in the campaign's rows")
    df = df[df["status"] == "ok"]
    present = [m for m in methods if m in set(df["method"])]
    if not present:
        raise InputError("methods", f"none of {methods} in the campaign's rows")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, metric, what in zip(
        axes, ("added_tau_peak", "added_tau_mean"), ("largest", "mean"), strict=True
    ):
        for m in present:
            sub = df[df["method"] == m]
            stats = sub.groupby("size_factor")[metric]
            f = np.array(sorted(sub["size_factor"].unique()))
            med = stats.median().reindex(f).to_numpy()
            lo = stats.quantile(band[0] / 100).reindex(f).to_numpy()
            hi = stats.quantile(band[1] / 100).reindex(f).to_numpy()
            (line,) = ax.plot(f, med, marker="o", label=f"{m} (median of {sub['seed'].nunique()})")
            ax.fill_between(f, lo, hi, color=line.get_color(), alpha=0.25, linewidth=0)
            ax.plot(f, stats.min().reindex(f), ":", color=line.get_color(), linewidth=0.8)
            ax.plot(f, stats.max().reindex(f), ":", color=line.get_color(), linewidth=0.8)
        ax.set_xlabel("size factor")
        ax.set_ylabel(f"{what} added torque [N·m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(
        f"Fig. 7 over current seeds: median, {band[0]:g}-{band[1]:g} % band, extremes dotted",
        fontsize=10,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def speed_map(
    df: Any,
    *,
    values: tuple[str, ...] = ("drift_peak", "contact_error_peak"),
    method: str | None = None,
    path: str | Path | None = None,
    dpi: int = 110,
) -> Any:
    """Where the static allocation stops being enough: speed x current, static against dynamic.

    A ``"simulate"`` campaign over ``task_duration`` (the speed is the paper's
    10 s over it), ``current_speed`` and ``feedforward``: one row of panels per
    metric in ``values``, one panel per feedforward, a cell per (speed,
    current) coloured by the metric's largest value over the cell's rows (a
    shared logarithmic scale per metric, so that the two feedforwards compare).
    """
    plt = _plt()
    from matplotlib.colors import LogNorm

    for column in ("task_duration", "current_speed", "feedforward", *values):
        if column not in df.columns:
            raise InputError("df", f"no column {column!r} in the campaign's rows")
    df = _one(df, "method", method, "methods")
    df = df[df["status"] == "ok"] if "status" in df.columns else df
    if df.empty:
        raise InputError("df", "no row has metrics (every point failed)")
    feeds = [f for f in ("dynamic", "static") if f in set(df["feedforward"])]
    speeds = np.sort((10.0 / df["task_duration"].astype(float)).unique())
    currents = np.sort(df["current_speed"].astype(float).unique())
    fig, axes = plt.subplots(len(values), len(feeds), figsize=(4.2 * len(feeds) + 1.2,
                             3.4 * len(values)), squeeze=False)  # fmt: skip
    for r, value in enumerate(values):
        grids = {}
        for f in feeds:
            sub = df[df["feedforward"] == f]
            g = np.full((currents.size, speeds.size), np.nan)
            for i, c in enumerate(currents):
                for j, sp in enumerate(speeds):
                    cell = sub[np.isclose(sub["current_speed"], c)
                               & np.isclose(10.0 / sub["task_duration"], sp)][value]  # fmt: skip
                    if len(cell):
                        g[i, j] = float(cell.max())
            grids[f] = g
        finite = np.concatenate([g[np.isfinite(g) & (g > 0)] for g in grids.values()])
        norm = LogNorm(vmin=float(finite.min()), vmax=float(finite.max())) if finite.size else None
        for c_, f in enumerate(feeds):
            ax = axes[r, c_]
            im = ax.pcolormesh(np.arange(speeds.size + 1), np.arange(currents.size + 1),
                               grids[f], norm=norm, cmap="viridis")  # fmt: skip
            ax.set_xticks(np.arange(speeds.size) + 0.5, [f"{s:g}x" for s in speeds])
            ax.set_yticks(np.arange(currents.size) + 0.5, [f"{c:g}" for c in currents])
            ax.set_xlabel("speed (x the paper's)")
            ax.set_ylabel(_label("current_speed"))
            ax.set_title(f"{f} feedforward: {value}")
            fig.colorbar(im, ax=ax, label=_label(value))
    fig.suptitle("Where the static allocation stops being enough")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
