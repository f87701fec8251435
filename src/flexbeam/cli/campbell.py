"""`flexbeam campbell`: the Campbell diagram of a model (flexbeam.tools.linear)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexbeam.errors import OptionError
from flexbeam.runtime.model import load_model
from flexbeam.tools.linear import campbell, parse_spin_rates, plot_campbell, write_campbell_csv


def add_parser(sub, count, model_arg=None) -> None:
    """Register ``flexbeam campbell`` on the CLI's subparsers."""
    c = sub.add_parser(
        "campbell", help="eigenvalues of the linearised model against the spin rate (CSV, plot)",
        description="Linearise the model about the steady spin at each rate (flexbeam.tools.linear) and write "
        "spin_rate, mode, frequency, growth_rate [rad/s]; mode k is the branch starting at bending mode k at "
        "rest.  SCENE gives the beam (default: the paper's).")
    c.add_argument("scene", nargs="?", default=None, metavar="SCENE",
                   help="built-in scene name or .toml file whose beam is used (default: the paper's beam)")
    c.add_argument("--model", default="F", metavar="{Un,Z,Sz,F}", help="model preset (default F)")
    c.add_argument("--effects", metavar="LIST", help="comma-separated effect set instead of a preset")
    c.add_argument("--n-axial", type=count("--n-axial"), metavar="N", help="axial modes (default: the model's)")
    c.add_argument("--n-bending", type=count("--n-bending"), default=4, metavar="N", help="bending modes (default 4)")
    c.add_argument("--spin-rates", default="0:2.5:51", metavar="START:STOP:COUNT",
                   help="spin rates [rad/s] (inclusive, like linspace; default 0:2.5:51) or a list a,b,c")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene parameter override")
    c.add_argument("--out", required=True, metavar="FILE.csv", help="output CSV")
    c.add_argument("--plot", metavar="FILE.png", help="also draw the diagram")
    c.add_argument("--basis", choices=("free-free", "load-adapted"), default="free-free",
                   help="assumed shapes: the free-free modes (default) or the load-adapted basis of the scene's "
                        "point moments (as flexbeam simulate --basis)")


def cmd_campbell(args, err) -> int:
    from flexbeam.cli.common import _check_out, _note
    from flexbeam.scenes import load_scene

    beam = member = basis = None
    left_out = []
    if args.scene is not None:
        sc = load_scene(args.scene, args.set)
        from flexbeam.runtime.options import scene_basis
        from flexbeam.scenes.hub import HubScene

        if isinstance(sc, HubScene):
            return _hub_campbell(args, sc, err)
        beam, member = sc.beam, sc.member
        basis = scene_basis(sc, args.basis)
        # the linearisation is about the steady spin of the free structure: say what of the scene it leaves out
        for what, items in (("loads", sc.point_forces + sc.generalized + sc.point_moments),
                            ("controllers", sc.controllers)):
            if items:
                left_out.append(f"{len(items)} {what if len(items) > 1 else what[:-1]}")
        if sc.initial != type(sc.initial)():
            left_out.append("the initial state")
    elif args.set:
        raise OptionError("--set needs a SCENE")
    elif args.basis != "free-free":
        raise OptionError("--basis load-adapted needs a SCENE with point moments (its stations)")
    rates = parse_spin_rates(args.spin_rates)
    out = _check_out(args.out)
    if args.plot is not None and Path(args.plot).suffix.lower() != ".png":
        raise OptionError(f"--plot {args.plot!r} is not allowed: give a file name ending in .png")
    mdl = load_model(args.model if args.effects is None else None,
                     effects=None if args.effects is None else ([] if args.effects == "none" else args.effects),
                     n_axial=args.n_axial, n_bending=args.n_bending, beam=beam, member=member, basis=basis)
    diag = campbell(mdl, rates)
    if left_out:
        _note(err, "the diagram is of the free structure about a steady spin; it leaves out the scene's "
              + ", ".join(left_out) + " (flexbeam.linearize takes loads and controllers as inputs)")
    write_campbell_csv(diag, out)
    msg = f"wrote {out} ({rates.size} spin rates x {mdl.n_bending} bending branches, model {mdl.name})"
    if args.plot:
        ref = None
        if mdl.effects != load_model("F", n_bending=mdl.n_bending, beam=mdl.beam).effects:
            ref = campbell(load_model("F", n_bending=mdl.n_bending, beam=mdl.beam, member=member, basis=basis), rates)
        crit = load_model("Sz", n_bending=mdl.n_bending, beam=mdl.beam, member=member, basis=basis).critical_spin_rate
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_campbell(diag, args.plot, reference=ref, critical_rate=crit)
        msg += f" and {args.plot}"
    _note(err, msg)
    unstable = diag.growth_rate.max(initial=0.0)
    if unstable > 0:
        i, k = np.unravel_index(np.argmax(diag.growth_rate), diag.growth_rate.shape)
        _note(err, f"unstable: mode {k + 1} grows at {unstable:.4g} 1/s at {diag.spin_rates[i]:g} rad/s")
    return 0


def _hub_campbell(args, sc, err) -> int:
    """The Campbell diagram of a hub scene's appendages with the spin held at each rate (prescribed)."""
    from flexbeam.cli.common import _check_out, _note
    from flexbeam.runtime.hub import load_hub_model

    rates = parse_spin_rates(args.spin_rates)
    out = _check_out(args.out)
    if args.plot is not None and Path(args.plot).suffix.lower() != ".png":
        raise OptionError(f"--plot {args.plot!r} is not allowed: give a file name ending in .png")
    mdl = load_hub_model(sc, args.model if args.effects is None else None,
                         effects=None if args.effects is None else ([] if args.effects == "none" else args.effects),
                         n_axial=args.n_axial, n_bending=args.n_bending,
                         basis=None if args.basis == "free-free" else args.basis)
    diag = campbell(mdl, rates)
    left_out = ["the hub's own motion (each rate is held by the drive: the rotating appendages)"]
    for what, items in (("loads", sc.point_forces + sc.generalized + sc.point_moments), ("controllers", sc.controllers)):
        if items:
            left_out.append(f"{len(items)} {what if len(items) > 1 else what[:-1]}")
    _note(err, "the diagram is of the appendages about a steady spin; it leaves out " + ", ".join(left_out))
    write_campbell_csv(diag, out)
    nb = diag.frequency.shape[1]
    msg = f"wrote {out} ({rates.size} spin rates x {nb} bending branches of {len(mdl.appendages)} appendage(s), model {mdl.name})"
    if args.plot:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_campbell(diag, args.plot)
        msg += f" and {args.plot}"
    _note(err, msg)
    return 0
