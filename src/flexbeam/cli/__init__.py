"""Command line interface: ``flexbeam simulate | scenes | plot | animate | crosscheck``.

Examples::

    flexbeam scenes                                  # list the built-in scenes and parameters
    flexbeam scenes spinup --set fac=1.2             # describe one (or a TOML file: validate it)
    flexbeam scenes transport --toml > my.toml       # a built-in as an editable TOML scene
    flexbeam simulate spinup --model F --set fac=1.2 --out out/spinup_F.csv
    flexbeam simulate transport --effects inertial,centrifugal,coriolis,rotary --out out/tr.csv
    flexbeam simulate my.toml --model auto --n-bending 4 --out out/my.csv
    flexbeam plot out/spinup_F.csv out/spinup_Z.csv --out out/spinup.png
    flexbeam crosscheck freespin --set fac=1.2 --model F --out out/xc   # vs Exudyn ANCF
    flexbeam sweep spinup --model Sz,F --grid fac=0.8,1.2 --out out/sw  # Dask (docs/sweeps.md)
    flexbeam plot-sweep out/sw

Exit codes: 0 success; 2 bad input (scene, option or file -- reported before integrating, as
``flexbeam: error: <message>``, no traceback); 3 solver failure, divergence or a run stopped as
invalid (the partial result is written next to the intended output as ``<stem>.partial.csv`` with
the reason in ``<stem>.partial.meta.json``; a previous good result file is never overwritten);
130 interrupted.  The runtime (``flexbeam.simulate``, ``flexbeam.advise``) is imported lazily.
"""

from __future__ import annotations

import argparse
import difflib
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Sequence, TextIO

from flexbeam.errors import FlexbeamError, OptionError, SolverError

__all__ = ["main", "EFFECTS", "MODELS", "parse_effects", "build_parser"]

from flexbeam.cli.common import (  # noqa: F401 (shared by the subcommands; re-exported)
    EFFECTS, MODELS, METHODS, EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, _ArgumentError, _Parser, _model_arg, _positive_float, _count, _err, _note, _fmt_effects, _fmt_warning, _check_out, parse_effects,
)

