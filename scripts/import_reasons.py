"""Write the one-line reason above each run of function-level imports of hfsim/ that has none
(the reasons by module kind: a CLI module keeps `hfsim --help` light, ...); a module with no
known reason is listed for a person to decide. See scripts/hoist_imports.py."""
import ast
from pathlib import Path
CLI = "# on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)"
R = {
 "hfsim/sim.py": "# on use: JSBSim loads only where a flight is built",
 "hfsim/aircraft.py": "# on use: JSBSim loads only where a flight is built",
 "hfsim/campaign/config.py": "# on use: reading a dataset's config needs neither the scenario files nor JSBSim",
 "hfsim/campaign/executors.py": "# on use: dask is optional (the dask extra)",
 "hfsim/design.py": "# on use: scipy.stats takes a second to import",
 "hfsim/factors.py": "# on use: reading a config loads no scipy (tests/test_architecture.py)",
 "hfsim/files.py": "# on use: --help and reading a config load no pandas or pyarrow",
 "hfsim/seeds.py": "# on use: `hfsim --help` loads no numpy",
 "hfsim/pilots/__init__.py": "# on use: only the campaign's pilot family is loaded",
 "hfsim/studies/paper/__init__.py": "# on use: the package's lazy export",
 "hfsim/studies/gsa/indices.py": "# optional: scikit-learn brings threadpoolctl",
 "hfsim/studies/core.py": "# on use: dask and the executors load only when a verb flies",
}
for p in sorted(Path("hfsim").rglob("*.py")):
    key = str(p)
    reason = R.get(key) or (CLI if key.endswith("cli.py") or key == "hfsim/studies/validation.py" else None)
    src = p.read_text(); lines = src.splitlines(keepends=True)
    tree = ast.parse(src)
    runs = []  # first line numbers of runs of function-level imports
    def block_walk(node, f):
        for field in ("body", "orelse", "finalbody"):
            block = getattr(node, field, None)
            if not isinstance(block, list):
                continue
            prev_import = False
            for st in block:
                is_imp = isinstance(st, (ast.Import, ast.ImportFrom))
                if is_imp and f and not prev_import:
                    runs.append(st)
                prev_import = is_imp
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.ExceptHandler):
                block_walk(ch, f)
            else:
                block_walk(ch, f or isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef)))
    block_walk(tree, False)
    if not runs:
        continue
    if reason is None:
        print("NO REASON", p, [r.lineno for r in runs]); continue
    inserts = []
    for st in runs:
        first = st.lineno - 1
        if "#" in lines[first] or "#" in lines[first - 1]:
            continue
        indent = lines[first][: st.col_offset]
        inserts.append((first, indent + reason + "\n"))
    for first, text in sorted(inserts, reverse=True):
        lines.insert(first, text)
    p.write_text("".join(lines))
    print(p, len(inserts))
