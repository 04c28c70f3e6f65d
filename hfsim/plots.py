"""Figures of flights: one flight's trajectory, and a sample of flights against the reference.

Every figure function of hfsim returns a ``matplotlib.figure.Figure`` built without pyplot (so it
needs no display and never changes a notebook's backend), and takes ``ax=`` where it has one
panel; :func:`save` writes one to a file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["plot_flight", "plot_trajectories", "save"]


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    """Write a figure to `path` (PNG by its suffix) and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def _phase_lines(ax, times_s: Mapping[str, float]) -> None:
    for label, t in times_s.items():
        ax.axvline(t, color="0.6", lw=0.8, ls=":")
        ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -10),
                    textcoords="offset points", fontsize=8, color="0.35")


def plot_flight(
    trajectory: Mapping[str, np.ndarray],
    events: Sequence[tuple] = (),
    *,
    title: str = "",
    phases_s: Mapping[str, float] | None = None,
    reference_label: str = "reference",
    error_label: str = "altitude error [m]",
):
    """Altitude against the reference, the altitude error, and the elevator with the pilot's
    actions. `trajectory` has time_s, altitude_m, reference_altitude_m, elevator_deg and
    pilot_elevator_command_deg; `events` are (time_s, kind, indicator, value) tuples."""
    from matplotlib.figure import Figure

    t = np.asarray(trajectory["time_s"])
    h = np.asarray(trajectory["altitude_m"])
    ref = np.asarray(trajectory["reference_altitude_m"])
    fig = Figure(figsize=(9, 8), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True, height_ratios=[2, 1, 1.4])
    ax = axes[0]
    ax.plot(t, ref, color="k", lw=1.2, ls="--", label=reference_label)
    ax.plot(t, h, color="C0", lw=1.4, label="aircraft")
    ax.set_ylabel("altitude [m]")
    ax.legend(loc="upper left", fontsize=9)
    if title:
        ax.set_title(title, fontsize=10)
    axes[1].plot(t, h - ref, color="C3", lw=1.0)
    axes[1].axhline(0.0, color="k", lw=0.6)
    axes[1].set_ylabel(error_label)
    ax = axes[2]
    ax.plot(t, trajectory["elevator_deg"], color="C2", lw=1.0, label="elevator deflection")
    ax.step(t, trajectory["pilot_elevator_command_deg"], where="post", color="C1", lw=1.0,
            label="pilot (autopilot before B) command")
    actions = [(e[0], e[3]) for e in events if e[1] == "action"]
    if actions:
        at, av = zip(*actions)
        ax.plot(at, av, ls="none", marker="|", ms=8, color="C1", label="pilot actions")
    ax.set_ylabel("elevator [deg]\n(+ trailing edge down)")
    ax.set_xlabel("time since A [s]")
    ax.legend(loc="lower right", fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
        if phases_s:
            _phase_lines(a, phases_s)
    return fig


def plot_trajectories(
    trajectories: Sequence[Mapping[str, np.ndarray]],
    labels: Sequence[str],
    *,
    ax=None,
    title: str = "",
    phases_s: Mapping[str, float] | None = None,
):
    """Several flights' altitude against the common reference (the paper's Fig 2)."""
    from matplotlib.figure import Figure

    if ax is None:
        ax = Figure(figsize=(9, 4.5), layout="constrained").add_subplot()
    fig = ax.figure
    for i, (tr, label) in enumerate(zip(trajectories, labels)):
        ax.plot(tr["time_s"], tr["altitude_m"], lw=1.0, color=f"C{i % 10}", label=label)
    if trajectories:
        ax.plot(trajectories[0]["time_s"], trajectories[0]["reference_altitude_m"], color="k",
                lw=1.6, ls="--", label="reference")
    ax.set_xlabel("time since A [s]")
    ax.set_ylabel("altitude [m]")
    ax.grid(alpha=0.3)
    if phases_s:
        _phase_lines(ax, phases_s)
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    if title:
        ax.set_title(title, fontsize=10)
    return fig
