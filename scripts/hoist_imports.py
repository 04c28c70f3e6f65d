"""Move function-level imports of hfsim/ to the top of their modules, where it is safe.

    python scripts/hoist_imports.py && python scripts/import_reasons.py

Run from the repository's root after merging code that imports inside functions; review the
diff. An import stays where it is when it sits under a ``try``, when its module is loaded by
``hfsim --help`` or by reading a campaign config and the target is not already loaded there
(tests/test_architecture.py), when its target is optional (dask) or JSBSim, or when moving it
would rebind a name. tests/test_imports.py holds the share inside functions to <= 10 %, each
with a reason (scripts/import_reasons.py writes the usual ones).
"""
import ast
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path("hfsim")
NEVER = {"dask", "distributed", "jsbsim"}  # optional, or loaded only in workers/flights
HELP_OK_THIRD = set()
CFG_OK_THIRD = {"numpy"}
STD = set(sys.stdlib_module_names)


def modname(path):
    parts = list(path.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODS = {modname(p): p for p in ROOT.rglob("*.py")}


def is_pkg(name):
    return MODS[name].name == "__init__.py"


def resolve(name, node):
    """The absolute module of an import node in module `name` (a list of targets)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    here = name.split(".") if is_pkg(name) else name.split(".")[:-1]
    if node.level:
        base = ".".join(here[: len(here) - node.level + 1] + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    out = []
    for a in node.names:
        sub = f"{base}.{a.name}"
        out.append(sub if sub in MODS else (base + ":attr" if base in MODS and is_pkg(base) else base))
    return out


def top_imports(name):
    tree = ast.parse(MODS[name].read_text())
    found = set()
    for node in tree.body:
        nodes = [node]
        if isinstance(node, ast.If):  # TYPE_CHECKING: not at run time
            continue
        if isinstance(node, ast.Try):
            nodes = node.body
        for n in nodes:
            if isinstance(n, (ast.Import, ast.ImportFrom)):
                for t in resolve(name, n):
                    found.add(t.split(":")[0])
    return found


def closure(roots):
    seen, todo = set(), list(roots)
    while todo:
        m = todo.pop()
        if m in seen or m not in MODS:
            continue
        seen.add(m)
        # a submodule import loads its parent packages
        parts = m.split(".")
        for i in range(1, len(parts)):
            todo.append(".".join(parts[:i]))
        todo.extend(t for t in top_imports(m) if t.startswith("hfsim"))
    return seen


def _command_modules():
    """hfsim.cli's COMMAND_MODULES (every verb's module, loaded by ``hfsim --help``), read from its AST."""
    tree = ast.parse(MODS["hfsim.cli"].read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "COMMAND_MODULES" for t in node.targets):
            return [e.value for e in node.value.elts]
    return []


CLI_ROOTS = ["hfsim.cli", "hfsim.__main__", "hfsim", "hfsim.flags_doc", *_command_modules()]
HELP_LIGHT = closure(CLI_ROOTS)
CFG_LIGHT = closure(["hfsim.campaign.config"])


def allowed(name, target):
    top = target.split(".")[0]
    if top in NEVER:
        return False
    light_help, light_cfg = name in HELP_LIGHT, name in CFG_LIGHT
    if not (light_help or light_cfg):
        return True
    if target.endswith(":attr"):
        return False  # a package's lazy attribute may load anything
    if top == "hfsim":
        return (not light_help or target in HELP_LIGHT) and (not light_cfg or target in CFG_LIGHT)
    if top in STD:
        return top not in {"tkinter"}
    return (not light_help or top in HELP_OK_THIRD) and (not light_cfg or top in CFG_OK_THIRD)


def bindings(node):
    out = []
    for a in node.names:
        if isinstance(node, ast.Import):
            out.append(a.asname or a.name.split(".")[0])
        else:
            out.append(a.asname or a.name)
    return out


def key(node):
    if isinstance(node, ast.Import):
        return ("import", tuple((a.name, a.asname) for a in node.names))
    return ("from", node.level, node.module, tuple((a.name, a.asname) for a in node.names))


def process(path, dry=False):
    name = modname(path)
    src = path.read_text()
    lines = src.splitlines(keepends=True)
    tree = ast.parse(src)
    top_bound = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            top_bound[node.name] = "def"
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        top_bound[n.id] = "assign"
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for b, a in zip(bindings(node), node.names):
                top_bound[b] = ("imp", key_single(node, a))
    # function-level imports (not under try, not in classes' bodies directly)
    cands = []

    def visit(node, func, in_try):
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, (ast.Import, ast.ImportFrom)) and func is not None:
                cands.append((ch, func, in_try))
            nf = ch if isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)) else func
            visit(ch, nf, in_try or isinstance(ch, ast.Try))

    visit(tree, None, False)
    # names bound differently by several function-level imports
    by_name = defaultdict(set)
    for node, func, _ in cands:
        for b, a in zip(bindings(node), node.names):
            by_name[b].add(key_single(node, a))
    moved, kept = [], []
    for node, func, in_try in cands:
        ok = not in_try
        if ok:
            ok = all(allowed(name, t) for t in resolve(name, node))
        if ok:
            args = {a.arg for a in ast.walk(func.args) if isinstance(a, ast.arg)} if hasattr(func, "args") else set()
            for b, a in zip(bindings(node), node.names):
                k = key_single(node, a)
                if len(by_name[b]) > 1 or b in args:
                    ok = False
                elif b in top_bound and top_bound[b] != ("imp", k):
                    ok = False
        # whole lines only
        if ok:
            first = lines[node.lineno - 1]
            last = lines[node.end_lineno - 1]
            if first[: node.col_offset].strip() or last[node.end_col_offset:].strip().split("#")[0].strip():
                ok = False
        # the function must keep a statement
        if ok:
            body = getattr(func, "body", None)
            if not isinstance(body, list):
                ok = False
        (moved if ok else kept).append(node)
    if not moved:
        return 0, len(kept)
    # do not empty a block
    parents = {}
    for p in ast.walk(tree):
        for f in ("body", "orelse", "finalbody", "handlers"):
            block = getattr(p, f, None)
            if isinstance(block, list):
                for st in block:
                    parents[id(st)] = block
    movedset = {id(n) for n in moved}
    final = []
    for n in moved:
        block = parents[id(n)]
        if all(id(s) in movedset for s in block):
            # keep the last one of the block in place
            if n is block[-1]:
                kept.append(n)
                continue
        final.append(n)
    moved = final
    # new top-level statements (deduplicated, skipping what is already imported at top)
    new = []
    seen = set()
    existing = {("imp", key_single(n, a)) for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))
                for a in n.names}
    for n in moved:
        for a in n.names:
            k = key_single(n, a)
            if ("imp", k) in existing or k in seen:
                continue
            seen.add(k)
            new.append(k)
    # delete lines (and a blank line left after an import block at function start)
    drop = set()
    for n in moved:
        for i in range(n.lineno - 1, n.end_lineno):
            drop.add(i)
    out = []
    for i, line in enumerate(lines):
        if i in drop:
            continue
        out.append(line)
    # a blank line left after a dropped block that opened a function body (after a docstring or ':')
    cleaned = []
    i = 0
    kept_lines = [(i, l) for i, l in enumerate(lines) if i not in drop]
    for j, (i, line) in enumerate(kept_lines):
        if not line.strip() and j > 0 and (i - 1) in drop:
            prev = kept_lines[j - 1][1].rstrip()
            if prev.split("#")[0].rstrip().endswith(":") or prev.endswith('"""'):
                continue
        cleaned.append(line)
    result = reemit("".join(cleaned), new)
    # a blank line after an import block that opened a function body
    if not dry:
        path.write_text(result)
    return len(moved), len(kept)