def _add_tolerance_args(p: argparse.ArgumentParser, when: str = "") -> None:
    """The advisor's tolerance options (flexbeam advise, simulate --model auto)."""
    p.add_argument("--tol-rel", type=float, default=None, metavar="X",
                   help=f"{when}error allowed as a fraction of the peak deflection of the tracked points (default 0.01)")
    p.add_argument("--tol-abs", type=float, default=None, metavar="M",
                   help=f"{when}error allowed in metres (default 0.01); the larger of the two counts")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="flexbeam", description="Rigid-flexible dynamics of a free-free beam in "
                "large planar motion: simulate scenes, list them, plot results.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    s = sub.add_parser("simulate", help="integrate a scene and write a CSV",
                       description="Integrate SCENE (a built-in name or a TOML file) with a model "
                       "and write the CSV (t,xl,yl,xm,ym,xr,yr,xc,yc,theta,...) plus a "
                       ".meta.json sidecar.")
    s.add_argument("scene", metavar="SCENE", help="built-in scene name (see 'flexbeam scenes') "
                   "or path of a .toml scene file")
    s.add_argument("--model", type=_model_arg, metavar="{Un,Z,Sz,F,auto}",
                   help="model preset, or 'auto' to let flexbeam pick the effects the scene needs")
    s.add_argument("--effects", metavar="LIST",
                   help=f"comma-separated effect set instead of a preset ({', '.join(EFFECTS)}; "
                   "'none' for none)")
    s.add_argument("--n-axial", type=_count("--n-axial"), metavar="N",
                   help="number of axial modes (default: the model's)")
    s.add_argument("--n-bending", type=_count("--n-bending"), metavar="N",
                   help="number of bending modes (default: the model's)")
    s.add_argument("--basis", choices=("free-free", "load-adapted"), default=None,
                   help="assumed shapes: free-free modes (default) or load-adapted (one static-correction "
                   "shape per point moment and point-moment actuator of the scene replaces a high mode; "
                   "docs/control.md)")
    s.add_argument("--method", choices=METHODS,
                   help="integrator (default: chosen per model and backend, with the reason in the "
                   "meta file: DOP853 without stiff axial dofs, else Radau with the generated "
                   "Jacobian)")
    s.add_argument("--axial", choices=("dynamic", "quasistatic", "dynamic-equilibrium", "reduced", "auto"),
                   default=None,
                   help="axial dofs: auto (default: reduced where its error bound holds, else integrated; "
                   "with --model auto, the advisor's choice), integrated (dynamic), statically condensed "
                   "(no stiff modes), integrated from their quasi-static equilibrium, or reduced (stretch "
                   "and its rate on the slow manifold, docs/axial.md)")
    s.add_argument("--backend", choices=("auto", "c", "numpy", "numba"), default="auto",
                   help="generated code compiled to C (built by the system compiler on first use), as NumPy + "
                   "SciPy, or compiled with numba (optional); auto: c where a C compiler exists, else numpy")
    s.add_argument("--rtol", type=_positive_float("--rtol"), metavar="X",
                   help="relative tolerance (default 1e-8)")
    s.add_argument("--atol", type=_positive_float("--atol"), metavar="X",
                   help="absolute tolerance, SI units (default: equal to --rtol)")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene parameter (repeatable), e.g. --set fac=1.2, "
                   "--set t_end=600, --set beam.mass=700, --set load[1].fy.t1=4")
    _add_tolerance_args(s, "with --model auto: ")
    s.add_argument("--output-foreshortening", action="store_true",
                   help="for a model without foreshortening: output points with the kinematic shortening w_c "
                   "(--model auto sets it when only the output needs it)")
    s.add_argument("--stop-on-invalid", action="store_true",
                   help="stop (exit 3) when the model leaves its range of validity")
    s.add_argument("--out", required=True, metavar="FILE.csv",
                   help="output CSV (missing parent directories are created; checked before "
                   "the run)")
    prog = s.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_const", const=True,
                      default=None, help="always show the progress bar")
    prog.add_argument("--no-progress", dest="progress", action="store_const", const=False,
                      help="never show the progress bar")
    s.add_argument("-q", "--quiet", action="store_true", help="no summary line")

    ad = sub.add_parser("advise", help="the cheapest model and mode counts a scene needs, to a tolerance",
                        description="Predict, from a cheap pilot run, the error each effect and mode left out "
                        "would cause at the tracked points (ends, midpoint, the scene's [[point]]s) and advise "
                        "the cheapest configuration within max(tol-rel x peak deflection, tol-abs) of the "
                        "reference (F, all effects, converged modes). docs/advisor.md")
    ad.add_argument("scene", metavar="SCENE", help="built-in scene name or path of a .toml scene file")
    ad.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scene parameter (repeatable), as for simulate")
    _add_tolerance_args(ad)
    ad.add_argument("--n-axial", type=_count("--n-axial"), metavar="N", help="fix the number of axial modes")
    ad.add_argument("--n-bending", type=_count("--n-bending"), metavar="N", help="fix the number of bending modes")
    ad.add_argument("--backend", choices=("auto", "c", "numpy", "numba"), default="auto", help="backend of the pilot run")
    ad.add_argument("--json", action="store_true", help="print the advice as JSON")

    sc = sub.add_parser("scenes", help="list the built-in scenes, or describe/validate one",
                        description="Without SCENE: list the built-in scenes and their "
                        "parameters.  With SCENE (a built-in or a TOML file): validate it and "
                        "describe it (or print it as TOML with --toml).")
    sc.add_argument("scene", nargs="?", metavar="SCENE")
    sc.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sc.add_argument("--toml", action="store_true", help="print SCENE as a TOML scene file")

    pl = sub.add_parser("plot", help="draw trajectory figures (PNG) of one or more runs",
                        description="Overlay the runs of several CSV files in the paper's "
                        "figures: 'transport' (X(t) and X-Y of both ends in the window) or "
                        "'paths' (X-Y of left end, midpoint, right end).")
    pl.add_argument("csv", nargs="+", metavar="FILE.csv")
    pl.add_argument("--out", metavar="FIG.png", help="output PNG (default: first CSV name "
                    "with .png)")
    pl.add_argument("--kind", choices=("auto", "transport", "paths"), default="auto")
    pl.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"),
                    help="time window (default: the scene's)")
    pl.add_argument("--labels", metavar="A,B,...", help="comma-separated legend labels")
    pl.add_argument("--title", help="figure title")
    _add_crosscheck_parser(sub)
    _add_animate_parser(sub)
    from flexbeam.cli.sweep import add_parsers as _add_sweep_parsers  # sweep, plot-sweep (Dask)

    _add_sweep_parsers(sub, _count, _positive_float)
    from flexbeam.cli.campbell import add_parser as _add_campbell_parser  # campbell (linearised models)

    _add_campbell_parser(sub, _count)
    return p


