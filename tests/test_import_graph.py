"""The package import graph: no circles between subpackages, lower floors never import higher ones.

Every ``import`` counts, including imports inside functions and under
``TYPE_CHECKING``: a lazy import still ties two packages together.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "flexiclip"

#: Floors of the pipeline, low to high, and what each may import besides itself.
#: ``rig`` sits below ``clipart`` because a ``Clipart`` holds a ``Rig``; both read SVG
#: through ``svg`` (safe parsing, view-box map), which sits with ``errors`` at the bottom,
#: beside ``examples`` (the bundled files) and ``hardware`` (device and threads).
#: ``runs`` (the run folder's names, reader, writer, staging) sits above ``export`` and
#: ``render`` and below ``metrics``, ``train`` and ``api``; ``motion``, ``guidance``,
#: ``render`` and ``export`` are held only by the no-circle test.
_BOTTOM = {"errors", "io_utils", "svg", "examples", "hardware"}
_GEOMETRY = _BOTTOM | {"rig", "clipart", "mesh", "deform"}
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "examples": set(),
    "hardware": {"errors"},
    "io_utils": {"errors"},
    "svg": {"errors"},
    "rig": {"errors", "io_utils", "svg"},
    "clipart": {"errors", "io_utils", "svg", "rig"},
    "mesh": {"errors", "io_utils", "svg", "rig", "clipart"},
    "deform": {"errors", "io_utils", "svg", "rig", "clipart", "mesh"},
    "runs": _GEOMETRY | {"render", "export"},
    "metrics": _GEOMETRY | {"render", "export", "runs"},
}


def _unit(path: Path, src: Path) -> str:
    """The subpackage (or top-level module) a source file belongs to; ``flexiclip`` for ``__init__``."""
    rel = path.relative_to(src).parts
    return rel[0].removesuffix(".py") if rel != ("__init__.py",) else "flexiclip"


def _units(src: Path) -> set[str]:
    return {p.name.removesuffix(".py") for p in src.iterdir() if p.suffix == ".py" or (p / "__init__.py").is_file()}


def import_graph(src: Path = SRC) -> dict[str, dict[str, list[str]]]:
    """``{unit: {imported unit: [files importing it]}}`` over every ``flexiclip`` import in ``src``."""
    units = _units(src)
    graph: dict[str, dict[str, list[str]]] = {}
    for path in sorted(src.rglob("*.py")):
        unit = _unit(path, src)
        package = ["flexiclip", *path.relative_to(src).parts[:-1]]
        edges = graph.setdefault(unit, {})
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: resolve against this file's package
                    base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
                targets = [base] if base != "flexiclip" else [f"flexiclip.{a.name}" for a in node.names]
            for name in targets:
                parts = name.split(".")
                if parts[0] != "flexiclip":
                    continue
                other = parts[1] if len(parts) > 1 and parts[1] in units else "flexiclip"
                if other != unit:
                    edges.setdefault(other, []).append(str(path.relative_to(src)))
    return graph


def find_cycle(graph: dict[str, dict[str, list[str]]]) -> list[str] | None:
    """One import circle as ``[a, b, ..., a]``, or ``None`` when the graph is acyclic."""
    state: dict[str, int] = {}  # 1 = on the stack, 2 = done
    stack: list[str] = []

    def visit(u: str) -> list[str] | None:
        state[u] = 1
        stack.append(u)
        for v in sorted(graph.get(u, {})):
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state and (found := visit(v)):
                return found
        stack.pop()
        state[u] = 2
        return None

    for u in sorted(graph):
        if u not in state and (found := visit(u)):
            return found
    return None


def test_no_import_circles_between_subpackages() -> None:
    graph = import_graph()
    assert {"clipart", "rig", "mesh", "deform", "train"} <= set(graph)
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle) + " (" + "; ".join(
        f"{a}->{b}: {graph[a][b][0]}" for a, b in zip(cycle, cycle[1:])) + ")"


@pytest.mark.parametrize("unit", sorted(ALLOWED))
def test_lower_floors_import_only_lower_floors(unit: str) -> None:
    imported = import_graph().get(unit, {})
    bad = {other: files for other, files in imported.items() if other not in ALLOWED[unit]}
    assert not bad, f"{unit} imports higher floors: {bad}"


def test_the_checker_sees_circles_and_lazy_imports(tmp_path: Path) -> None:
    # a package whose lower floor imports a higher one inside a function: the checker must see it
    pkg = tmp_path / "flexiclip"
    for name, text in {
        "__init__.py": "",
        "clipart/__init__.py": "",
        "clipart/clipart.py": "def mesh():\n    from flexiclip.mesh.build_mesh import build_mesh\n",
        "mesh/__init__.py": "",
        "mesh/build_mesh.py": "from flexiclip.clipart.clipart import mesh\nfrom . import other\n",
        "mesh/other.py": "from ..errors import X\n",
        "errors.py": "",
    }.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    graph = import_graph(pkg)
    assert set(graph["clipart"]) == {"mesh"} and set(graph["mesh"]) == {"clipart", "errors"}
    assert find_cycle(graph) in (["clipart", "mesh", "clipart"], ["mesh", "clipart", "mesh"])
    assert find_cycle({"a": {"b": []}, "b": {"c": []}}) is None