def key_single(node, alias):
    if isinstance(node, ast.Import):
        return ("import", alias.name, alias.asname)
    return ("from", node.level, node.module, alias.name, alias.asname)


def fmt(level, module, names):
    mod = "." * level + (module or "")
    parts = [n + (f" as {a}" if a else "") for n, a in names]
    line = f"from {mod} import {', '.join(parts)}\n"
    if len(line) > 110:
        line = f"from {mod} import (\n" + "".join(f"    {p},\n" for p in parts) + ")\n"
    return line


def group(k):
    """0 future, 1 stdlib, 2 third party, 3 absolute hfsim, 4 relative."""
    if k[0] == "import":
        top = k[1].split(".")[0]
    else:
        if k[1]:
            return 4
        top = (k[2] or "").split(".")[0]
        if top == "__future__":
            return 0
    if top == "hfsim":
        return 3
    return 1 if top in STD else 2


def reemit(src, new):
    """Add the `new` import keys to the module's top-level imports: merged into an existing
    `from M import ...` of the same module where there is one, else added; the top import block
    is re-sorted when it is plain (imports and blank lines only, no comments)."""
    tree = ast.parse(src)
    lines = src.splitlines(keepends=True)
    body = tree.body
    start = 1 if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) else 0
    block = []
    for node in body[start:]:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            block.append(node)
        else:
            break
    keys = [key_single(n, a) for n in block for a in n.names]
    existing = set(keys)
    add = [k for k in new if k not in existing]
    if not add:
        return src
    plain = bool(block)
    if plain:
        first, last = block[0].lineno - 1, block[-1].end_lineno
        region = lines[first:last]
        if any("#" in l for l in region) or any(l.strip() and not l.startswith(("import ", "from ", "    ", ")")) for l in region):
            plain = False
    if not plain:
        # after the last top-level import before the first def/class (or after the docstring)
        insert_at = 0 if not start else body[0].end_lineno
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                break
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                insert_at = node.end_lineno
        text = emit(add)
        if insert_at == (body[0].end_lineno if start else 0) and not block:
            text = "\n" + text
        return "".join(lines[:insert_at]) + text + "".join(lines[insert_at:])
    text = emit(keys + add)
    return "".join(lines[:first]) + text + "".join(lines[last:])


def emit(keys):
    groups = defaultdict(list)
    seen = set()
    for k in keys:
        if k in seen:
            continue
        seen.add(k)
        groups[group(k)].append(k)
    chunks = []
    for g in sorted(groups):
        ks = groups[g]
        plain = sorted({(k[1], k[2]) for k in ks if k[0] == "import"})
        froms = defaultdict(list)
        for k in ks:
            if k[0] == "from":
                froms[(k[1], k[2])].append((k[3], k[4]))
        text = [f"import {n}" + (f" as {a}" if a else "") + "\n" for n, a in plain]
        order = sorted(froms, key=lambda lm: (-lm[0], lm[1] or "") if g == 4 else (lm[1] or ""))
        for lm in order:
            names = sorted(set(froms[lm]), key=lambda na: (not na[0][:1].isupper() if False else 0, na[0]))
            text.append(fmt(lm[0], lm[1], names))
        chunks.append("".join(text))
    return "\n".join(chunks)


if __name__ == "__main__":
    total_m = total_k = 0
    only = sys.argv[1:]
    for p in sorted(ROOT.rglob("*.py")):
        if only and str(p) not in only:
            continue
        if p.name == "__init__.py" and modname(p) == "hfsim":
            continue
        m, k = process(p)
        total_m += m
        total_k += k
        if m or k:
            print(f"{p}: moved {m}, kept {k}")
    print("moved", total_m, "kept", total_k)

