"""The report of a robustness study: ``DIR/report/index.html``, self-contained (inline style, no
scripts, no links outside its folder), beside the PNG figures it shows; built from the study's
result (the files of ``DIR``) only.

:func:`copy_report` copies the finished page and its figures into another folder (`hfsim paper`'s
report folder), so that a page there can link to it and stay self-contained.
"""

from __future__ import annotations

import html
import math
import shutil
from pathlib import Path

from ...factors import FACTORS, FACTOR_NAMES
from ...files import INDEX_HTML, write_text_atomic
from ...plots import save
from ..report_style import report_style
from ..findings import FINDINGS
from .findings import paired_fpis
from .plots import plot_numerical_check, plot_rank_heatmap, plot_swings

__all__ = ["HEATMAP_PNG", "SWINGS_PNG", "copy_report", "write_robustness_report"]

HEATMAP_PNG = "rank_heatmap.png"
SWINGS_PNG = "tornado_swings.png"

_STYLE = report_style(max_width="75em", table_font=".88em", cell_padding=".5em", extra=(
    ".yes { color: #11703a; font-weight: 600; }\n"
    ".partly { color: #8a6d00; font-weight: 600; } .no { color: #a2410a; font-weight: 600; }\n"
    "code { background: #f5f5f5; padding: 0 .2em; } li { margin: .3em 0; }\n"
))

_PHYSICS = {
    "pitch_observation_error_rad": "a constant pitch observation error is held by the attitude loop as a standing pitch "
    "offset, which a proportional altitude loop answers only with a standing altitude error",
    "elevator_motor_error_deg": "a constant elevator motor error is cancelled by a standing pitch error, and so again by a standing "
    "altitude error",
    "reaction_time_s": "the printed law multiplies the 'integral' term by T_RT, so T_RT sets the loop gain "
    "Kp + Ki T_RT and with it the size of the standing offsets; as a pure delay it only slows the loop",
    "dwell_time_s": "it sets how often the pilot looks: the loop's dynamics, not the standing offsets, until a long "
    "dwell makes the sampled loop oscillate",
    "altitude_threshold_m": "it acts through the moment the pilot first notices the error (a discrete detection); "
    "where errors stay large it barely matters, where the pilot would otherwise hold the error small it sets how "
    "large the error grows before each correction",
    "altitude_observation_error_m": "it shifts the perceived altitude by a few metres, small against the offsets "
    "that e_theta and e_de cause",
}


def _e(text: object) -> str:
    return html.escape(str(text))


def _verdict(v: str) -> str:
    return f'<td class="{_e(v)}">{_e(v)}</td>' if v in ("yes", "partly", "no") else f"<td>{_e(v)}</td>"


def _table(head: list[str], rows: list[list[str]]) -> str:
    """`rows` hold finished cells (``<td>...</td>``)."""
    h = "".join(f"<th>{_e(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _na(findings, key: str) -> str:
    """The variants whose verdict on a finding is n/a, and why."""
    rows = findings[findings[f"agrees_{key}"] == "n/a"]
    departed = "the tornado's baseline flight departed"
    return "; ".join(f"{r.variant}: {r.not_judged if isinstance(r.not_judged, str) and r.not_judged else departed}"
                     for r in rows.itertuples())


def _fragile(findings, vf, key: str) -> str:
    """The numerical checks whose verdict on a finding differs from the variant they check."""
    verdict = dict(zip(findings["variant"], findings[f"agrees_{key}"].astype(str)))
    out = [f"{v.name} says {verdict[v.name]}, {v.numerical_check_of} {verdict[v.numerical_check_of]}"
           for v in vf.variants if v.is_check and verdict.get(v.name) != verdict.get(v.numerical_check_of)]
    return "; ".join(out)


def _figure(name: str, caption: str, report_dir: Path) -> str:
    if not (report_dir / name).is_file():
        return f"<p><em>(figure {_e(name)} was not made)</em></p>"
    return f'<figure><img src="{_e(name)}" alt="{_e(caption)}"><figcaption>{_e(caption)}</figcaption></figure>'


def _pct(x) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * float(x):.1f} %"


