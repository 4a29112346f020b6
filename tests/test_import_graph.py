"""The import graph: no circles between subpackages nor between files, lower floors never import higher ones.

Every ``import`` counts, including imports inside functions and under
``TYPE_CHECKING``: a lazy import still ties two packages (or two files) together.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "flexiclip"

#: Floors of the pipeline, low to high, and what each may import besides itself.
#: ``rig`` sits below ``clipart`` because a ``Clipart`` holds a ``Rig``; both read SVG
#: through ``svg`` (safe parsing, view-box map), which sits with ``errors`` at the bottom,
#: beside ``examples`` (the bundled files), ``hardware`` (device and threads), ``helper_process``
#: (the console script's second process) and ``native`` (the C kernels, which import nothing
#: else of the package).
#: ``runs`` (the run folder's names, reader, writer, staging) sits above ``export`` and
#: ``render`` and below ``metrics``, ``train`` and ``api``; ``motion``, ``guidance``,
#: ``render`` and ``export`` are held only by the no-circle test. ``mocap`` (motion files,
#: retargeting onto the rig's named parts) sits at the motion floor: rig and motion, never train.
_BOTTOM = {"errors", "io_utils", "svg", "examples", "hardware", "helper_process", "native"}
_GEOMETRY = _BOTTOM | {"rig", "clipart", "mesh", "deform"}
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "examples": set(),
    "hardware": {"errors"},
    "helper_process": {"errors"},
    "native": set(),
    "io_utils": {"errors"},
    "svg": {"errors"},
    "rig": {"errors", "io_utils", "svg"},
    "clipart": {"errors", "io_utils", "svg", "rig"},
    "mesh": {"errors", "io_utils", "svg", "rig", "clipart", "native"},
    "deform": {"errors", "io_utils", "svg", "rig", "clipart", "mesh", "native"},
    "runs": _GEOMETRY | {"render", "export"},
    "metrics": _GEOMETRY | {"render", "export", "runs"},
    "mocap": {"errors", "io_utils", "svg", "rig", "motion"},
}


def _unit(path: Path, src: Path) -> str:
    """The subpackage (or top-level module) a source file belongs to; ``flexiclip`` for ``__init__``."""
    rel = path.relative_to(src).parts
    return rel[0].removesuffix(".py") if rel != ("__init__.py",) else "flexiclip"


def _units(src: Path) -> set[str]:
    return {p.name.removesuffix(".py") for p in src.iterdir() if p.suffix == ".py" or (p / "__init__.py").is_file()}


def imports(path: Path, src: Path) -> list[tuple[str, list[str]]]:
    """``(module, names)`` of every import statement in ``path``, relative ones resolved.

    ``import a.b`` gives ``("a.b", [])``, ``from a import b, c`` gives ``("a", ["b", "c"])``;
    ``src`` is the package folder ``path`` lies in (``.../flexiclip``).
    """
    package = list(path.relative_to(src.parent).parts[:-1])
    out: list[tuple[str, list[str]]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against this file's package
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            out.append((base, [a.name for a in node.names]))
    return out


def import_graph(src: Path = SRC) -> dict[str, dict[str, list[str]]]:
    """``{unit: {imported unit: [files importing it]}}`` over every ``flexiclip`` import in ``src``."""
    units = _units(src)
    graph: dict[str, dict[str, list[str]]] = {}
    for path in sorted(src.rglob("*.py")):
        unit = _unit(path, src)
        edges = graph.setdefault(unit, {})
        for base, names in imports(path, src):
            targets = [base] if base != "flexiclip" or not names else [f"flexiclip.{n}" for n in names]
            for name in targets:
                parts = name.split(".")
                if parts[0] != "flexiclip":
                    continue
                other = parts[1] if len(parts) > 1 and parts[1] in units else "flexiclip"
                if other != unit:
                    edges.setdefault(other, []).append(str(path.relative_to(src)))
    return graph


def module_graph(src: Path = SRC) -> dict[str, set[str]]:
    """``{module: modules it imports}`` over every file of ``src`` (a package folder).

    ``from a import b`` counts as an import of ``a`` and, when ``a.b`` is a module,
    of ``a.b``; a package is its ``__init__.py``.
    """
    modules: dict[str, Path] = {}
    for path in sorted(src.rglob("*.py")):
        parts = list(path.relative_to(src.parent).with_suffix("").parts)
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        for base, names in imports(path, src):
            graph[module].update(n for n in [base] + [f"{base}.{x}" for x in names] if n in modules and n != module)
    return graph


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """The circles of ``graph``: its strongly connected components of two or more nodes (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _in_package(modules: list[str], package: str) -> bool:
    return all(m == package or m.startswith(package + ".") for m in modules)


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


def test_no_import_circles_between_files() -> None:
    graph = module_graph()
    assert {"flexiclip.svg.walk", "flexiclip.svg.document", "flexiclip.export.lottie.document"} <= set(graph)
    circles = strongly_connected(graph)
    assert not circles, "file-level import circles: " + "; ".join(" <-> ".join(c) for c in circles)


def test_export_uses_only_the_clipart_dataclass() -> None:
    # export/ reads shapes and paint through svg/; of clipart/ it may know the Clipart class alone
    graph = module_graph()
    used = {m for e, deps in graph.items() if e.startswith("flexiclip.export") for m in deps
            if m.startswith("flexiclip.clipart")}
    assert used <= {"flexiclip.clipart.clipart"}, used


@pytest.mark.parametrize("unit", sorted(ALLOWED))
def test_lower_floors_import_only_lower_floors(unit: str) -> None:
    imported = import_graph().get(unit, {})
    bad = {other: files for other, files in imported.items() if other not in ALLOWED[unit]}
    assert not bad, f"{unit} imports higher floors: {bad}"


#: A package with a lazy circle between two subpackages and a ``TYPE_CHECKING`` / lazy circle
#: between two files of a third, for the checkers' own tests.
FIXTURE = {
    "__init__.py": "",
    "errors.py": "",
    "clipart/__init__.py": "",
    "clipart/clipart.py": "def mesh():\n    from flexiclip.mesh.build_mesh import build_mesh\n",
    "mesh/__init__.py": "",
    "mesh/build_mesh.py": "from flexiclip.clipart.clipart import mesh\nfrom . import other\n",
    "mesh/other.py": "from ..errors import X\n",
    "svg/__init__.py": "",
    "svg/walk.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .document import X\n",
    "svg/document.py": "def f():\n    from flexiclip.svg import walk\n",
    "svg/write.py": "from . import shape\n",
    "svg/shape.py": "import flexiclip.errors\n",
}


def _fixture(tmp_path: Path) -> Path:
    pkg = tmp_path / "flexiclip"
    for name, text in FIXTURE.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    return pkg


def test_the_checker_sees_circles_and_lazy_imports(tmp_path: Path) -> None:
    # a lower floor importing a higher one inside a function: the checker must see it
    graph = import_graph(_fixture(tmp_path))
    assert set(graph["clipart"]) == {"mesh"} and set(graph["mesh"]) == {"clipart", "errors"}
    assert set(graph["svg"]) == {"errors"}
    assert find_cycle(graph) in (["clipart", "mesh", "clipart"], ["mesh", "clipart", "mesh"])
    assert find_cycle({"a": {"b": []}, "b": {"c": []}}) is None


def test_the_file_checker_sees_lazy_type_checking_and_relative_circles(tmp_path: Path) -> None:
    graph = module_graph(_fixture(tmp_path))
    assert graph["flexiclip.svg.walk"] == {"flexiclip.svg.document"}
    assert graph["flexiclip.svg.document"] == {"flexiclip.svg", "flexiclip.svg.walk"}
    assert graph["flexiclip.svg.write"] == {"flexiclip.svg", "flexiclip.svg.shape"}
    assert graph["flexiclip.mesh.other"] == {"flexiclip.errors"}
    assert strongly_connected(graph) == [["flexiclip.clipart.clipart", "flexiclip.mesh.build_mesh"],
                                         ["flexiclip.svg.document", "flexiclip.svg.walk"]]
    assert strongly_connected({"a": {"b"}, "b": {"c"}, "c": set()}) == []
