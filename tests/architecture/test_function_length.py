"""No function in ``addon/prismlab`` is longer than 80 lines (its ``def`` to its last line, decorators and
docstring included), read with ``ast``: a longer one fails, naming the file, the line and its length."""
from __future__ import annotations

import ast
from pathlib import Path

import prismlab

PACKAGE = Path(prismlab.__file__).parent
MAX_LINES = 80


def long_functions(source: str, filename: str, limit: int = MAX_LINES) -> list[str]:
    """``file:line: name is N lines`` for every function (nested and methods too) longer than ``limit``."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            length = node.end_lineno - first + 1
            if length > limit:
                found.append(f"{filename}:{first}: {node.name} is {length} lines")
    return found


def test_no_function_is_longer_than_80_lines():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += long_functions(path.read_text(encoding="utf-8"), str(path.relative_to(PACKAGE.parent)))
    assert not found, "functions over 80 lines:\n" + "\n".join(found)


def test_a_long_function_is_found_and_named():
    body = "".join(f"    x{i} = {i}\n" for i in range(79))
    assert long_functions(f"def short():\n{body}", "m.py") == []  # 80 lines: at the limit
    text = f"class C:\n    @staticmethod\n    def long():\n    {body.replace(chr(10), chr(10) + '    ')}    return 0\n"
    assert long_functions(text, "m.py") == ["m.py:2: long is 82 lines"]