# --------------------------------------------------------------------------------------------
def _cmd_simulate(args: argparse.Namespace, err: TextIO) -> int:
    from flexbeam.scenes import load_scene, parse_set_options

    overrides = parse_set_options(args.overrides)
    scene = load_scene(args.scene, overrides)
    effects = parse_effects(args.effects) if args.effects is not None else None
    if args.model is None and effects is None:
        raise OptionError("give --model {Un,Z,Sz,F,auto} or --effects LIST")
    out = _check_out(args.out)

    import flexbeam

    model = args.model
    if effects is not None and model is not None:
        _note(err, f"both --model {model} and --effects given: using the effects "
              f"{_fmt_effects(effects)}")
        model = None
    advice = None
    if model == "auto" and args.basis not in (None, "free-free"):
        raise OptionError(f"--model auto advises for the free-free basis only: with --basis {args.basis} "
                          "choose the model and --n-bending yourself")
    if model == "auto" and effects is None:
        advice = flexbeam.advise(scene, **_tol_kwargs(args), n_axial=args.n_axial, n_bending=args.n_bending,
                                 backend=args.backend)
        effects = advice.effects
        args.n_axial, args.n_bending = advice.n_axial, advice.n_bending
        if args.method is None:
            args.method = advice.method
        if args.axial is None:  # what the advisor validated (its candidates are integrated or reduced)
            args.axial = advice.axial
        args.output_foreshortening = args.output_foreshortening or advice.output_foreshortening
        _note(err, f"--model auto: {advice.model_name}, n_axial = {advice.n_axial}"
              + (" (reduced)" if advice.axial == "reduced" else "") + f", n_bending = {advice.n_bending}"
              + (", foreshortening in the output points" if advice.output_foreshortening else "")
              + f"; predicted error {advice.predicted_error:.3g} m within the tolerance {advice.tolerance:.3g} m")
        for reason in advice.reasons:
            print(f"  - {reason}", file=err)
        model = None
    elif args.tol_rel is not None or args.tol_abs is not None:
        raise OptionError("--tol-rel/--tol-abs are the advisor's tolerances: use them with --model auto")

    bar = None
    if args.progress is not False:
        from flexbeam.progress import ProgressBar

        bar = ProgressBar(f"{scene.name}", scene.t_end, stream=err,
                          force=True if args.progress else None)
    kwargs = dict(n_axial=args.n_axial, n_bending=args.n_bending, effects=effects,
                  method=args.method, rtol=args.rtol, atol=args.atol, progress=bar,
                  stop_on_invalid=args.stop_on_invalid, axial=args.axial or "auto", backend=args.backend,
                  compile_notice=args.progress is not False, output_foreshortening=args.output_foreshortening)
    if args.basis is not None:
        kwargs["basis"] = args.basis
    try:
        result = flexbeam.simulate(scene, model, **kwargs)
        if advice is not None:
            result.advice = {"model": advice.model_name, "effects": sorted(advice.effects),
                             "n_axial": advice.n_axial, "n_bending": advice.n_bending,
                             "output_foreshortening": advice.output_foreshortening, "method": advice.method,
                             "tol_rel": advice.tol_rel, "tol_abs": advice.tol_abs, "tolerance": advice.tolerance,
                             "predicted_error": advice.predicted_error, "omitted": advice.omitted,
                             "predicted_cpu": advice.predicted_cpu, "advice_cpu": advice.advice_cpu,
                             "reasons": list(advice.reasons)}
    except SolverError as exc:
        if bar is not None:
            bar.close("failed")
        _err(err, f"solver failure: {exc} (no result written)")
        return EXIT_FAILED
    except KeyboardInterrupt:
        if bar is not None:
            bar.close("interrupted")
        raise
    except BaseException:
        if bar is not None:
            bar.close("failed")
        raise
    if bar is not None:
        bar.close(result.status)

    from flexbeam.io import write_result

    written = write_result(result, out)
    meta = result.meta()
    for w in meta.get("warnings") or []:
        _note(err, f"warning: {_fmt_warning(w)}")
    if written.dropped_rows:
        _note(err, f"warning: {written.dropped_rows} output row(s) containing NaN/inf were not "
              f"written to {written.csv}")
    cpu = meta.get("cpu_time")
    cpu_text = f"{cpu:.3g} s" if isinstance(cpu, (int, float)) else "?"
    n_warn = len(meta.get("warnings") or [])  # the model's validity warnings (also in the meta file)
    status = result.status + (f", {n_warn} validity warning{'s' if n_warn != 1 else ''}"
                              if n_warn else "")
    summary = (f"{status}: scene {scene.name}, model {meta.get('model', model)} "
               f"(effects {_fmt_effects(meta.get('effects', effects))}), "
               f"method {meta.get('method', args.method)}, nfev {meta.get('nfev', '?')}, "
               f"CPU {cpu_text} -> {written.csv} ({written.rows} rows)")
    if result.ok:
        if not args.quiet:
            _note(err, summary)
        return EXIT_OK
    _err(err, f"run {result.status}: {result.message}")
    _note(err, summary)
    if out.exists():
        _note(err, f"the previous result {str(out)!r} was left untouched")
    return EXIT_FAILED


