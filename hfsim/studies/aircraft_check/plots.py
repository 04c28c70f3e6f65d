"""The figure of `hfsim aircraft check`: the open-loop elevator steps (a Figure built without pyplot)."""

from __future__ import annotations

__all__ = ["plot_steps"]


def plot_steps(steps, title: str = ""):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 7.0))
    panels = (("alpha_deg", "alpha change [deg]"), ("pitch_rate_deg_s", "pitch rate [deg/s]"),
              ("nz_g", "load factor change [g]"), ("pitch_deg", "pitch change [deg]"))
    axes = [fig.add_subplot(2, 2, i + 1) for i in range(len(panels))]
    for step in steps:
        before = step.time_s < 0.0
        label = f"hand {step.step_deg:+g} deg ({'nose down' if step.step_deg > 0 else 'nose up'})"
        for ax, (name, ylabel) in zip(axes, panels):
            y = getattr(step, name)
            ax.plot(step.time_s, y - y[before].mean(), label=label)
            ax.set_ylabel(ylabel)
    for ax in axes:
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("time from the step [s]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{title}: open-loop elevator steps, SAS on")
    fig.tight_layout()
    return fig
