"""Rewrite docs/reference/config.md from the key table of the readers (hfsim.config_keys).

    python scripts/config_doc.py
"""

from pathlib import Path

from hfsim.config_doc import config_markdown

PAGE = Path(__file__).resolve().parent.parent / "docs" / "reference" / "config.md"

if __name__ == "__main__":
    PAGE.write_text(config_markdown(), encoding="utf-8")
    print(f"wrote {PAGE}")