def _tol_kwargs(args: argparse.Namespace) -> dict:
    kw = {}
    if args.tol_rel is not None:
        kw["tol_rel"] = args.tol_rel
    if args.tol_abs is not None:
        kw["tol_abs"] = args.tol_abs
    return kw


def _cmd_advise(args: argparse.Namespace, out: TextIO) -> int:
    import json

    import flexbeam
    from flexbeam.scenes import load_scene, parse_set_options

    scene = load_scene(args.scene, parse_set_options(args.overrides))
    advice = flexbeam.advise(scene, **_tol_kwargs(args), n_axial=args.n_axial, n_bending=args.n_bending,
                             backend=args.backend)
    if args.json:
        print(json.dumps(advice.to_dict(), indent=1, default=str), file=out)
    else:
        print(advice.summary(), file=out)
    return EXIT_OK


def _cmd_scenes(args: argparse.Namespace, out: TextIO) -> int:
    from flexbeam.scenes import (BUILTINS, PARAMETER_HELP, builtin_defaults, load_scene,
                                 parse_set_options)

    overrides = parse_set_options(args.overrides)
    if args.scene is not None:
        scene = load_scene(args.scene, overrides)
        text = scene.to_toml() if args.toml else scene.describe() + "\n"
        out.write(text)
        return EXIT_OK
    if overrides or args.toml:
        raise OptionError("--set and --toml need a SCENE (e.g. flexbeam scenes spinup --toml)")
    print("Built-in scenes (override parameters with --set KEY=VALUE):", file=out)
    beam_keys: dict[str, float] = {}
    for name, entry in BUILTINS.items():
        print(f"\n{name}: {entry.description}", file=out)
        for key, value in builtin_defaults(name).items():
            if key.startswith("beam.") and key not in entry.defaults:
                beam_keys[key] = value
                continue
            print(f"    {key:<14} = {value:<12.6g} {PARAMETER_HELP.get(key, '')}", file=out)
    print("\nBeam parameters of every scene (default: the paper's beam, unless a scene lists its own):", file=out)
    for key, value in beam_keys.items():
        print(f"    {key:<20} = {value:<12.6g} {PARAMETER_HELP.get(key, '')}", file=out)
    print("\nTOML scene files: see docs/scenes.md; 'flexbeam scenes FILE.toml' validates one.",
          file=out)
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace, err: TextIO) -> int:
    from flexbeam.reports.plot import plot_runs

    out = Path(args.out) if args.out else Path(args.csv[0]).with_suffix(".png")
    if out.suffix.lower() != ".png":
        raise OptionError(f"--out {str(out)!r} is not allowed: give a file name ending in .png")
    labels = [s.strip() for s in args.labels.split(",")] if args.labels else None
    written = plot_runs(args.csv, out, kind=args.kind,
                        window=tuple(args.window) if args.window else None, labels=labels,
                        title=args.title)
    _note(err, f"wrote {written}")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# crosscheck: the scene against a geometrically exact beam (Exudyn ANCF, optional extra)
