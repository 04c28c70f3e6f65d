"""Write tests/golden/paper.json: every number of `hfsim paper`'s report on its defaults.

    python scripts/paper_golden.py [DIR]

runs (or resumes: finished stages are reused) ``hfsim paper --out DIR`` (default
/tmp/paper-golden) on its defaults, then writes `golden_numbers(DIR)` to tests/golden/paper.json,
which `tests/test_paper_golden.py` compares exactly. Regenerate it only for a change that moves
the numbers on purpose, and list in the commit what moved (`git diff tests/golden/paper.json`).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from hfsim.studies.paper.report import golden_numbers

GOLDEN = Path(__file__).resolve().parents[1] / "tests" / "golden" / "paper.json"


def main(argv: list[str]) -> int:
    out = Path(argv[0] if argv else "/tmp/paper-golden")
    subprocess.run([sys.executable, "-m", "hfsim", "paper", "--out", str(out), "--quiet"], check=True)
    GOLDEN.write_text(json.dumps(golden_numbers(out), indent=1) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
