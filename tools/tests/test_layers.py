"""The import direction: host_tools never imports hil, and docs/architecture.md's graph is the real one.

Static scan (ast) of every module, so an import inside a function or a test counts too.
Each module belongs to one box of the graph (BOXES); the edges between boxes that the
code has must be exactly the `A --> B` lines of the mermaid block in docs/architecture.md.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]
DOC = TOP / "docs" / "architecture.md"

# box -> the modules in it (a name covers its submodules; the longest match wins)
BOXES = {
    "link": ("host_tools.link",),
    "model": ("host_tools", "host_tools.config", "host_tools.kinematics", "host_tools.estimation",
              "host_tools.trajectory", "host_tools.tension", "host_tools.tension_kernel", "host_tools.planner",
              "host_tools.controller",
              "host_tools.workspace", "host_tools.bench"),
    "session": ("host_tools.session",),
    "loop": ("host_tools.loop",),
    "operator": ("host_tools.operator", "host_tools.__main__", "host_tools.cli", "host_tools.calibration"),
    "plant": ("hil.plant",),
    "virtual_rig": ("hil.sim_process", "hil.virtual_rig", "hil.virtual_rig_kernel", "hil.rig"),
    "scenarios": ("hil", "hil.scenarios", "hil.__main__", "hil.campaign", "hil.rig_generator", "hil.serve",
                  "hil.truth"),
    "link_tools": ("hil.link_peer", "hil.link_bench"),
}
PACKAGES = {"host_tools", "hil"}          # these names alone cover only the package's __init__


def box_of(module: str) -> str | None:
    best, best_len = None, -1
    for box, names in BOXES.items():
        for name in names:
            covers = module == name or (name not in PACKAGES and module.startswith(name + "."))
            if covers and len(name) > best_len:
                best, best_len = box, len(name)
    return best


def module_name(path: Path) -> str:
    parts = list(path.relative_to(TOP).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> list[str]:
    """Absolute names of every module the file imports (relative imports resolved)."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                out.append(".".join(base + ([node.module] if node.module else [])))
            else:
                out.append(node.module or "")
    return out


def sources(package: str, with_tests: bool) -> list[Path]:
    return sorted(p for p in (TOP / package).rglob("*.py")
                  if with_tests or not ({"tests"} & set(p.relative_to(TOP).parts) or p.name == "conftest.py"))


def test_host_tools_imports_nothing_of_hil() -> None:
    # Invariant: the production host code (and its tests) never depends on the harness; catches
    # `import hil...` anywhere in host_tools, even inside a function.
    bad = [(str(p.relative_to(TOP)), name) for p in sources("host_tools", with_tests=True)
           for name in imports(p) if name == "hil" or name.startswith("hil.")]
    assert not bad, bad
    # The issue's own check, as a text search over every file (not only .py).
    pattern = re.compile(r"^\s*(from|import) hil", re.M)
    hits = [str(p.relative_to(TOP)) for p in (TOP / "host_tools").rglob("*")
            if p.is_file() and p.suffix not in (".pyc",) and pattern.search(p.read_text(errors="replace"))]
    assert not hits, hits


def test_architecture_graph_is_the_real_one() -> None:
    # Invariant: docs/architecture.md's dependency graph has exactly the edges the code has
    # between its boxes, and every module sits in a box; catches a new import across layers
    # (or a new module) the page does not show, and an edge the page shows that is gone.
    real: set[tuple[str, str]] = set()
    for package in PACKAGES:
        for p in sources(package, with_tests=False):
            src = box_of(module_name(p))
            assert src is not None, f"{module_name(p)}: put it in a box of tools/tests/test_layers.py and the graph"
            for name in imports(p):
                dst = box_of(name)
                if dst is not None and dst != src:
                    real.add((src, dst))
    block = re.search(r"```mermaid\n(.*?)```", DOC.read_text(), re.S)
    assert block, "docs/architecture.md has no mermaid graph"
    drawn = set(re.findall(r"^\s*(\w+)\s*-->\s*(\w+)\s*$", block.group(1), re.M))
    boxes = set(re.findall(r"^\s*(\w+)\[", block.group(1), re.M))
    assert boxes == set(BOXES), boxes ^ set(BOXES)
    assert drawn == real, {"in the code, not drawn": sorted(real - drawn), "drawn, not in the code": sorted(drawn - real)}
    assert ("model", "scenarios") not in real and not any(a in ("link", "model", "session", "loop", "operator")
                                                        and b in ("plant", "virtual_rig", "scenarios", "link_tools")
                                                        for a, b in real)