# --------------------------------------------------------------------------------------------
def _add_crosscheck_parser(sub: Any) -> None:
    c = sub.add_parser(
        "crosscheck", help="compare a model with a geometrically exact ANCF beam (Exudyn)",
        description="Run SCENE with a model and with a free-free beam of Exudyn ANCF cable "
        "elements (a hub scene: a rigid bus with clamped ANCF cable appendages) (optional extra: pip install 'flexbeam[crosscheck]'), and write "
        "DIR/model.csv, DIR/ancf.csv, DIR/ancf_refined.csv, DIR/report.md (distances, "
        "energy and angular-momentum balance, timings, convergence of the reference) and "
        "DIR/overlay.png.  See docs/crosscheck.md.")
    c.add_argument("scene", metavar="SCENE", help="built-in scene name or .toml scene file")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene parameter (repeatable), e.g. --set fac=1.2")
    c.add_argument("--model", type=_model_arg, default=None, metavar="{Un,Z,Sz,F,auto}",
                   help="model preset (default F), or 'auto' (flexbeam.advise)")
    c.add_argument("--effects", metavar="LIST", help="comma-separated effect set instead of a "
                   "preset")
    c.add_argument("--n-axial", type=_count("--n-axial"), metavar="N",
                   help="axial modes of the model")
    c.add_argument("--n-bending", type=_count("--n-bending"), metavar="N",
                   help="bending modes of the model")
    c.add_argument("--method", choices=METHODS, help="integrator of the model (default: the "
                   "runtime's choice, see flexbeam simulate --help)")
    c.add_argument("--rtol", type=_positive_float("--rtol"), metavar="X",
                   help="relative tolerance of the model run")
    c.add_argument("--atol", type=_positive_float("--atol"), metavar="X",
                   help="absolute tolerance of the model run")
    c.add_argument("--elements", type=_count("--elements"), default=None, metavar="N",
                   help="ANCF cable elements (default 32; a hub scene: per appendage, default 16)")
    c.add_argument("--step", type=_positive_float("--step"), default=None, metavar="H",
                   help="RK4 step of the ANCF run [s] (a hub scene: its generalized-alpha step) (default: just under its stability "
                   "limit, a whole fraction of dt_out)")
    c.add_argument("--no-refine", dest="refine", action="store_false",
                   help="skip the refined ANCF run (2x elements, half the step) that estimates "
                   "the accuracy of the reference")
    c.add_argument("--basis", choices=("free-free", "load-adapted"), default=None,
                   help="the model's shapes (as flexbeam simulate --basis; load-adapted for point moments)")
    c.add_argument("--out", required=True, metavar="DIR", help="output directory")
    prog = c.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_const", const=True,
                      default=None, help="always show the progress bars")
    prog.add_argument("--no-progress", dest="progress", action="store_const", const=False,
                      help="never show the progress bars")
    c.add_argument("-q", "--quiet", action="store_true", help="no summary")


