"""Execute the notebooks in a Jupyter kernel and write the executed copies to notebooks/executed/.

    python notebooks/execute.py                  # every notebooks/*.ipynb (make notebooks)
    python notebooks/execute.py 02_models.ipynb  # some of them
    python notebooks/execute.py --timeout 1200

Needs nbformat, nbclient and ipykernel: ``pip install -e '.[notebooks]'``. The committed notebooks
keep their outputs cleared and are never modified; the executed copies (with outputs) go to
notebooks/executed/, which ignores itself for git (a ``.gitignore`` of ``*`` is written there).
The kernel runs with notebooks/ as its working directory. Exit status: 0 when every notebook ran,
1 when a cell failed (the partly executed copy is still written), 2 when a dependency is missing.
Without a kernel, ``pytest tests/test_notebooks.py`` runs the same code cells with exec().
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

NB_DIR = Path(__file__).resolve().parent
OUT_DIR = NB_DIR / "executed"
INSTALL_HINT = "pip install -e '.[notebooks]'  (nbformat, nbclient, ipykernel)"


def notebooks(names) -> list[Path]:
    if not names:
        return sorted(NB_DIR.glob("*.ipynb"))
    paths = []
    for name in names:
        p = Path(name)
        if not p.is_file():
            p = NB_DIR / name
        if not p.is_file():
            raise SystemExit(f"execute.py: no notebook {name!r} (looked in {NB_DIR})")
        paths.append(p.resolve())
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("notebooks", nargs="*", help="notebook files (default: notebooks/*.ipynb)")
    ap.add_argument("--timeout", type=int, default=600, help="per-cell timeout [s] (default 600)")
    ap.add_argument("--kernel", default="python3", help="kernel name (default python3, ipykernel's)")
    ap.add_argument("--out", type=Path, default=OUT_DIR, help=f"output directory (default {OUT_DIR})")
    args = ap.parse_args(argv)

    try:
        import nbformat
        from nbclient import NotebookClient
        from nbclient.exceptions import CellExecutionError
    except ImportError as exc:
        print(f"execute.py: {exc.name or exc} is not installed: {INSTALL_HINT}", file=sys.stderr)
        return 2
    try:
        import ipykernel  # noqa: F401 - provides the python3 kernel
    except ImportError:
        print(f"execute.py: ipykernel is not installed: {INSTALL_HINT}", file=sys.stderr)
        return 2

    paths = notebooks(args.notebooks)
    if not paths:
        print(f"execute.py: no notebooks in {NB_DIR}", file=sys.stderr)
        return 1
    out_dir = args.out.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    if out_dir == OUT_DIR:
        (out_dir / ".gitignore").write_text("# executed copies written by notebooks/execute.py\n*\n")

    failed = []
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(
            nb, timeout=args.timeout, kernel_name=args.kernel, resources={"metadata": {"path": str(path.parent)}}
        )
        target = out_dir / path.name
        t0 = time.perf_counter()
        try:
            client.execute()
        except CellExecutionError as exc:
            failed.append(path.name)
            lines = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).strip().splitlines()
            print(f"FAILED {path.name}: {lines[-1] if lines else type(exc).__name__}", file=sys.stderr)
        finally:
            nbformat.write(nb, target)
        status = "failed" if path.name in failed else "ok"
        print(f"{status:6s} {path.name} ({time.perf_counter() - t0:.1f} s) -> {target}")
    if failed:
        print(f"execute.py: {len(failed)} of {len(paths)} notebooks failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
