"""The thesis figures of a run, drawn with matplotlib from a shoal.Run.

Fleet scenes: trajectories (the paths of every agent with the food and the predator's path),
snapshots (thesis figures 6.30-6.51: the fleet by mode at six instants on shared, equal-aspect
axes), modes over time and distances over time. Single-agent tracking scenes (s6.1): the path
against its reference (figure 6.1), the tracking errors (6.2-6.4) and the inputs (6.5-6.7).
Every function takes an optional Axes (or Figure) and returns the Figure.
"""
from __future__ import annotations

import os
from typing import Iterable, List, Optional

import numpy as np

from .run import MODE_NAMES, Run

#: Mode colours, the same as the video and the gnuplot figures.
MODE_COLORS = {0: "#1f6fc4", 1: "#f08a00", 2: "#808080"}
FOOD_COLOR, PREDATOR_COLOR, REFERENCE_COLOR = "#2ca02c", "#d62728", "#d62728"


def _plt():
    import matplotlib.pyplot as plt
    return plt


def _end_time(run: Run) -> float:
    return float(run.metrics["t"].max()) if len(run.metrics) else float(run.parameters.get("scene.duration", 1.0))


def trajectories(run: Run, ax=None, max_agents: int = 2000):
    """Every agent's path (up to max_agents of them), start points, food and predator path."""
    plt = _plt()
    fig = ax.figure if ax is not None else plt.figure(figsize=(8, 8))
    ax = ax or fig.add_subplot()
    a = run.agents
    ids = np.unique(a["id"].to_numpy())[:max_agents]
    for i in ids:
        p = a[a["id"] == i]
        ax.plot(p["x"], p["y"], lw=0.8, color=MODE_COLORS[0], alpha=0.6)
    first = a[a["t"] == a["t"].min()]
    ax.plot(first["x"], first["y"], "o", ms=3, color="black", label="start")
    if run.predator is not None:
        ax.plot(run.predator["x"], run.predator["y"], "-", lw=1.5, color=PREDATOR_COLOR, label="predator")
    _food(run, ax)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{run.parameters.get('scene.name', '')}: trajectories")
    ax.legend(loc="best")
    return fig


def _food(run: Run, ax):
    if run.parameters.get("navigation.enabled", True):
        ax.plot([run.parameters.get("food.x", 0)], [run.parameters.get("food.y", 0)], "s", ms=8, color=FOOD_COLOR,
                label="food")


def snapshots(run: Run, times: Optional[Iterable[float]] = None, panels: int = 6):
    """The fleet by mode at `panels` instants (or at `times`, s) on shared, equal-aspect axes."""
    plt = _plt()
    ft = run.frame_times
    if times is None:
        idx = np.unique(np.round(np.linspace(0, len(ft) - 1, min(panels, len(ft)))).astype(int))
    else:
        idx = np.unique([int(np.argmin(np.abs(ft - t))) for t in times])
    cols = min(3, len(idx))
    rows = (len(idx) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 5 * rows), sharex=True, sharey=True, squeeze=False)
    frames = [run.frame(int(k)) for k in idx]
    present = sorted({int(m) for f in frames for m in np.unique(f["mode"])})
    for ax, f, k in zip(axes.flat, frames, idx):
        for m in present:
            g = f[f["mode"] == m]
            if len(g):
                ax.quiver(g["x"], g["y"], np.cos(g["theta"]), np.sin(g["theta"]), color=MODE_COLORS.get(m, "m"),
                          angles="xy", scale_units="xy", scale=0.5 / max(run.parameters.get("navigation.spacing", 4), 1e-9),
                          width=0.004)
        if run.predator is not None:
            p = run.predator.iloc[int(np.argmin(np.abs(run.predator["t"].to_numpy() - ft[k])))]
            ax.plot([p["x"]], [p["y"]], "D", color=PREDATOR_COLOR, ms=8)
            r_p = run.parameters.get("navigation.r_p", 12.0)
            for ring, style in ((1, "-"), (2, "--")):
                ax.add_patch(plt.Circle((p["x"], p["y"]), ring * r_p, fill=False, ls=style, color=PREDATOR_COLOR))
        _food(run, ax)
        ax.set_title(f"t = {ft[k]:.1f} s")
        ax.set_aspect("equal", adjustable="box")  # shared axes: one scale for every panel
    for ax in axes.flat[len(idx):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    # One legend for the figure: every mode present in any panel, the predator, the food.
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], marker=">", ls="", color=MODE_COLORS[m], label=MODE_NAMES.get(m, str(m))) for m in present]
    if run.predator is not None:
        handles.append(Line2D([], [], marker="D", ls="", color=PREDATOR_COLOR, label="predator (r_p, 2 r_p)"))
    if run.parameters.get("navigation.enabled", True):
        handles.append(Line2D([], [], marker="s", ls="", color=FOOD_COLOR, label="food"))
    fig.suptitle(f"{run.parameters.get('scene.name', '')}: fleet snapshots")
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=len(handles), frameon=False)
    return fig


