"""Library modules import their dependencies at the top: at most 10 % of hfsim/'s import
statements sit inside functions, each with a one-line reason.

How it counts (on the AST of every ``hfsim/**/*.py``): every ``import`` and ``from ... import``
statement is one import. One at module level, including those under ``if TYPE_CHECKING:``, in a
module-level ``try:`` and ``from __future__``, is top-level; one anywhere inside a function or
method body is inside. ``importlib.import_module`` calls are not import statements and are not
counted (the verb registry and the packages' lazy ``__getattr__`` use them).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "hfsim"
MAX_INSIDE_SHARE = 0.10


def _imports() -> tuple[int, list[tuple[Path, int, bool]]]:
    """(top-level count, [(file, line, has a reason) of each import inside a function])."""
    top, inside = 0, []
    for path in sorted(ROOT.rglob("*.py")):
        lines = path.read_text(encoding="utf-8").splitlines()

        def visit(node, in_function: bool, block_reason: bool = False):
            nonlocal top
            for field in ("body", "orelse", "finalbody", "handlers"):
                block = getattr(node, field, None)
                if not isinstance(block, list):
                    continue
                reason = False
                for statement in block:
                    if isinstance(statement, (ast.Import, ast.ImportFrom)):
                        if not in_function:
                            top += 1
                            continue
                        # the reason: a comment on the import's first line, or above a run of imports
                        first = lines[statement.lineno - 1]
                        above = lines[statement.lineno - 2] if statement.lineno > 1 else ""
                        reason = reason or "#" in first or "#" in above
                        inside.append((path, statement.lineno, reason))
                    else:
                        reason = False
                        visit(statement, in_function or isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef)))

        visit(ast.parse("\n".join(lines)), False)
    return top, inside


def test_at_most_a_tenth_of_the_imports_are_inside_functions():
    top, inside = _imports()
    share = len(inside) / (top + len(inside))
    assert share <= MAX_INSIDE_SHARE, f"{len(inside)} of {top + len(inside)} imports inside functions ({share:.1%})"


def test_every_import_inside_a_function_says_why():
    _, inside = _imports()
    missing = [f"{path.relative_to(ROOT.parent)}:{line}" for path, line, reason in inside if not reason]
    assert not missing, missing
