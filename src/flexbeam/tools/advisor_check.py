"""Validate the advisor against the full answer: ``python -m flexbeam.tools.advisor_check``.

For every case of :data:`CASES` — the four built-in scenes and varied ones (spin rates from 0.05 to
2 ω_1, free spin with modal perturbations, load durations from 0.5 s to 50 s, transverse and axial
pulses, dead and body-frame forces, a stiffer and a softer beam, a shorter and a longer one) — the
advised configuration is run and compared with the reference (F, REFERENCE_AXIAL axial and
REFERENCE_BENDING bending modes; F + relief on the towed and pushed cases of :data:`RELIEF_CASES`)
on the tracked points. Writes ``docs/data/advisor_validation.json``
and the table between the markers of ``docs/advisor.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from flexbeam.tools.advisor import REFERENCE_AXIAL, REFERENCE_BENDING, SAFETY, TOL_ABS, TOL_REL, advise
from flexbeam.io import atomic_write_text
from flexbeam.scenes import builtin_scene, load_scene

_HERE = Path(__file__).resolve().parents[1] / "scenes" / "advisor"
_E = 181.72e6  # the paper's Young's modulus [Pa]

#: (label, builder) of the validation cases
CASES = [
    ("transport", lambda: builtin_scene("transport")),
    ("spinup fac=0.8", lambda: builtin_scene("spinup", fac=0.8)),
    ("freespin fac=0.8", lambda: builtin_scene("freespin", fac=0.8)),
    ("endpulse", lambda: builtin_scene("endpulse")),
    ("freespin fac=0.05", lambda: builtin_scene("freespin", fac=0.05)),
    ("freespin fac=0.3", lambda: builtin_scene("freespin", fac=0.3)),
    ("freespin fac=2.0", lambda: builtin_scene("freespin", fac=2.0, t_end=30.0)),
    ("spinup fac=1.2", lambda: builtin_scene("spinup", fac=1.2)),
    ("spinup fac=0.5 T_e=5", lambda: builtin_scene("spinup", fac=0.5, T_e=5.0, t_end=30.0)),
    ("spinup fac=0.2 T_e=50", lambda: builtin_scene("spinup", fac=0.2, T_e=50.0, t_end=80.0)),
    ("endpulse duration=0.5", lambda: builtin_scene("endpulse", duration=0.5)),
    ("endpulse duration=50", lambda: builtin_scene("endpulse", duration=50.0, t_end=70.0)),
    ("axial pull 20 kN, 2 s", lambda: load_scene(str(_HERE / "axialpulse.toml"))),
    ("axial pull 5 kN, 0.5 s", lambda: load_scene(str(_HERE / "axialpulse_short.toml"))),
    ("axial push 5 kN, 0.5 s (buckles)", lambda: load_scene(str(_HERE / "axialpush.toml"))),
    ("body-frame side thrust", lambda: load_scene(str(_HERE / "bodythrust.toml"))),
    ("spinning + dead push, mode 2", lambda: load_scene(str(_HERE / "spinthrust.toml"))),
    ("transport, 10x EI", lambda: builtin_scene("transport", **{"beam.youngs_modulus": 10 * _E})),
    ("spinup fac=0.8, 0.1x EI", lambda: builtin_scene("spinup", fac=0.8, **{"beam.youngs_modulus": 0.1 * _E})),
    ("endpulse, L=100 m", lambda: builtin_scene("endpulse", **{"beam.length": 100.0, "beam.mass": 300.0})),
    ("freespin fac=0.8, L=400 m", lambda: builtin_scene("freespin", fac=0.8, **{"beam.length": 400.0, "beam.mass": 1200.0})),
]
#: cases of the inertial relief (issue 22), validated against the reference FR (F + relief): a towed
#: and a pushed beam (constant end force along the axis), where the paper's F is the wrong physics
RELIEF_CASES = [
    ("towed 2 kN, 10 s", lambda: builtin_scene("towed", force=2000.0, t_end=10.0)),
    ("pushed 2 kN from behind, 10 s", lambda: builtin_scene("towed", force=2000.0, push=1.0, t_end=10.0)),
]
#: the committed table: (label, builder, reference) -- the cases against F, then the relief cases against FR
VALIDATION = [(label, build, "F") for label, build in CASES] + [(label, build, "FR") for label, build in RELIEF_CASES]


# ------------------------------------------------------------------------------------------------
# held-out cases (issue 25 item 1): point moments and closed loops, which the advisor learned to advise
# after the table above was made; not tuned on (the advisor was written, then these were run), reported
# in a section of their own (``--held-out``, docs/data/advisor_heldout.json), on the C backend
# ------------------------------------------------------------------------------------------------
def wheel_scene(x=0.0, moment=3500.0, t_slew=60.0, t_end=90.0, name="wheel"):
    """A bang-bang slew by a moment at the station x [m] of the paper's beam: +moment on [0, t_slew/2),
    −moment on [t_slew/2, t_slew) [N m] (a reaction wheel or a moment actuator on the truss), free after."""
    from flexbeam import Beam
    from flexbeam.scenes import PointMoment, Scene
    from flexbeam.scenes.profiles import Pulse

    prof = Pulse(moment, 0.0, 0.5 * t_slew) + Pulse(-moment, 0.5 * t_slew, t_slew)
    return Scene(name=name, description=f"bang-bang moment {moment:g} N m at x = {x:g} m, slew {t_slew:g} s",
                 beam=Beam.paper(), t_end=t_end, dt_out=0.1, point_moments=(PointMoment(x, prof, "wheel"),))


def wheel_slew_scene(x=0.0, t_end=90.0, **params):
    """The built-in ``slew`` with its PD on a point moment at x [m] (a wheel on the truss) instead of the
    end couple."""
    import dataclasses

    sc = builtin_scene("slew", t_end=t_end, **params)
    ct = dataclasses.replace(sc.controllers[0], actuator="point_moment", actuator_x=x, label="wheel PD")
    return dataclasses.replace(sc, name="wheel slew", controllers=(ct,))


#: (label, builder, kind): kind 'moment' (point moments) or 'loop' (controllers)
HELD_OUT = [
    ("wheel moment at the centre, 3.5 kN m bang-bang, 60 s", lambda: wheel_scene(0.0, 3500.0), "moment"),
    ("moment at the right end, 2 kN m bang-bang, 20 s", lambda: wheel_scene(100.0, 2000.0, 20.0, 40.0), "moment"),
    ("large wheel moment at the centre, 70 kN m (metres)", lambda: wheel_scene(0.0, 70000.0), "moment"),
    ("moment at x = -50 m on the spinning beam", lambda: _spinning_moment(), "moment"),
    ("slew: PD on the end couple, frame sensor", lambda: builtin_scene("slew", t_end=120.0), "loop"),
    ("slew, bandwidth 1.5 rad/s", lambda: builtin_scene("slew", t_end=120.0, bandwidth=1.5), "loop"),
    ("slew, star tracker at the middle + notch", lambda: builtin_scene(
        "slew", t_end=120.0, bandwidth=0.5, tangent_sensor=1.0, sensor_x=0.0, notch=3.464), "loop"),
    ("wheel slew: PD on a point moment at the centre", lambda: wheel_slew_scene(0.0), "loop"),
]


def _spinning_moment():
    """A free spin at 0.5 ω_c with a moment pulse of 1 kN m for 5 s at x = −50 m."""
    import dataclasses

    from flexbeam.scenes import PointMoment
    from flexbeam.scenes.profiles import Pulse

    sc = builtin_scene("freespin", fac=0.5, t_end=40.0)
    return dataclasses.replace(sc, name="spinning moment",
                               point_moments=(PointMoment(-50.0, Pulse(1000.0, 2.0, 7.0), "moment pulse"),))


def run_held_out(label, scene, kind, backend="c", tol_rel=TOL_REL, tol_abs=TOL_ABS) -> dict:
    """A held-out case: the advice (on ``backend``) run and compared with the advisor's reference (F,
    REFERENCE_AXIAL axial modes and REFERENCE_BENDING bending modes — PM_REFERENCE_BENDING under point
    moments) and, under point moments, with the converged answer F with PM_CHECK_BENDING modes (the
    verdict's reference: free-free modes converge slowly under a concentrated moment); also the advised
    mode count in the load-adapted basis against the converged answer (the basis the advisor does not
    choose)."""
    from flexbeam.runtime.simulate import simulate
    from flexbeam.tools.advisor import PM_CHECK_BENDING, PM_REFERENCE_BENDING

    has_pm = bool(scene.point_moments) or any(c.actuator == "point_moment" for c in scene.controllers)
    adv = advise(scene, tol_rel=tol_rel, tol_abs=tol_abs, backend=backend)
    run = simulate(scene, **adv.simulate_kwargs(), backend=backend)
    nb_ref = PM_REFERENCE_BENDING if has_pm else REFERENCE_BENDING
    ref = simulate(scene, "F", n_axial=REFERENCE_AXIAL, n_bending=nb_ref, axial="dynamic", backend=backend)
    row = {"case": label, "kind": kind, "scene": scene.name, "advice": adv.model_name, "effects": sorted(adv.effects),
           "n_axial": adv.n_axial, "n_bending": adv.n_bending, "output_foreshortening": adv.output_foreshortening,
           "method": adv.method, "tolerance": adv.tolerance, "predicted_error": adv.predicted_error,
           "reference_bending": nb_ref, "error_vs_reference": tracked_error(run, ref) if run.ok and ref.ok else math.inf,
           "advice_cpu": adv.advice_cpu, "advised_cpu": run.cpu_time, "reference_cpu": ref.cpu_time,
           "advised_status": run.status, "reference_status": ref.status, "peak_deflection": adv.peak_deflection,
           "backend": run.backend, "fallback": any(r.startswith("no configuration is predicted") for r in adv.reasons),
           "reference_advised": any("reference configuration is advised" in r for r in adv.reasons)}
    if has_pm:
        conv = simulate(scene, "F", n_axial=REFERENCE_AXIAL, n_bending=PM_CHECK_BENDING, axial="dynamic", backend=backend)
        row["check_bending"] = PM_CHECK_BENDING
        row["reference_vs_converged"] = tracked_error(ref, conv)
        row["actual_error"] = tracked_error(run, conv) if run.ok and conv.ok else math.inf
        la = simulate(scene, **dict(adv.simulate_kwargs(), basis="load-adapted"), backend=backend)
        row["load_adapted_error"] = tracked_error(la, conv) if la.ok else math.inf
    else:
        row["actual_error"] = row["error_vs_reference"]
    row["within"] = bool(row["actual_error"] <= adv.tolerance)
    row["under_prediction"] = bool(row["actual_error"] <= adv.predicted_error)
    return row


def held_out_table(rows) -> str:
    out = ["| case | advice | predicted error [m] | measured error [m] | measured / predicted | tolerance [m] | within | "
           "reference's own error [m] | load-adapted, same count [m] | CPU advised / reference |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pred = r["predicted_error"]
        ratio = r["actual_error"] / pred if pred > 0 else math.nan
        note = " (fallback: none predicted within)" if r["fallback"] else (" (the reference: loop grows)" if r["reference_advised"] else "")
        own = f"{r['reference_vs_converged']:.3g} (F n_b={r['reference_bending']} vs {r['check_bending']})" if "reference_vs_converged" in r else "-"
        la = f"{r['load_adapted_error']:.3g}" if "load_adapted_error" in r else "-"
        out.append(f"| {r['case']} | {_short(r)}{note} | {pred:.3g} | {r['actual_error']:.3g} | {ratio:.2g} | {r['tolerance']:.3g} | "
                   f"{'yes' if r['within'] else '**NO**'} | {own} | {la} | {r['advised_cpu']:.3g} s / {r['reference_cpu']:.3g} s |")
    n_ok = sum(r["within"] for r in rows)
    n_b = sum(r["under_prediction"] for r in rows)
    out.append("")
    out.append(f"**{n_ok} of {len(rows)} held-out cases within the tolerance; the measured error is at most the predicted "
               f"one in {n_b} of {len(rows)}.** Measured against F with n_a = {REFERENCE_AXIAL} and, under point moments, the "
               f"converged n_b given in the column of the reference's own error (else n_b = {REFERENCE_BENDING}); backend "
               f"{', '.join(sorted({r['backend'] for r in rows}))}.")
    return "\n".join(out)


HELD_BEGIN, HELD_END = "<!-- advisor:heldout:begin -->", "<!-- advisor:heldout:end -->"


#: a quick subset (the default test run): cheap cases that still exercise different choices
QUICK = ("endpulse", "freespin fac=0.3", "axial pull 5 kN, 0.5 s")


def tracked_error(a, b) -> float:
    """Largest distance between the tracked points of two runs over their common samples [m]."""
    k = min(len(a.t), len(b.t))
    return float(max(np.max(np.hypot(*(a.points[nm][:k] - b.points[nm][:k]).T)) for nm in a.points))


def run_case(label, scene, tol_rel=TOL_REL, tol_abs=TOL_ABS, reference="F") -> dict:
    """The advice for ``scene`` run and compared with the reference (``reference``: the preset of the
    reference, F; FR for the relief cases), both at REFERENCE_AXIAL / REFERENCE_BENDING modes."""
    from flexbeam.runtime.simulate import simulate

    adv = advise(scene, tol_rel=tol_rel, tol_abs=tol_abs, reference=reference)
    run = simulate(scene, **adv.simulate_kwargs())
    ref = simulate(scene, reference, n_axial=REFERENCE_AXIAL, n_bending=REFERENCE_BENDING, axial="dynamic")
    err = tracked_error(run, ref) if run.ok and ref.ok else math.inf
    return {
        "case": label, "scene": scene.name, "advice": adv.model_name, "effects": sorted(adv.effects),
        "n_axial": adv.n_axial, "n_bending": adv.n_bending, "output_foreshortening": adv.output_foreshortening,
        "method": adv.method, "tolerance": adv.tolerance, "predicted_error": adv.predicted_error,
        "actual_error": err, "within": bool(err <= adv.tolerance), "advice_cpu": adv.advice_cpu,
        "advised_cpu": run.cpu_time, "predicted_cpu": adv.predicted_cpu, "reference_cpu": ref.cpu_time,
        "cpu_ratio": run.cpu_time / ref.cpu_time if ref.cpu_time > 0 else math.nan,
        "advised_status": run.status, "reference_status": ref.status,
        "peak_deflection": adv.peak_deflection, "reference": reference,
    }


def _short(row) -> str:
    letters = {"axial": "a", "inertial": "i", "centrifugal": "c", "coriolis": "k", "foreshortening": "f", "rotary": "r",
               "relief": "m"}
    eff = "".join(letters[e] for e in ("axial", "inertial", "centrifugal", "coriolis", "foreshortening", "rotary", "relief")
                  if e in row["effects"])
    s = f"{row['advice']} ({eff or '-'}) n_a={row['n_axial']} n_b={row['n_bending']}"
    return s + (" +w_c out" if row["output_foreshortening"] else "")


def table(rows, first_advice_cpu=None) -> str:
    out = ["| case | reference | advice | predicted error [m] | actual error [m] | tolerance [m] | within | CPU advised / reference | advice CPU [s] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['case']} | {r.get('reference', 'F')} | {_short(r)} | {r['predicted_error']:.3g} | {r['actual_error']:.3g} | "
                   f"{r['tolerance']:.3g} | {'yes' if r['within'] else '**NO**'} | "
                   f"{r['advised_cpu']:.3g} s / {r['reference_cpu']:.3g} s = {r['cpu_ratio']:.2g} | {r['advice_cpu']:.3g} |")
    n_ok = sum(r["within"] for r in rows)
    ratios = [r["actual_error"] / r["predicted_error"] for r in rows if r["predicted_error"] > 0]
    cpu = [r["cpu_ratio"] for r in rows if math.isfinite(r["cpu_ratio"])]
    budget = [r["advice_cpu"] <= max(0.1 * r["advised_cpu"], 0.2) for r in rows]
    pc = [r["advised_cpu"] / r["predicted_cpu"] for r in rows if r["predicted_cpu"] > 0]
    out.append("")
    out.append(f"**{n_ok} of {len(rows)} cases within the tolerance.** Measured / predicted error: median "
               f"{np.median(ratios):.2g}, largest {max(ratios):.2g} (the advisor accepts a configuration when "
               f"{SAFETY:g} x its prediction is within the tolerance). CPU of the advised run / the reference's: "
               f"median {np.median(cpu):.2g}, range {min(cpu):.2g}-{max(cpu):.2g}. Advice within max(0.1 x the "
               f"advised run, 0.2 s): {sum(budget)} of {len(rows)} cases"
               + (f"; the first advice in a fresh process costs {first_advice_cpu:.2g} s more or less at once, since "
                  "it loads the pilot's compiled library (which the advised run in the same process then does not pay "
                  "again)" if first_advice_cpu is not None else "")
               + f". Measured / predicted CPU of the advised run: median {np.median(pc):.2g}, range "
               f"{min(pc):.2g}-{max(pc):.2g}.")
    return "\n".join(out)


BEGIN, END = "<!-- advisor:validation:begin -->", "<!-- advisor:validation:end -->"
PROMISE_BEGIN, PROMISE_END = "<!-- advisor:promise:begin -->", "<!-- advisor:promise:end -->"


def promise(rows) -> str:
    """The README's paragraph on what `--model auto` promises, from the validation rows."""
    n_ok = sum(r["within"] for r in rows)
    cpu = [r["cpu_ratio"] for r in rows if math.isfinite(r["cpu_ratio"])]
    ratios = [r["actual_error"] / r["predicted_error"] for r in rows if r["predicted_error"] > 0]
    nfr = sum(r.get("reference", "F") == "FR" for r in rows)
    return (f"`--model auto` promises that the tracked points (ends, midpoint, the scene's `[[point]]`s) stay within "
            f"max({TOL_REL:g} × their peak deflection, {TOL_ABS:g} m) of the first-order model with converged modes "
            f"(`--tol-rel`, `--tol-abs` to change it; `advise(..., reference='FR')` measures against F + relief, as "
            f"{nfr} of the cases do). On the {len(rows)} validation scenes of "
            f"[docs/advisor.md](docs/advisor.md) it held in {n_ok} of {len(rows)}; the measured error was at most "
            f"{max(ratios):.2g} × the predicted one, and the advised run cost a median {np.median(cpu):.2g} × the "
            f"reference's CPU (from docs/data/advisor_validation.json, written by `python -m flexbeam.tools.advisor_check`).")


def _replace_between(text: str, begin: str, end: str, body: str) -> str:
    i, j = text.index(begin), text.index(end)
    return text[: i + len(begin)] + "\n" + body + "\n" + text[j:]


def load(data: Path) -> tuple[list, float | None]:
    """(rows, first_advice_cpu) of a validation data file."""
    d = json.loads(Path(data).read_text())
    return d["rows"], d.get("first_advice_cpu")


def write(rows, doc: Path, data: Path, readme: Path | None = None, first_advice_cpu=None) -> None:
    atomic_write_text(data, json.dumps({"first_advice_cpu": first_advice_cpu, "rows": rows}, indent=1, default=float) + "\n")
    text = doc.read_text() if doc.exists() else f"{BEGIN}\n{END}\n"
    atomic_write_text(doc, _replace_between(text, BEGIN, END, table(rows, first_advice_cpu)))
    if readme is not None and readme.exists() and PROMISE_BEGIN in readme.read_text():
        atomic_write_text(readme, _replace_between(readme.read_text(), PROMISE_BEGIN, PROMISE_END, promise(rows)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.tools.advisor_check", description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", help="labels of the cases to run (default: all)")
    ap.add_argument("--doc", default="docs/advisor.md")
    ap.add_argument("--data", default="docs/data/advisor_validation.json")
    ap.add_argument("--readme", default="README.md", help="README whose advisor paragraph is rewritten ('' for none)")
    ap.add_argument("--held-out", action="store_true", help="run the held-out cases (point moments, controllers) "
                    "on the C backend and write their section and docs/data/advisor_heldout.json only")
    args = ap.parse_args(argv)
    if args.held_out:
        return main_held_out(args)
    rows = []
    t0 = time.perf_counter()
    c0 = time.process_time()  # the first advice in this process: loads the pilot's compiled library
    advise(builtin_scene("endpulse", t_end=1.0))
    first = time.process_time() - c0
    for label, build, reference in VALIDATION:
        if args.cases and label not in args.cases:
            continue
        row = run_case(label, build(), reference=reference)
        rows.append(row)
        print(f"[{time.perf_counter() - t0:6.0f} s] {label}: {_short(row)} predicted {row['predicted_error']:.3g} "
              f"actual {row['actual_error']:.3g} tol {row['tolerance']:.3g} {'ok' if row['within'] else 'OUTSIDE'}",
              file=sys.stderr, flush=True)
    write(rows, Path(args.doc), Path(args.data), Path(args.readme) if args.readme else None, first)
    return 0 if all(r["within"] for r in rows) else 1


def main_held_out(args) -> int:
    rows = []
    t0 = time.perf_counter()
    for label, build, kind in HELD_OUT:
        if args.cases and label not in args.cases:
            continue
        row = run_held_out(label, build(), kind)
        rows.append(row)
        print(f"[{time.perf_counter() - t0:6.0f} s] {label}: {_short(row)} predicted {row['predicted_error']:.3g} "
              f"measured {row['actual_error']:.3g} tol {row['tolerance']:.3g} {'ok' if row['within'] else 'OUTSIDE'}"
              f"{'' if row['under_prediction'] else ' ABOVE THE PREDICTION'}", file=sys.stderr, flush=True)
    data = Path(args.data).with_name("advisor_heldout.json")
    atomic_write_text(data, json.dumps({"rows": rows}, indent=1, default=float) + "\n")
    doc = Path(args.doc)
    text = doc.read_text()
    atomic_write_text(doc, _replace_between(text, HELD_BEGIN, HELD_END, held_out_table(rows)))
    return 0 if all(r["within"] and r["under_prediction"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