def modes(run: Run, ax=None):
    """Agents foraging, evading and captured over time (metrics.csv)."""
    plt = _plt()
    fig = ax.figure if ax is not None else plt.figure(figsize=(9, 4))
    ax = ax or fig.add_subplot()
    m = run.metrics
    for k, col in ((0, "forage"), (1, "evade"), (2, "captured")):
        ax.plot(m["t"], m[col], color=MODE_COLORS[k], lw=2, label=MODE_NAMES[k])
    ax.set_xlim(0, _end_time(run))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("agents")
    ax.set_title(f"{run.parameters.get('scene.name', '')}: modes over time")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    return fig


def distances(run: Run, ax=None):
    """Centroid to food, minimum pair distance and nearest agent to the predator over time."""
    plt = _plt()
    fig = ax.figure if ax is not None else plt.figure(figsize=(9, 4))
    ax = ax or fig.add_subplot()
    m = run.metrics
    ax.plot(m["t"], m["centroid_food_dist"], lw=2, label="centroid to food")
    ax.plot(m["t"], m["min_pair_dist"], lw=2, label="minimum pair distance")
    if run.predator is not None and "min_predator_dist" in m:
        ax.plot(m["t"], m["min_predator_dist"], lw=2, color=PREDATOR_COLOR, label="nearest agent to predator")
        ax.axhline(run.parameters.get("navigation.r_p", 12.0), color=PREDATOR_COLOR, ls="--", lw=1, label="r_p")
    ax.axhline(run.parameters.get("metrics.safety_distance", 1.0), color="black", ls=":", lw=1, label="safety distance")
    ax.set_xlim(0, _end_time(run))
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    ax.set_title(f"{run.parameters.get('scene.name', '')}: distances")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    return fig


def tracking(run: Run):
    """Single-agent scenes: path against reference, chained-form errors and inputs (figs 6.1-6.7)."""
    plt = _plt()
    a = run.agents
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    ax = axes[0, 0]
    for i in np.unique(a["id"])[:8]:
        p = a[a["id"] == i]
        ax.plot(p["x"], p["y"], lw=2, color=MODE_COLORS[0], label="agent" if i == 0 else None)
        ax.plot(p["xd"], p["yd"], lw=2, ls="--", color=REFERENCE_COLOR, label="reference" if i == 0 else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="trajectory and reference")
    ax.legend()
    end = _end_time(run)
    for ax, cols, ylabel in ((axes[0, 1], ("zx", "zy"), "error [m]"), (axes[1, 0], ("ztheta",), "error [rad]")):
        for c in cols:
            for i in np.unique(a["id"])[:8]:
                p = a[a["id"] == i]
                ax.plot(p["t"], p[c], lw=1.5, label=c if i == 0 else None)
        ax.set(xlabel="t [s]", ylabel=ylabel, xlim=(0, end), title="tracking errors")
        ax.legend()
    ax = axes[1, 1]
    p = a[a["id"] == a["id"].min()]
    ax.plot(p["t"], p["u1"], lw=2, label="u1 [m/s]")
    ax.plot(p["t"], p["vd"], lw=2, ls="--", label="v_d [m/s]")
    ax.plot(p["t"], p["u2"], lw=2, label="u2 [rad/s]")
    ax.plot(p["t"], p["wd"], lw=2, ls="--", label="w_d [rad/s]")
    ax.set(xlabel="t [s]", title="inputs against the reference", xlim=(0, end))
    ax.legend()
    fig.suptitle(run.parameters.get("scene.name", ""))
    fig.tight_layout()
    return fig


def thesis_figures(run: Run, out_dir: str) -> List[str]:
    """Draws every figure that fits the run into out_dir as PNG; returns the files written."""
    plt = _plt()
    os.makedirs(out_dir, exist_ok=True)
    if run.single_agent_scene:
        figs = {"tracking": tracking(run)}
    else:
        figs = {"modes": modes(run), "distances": distances(run)}
        if run.trajectory_file is not None:
            figs["snapshots"] = snapshots(run)
            figs["trajectories"] = trajectories(run)
    written = []
    for name, fig in figs.items():
        path = os.path.join(out_dir, f"py_{name}.png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