def _cmd_crosscheck(args: argparse.Namespace, err: TextIO) -> int:
    from flexbeam.scenes import load_scene, parse_set_options

    overrides = parse_set_options(args.overrides)
    scene = load_scene(args.scene, overrides)
    effects = parse_effects(args.effects) if args.effects is not None else None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {args.out!r} is not a directory: give the directory for "
                          "model.csv, ancf.csv, report.md and overlay.png")
    if args.elements is not None and args.elements < 2:
        raise OptionError(f"--elements {args.elements} is not allowed: at least 2 elements")

    from flexbeam.references import crosscheck as xc
    if not xc.exudyn_available():
        from flexbeam.errors import MissingExtra

        raise MissingExtra("the crosscheck needs Exudyn, which is not installed: "
                           "pip install 'flexbeam[crosscheck]'", module="exudyn", extra="crosscheck")
    model = args.model if args.model is not None else ("F" if effects is None else None)
    if effects is not None and args.model is not None:
        _note(err, f"both --model {args.model} and --effects given: using the effects "
              f"{_fmt_effects(effects)}")
        model = None
    elif model == "auto":
        import flexbeam

        advice = flexbeam.advise(scene)
        effects = advice.effects
        _note(err, f"--model auto: effects {_fmt_effects(effects)} (the cross-check uses the advised effects "
              "with its own mode counts)")
        for reason in advice.reasons:
            print(f"  - {reason}", file=err)
        model = None

    bars: dict[str, Any] = {}

    def progress(stage: str, t: float, t_end: float) -> None:
        if args.progress is False:
            return
        bar = bars.get(stage)
        if bar is None:
            for other in bars.values():
                other.close("done")
            from flexbeam.progress import ProgressBar

            bar = bars[stage] = ProgressBar(f"{scene.name} {stage}", t_end, stream=err,
                                            force=True if args.progress else None)
        bar(t, t_end)

    try:
        cc = xc.crosscheck(scene, model, n_axial=args.n_axial, n_bending=args.n_bending,
                           effects=effects, method=args.method, rtol=args.rtol,
                           atol=args.atol, elements=args.elements, step=args.step,
                           refine=args.refine, progress=progress, basis=args.basis)
    finally:
        for bar in bars.values():
            bar.close("done")
    files = xc.write_crosscheck(cc, out)
    if not args.quiet and hasattr(scene, "appendages"):
        worst = cc.worst_tip()
        d = cc.distance["tips"][worst]
        acc = (f"{cc.convergence['tips'][worst]['position']['max']:.2g} m" if cc.convergence is not None
               else "not estimated (--no-refine)")
        _note(err, f"crosscheck {scene.name}: model {cc.model.name} ({cc.model.status}) vs {cc.ancf.name} "
              f"({cc.ancf.status}): max distance {d['position']['max']:.3g} m at {worst}, reference accuracy {acc}; "
              f"model CPU {cc.model.cpu_time:.3g} s, ANCF CPU {cc.ancf.cpu_time:.3g} s -> {files['report']}")
    elif not args.quiet:
        d = cc.distance["points"]
        worst = max(("l", "m", "r"), key=lambda p: d[p]["position"]["max"])
        acc = (f"{cc.convergence['points'][worst]['position']['max']:.2g} m"
               if cc.convergence is not None else "not estimated (--no-refine)")
        _note(err, f"crosscheck {scene.name}: model {cc.model.name} ({cc.model.status}) vs ANCF "
              f"{cc.ancf.elements} el ({cc.ancf.status}): max distance "
              f"{d[worst]['position']['max']:.3g} m at point {worst}, reference accuracy "
              f"{acc}; model CPU {cc.model.cpu_time:.3g} s, ANCF CPU "
              f"{cc.ancf.cpu_time:.3g} s -> {files['report']}")
    if not cc.ancf.ok:
        _err(err, f"the ANCF reference did not succeed ({cc.ancf.status}: {cc.ancf.message}); "
             "its partial result and the report were written")
        return EXIT_FAILED
    return EXIT_OK


