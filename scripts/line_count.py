"""The package's size at git revisions: all lines and code lines of the ``.py`` files under ``grasp_affordance/``
and ``hrl/``. A code line holds a token that is not a comment and lies outside any docstring (module, class,
function, or the attribute docstrings the configs carry).

Usage: ``python scripts/line_count.py REV [REV ...]`` from the repository root, one line per revision.
"""

from __future__ import annotations

import ast
import io
import subprocess
import sys
import tokenize

PACKAGES = ("grasp_affordance", "hrl")
SKIPPED = frozenset(
    {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER}
)


def docstring_lines(tree: ast.AST) -> set[int]:
    """Line numbers of every string statement (docstrings, attribute docstrings included)."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        for stmt in body if isinstance(body, list) else []:  # a lambda's body is one expression
            if (
                isinstance(stmt, ast.Expr)
                and isinstance(stmt.value, ast.Constant)
                and isinstance(stmt.value.value, str)
            ):
                lines.update(range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1))
    return lines


def code_lines(source: str) -> int:
    """Lines of ``source`` that hold code."""
    docs = docstring_lines(ast.parse(source))
    lines: set[int] = set()
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type not in SKIPPED:
            lines.update(n for n in range(token.start[0], token.end[0] + 1) if n not in docs)
    return len(lines)


def count(rev: str) -> dict[str, tuple[int, int]]:
    """``package -> (all lines, code lines)`` at ``rev``."""
    names = subprocess.run(
        ["git", "ls-tree", "-r", "--name-only", rev, *PACKAGES], capture_output=True, text=True, check=True
    ).stdout.split()
    out = dict.fromkeys(PACKAGES, (0, 0))
    for name in names:
        if name.endswith(".py"):
            source = subprocess.run(
                ["git", "show", f"{rev}:{name}"], capture_output=True, text=True, check=True
            ).stdout
            total, code = out[name.split("/")[0]]
            out[name.split("/")[0]] = (total + len(source.splitlines()), code + code_lines(source))
    return out


def main(revs: list[str]) -> int:
    if not revs:
        print("usage: python scripts/line_count.py REV [REV ...]", file=sys.stderr)
        return 2
    for rev in revs:
        try:
            counts = count(rev)
        except subprocess.CalledProcessError:
            print(f"line_count: error: {rev!r} is not a revision of this repository", file=sys.stderr)
            return 2
        parts = ", ".join(f"{p} {t} lines ({c} code)" for p, (t, c) in counts.items())
        total = sum(t for t, _ in counts.values())
        code = sum(c for _, c in counts.values())
        print(f"{rev}: {parts}; total {total} lines ({code} code)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
