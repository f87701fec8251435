"""``python -m flexbeam.bench --quick | --full [--out DIR] [--sections ...] [--report-only]``.

Writes ``DIR/REPORT.md``, ``DIR/figures/*.png`` and ``DIR/data/*.csv`` (plus
``DIR/data/results.json``, everything the report is made from); progress lines on stderr.
The default DIR is ``bench/`` for ``--full`` (the committed report) and ``bench/quick/``
(git-ignored) otherwise; a non-full run never overwrites a full report (``--overwrite-full``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

from flexbeam.bench.common import Log, config, machine_info, read_json, write_json
from flexbeam.bench.context import Context
from flexbeam.bench.report import FullReportProtected

SECTIONS = ("wp", "percall", "derive", "baselines", "fixed", "axred", "cbackend")


def _config_dict(cfg) -> dict:
    d = dataclasses.asdict(cfg)
    d["scenes"] = [dict(key=s.key, name=s.name, params=dict(s.params), label=s.label) for s in cfg.scenes]
    d["models"] = [m.label for m in cfg.models]
    return d


FULL_OUT = Path("bench")
QUICK_OUT = Path("bench") / "quick"


def default_out(mode: str) -> Path:
    """Output folder of a mode: the committed bench/ for the full run only."""
    return FULL_OUT if mode == "full" else QUICK_OUT


def run(mode: str, out: Path, sections=SECTIONS, log: Log | None = None, overrides=None,
        allow_overwrite_full: bool = False) -> dict:
    """Run the benchmark sections of `mode` and write the outputs into `out`; returns the results."""
    from flexbeam.bench import baselines, derivation, fixedcost, percall, report, workprecision

    report.check_overwrite(Path(out), mode, allow_overwrite_full)  # before minutes of work
    log = log or Log()
    cfg = config(mode)
    for k, v in (overrides or {}).items():
        setattr(cfg, k, v)
    ctx = Context(cfg, log)
    out = Path(out)
    results = {"config": _config_dict(cfg), "machine": machine_info()}
    merged = False
    previous = out / "data" / "results.json"
    if set(sections) != set(SECTIONS) and previous.exists():
        # a subset of the sections: update them in the report of the last run of this mode, keep the rest
        old = read_json(previous)
        if old.get("config", {}).get("mode") == mode:
            old.setdefault("updated_sections", [])
            old["updated_sections"] = sorted(set(old["updated_sections"]) | set(sections))
            results, merged = old, True
    notes = results["config"].setdefault("notes", [])
    if cfg.backend == "numba":
        from flexbeam.runtime import fast
        if not fast.HAVE_NUMBA:
            notes.append("numba is not installed: the sweeps run on the NumPy backend")
            cfg.backend = "numpy"
    elif cfg.backend == "c":
        from flexbeam.runtime import cbackend
        if cbackend.find_compiler() is None:
            notes.append("no C compiler found: the sweeps run on the NumPy backend")
            cfg.backend = "numpy"
    results["config"]["backend"] = cfg.backend
    t0 = time.perf_counter()
    data = out / "data"

    def save():
        if not merged:  # a merged subset keeps the totals of the run it updates
            results["elapsed_s"] = time.perf_counter() - t0
            try:
                results["loadavg_end"] = os.getloadavg()
            except OSError:  # pragma: no cover
                pass
        report.write_all(out, results, allow_overwrite_full=allow_overwrite_full)
        write_json(data / "results.json", results)

    log("bench", f"mode {mode}, sections {', '.join(sections)}, output {out}")
    if "wp" in sections:
        results["workprecision"] = workprecision.run(ctx)
        save()
    if "percall" in sections:
        results["percall"] = percall.run(ctx)
        save()
    if "derive" in sections:
        results["derivation"] = derivation.run(ctx)
        save()
    if "baselines" in sections:
        dv = results.get("derivation") or {}
        results["baselines"] = baselines.run(ctx, dv.get("wall_median_s"))
        save()
    if "fixed" in sections:
        results["fixed"] = fixedcost.run(ctx)
        save()
    if "axred" in sections:  # issue 14: reduced axial dofs against integrated ones
        from flexbeam.bench import axialred

        results["axial_reduced"] = axialred.run(ctx)
        save()
    if "cbackend" in sections:  # issue 23: cold start, warm CLI and cost per evaluation of the C backend
        from flexbeam.bench import cstart

        results["cbackend"] = cstart.run(ctx)
        results["cbackend"]["measured"] = time.strftime("%Y-%m-%d", time.gmtime())
        save()
    save()
    log("bench", f"done in {time.perf_counter() - t0:.0f} s: {out / 'REPORT.md'}")
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="CI-sized subset (a few minutes)")
    g.add_argument("--full", action="store_true", help="the whole grid (make bench)")
    g.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: bench/ with --full, bench/quick/ otherwise)")
    ap.add_argument("--overwrite-full", action="store_true",
                    help="allow a non-full run to overwrite a full report in OUT")
    ap.add_argument("--sections", default=",".join(SECTIONS),
                    help=f"comma-separated subset of {', '.join(SECTIONS)} (default: all)")
    ap.add_argument("--repeats", type=int, help="timing repeats of the work-precision runs")
    ap.add_argument("--no-naive", action="store_true", help="skip baseline (a), the naive SymPy route")
    ap.add_argument("--report-only", action="store_true", help="rewrite figures and REPORT.md from OUT/data/results.json")
    args = ap.parse_args(argv)
    mode = "full" if args.full else "tiny" if args.tiny else "quick"
    if args.out is None:
        args.out = default_out(mode)
    if args.report_only:
        from flexbeam.bench import report

        results = read_json(args.out / "data" / "results.json")
        for p in report.write_all(args.out, results, allow_overwrite_full=args.overwrite_full):
            print(p, file=sys.stderr)
        return 0
    sections = tuple(s.strip() for s in args.sections.split(",") if s.strip())
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        ap.error(f"unknown section(s) {', '.join(sorted(unknown))}: choose from {', '.join(SECTIONS)}")
    overrides = {}
    if args.repeats:
        overrides["repeats"] = args.repeats
    if args.no_naive:
        overrides["naive_nbs"] = []
    try:
        run(mode, args.out, sections, overrides=overrides, allow_overwrite_full=args.overwrite_full)
    except FullReportProtected as exc:
        print(f"python -m flexbeam.bench: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