def _add_animate_parser(sub: Any) -> None:
    a = sub.add_parser(
        "animate", help="animate the beam's deformed shape of one or more runs (GIF or MP4)",
        description="Draw the whole beam of each run (from the modal coordinates in the CSV and "
        "the model in its .meta.json), overlaid, with a time stamp, as a GIF (Pillow) or an MP4 "
        "(ffmpeg on the PATH).  See flexbeam.reports.animate.")
    a.add_argument("csv", nargs="+", metavar="RUN.csv")
    a.add_argument("--out", required=True, metavar="FILE.gif|FILE.mp4", help="output animation")
    a.add_argument("--speed", type=_positive_float("--speed"), default=1.0, metavar="X",
                   help="simulated seconds per second of animation (default 1)")
    a.add_argument("--fps", type=_positive_float("--fps"), default=20.0, metavar="N",
                   help="frames per second (default 20)")
    a.add_argument("--follow", choices=("centroid",), default=None,
                   help="keep the first run's centroid in the middle of the view")
    a.add_argument("--exaggerate", type=_positive_float("--exaggerate"), default=1.0, metavar="K",
                   help="multiply the deflections (modal coordinates) by K; shown on the figure")
    a.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"),
                   help="time window (default: the whole runs)")
    a.add_argument("--labels", metavar="A,B,...", help="comma-separated legend labels")
    a.add_argument("--title", help="figure title")


def _cmd_animate(args: argparse.Namespace, err: TextIO) -> int:
    from flexbeam.reports.animate import animate_runs

    labels = [s.strip() for s in args.labels.split(",")] if args.labels else None
    info = animate_runs(args.csv, args.out, speed=args.speed, fps=args.fps, follow=args.follow,
                        exaggerate=args.exaggerate, labels=labels,
                        window=tuple(args.window) if args.window else None, title=args.title)
    _note(err, f"wrote {info['out']} ({info['frames']} frames, {info['frames'] / info['fps']:.1f} s "
          f"at {info['fps']:g} fps)")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (see the module docstring)."""
    out, err = sys.stdout, sys.stderr
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except _ArgumentError as exc:
        _err(err, str(exc))
        return EXIT_BAD_INPUT
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_BAD_INPUT
    if args.command is None:
        parser.print_help(out)
        return EXIT_BAD_INPUT
    t0 = time.perf_counter()
    try:
        if args.command == "simulate":
            return _cmd_simulate(args, err)
        if args.command == "scenes":
            return _cmd_scenes(args, out)
        if args.command == "advise":
            return _cmd_advise(args, out)
        if args.command == "crosscheck":
            return _cmd_crosscheck(args, err)
        if args.command == "animate":
            return _cmd_animate(args, err)
        if args.command == "campbell":
            from flexbeam.cli.campbell import cmd_campbell

            return cmd_campbell(args, err)
        if args.command in ("sweep", "plot-sweep"):
            from flexbeam.cli import sweep
            return (sweep.cmd_sweep if args.command == "sweep" else sweep.cmd_plot_sweep)(args, err)
        return _cmd_plot(args, err)
    except SolverError as exc:
        _err(err, str(exc))
        return EXIT_FAILED
    except FlexbeamError as exc:
        _err(err, str(exc))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _err(err, f"interrupted after {time.perf_counter() - t0:.1f} s")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. 'flexbeam scenes | head'
        return EXIT_OK
    except OSError as exc:  # a file that cannot be written or read (no traceback)
        where = f" {exc.filename!r}" if exc.filename else ""
        _err(err, f"cannot write or read{where}: {exc.strerror or exc}")
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
