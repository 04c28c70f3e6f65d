"""Rewrite docs/guide/flags.md from the parsers and hfsim.cli_args.SIZE_LIMITS.

    python scripts/flags_doc.py
"""

from pathlib import Path

from hfsim.flags_doc import flags_markdown

if __name__ == "__main__":
    page = Path(__file__).resolve().parent.parent / "docs" / "guide" / "flags.md"
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(flags_markdown(), encoding="utf-8")
    print(f"wrote {page}")
