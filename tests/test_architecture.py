"""The package's folders are its layers (issue 21): imports go one way, there is no circle, and the
runtime stays small and free of SymPy.

Read from the source (ast), not from what happens to be imported: every ``import`` and ``from …
import`` anywhere in a module counts, also inside functions (a lazy import is still a dependency);
only ``if TYPE_CHECKING:`` blocks (annotations) are skipped. docs/ARCHITECTURE.md draws the layers.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "flexbeam"

#: lowest first; a module may import its own layer and the ones below it, never one above
LAYERS = (
    ("base", ("flexbeam.errors", "flexbeam.io", "flexbeam.progress")),
    ("structure", ("flexbeam.structure",)),
    ("scenes", ("flexbeam.scenes",)),
    ("runtime", ("flexbeam.runtime",)),
    ("references", ("flexbeam.references",)),
    ("tools", ("flexbeam.tools",)),
    ("api", ("flexbeam",)),  # the package's __init__: the public functions
    ("reports", ("flexbeam.reports", "flexbeam.bench")),
    ("cli", ("flexbeam.cli",)),
)
#: layers that must not import SymPy or the derivation (the runtime never imports SymPy)
NO_SYMPY = ("base", "structure", "scenes", "runtime", "references", "tools", "api", "cli")
#: the generated package is read by the runtime and what sits above it
GENERATED_FROM = "runtime"
MAX_RUNTIME_LINES = 800


def module_name(path: Path, base: Path, package: str) -> str:
    parts = [package, *path.relative_to(base).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(base: Path, package: str) -> dict[str, Path]:
    return {module_name(p, base, package): p for p in base.rglob("*.py") if "__pycache__" not in p.parts}


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def imports_of(path: Path, name: str) -> set[str]:
    """Absolute names of everything the module imports (any depth, TYPE_CHECKING blocks skipped)."""
    tree = ast.parse(path.read_text())
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()

    def visit(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for sub in child.orelse:
                    visit(sub)
                continue
            if isinstance(child, ast.Import):
                found.update(a.name for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package[: len(package) - child.level + 1]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                found.add(mod)
                found.update(f"{mod}.{a.name}" for a in child.names)
            visit(child)

    visit(tree)
    return found


def resolve(target: str, known: dict) -> str | None:
    while target and target not in known:
        target = target.rpartition(".")[0]
    return target or None


def layer_of(name: str) -> int:
    best, index = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (name == p or name.startswith(p + ".")) and len(p) > best:
                best, index = len(p), i
    assert index is not None, f"module {name} is in no layer: add its package to LAYERS"
    return index


@pytest.fixture(scope="module")
def graph():
    mods = modules(SRC, "flexbeam")
    g, raw = {}, {}
    for name, path in mods.items():
        found = imports_of(path, name)
        raw[name] = found
        g[name] = {d for d in (resolve(t, mods) for t in found if t.startswith("flexbeam"))
                   if d and d != name and not name.startswith(d + ".")}
    return mods, g, raw


def cycles(g: dict) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            strong(v)
    return out


def test_no_import_circles(graph):
    _, g, _ = graph
    assert cycles(g) == []


def test_no_circles_in_the_derivation():
    mods = modules(ROOT / "derive", "derive")
    g = {n: {d for d in (resolve(t, mods) for t in imports_of(p, n) if t.startswith("derive"))
             if d and d != n and not n.startswith(d + ".")} for n, p in mods.items()}
    assert cycles(g) == []


def test_imports_go_down_the_layers(graph):
    _, g, _ = graph
    upward = sorted(f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
                    for a, deps in g.items() for b in deps if layer_of(b) > layer_of(a))
    assert upward == []


def test_the_runtime_and_below_never_import_sympy_or_the_derivation(graph):
    _, _, raw = graph
    bad = sorted(f"{m} imports {t}" for m, found in raw.items() if LAYERS[layer_of(m)][0] in NO_SYMPY
                 for t in found if t.split(".")[0] in ("sympy", "derive"))
    assert bad == []


def test_generated_code_is_read_from_the_runtime_up(graph):
    _, _, raw = graph
    floor = [n for n, _ in LAYERS].index(GENERATED_FROM)
    bad = sorted(m for m, found in raw.items() if any(t.split(".")[0] == "flexbeam_generated" for t in found)
                 and layer_of(m) < floor)
    assert bad == []


def test_the_derivation_does_not_import_the_package():
    mods = modules(ROOT / "derive", "derive")
    bad = sorted(f"{n} imports {t}" for n, p in mods.items() for t in imports_of(p, n)
                 if t.split(".")[0] in ("flexbeam", "flexbeam_generated"))
    assert bad == []


def test_no_runtime_module_over_800_lines(graph):
    mods, _, _ = graph
    long = {n: len(p.read_text().splitlines()) for n, p in mods.items()
            if n.startswith("flexbeam.runtime.")}
    assert {n: k for n, k in long.items() if k > MAX_RUNTIME_LINES} == {}


def test_every_package_folder_is_a_layer():
    folders = sorted(p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists())
    named = {p.split(".")[1] for _, ps in LAYERS for p in ps if p.count(".") == 1}
    assert set(folders) <= named


def test_the_checker_sees_a_circle_and_an_upward_import(tmp_path):
    """The checks above can fail: a tiny package with a lazy circle and an upward import."""
    pkg = tmp_path / "flexbeam"
    (pkg / "runtime").mkdir(parents=True)
    (pkg / "structure").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "runtime" / "__init__.py").write_text("")
    (pkg / "structure" / "__init__.py").write_text("")
    (pkg / "runtime" / "a.py").write_text("def f():\n    from flexbeam.runtime import b\n")
    (pkg / "runtime" / "b.py").write_text("from .a import f\n")
    (pkg / "structure" / "m.py").write_text("import flexbeam.runtime.a\n")
    (pkg / "structure" / "t.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                            "    from flexbeam.runtime import a\n")
    mods = modules(pkg, "flexbeam")
    g = {n: {d for d in (resolve(t, mods) for t in imports_of(p, n) if t.startswith("flexbeam"))
             if d and d != n and not n.startswith(d + ".")} for n, p in mods.items()}
    assert cycles(g) == [["flexbeam.runtime.a", "flexbeam.runtime.b"]]
    assert layer_of("flexbeam.runtime.a") > layer_of("flexbeam.structure.m")
    assert "flexbeam.runtime.a" in g["flexbeam.structure.m"]
    assert g["flexbeam.structure.t"] == set()


def test_every_package_folder_is_installed():
    """pyproject.toml lists its packages one by one: a package folder missing there works in the
    editable install and is absent from a wheel (flexbeam.cli was, until this test)."""
    import tomllib

    root = SRC.parent
    listed = set(tomllib.loads((root.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.relative_to(root).parts) for p in SRC.rglob("__init__.py") for p in [p.parent]
             if "__pycache__" not in p.parts}
    assert found <= listed, sorted(found - listed)
