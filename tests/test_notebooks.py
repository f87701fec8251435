"""The notebooks (notebooks/*.ipynb): valid nbformat-4 JSON with cleared outputs, and every code cell runs.

No Jupyter kernel is needed: the JSON is read with the json module and the code cells are executed in
order with exec() in one fresh namespace per notebook, from notebooks/ as the current directory (as
Jupyter does), with matplotlib's Agg backend. When IPython is not installed (or with
FLEXBEAM_NOTEBOOK_STUB_IPYTHON=1) the notebook's `import IPython.display` gets a stub whose display()
and display objects (Math, Markdown, ...) do nothing.
`make notebooks` (notebooks/execute.py) runs them in a real kernel instead.
"""

from __future__ import annotations

import json
import os
import re
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NB_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))
EXPECTED = {"01_terms.ipynb", "02_models.ipynb", "03_effects.ipynb", "04_control.ipynb"}

CELL_KEYS = {
    "code": {"cell_type", "id", "metadata", "source", "outputs", "execution_count"},
    "markdown": {"cell_type", "id", "metadata", "source", "attachments"},
    "raw": {"cell_type", "id", "metadata", "source", "attachments"},
}
CELL_ID = re.compile(r"^[a-zA-Z0-9_-]{1,64}$")
MAX_BYTES = 100_000  # committed notebooks stay small (no outputs, no embedded images)


def load(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def source(cell: dict) -> str:
    s = cell["source"]
    return s if isinstance(s, str) else "".join(s)


def code_cells(nb: dict) -> list[dict]:
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def test_the_notebooks_exist():
    assert EXPECTED <= {p.name for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_valid_nbformat4_with_cleared_outputs(path):
    assert path.stat().st_size < MAX_BYTES, f"{path.name} is {path.stat().st_size} bytes: outputs left in?"
    nb = load(path)
    assert set(nb) == {"cells", "metadata", "nbformat", "nbformat_minor"}
    assert nb["nbformat"] == 4
    assert isinstance(nb["nbformat_minor"], int) and nb["nbformat_minor"] >= 0
    assert isinstance(nb["metadata"], dict) and isinstance(nb["cells"], list) and nb["cells"]
    ids = []
    for i, cell in enumerate(nb["cells"]):
        where = f"{path.name} cell {i}"
        kind = cell.get("cell_type")
        assert kind in CELL_KEYS, f"{where}: cell_type {kind!r}"
        assert set(cell) <= CELL_KEYS[kind], f"{where}: unexpected keys {sorted(set(cell) - CELL_KEYS[kind])}"
        assert isinstance(cell.get("metadata"), dict), f"{where}: metadata"
        src = cell.get("source")
        assert isinstance(src, str) or (isinstance(src, list) and all(isinstance(s, str) for s in src)), f"{where}: source"
        if nb["nbformat_minor"] >= 5:
            assert CELL_ID.match(cell.get("id", "")), f"{where}: cell id {cell.get('id')!r}"
            ids.append(cell["id"])
        if kind == "code":
            assert cell.get("outputs") == [], f"{where}: outputs not cleared"
            assert cell.get("execution_count") is None, f"{where}: execution_count not cleared"
            for line in source(cell).splitlines():
                assert not line.lstrip().startswith(("%", "!")), f"{where}: IPython magic {line!r} (cells must be plain Python)"
            compile(source(cell), where, "exec")
    assert len(ids) == len(set(ids)), f"{path.name}: duplicate cell ids"
    try:
        import nbformat
    except ImportError:
        return
    nbformat.validate(nbformat.reads(path.read_text(encoding="utf-8"), as_version=4))


def _ipython_stub() -> tuple[types.ModuleType, types.ModuleType]:
    """IPython and IPython.display modules whose display objects do nothing."""
    ipython = types.ModuleType("IPython")
    display_mod = types.ModuleType("IPython.display")

    class _DisplayObject:
        def __init__(self, data=None, *args, **kwargs):
            self.data = data

    for name in ("Math", "Markdown", "Latex", "HTML", "Image", "SVG", "JSON", "Pretty"):
        setattr(display_mod, name, type(name, (_DisplayObject,), {}))
    display_mod.display = lambda *objs, **kwargs: None
    display_mod.clear_output = lambda *args, **kwargs: None
    ipython.display = display_mod
    return ipython, display_mod


def _builtins_with_ipython_stub() -> dict:
    """Builtins whose __import__ resolves IPython / IPython.display to the stub.

    Only the notebook's own import statements see the stub (it is not put into sys.modules, where
    matplotlib and other libraries would take it for a real IPython).
    """
    import builtins

    ipython, display_mod = _ipython_stub()
    modules = {"IPython": ipython, "IPython.display": display_mod}
    real_import = builtins.__import__

    def __import__(name, globals=None, locals=None, fromlist=(), level=0):  # noqa: A002 - the builtin's signature
        if level == 0 and name in modules:
            return modules[name] if fromlist else ipython
        if level == 0 and name.startswith("IPython."):
            raise ImportError(f"{name} is not available in the IPython stub")
        return real_import(name, globals, locals, fromlist, level)

    return {**builtins.__dict__, "__import__": __import__}


def _needs_ipython_stub() -> bool:
    if os.environ.get("FLEXBEAM_NOTEBOOK_STUB_IPYTHON") == "1":
        return True
    try:
        import IPython.display  # noqa: F401
    except ImportError:
        return True
    return False


@pytest.fixture
def notebook_env(monkeypatch):
    """Agg backend, notebooks/ as cwd, sys.path restored afterwards."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    monkeypatch.setattr(sys, "path", list(sys.path))
    monkeypatch.chdir(NB_DIR)
    yield plt
    plt.close("all")


#: notebooks that take minutes (03 runs 8 scenes x 5 models + the advisor): slow cases
SLOW_NOTEBOOKS = ("03_effects.ipynb",)


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_NOTEBOOKS else p
                                  for p in NOTEBOOKS], ids=lambda p: p.name)
def test_code_cells_run_in_order(path, notebook_env):
    plt = notebook_env
    namespace = {"__name__": "__notebook__"}
    if _needs_ipython_stub():
        namespace["__builtins__"] = _builtins_with_ipython_stub()
    for i, cell in enumerate(code_cells(load(path))):
        code = compile(source(cell), f"<{path.name} code cell {i} ({cell.get('id', '')})>", "exec")
        try:
            exec(code, namespace)  # noqa: S102 - the notebook's own code
        finally:
            plt.close("all")
