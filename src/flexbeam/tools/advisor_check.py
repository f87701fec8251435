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
    args = ap.parse_args(argv)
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


if __name__ == "__main__":
    raise SystemExit(main())
