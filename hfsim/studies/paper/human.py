"""The paper report's section "How human is the pilot": `hfsim identify` of the study's pilot.

The study's own (discrete) pilot is identified at the Table 1 medians and as the Table 2 pilot,
and beside it the two continuous families at their defaults and the Table 1 medians, each by one
flight of the compensatory pitch disturbance task (:mod:`hfsim.studies.identify`); every number
is set against the crossover-model acceptance ranges of T6 (docs/pilots.md), with their sources.
The numbers are also written to ``report/human.json``. About four identification flights: the
section's cost is what they fly (docs/guide/paper.md).
"""

from __future__ import annotations

import html
import math
from pathlib import Path

__all__ = ["ACCEPTANCE", "HUMAN_JSON", "identify_pilots", "human_section"]

HUMAN_JSON = "human.json"
"""``report/human.json``: the section's identifications (read by nothing else)."""

ACCEPTANCE = {
    "effective_delay_s": (0.2, 0.4, "s", "McRuer & Jex (1967), the crossover model's effective delay tau_e "
                          "for compensatory attitude tracking"),
    "crossover_frequency_rad_s": (1.5, 4.0, "rad/s", "McRuer & Jex (1967), the crossover frequency of the same "
                                  "tasks"),
    "phase_margin_deg": (30.0, 70.0, "deg", "hfsim's acceptance range (issue 21, T6), bracketing the 45 deg the "
                         "phase-margin gain rule aims at"),
    "linear_fraction": (0.7, 1.0, "1", "hfsim's acceptance range (issue 21, T6): at least 70 % of the pilot's "
                        "output power at the forcing frequencies"),
}
"""T6's ranges: field -> (low, high, unit, source)."""

_COLUMNS = (("crossover_frequency_rad_s", "w_c [rad/s]", "{:.2f}"), ("phase_margin_deg", "PM [deg]", "{:.1f}"),
            ("gain_margin_db", "GM [dB]", "{:.1f}"), ("phase_crossover_rad_s", "w_180 [rad/s]", "{:.2f}"),
            ("effective_delay_s", "tau_e [s]", "{:.3f}"), ("pilot_effective_delay_s", "pilot delay [s]", "{:.3f}"),
            ("linear_fraction", "linear fraction", "{:.2f}"), ("scan_spectral_radius", "scan rho", "{:.2f}"))


def identify_pilots(campaign_config, report_dir: Path | None = None) -> list[dict[str, object]]:
    """The section's identifications: the campaign's pilot at the Table 1 medians and as the
    Table 2 pilot, and the crossover and precision families at the medians (one flight each).
    With `report_dir`, each Bode figure is saved there as ``pilot_bode_<row>.png``."""
    from ...factors import table2_baseline
    from ...pilots import settings_from_mapping
    from ..identify.one import identify_one
    from ..identify.run import median_factors

    own = settings_from_mapping(campaign_config.pilot, field="pilot")
    own_model = getattr(own, "model", "discrete")
    medians = median_factors(campaign_config.factors)
    rows = [("medians", f"{own_model} (the study's), Table 1 medians", own, medians),
            ("table2", f"{own_model} (the study's), the Table 2 pilot", own, table2_baseline())]
    for model in ("crossover", "precision"):
        if model != own_model:
            rows.append((model, f"{model} at its defaults, Table 1 medians",
                         settings_from_mapping({"model": model}, field="pilot"), medians))
    out = []
    for key, label, settings, factors in rows:
        model = getattr(settings, "model", "discrete")
        summary = identify_one(campaign_config, settings, model, dict(factors), report_dir, analytic=False,
                               figure=report_dir is not None, figure_name=f"pilot_bode_{key}.png")
        out.append({"row": key, "pilot": label, **summary})
    return out


def _cell_class(field: str, value) -> str:
    """``num``, and ``differ`` (the report's mark) where a value falls outside T6's range."""
    if field not in ACCEPTANCE:
        return " class='num'"
    low, high, _, _ = ACCEPTANCE[field]
    inside = value is not None and math.isfinite(value) and low <= value <= high
    return " class='num'" if inside else " class='num differ'"


def human_section(campaign_config, report_dir: Path, number: int) -> str:
    """The section's HTML (heading numbered `number`); writes report_dir/human.json and the Bode
    figures of its rows."""
    from ...files import json_safe, write_json_atomic

    rows = identify_pilots(campaign_config, report_dir)
    write_json_atomic(json_safe({"acceptance": {k: {"low": v[0], "high": v[1], "unit": v[2], "source": v[3]}
                                                for k, v in ACCEPTANCE.items()},
                                 "pilots": rows}), report_dir / HUMAN_JSON)
    head = "".join(f"<th>{html.escape(title)}</th>" for _, title, _ in _COLUMNS)
    body = []
    for r in rows:
        cells = []
        for field, _, fmt in _COLUMNS:
            v = r.get(field)
            text = "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)
            if r.get("diverged"):
                text = "diverged" if field == "crossover_frequency_rad_s" else "-"
            cells.append(f"<td{_cell_class(field, v)}>{text}</td>")
        body.append(f"<tr><td>{html.escape(r['pilot'])}</td>{''.join(cells)}</tr>")
    ranges = "".join(
        f"<td>{low:g} - {high:g}</td>" if (low, high) != (0.7, 1.0) else "<td>&ge; 0.7</td>"
        for low, high in (ACCEPTANCE.get(f, (math.nan, math.nan))[:2] for f, _, _ in _COLUMNS)
    ).replace("<td>nan - nan</td>", "<td></td>")
    body.append(f"<tr><td><b>T6's acceptance range</b></td>{ranges}</tr>")
    sources = "".join(f"<li><code>{html.escape(k)}</code> {v[0]:g}-{v[1]:g} {html.escape(v[2])}: "
                      f"{html.escape(v[3])}</li>" for k, v in ACCEPTANCE.items())
    figures = "".join(f"<figure><img src='pilot_bode_{r['row']}.png' alt='Bode plot of {html.escape(r['pilot'])}'>"
                      f"<figcaption>{html.escape(r['pilot'])}: L, Yp and Yc at the forcing bins.</figcaption></figure>"
                      for r in rows if (report_dir / f"pilot_bode_{r['row']}.png").is_file())
    return (f"<h2>{number}. How human is the pilot</h2>"
            "<p>Each pilot flies <code>hfsim identify</code>'s compensatory pitch disturbance task (altitude term off, "
            "a sum of 10 sines added to the hand, an 80 s window after a 20 s run-in; docs/pilots.md), and its "
            "pilot-plus-aircraft loop is estimated at the forcing bins: crossover w_c, phase and gain margins, the "
            "phase crossover w_180, the loop's effective delay tau_e (a fit of w_c e^(-tau_e s)/s near crossover), "
            "the pilot's own delay and the linear fraction; the discrete pilot's scan rho is the exact spectral "
            "radius of its sampled loop per scan cycle (above 1 it grows). A value outside T6's range is marked. "
            "The study's findings rest on the first two rows; the continuous families are the human-like "
            "comparison (the robustness study's <code>pilot_crossover</code> and <code>pilot_precision</code> "
            "variants).</p>"
            f"<table><thead><tr><th>pilot</th>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
            f"<p>Sources of the ranges:</p><ul>{sources}</ul>"
            "<p>Also written as <code>report/human.json</code>.</p>"
            f"<details><summary>Bode figures (click to open)</summary>{figures}</details>")