def write_robustness_report(result, report_dir: str | Path) -> Path:
    """Write ``index.html`` and its figures into `report_dir` from a
    :class:`~.study.RobustnessResult`; return the page's path."""
    report = Path(report_dir)
    report.mkdir(parents=True, exist_ok=True)
    vf, findings, ranks, across, checks = result.variants, result.findings, result.ranks, result.across, result.checks
    names = list(vf.names)
    check_names = set(result.check_names)
    readings = [v for v in vf.variants if not v.is_check]
    save(plot_rank_heatmap(ranks, names, checks=check_names), report / HEATMAP_PNG, dpi=110)
    save(plot_swings(ranks, names), report / SWINGS_PNG, dpi=110)
    check_figures = {}
    for row in checks.to_dict(orient="records") if len(checks) else []:
        pairs = paired_fpis(result.out_dir / "variants" / row["variant"], result.out_dir / "variants" / row["reference"])
        png = f"check_{row['variant']}.png"
        save(plot_numerical_check(pairs, name=row["variant"], reference=row["reference"], fpm_m=row["fpm_m"],
                                  reference_fpm_m=row["reference_fpm_m"]), report / png, dpi=110)
        check_figures[row["variant"]] = png

    s = result.settings
    parts = [
        "<h1>hfsim robustness: which findings hold across the readings of the paper</h1>",
        ("<p>The paper leaves much unspecified: the reference trajectory's shape and size, the gains, what the errors "
        "mean, whether the K<sub>i</sub>&middot;T<sub>RT</sub> term is an integral. hfsim chose defensible readings; "
        f"this study repeats the whole study under {len(readings)} readings ({len(vf.variants)} variants with "
        f"{len(check_names)} numerical check{'s' if len(check_names) != 1 else ''}), each a complete small study on "
        f"its own datasets: a Monte Carlo campaign of {_e(s.get('runs'))} runs of the Table 1 population, the "
        f"Table 2 tornado, the analysis (FPM at each variant's own median FPI), and validation campaigns of "
        f"{_e(s.get('validation_runs'))} runs inside the paper's box and inside the oblique region found. "
        f"Variants file: <code>{_e(Path(str(s.get('variants_file', ''))).name)}</code>.</p>"),
    ]

    parts.append("<h2>1. The readings</h2>")
    rows = []
    for v in vf.variants:
        kind = f"numerical check of {v.numerical_check_of}" if v.is_check else "reading"
        rows.append([f"<td><b>{_e(v.name)}</b></td>", f"<td>{_e(v.description)}</td>", f"<td>{_e(v.settings_text())}</td>",
                     f"<td>{_e(kind)}</td>"])
    parts.append(_table(["variant", "what it reads differently", "settings", "kind"], rows))

    parts.append("<h2>2. Findings by variant (findings.csv)</h2>")
    head = ["variant", "departed", "KDE top 3 (significant, by score)", "tornado order", "from-data top 3",
            "good ratio: oblique", "good ratio: paper's box"] + [f.title for f in FINDINGS]
    rows = []
    for r in findings.to_dict(orient="records"):
        cells = [f"<td><b>{_e(r['variant'])}</b></td>", f'<td class="num">{_pct(r["departed_fraction"])}</td>',
                 f"<td>{_e(r['kde_top3'])}</td>", f"<td>{_e(r['tornado_order'])}</td>",
                 f"<td>{_e(r['gsa_top3'])}" + (f" ({_e(r['gsa_method'])})" if r["gsa_method"] != "n/a" else "") + "</td>",
                 f'<td class="num">{_pct(r["good_ratio_oblique"])}</td>',
                 f'<td class="num">{_pct(r["good_ratio_paper"])}</td>']
        cells += [_verdict(str(r[f.column])) for f in FINDINGS]
        rows.append(cells)
    parts.append(_table(head, rows))
    parts.append("<p>Ties: in the tornado, swings within 1 m of the largest of their group (or, with noise errors, "
                 "within the 95 % half-width of either swing) are joined by <code>=</code>; in the KDE ranking, "
                 "factors whose bootstrap rank intervals overlap. The KDE top three shows only the factors significant "
                 "after Holm's adjustment, and a factor tied with the third.</p>")
    unjudged = [r for r in findings.to_dict(orient="records") if r["not_judged"]]
    if unjudged:
        parts.append("<p><b>Not labelled</b> (the KDE, top-three and paper's-box findings are n/a; the tornado and "
                     "from-data ones are judged): " + "; ".join(f"{_e(r['variant'])}: {_e(r['not_judged'])}"
                                                              for r in unjudged) + ".</p>")
    parts.append(_figure(HEATMAP_PNG, "Rank of each factor by variant, by the tornado, the KDE ranking and the "
                         "from-data indices (1 = most influential).", report))
    parts.append(_figure(SWINGS_PNG, "Tornado swing of each factor by variant.", report))

    parts.append("<h2>3. Which findings are robust, which depend on a reading</h2>")
    why_of = {v.name: v.why for v in vf.variants}
    robust, depends = [], []
    for a in across.to_dict(orient="records"):
        text = (f"<b>{_e(a['title'])}</b> (paper: {_e(a['paper'])}): the default says "
                f"<span class=\"{_e(a['reference'])}\">{_e(a['reference'])}</span>; "
                f"yes in {a['yes']}, partly in {a['partly']}, no in {a['no']} of {a['readings']} readings"
                + (f" (n/a in {a['n/a']}: {_e(_na(findings, a['finding']))})" if a["n/a"] else ""))
        fragile = _fragile(findings, vf, a["finding"])
        if fragile:
            text += (f"; <b>numerically fragile</b>: {_e(fragile)} (the verdict is within the default's numerical "
                     "noise)")
        if a["robustness"] == "robust":
            robust.append(f"<li>{text}: <b>robust</b>, every reading agrees.</li>")
        else:
            reasons = []
            for item in [x for x in str(a["differ"]).split(", ") if x]:
                name = item.split(" (")[0]
                reasons.append(f"<li><b>{_e(item)}</b>: {_e(why_of.get(name, '')) or '(no reason given in the variants file)'}</li>")
            depends.append(f"<li>{text}: <b>{_e(a['robustness'])}</b>. It moves with:<ul>{''.join(reasons)}</ul></li>")
    parts.append("<h3>Robust</h3>" + ("<ul>" + "".join(robust) + "</ul>" if robust else "<p>None of the paper's "
                 "findings is judged the same way under every reading.</p>"))
    parts.append("<h3>Depend on a reading</h3>" + ("<ul>" + "".join(depends) + "</ul>" if depends else
                 "<p>None: every finding is judged the same way under every reading.</p>"))
    parts.append("<p><i>Robust</i>: every reading gives the default's verdict; <i>mostly robust</i>: at least two "
                 "thirds of the readings do; otherwise it <i>depends on the reading</i>. Numerical checks are not "
                 "readings and are left out of the count.</p>")

    parts.append("<h2>4. Each factor's rank across the readings</h2>")
    rows = []
    reading_names = [v.name for v in readings]
    for n in FACTOR_NAMES:
        cells = [f"<td>{_e(FACTORS[n].symbol)}</td>"]
        for method in ("tornado", "kde", "gsa"):
            part = ranks[(ranks["method"] == method) & (ranks["factor"] == n) & ranks["variant"].isin(reading_names)]
            if part.empty:
                cells.append("<td>n/a</td>")
                continue
            ref = part[part["variant"] == (reading_names[0] if "default" not in reading_names else "default")]
            lo, hi = int(part["rank"].min()), int(part["rank"].max())
            own = f"{int(ref['rank'].iloc[0])}" if len(ref) else "n/a"
            extra = ""
            if method == "kde":
                extra = f"; significant in {int(part['significant'].astype(bool).sum())} of {len(part)}"
            cells.append(f"<td>{own} (from {lo} to {hi}{extra})</td>")
        cells.append(f"<td>{_e(_PHYSICS.get(n, ''))}</td>")
        rows.append(cells)
    parts.append(_table(["factor", "tornado rank: default (range)", "KDE rank: default (range)",
                         "from-data rank: default (range)", "the default model's physics"], rows))

    parts.append("<h2>5. Numerical checks</h2>")
    if not len(checks):
        parts.append("<p>The variants file names no numerical check.</p>")
    else:
        rows = [[f"<td>{_e(r['variant'])}</td>", f"<td>{_e(r['reference'])}</td>", f"<td>{_e(r['settings'])}</td>",
                 f'<td class="num">{r["median_abs_dfpi_m"]:.3g}</td>', f'<td class="num">{r["p95_abs_dfpi_m"]:.3g}</td>',
                 f'<td class="num">{r["max_abs_dfpi_m"]:.3g}</td>', f'<td class="num">{r["status_changed"]}</td>',
                 f'<td class="num">{r["class_changed"]} of {r["runs"]}</td>',
                 f'<td class="num">{r["fpm_m"] - r["reference_fpm_m"]:+.3g}</td>',
                 f'<td class="num">{r["tornado_max_abs_dfpi_m"]:.3g}</td>',
                 f"<td>{'none' if r['findings_same'] else _e(r['findings_changed'])}</td>"]
                for r in checks.to_dict(orient="records")]
        parts.append(_table(["check", "of", "settings", "median |ΔFPI| [m]", "95th percentile [m]", "largest [m]",
                             "runs changing status", "runs changing class", "ΔFPM [m]", "tornado: largest |ΔFPI| [m]",
                             "findings that change"], rows))
        parts.append("<p>Each check flies the same pilots (the same factors and seeds, run by run) as the variant it "
                     "checks. If the run-by-run differences do not shrink as the step does, they are not an "
                     "integration error that vanishes with the step, but the sensitivity of an event-driven pilot "
                     "to when its events land; a finding that a check changes is within the numerical noise of "
                     "the variant it checks.</p>")
    for r in checks.to_dict(orient="records") if len(checks) else []:
        verdict = ("the findings are the same" if r["findings_same"]
                   else f"findings that change: {_e(r['findings_changed'])}")
        parts.append(
            f"<p><b>{_e(r['variant'])}</b> ({_e(r['settings'])}) against <b>{_e(r['reference'])}</b>, on the same "
            f"{r['runs']} pilots: |&Delta;FPI| median {r['median_abs_dfpi_m']:.3g} m, 95th percentile "
            f"{r['p95_abs_dfpi_m']:.3g} m, largest {r['max_abs_dfpi_m']:.3g} m (median relative "
            f"{100 * r['median_rel_dfpi']:.2g} %); {r['status_changed']} runs change status (ok/departed), "
            f"{r['class_changed']} change class (good/poor, each at its own FPM: {r['fpm_m']:.3f} m against "
            f"{r['reference_fpm_m']:.3f} m; {r['class_changed_at_reference_fpm']} at the reference's FPM); the "
            f"tornado's 13 points move by at most {r['tornado_max_abs_dfpi_m']:.3g} m, its ranking "
            f"{'is the same' if r['tornado_same_ranking'] else 'changes'}. {verdict.capitalize()}"
            + (f" ({_e(r['reference'])}'s findings are numerically converged)." if r["findings_same"] else ".")
            + "</p>")
        parts.append(_figure(check_figures.get(r["variant"], ""), f"FPI differences of {r['variant']} against "
                             f"{r['reference']}, run by run.", report))

    parts.append("<h2>6. How each finding is judged</h2><ul>")
    for f in FINDINGS:
        parts.append(f"<li><b>{_e(f.title)}</b> (paper: {_e(f.paper)}; column <code>{_e(f.column)}</code>): "
                     f"{_e(f.rule)}.</li>")
    parts.append("</ul>")

    parts.append("<h2>7. Settings and times</h2>")
    rows = [[f"<td>{_e(k)}</td>", f"<td>{_e(v)}</td>"] for k, v in s.items()]
    rows += [[f"<td>wall time of {_e(k)} [s]</td>", f'<td class="num">{v:.1f}</td>'] for k, v in result.seconds.items()]
    parts.append(_table(["setting", "value"], rows))
    parts.append("<p>Every variant's folder (<code>variants/&lt;name&gt;/</code> beside this report's folder) is laid "
                 "out as <code>hfsim paper</code>'s: <code>campaign/</code>, <code>tornado/</code>, "
                 "<code>analysis/</code>, <code>validation/</code>; <code>hfsim analyze</code>, <code>hfsim campaign "
                 "status</code> and <code>hfsim fly --from</code> work on its datasets.</p>")

    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>hfsim robustness report</title><style>{_STYLE}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    return write_text_atomic(page, report / INDEX_HTML)


def copy_report(report_dir: str | Path, target_dir: str | Path) -> Path:
    """Copy a robustness report (``index.html`` and the images beside it) into `target_dir`;
    return the copied page. A page in the parent of `target_dir` can link to it as
    ``<target_dir name>/index.html`` and stay self-contained."""
    source, target = Path(report_dir), Path(target_dir)
    target.mkdir(parents=True, exist_ok=True)
    for path in source.iterdir():
        if path.suffix in (".html", ".png"):
            shutil.copyfile(path, target / path.name)
    return target / INDEX_HTML
