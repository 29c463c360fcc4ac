"""test/mutation-equivalents.txt stays in step with the code it excuses.

A listed mutant is never run (tools/mutate.py), so a wrong key hides a real one without a trace:
an unpinned C key matches every line with that text (seven such keys once hid mutants the suites
kill, at lines the reason was not about), and a key whose line is gone, or a Python name whose
function is gone, silently excuses nothing or, later, something else.
"""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(TOP / "tools"))
import mutate  # noqa: E402

EQUIVALENTS = mutate.load_equivalents()
C_KEYS = sorted(k for k in EQUIVALENTS if len(k) == 3)
PY_KEYS = sorted(k for k in EQUIVALENTS if len(k) == 2)


def _lines_with(path: Path, text: str) -> list[int]:
    return [n for n, line in enumerate(path.read_text().splitlines(), 1) if line.strip() == text]


@pytest.mark.parametrize("key", C_KEYS, ids=lambda k: f"{k[0]}:{k[1][:30]}->{k[2][:30]}")
def test_a_c_entry_names_exactly_the_line_it_excuses(key: tuple[str, str, str]) -> None:
    # Invariant: a pinned entry's line (`path:LINE`) holds its original text; an unpinned one's text
    # is on exactly one line of the file (on more, pin one entry per line the reason holds for).
    where, was, _ = key
    path, _, line = where.partition(":")
    hits = _lines_with(TOP / path, was)
    assert hits, f"{where}: no line reads {was!r} any more (stale entry)"
    if line:
        assert int(line) in hits, f"{where}: line {line} does not read {was!r} (it is on {hits})"
    else:
        assert len(hits) == 1, f"{path}: {was!r} is on lines {hits}: pin the entry (`{path}:LINE`)"


def _functions(path: str) -> set[str]:
    """mutmut's names for a module's functions: `x_f` for a function, `xǁCǁm` for a method."""
    tree = ast.parse((TOP / path).read_text())
    out = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            out.add(f"x_{node.name}")
        elif isinstance(node, ast.ClassDef):
            out |= {f"xǁ{node.name}ǁ{m.name}" for m in node.body if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))}
    return out


@pytest.mark.parametrize("key", PY_KEYS, ids=lambda k: k[1])
def test_a_python_entry_names_a_function_of_its_target(key: tuple[str, str]) -> None:
    # Invariant: a listed mutmut name belongs to its target's module and to a function that still
    # exists there (a renamed or removed function's names would excuse nothing, or a new function's).
    target, name = key
    path = mutate.PY_TARGETS[target]
    module = path.removesuffix(".py").replace("/", ".")
    m = re.fullmatch(re.escape(module) + r"\.(.+)__mutmut_\d+", name)
    assert m, f"{target}: {name} is not a mutant name of {module}"
    assert m.group(1) in _functions(path), f"{target}: {name}: {path} has no function {m.group(1)}"


def test_a_pinned_key_is_told_from_the_same_change_on_another_line() -> None:
    # Invariant (the check above relies on it): mutate.py looks a mutant up by `path:LINE` and by
    # the bare path, so a pinned entry excuses its own line only.
    pinned = [k for k in C_KEYS if ":" in k[0]]
    assert pinned, "no pinned entry to check the lookup with"
    where, was, now = pinned[0]
    path, _, line = where.partition(":")
    assert (where, was, now) in EQUIVALENTS and (path, was, now) not in EQUIVALENTS
