"""The stylesheet of the studies' HTML reports (``hfsim paper``, ``hfsim robustness``): one base,
with each report's widths and its own classes."""

from __future__ import annotations

from string import Template

__all__ = ["report_style"]

_BASE = Template("""
body { font-family: system-ui, -apple-system, Segoe UI, Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: $max_width; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; border-bottom: 1px solid #ddd; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: $table_font; display: block; overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: .3em $cell_padding; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: .9em; color: #555; } """)


def report_style(*, max_width: str, table_font: str, cell_padding: str, extra: str) -> str:
    """The base stylesheet (page width `max_width`, table font size `table_font`, horizontal cell
    padding `cell_padding`, CSS lengths), followed by the report's own rules `extra`."""
    return _BASE.substitute(max_width=max_width, table_font=table_font, cell_padding=cell_padding) + extra
