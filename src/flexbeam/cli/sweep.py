"""`flexbeam sweep` and `flexbeam plot-sweep` (flexbeam.tools.sweep, flexbeam.tools.sweepplot)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, TextIO

from flexbeam.errors import OptionError

if TYPE_CHECKING:
    from flexbeam.tools.sweep import SweepSpec


def add_parsers(sub: Any, count: Callable, positive_float: Callable) -> None:
    # the choices only: the sweep tool (flexbeam.tools.sweep) is imported when a sweep command runs
    from flexbeam.runtime.options import AXIAL_OPTIONS as AXIAL_CHOICES, BACKENDS as BACKEND_CHOICES

    s = sub.add_parser(
        "sweep", help="run a grid of scene parameters x models in parallel on Dask",
        description="Run the cross product of a grid of scene parameters (any --set key) and "
        "a list of models on Dask (a local cluster, or a running scheduler), resumable, and "
        "write DIR/results.csv (one row per run) and DIR/runs/ (the trajectories).  Needs the "
        "extra 'distributed': pip install 'flexbeam[distributed]'.  See docs/sweeps.md.")
    s.add_argument("scene", nargs="?", metavar="SCENE", help="built-in scene, .toml scene file, "
                   "or a .toml sweep file (a file with a top-level 'scene' key)")
    s.add_argument("--preset", metavar="NAME", help="a shipped sweep file (e.g. fidelity)")
    s.add_argument("--model", metavar="LIST", help="comma-separated presets, e.g. Sz,F")
    s.add_argument("--effects", action="append", default=[], metavar="[NAME=]LIST",
                   help="an effect set as one more model (repeatable), e.g. "
                   "--effects Fna=inertial,centrifugal,coriolis,foreshortening,rotary")
    s.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2|KEY=START:STOP:N",
                   help="a grid dimension (repeatable); KEY is anything --set accepts")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a fixed scene parameter of every run (repeatable)")
    s.add_argument("--n-axial", metavar="N[,N..]", help="axial modes (models with axial dofs)")
    s.add_argument("--n-bending", metavar="N[,N..]", help="bending modes (default 4)")
    s.add_argument("--rtol", metavar="X[,X..]", help="relative tolerances")
    s.add_argument("--atol", type=positive_float("--atol"), metavar="X", help="absolute tolerance")
    s.add_argument("--method", metavar="NAME", help="integrator (default: the runtime's)")
    s.add_argument("--backend", choices=BACKEND_CHOICES, default=None)
    s.add_argument("--axial", choices=AXIAL_CHOICES, default=None)
    s.add_argument("--basis", choices=("free-free", "load-adapted"), default=None,
                   help="the runs' shapes (as flexbeam simulate --basis; load-adapted: the scene's point moments)")
    s.add_argument("--reference", metavar="MODEL[:KEY=V..]|none",
                   help="model the distances are measured to (default F when in the sweep), "
                   "e.g. F:n_bending=12:rtol=1e-10")
    s.add_argument("--metrics", metavar="LIST", help="metric columns, comma-separated (default: all; docs/sweeps.md lists them, and an unknown "
                   "name is answered with the list)")
    grp = s.add_mutually_exclusive_group()
    grp.add_argument("--workers", type=count("--workers"), metavar="N",
                     help="worker processes of the local Dask cluster (default: cores, at most 4)")
    grp.add_argument("--scheduler", metavar="ADDRESS",
                     help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786, or "
                     "its scheduler file (dask scheduler --scheduler-file FILE)")
    s.add_argument("--retry-failed", action="store_true",
                   help="also rerun runs recorded as error or worker-died")
    s.add_argument("--dry-run", action="store_true", help="validate and list the runs, run nothing")
    s.add_argument("--check-advisor", action="store_true",
                   help="then run flexbeam.advise at every grid point and check the advice against "
                   "F with converged modes (DIR/advisor.csv)")
    s.add_argument("--tol-rel", type=positive_float("--tol-rel"), metavar="X",
                   help="advisor tolerance, fraction of the peak deflection (default the advisor's)")
    s.add_argument("--tol-abs", type=positive_float("--tol-abs"), metavar="M",
                   help="advisor tolerance in metres (default the advisor's)")
    s.add_argument("--out", required=True, metavar="DIR", help="output directory")
    prog = s.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_const", const=True,
                      default=None, help="always show the progress bar")
    prog.add_argument("--no-progress", dest="progress", action="store_const", const=False,
                      help="never show the progress bar")
    s.add_argument("-q", "--quiet", action="store_true", help="no summary")

    p = sub.add_parser("plot-sweep", help="draw the maps of a sweep (PNG)",
                       description="Draw a metric of DIR/results.csv over the sweep's grid: for a "
                       "2-D grid one map per model (log colour scale) and one of the CPU time, "
                       "for a 1-D grid curves.  See docs/sweeps.md.")
    p.add_argument("dir", metavar="DIR", help="output directory of flexbeam sweep")
    p.add_argument("--metric", default=None, help="metric to draw (default ref_distance when "
                   "there is a reference, else peak_deflection)")
    p.add_argument("--out", metavar="FIG.png", help="output PNG (default DIR/sweep.png)")
    p.add_argument("--title", help="figure title")
    p.add_argument("--summary", action="store_true",
                   help="also print a Markdown table per model (median/max of the metric, share "
                   "of points below 0.1, 1, 10, median CPU time)")


def spec_from_args(args: Any) -> "SweepSpec":
    """The sweep of a ``flexbeam sweep`` command line (a sweep file, then the options)."""
    from flexbeam.tools.sweep import (SweepSpec, check_metrics, float_list, int_list, is_sweep_file, load_sweep_file,
                                      parse_grid, parse_models, parse_reference, preset_path)
    from flexbeam.scenes import parse_set_options

    if args.preset and args.scene:
        raise OptionError("give either SCENE (or a sweep file) or --preset, not both")
    if args.preset:
        spec = load_sweep_file(preset_path(args.preset))
    elif args.scene and is_sweep_file(args.scene):
        spec = load_sweep_file(args.scene)
    elif args.scene:
        spec = SweepSpec(scene=args.scene, models=[])
    else:
        raise OptionError("give SCENE (a built-in, a .toml scene or a .toml sweep file) or "
                          "--preset NAME")
    if args.model or args.effects:
        spec.models = parse_models(args.model, args.effects)
        if args.reference is None and spec.reference is None:  # else: the file's reference
            spec.reference = parse_reference(None, spec.models)
    if args.reference is not None:
        spec.reference = parse_reference(args.reference, spec.models)
    axes = {a.key: a for a in spec.grid}
    for g in args.grid:
        a = parse_grid(g)
        if a.key in [parse_grid(x).key for x in args.grid if x is not g]:
            raise OptionError(f"--grid {a.key}: the key is given twice (give all its values in "
                              "one --grid)")
        axes[a.key] = a
    spec.grid = list(axes.values())
    overrides = parse_set_options(args.overrides)
    for k in overrides:
        if k in axes and any(parse_grid(g).key == k for g in args.grid):
            raise OptionError(f"--grid {k} and --set {k}: a key is either swept or set, not both")
        axes.pop(k, None)
    spec.grid = list(axes.values())
    spec.base_set = {**spec.base_set, **overrides}
    if args.n_axial:
        spec.n_axial = int_list(args.n_axial, "--n-axial")
    if args.n_bending:
        spec.n_bending = int_list(args.n_bending, "--n-bending")
    if args.rtol:
        spec.rtol = float_list(args.rtol, "--rtol")
    if args.atol is not None:
        spec.atol = args.atol
    for k in ("method", "backend", "axial", "basis"):
        if getattr(args, k) is not None:
            setattr(spec, k, getattr(args, k))
    if args.metrics:
        spec.metrics = check_metrics(args.metrics, "--metrics")
    return spec


def cmd_sweep(args: Any, err: TextIO) -> int:
    from flexbeam.tools.sweep import (SweepInterrupted, check_advisor, format_value, plan, read_record, require_dask,
                                      run_sweep)
    require_dask()
    spec = spec_from_args(args)
    if args.workers is not None and args.workers < 1:
        raise OptionError("--workers 0 is not allowed: at least 1 worker")
    p = plan(spec, args.out)
    tasks = p.tasks
    done = sum(1 for rid in tasks if read_record(p.out, rid) is not None)
    if args.dry_run:
        for r in p.runs:
            vals = ", ".join(f"{k}={format_value(v)}" for k, v in r.values.items())
            print(f"{r.task.run_id}  {r.role:<9} {vals}  model {r.task.label} "
                  f"n_axial={r.task.n_axial} n_bending={r.task.n_bending}", file=sys.stdout)
        print(f"flexbeam: sweep: {len(p.points)} grid points, {len(tasks)} runs "
              f"({done} already in {str(p.out)!r})", file=err)
        return 0
    bar = None
    if args.progress is not False:
        from flexbeam.progress import progress_enabled

        if progress_enabled(err, True if args.progress else None):
            from tqdm import tqdm

            bar = tqdm(total=len(tasks) - done, desc="sweep", unit="run", file=err,
                       dynamic_ncols=True)

    def progress(n, total):
        if bar is not None and n > bar.n:
            bar.update(n - bar.n)

    try:
        summary = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                            retry_failed=args.retry_failed, progress=progress)
    except SweepInterrupted as exc:
        if bar is not None:
            bar.close()
        s = exc.summary
        print(f"flexbeam: sweep interrupted: {s.ran} run(s) finished this time, "
              f"{s.counts.get('missing', 0)} missing; run the same command again to continue "
              f"-> {s.results}", file=err)
        raise KeyboardInterrupt from None
    if bar is not None:
        bar.close()
    if not args.quiet:
        counts = ", ".join(f"{v} {k}" for k, v in sorted(summary.counts.items()))
        where = (f"wall {summary.wall_s:.1f} s on {summary.workers} worker(s)" if summary.ran
                 else "nothing to run")
        print(f"flexbeam: sweep: {len(summary.rows)} rows ({counts}); ran {summary.ran}, "
              f"{summary.skipped} already done; {where} -> {summary.results}", file=err)
    if args.check_advisor:
        path, table = check_advisor(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                                    tol_rel=args.tol_rel, tol_abs=args.tol_abs)
        n_ok = sum(1 for r in table if r.get("within") is True)
        if not args.quiet:
            print(f"flexbeam: advisor: actual error within the tolerance at {n_ok} of "
                  f"{len(table)} grid points -> {path}", file=err)
    bad = {k: v for k, v in summary.counts.items() if k != "success"}
    return 0 if not bad.get("missing") else 3


def cmd_plot_sweep(args: Any, err: TextIO) -> int:
    from flexbeam.tools.sweepplot import plot_sweep

    out = Path(args.out) if args.out else Path(args.dir) / "sweep.png"
    if out.suffix.lower() != ".png":
        raise OptionError(f"--out {str(out)!r} is not allowed: give a file name ending in .png")
    written = plot_sweep(args.dir, out, metric=args.metric, title=args.title)
    print(f"flexbeam: wrote {written}", file=err)
    if args.summary:
        from flexbeam.tools.sweepplot import summary_table

        sys.stdout.write(summary_table(args.dir, args.metric))
    return 0
