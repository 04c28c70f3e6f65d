"""The rules of the house (docs/architecture.md), checked on the source and on a real start-up.

* ``hfsim.analysis`` reads datasets and nothing else: no module of it imports the campaign, the
  flight, the simulation or JSBSim, at any level (function-level imports included);
* the package has no import cycle, function-level imports included (a package's ``__init__``
  re-exporting its own children is not a cycle);
* ``hfsim --help`` and every ``hfsim VERB --help`` load none of the heavy packages.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "hfsim"
HEAVY = ("scipy", "pandas", "pyarrow", "matplotlib", "sklearn", "jsbsim", "dask", "distributed")
VERBS = ("fly", "campaign", "tornado", "analyze", "validate", "paper", "study", "gsa", "boundary", "reliability", "robustness")


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if package else parts)] = (path, package)
    return out


MODULES = _modules()


def _imports(name: str) -> set[str]:
    """Every hfsim module or outside package `name` imports, anywhere in its source."""
    path, package = MODULES[name]
    here = name.split(".") if package else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(here[: len(here) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in MODULES else base)
    return found


def test_analysis_imports_neither_the_campaign_nor_the_flight_nor_jsbsim():
    forbidden = ("hfsim.campaign", "hfsim.flight", "hfsim.sim", "hfsim.aircraft", "hfsim.studies", "jsbsim")
    bad = [(m, t) for m in MODULES if m == "hfsim.analysis" or m.startswith("hfsim.analysis.")
           for t in _imports(m) if any(t == f or t.startswith(f + ".") for f in forbidden)]
    assert not bad, bad


def test_the_package_has_no_import_cycle():
    graph = {m: {t for t in _imports(m) if t in MODULES and t != m} for m in MODULES}
    # a package importing its own children (re-exports) is not a cycle
    for m, (_, package) in MODULES.items():
        if package:
            graph[m] = {t for t in graph[m] if not t.startswith(m + ".")}
    cycles, state, stack = [], {}, []

    def visit(v):
        state[v] = 1
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                cycles.append(stack[stack.index(w):] + [w])
            elif w not in state:
                visit(w)
        stack.pop()
        state[v] = 2

    for v in sorted(graph):
        if v not in state:
            visit(v)
    assert not cycles, cycles


@pytest.mark.slow
@pytest.mark.parametrize("verb", ("", *VERBS))
def test_help_loads_no_heavy_package(verb):
    args = [sys.executable, "-X", "importtime", "-m", "hfsim", *([verb] if verb else []), "--help"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = set()
    for line in proc.stderr.splitlines():
        if line.startswith("import time:"):
            loaded.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_reading_a_campaign_config_loads_no_scipy():
    """The config is read before the workers start; scipy waits for the design, which overlaps
    the workers' start-up (the check of a population's extreme quantiles is in the stdlib)."""
    code = (
        "import sys\n"
        "from hfsim.campaign.config import load_campaign\n"
        "config = load_campaign('paper')\n"
        "print(sorted(m for m in ('scipy', 'pandas', 'jsbsim') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"


def test_the_population_check_quantiles_are_the_designs():
    from hfsim.factors import _extreme_quantiles, table1_population

    for spec in table1_population().values():
        q = _extreme_quantiles(spec)
        assert q == pytest.approx([float(v) for v in spec.ppf([1e-9, 1.0 - 1e-9])], rel=1e-9, abs=1e-12)
