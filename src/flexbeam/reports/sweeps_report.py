"""The numbers of docs/sweeps.md that a committed record holds, rendered from it (issue 25 point 6).

    python -m flexbeam.reports.sweeps_report [--update-doc]

``cost``: the "Cost of the map" paragraph, from docs/data/fidelity_map_sweep.json (the record
``flexbeam sweep --preset fidelity`` writes as DIR/sweep.json; copied there after the run).  Nothing
is measured here: the record is the measurement.  tests/test_sweeps_report.py checks doc == render.

Not rendered (the doc says so): the model table and the advisor paragraphs are read from the
sweep's results.csv / advisor.csv, which are not committed (like the other CSVs of docs/data); the
record holds only the spec and the totals (counts, times), no per-run rows to derive them from.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flexbeam.reports import docsections
from flexbeam.reports.stability_report import write_atomic

DATA = Path("docs/data/fidelity_map_sweep.json")
DOC = Path("docs/sweeps.md")
SECTIONS = ("cost",)


def _begin(name: str) -> str:
    return f"<!-- sweeps:{name}:begin (python -m flexbeam.reports.sweeps_report --update-doc) -->"


def _end(name: str) -> str:
    return f"<!-- sweeps:{name}:end -->"


def render_sections(record: dict) -> dict[str, str]:
    counts = record["counts"]
    status = (f"all `{next(iter(counts))}`" if len(counts) == 1
              else ", ".join(f"{n} `{k}`" for k, n in sorted(counts.items())))
    grid = " × ".join(f"{len(g['values'])} {g['key']}" for g in record["spec"]["grid"])
    models = len(record["spec"]["models"])
    cluster = "local cluster" if record["scheduler"] == "local" else f"cluster at {record['scheduler']}"
    return {"cost": (
        f"**Cost of the map** (from the record): {record['runs']} runs ({grid} × {models} models), {status}, "
        f"in {record['wall_s']:.1f} s of wall time on the\n"
        f"{cluster} of {record['workers']} workers, {record['cpu_s_total']:.0f} s of integration CPU time in total "
        "(backend numba, DOP853 for every\n"
        "model; the compiled kernels were already in the disk cache).\n")}


def doc_sections(text: str) -> dict[str, str]:
    """name → text between the markers (ValueError naming the first missing marker)."""
    return docsections.read(text, SECTIONS, _begin, _end, "docs/sweeps.md")


def render_doc(text: str, record) -> str:
    return docsections.replace(text, render_sections(record), _begin, _end)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.sweeps_report", description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=DATA, help=f"the sweep record (default {DATA})")
    ap.add_argument("--update-doc", action="store_true", help=f"re-render the marked sections of {DOC}")
    args = ap.parse_args(argv)
    record = json.loads(args.data.read_text())
    if args.update_doc:
        write_atomic(DOC, render_doc(DOC.read_text(), record))
    for name, md in render_sections(record).items():
        print(f"[{name}]\n{md}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
