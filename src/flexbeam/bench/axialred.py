"""Benchmark section "axred" (issue 14): F with reduced axial dofs against F with integrated ones.

    python -m flexbeam.bench.axialred [--quick] [--out docs/data/axial_reduced.json]

For each case (freespin fac 0.8 and 1.2, spinup fac 0.8; the paper's beam and a 10x stiffer one,
E x 10), in the same process and interleaved: F with n_a integrated axial dofs (the reference of the
comparison), F with the reduced axial dofs (simulate(axial='reduced')), F without axial dofs and F
with the static condensation (axial='quasistatic'). CPU times are medians of `repeats` interleaved
runs (compiled backend, DOP853); errors are the largest distance of the tracked points (ends,
midpoint) from the integrated run over the whole horizon. :func:`section` renders the Markdown
that bench/REPORT.md and docs/axial.md show (the docs check that their copy matches the data).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

NOAX = frozenset({"inertial", "centrifugal", "coriolis", "foreshortening", "rotary"})
CASES = (("freespin", 0.8, 1.0), ("freespin", 1.2, 1.0), ("spinup", 0.8, 1.0),
         ("freespin", 0.8, 10.0), ("freespin", 1.2, 10.0), ("spinup", 0.8, 10.0))
VARIANTS = (("integrated", dict(model="F", axial="dynamic")),
            ("reduced", dict(model="F", axial="reduced")),
            ("no axial dofs", dict(model=NOAX)),
            ("quasistatic", dict(model="F", axial="quasistatic")))
#: issue 14 targets
TARGET_ERR = 0.01
TARGET_RATIO = 3.0
DEFAULT = "docs/data/axial_reduced.json"


def _scene(name, fac, e_scale, t_end=None):
    from flexbeam.scenes import builtin_defaults, builtin_scene

    E = builtin_defaults(name)["beam.youngs_modulus"] * e_scale
    kw = {"fac": fac, "beam.youngs_modulus": E}
    if t_end is not None:
        kw["t_end"] = t_end
    return builtin_scene(name, **kw)


def _err(a, b):
    return max(float(np.max(np.hypot(*(a.points[p] - b.points[p]).T))) for p in b.points)


def measure(cases=CASES, repeats=3, t_end=None, n_axial=3, n_bending=6, rtol=1e-9, backend="auto", log=None):
    """Rows of the comparison (see the module docstring)."""
    import flexbeam
    from flexbeam.bench.common import run_backend
    from flexbeam.structure.modes import axial_frequencies

    rows = []
    for name, fac, es in cases:
        sc = _scene(name, fac, es, t_end)
        common = dict(n_bending=n_bending, rtol=rtol, backend=backend)
        kws = {lab: dict(common, **kw, **({"n_axial": n_axial} if kw["model"] == "F" else {})) for lab, kw in VARIANTS}
        for kw in kws.values():  # the C backend has no static condensation: that variant runs on numba (or NumPy)
            kw["backend"] = run_backend(None, backend, axial=kw.get("axial"))
        for kw in kws.values():  # compile / warm
            flexbeam.simulate(sc, t_end=min(0.5, sc.t_end), **kw)
        cpu = {lab: [] for lab in kws}
        res = {}
        for _ in range(repeats):
            for lab, kw in kws.items():
                r = flexbeam.simulate(sc, **kw)
                cpu[lab].append(r.cpu_time)
                res[lab] = r
        ref = res["integrated"]
        thd = float(np.max(np.abs(ref.nud[:, 2])))
        wa = float(axial_frequencies(sc.beam, 1)[0])
        row = {"scene": name, "fac": fac, "E_scale": es, "t_end": float(sc.t_end), "n_axial": n_axial,
               "n_bending": n_bending, "rtol": rtol, "omega_axial_1": wa, "theta_dot_max": thd,
               "epsilon": thd / wa, "variants": {}}
        for lab, r in res.items():
            row["variants"][lab] = {"status": r.status, "backend": r.backend, "nfev": int(r.nfev),
                                    "cpu_s": statistics.median(cpu[lab]),
                                    "cpu_runs": cpu[lab], "err_m": 0.0 if lab == "integrated" else _err(r, ref)}
        v = row["variants"]
        row["ratio_reduced_to_noaxial"] = v["reduced"]["cpu_s"] / v["no axial dofs"]["cpu_s"]
        row["speedup_vs_integrated"] = v["integrated"]["cpu_s"] / v["reduced"]["cpu_s"]
        row["pass_err"] = v["reduced"]["err_m"] <= TARGET_ERR
        row["pass_ratio"] = row["ratio_reduced_to_noaxial"] <= TARGET_RATIO
        rows.append(row)
        if log:
            log("axred", f"{name} fac {fac} E x{es:g}: reduced err {v['reduced']['err_m']:.2e} m, "
                         f"CPU {v['reduced']['cpu_s']:.3f} s = {row['ratio_reduced_to_noaxial']:.2f}x no-axial")
    return rows


def run(ctx):
    """The bench section: all cases (full) or one shortened case (quick/tiny)."""
    full = ctx.cfg.mode == "full"
    cases = CASES if full else CASES[:1]
    rows = measure(cases, repeats=ctx.cfg.repeats if full else 1, t_end=None if full else 10.0,
                   backend=ctx.cfg.backend, log=ctx.log)
    return {"rows": rows, "mode": ctx.cfg.mode}


def section(data) -> list[str]:
    """Markdown of the comparison (a heading-less block)."""
    rows = data["rows"]
    L = []
    hdr = ["case", "ε = θ̇/ω_a1", "integrated: nfev, CPU", "reduced: nfev, CPU, error",
           "no axial dofs: nfev, CPU, error", "quasistatic: error", "reduced / no axial (CPU)", "targets"]
    L.append("| " + " | ".join(hdr) + " |")
    L.append("|" + "---|" * len(hdr))
    for r in rows:
        v = r["variants"]
        case = f"{r['scene']} {r['fac']:g}, E x{r['E_scale']:g}, {r['t_end']:g} s"
        L.append("| " + " | ".join([
            case, f"{r['epsilon']:.3f}",
            f"{v['integrated']['nfev']}, {v['integrated']['cpu_s']:.3f} s",
            f"{v['reduced']['nfev']}, {v['reduced']['cpu_s']:.3f} s, {v['reduced']['err_m'] * 1e3:.2g} mm",
            f"{v['no axial dofs']['nfev']}, {v['no axial dofs']['cpu_s']:.3f} s, {v['no axial dofs']['err_m']:.3f} m",
            f"{v['quasistatic']['err_m']:.3f} m",
            f"{r['ratio_reduced_to_noaxial']:.2f}x",
            ("error ok" if r["pass_err"] else "ERROR") + ", " + ("CPU ok" if r["pass_ratio"] else "CPU over"),
        ]) + " |")
    worst_e = max(r["variants"]["reduced"]["err_m"] for r in rows)
    worst_r = max(r["ratio_reduced_to_noaxial"] for r in rows)
    med_s = statistics.median(r["speedup_vs_integrated"] for r in rows)
    L.append("")
    L.append(f"Reduced axial dofs: largest error {worst_e * 1e3:.2f} mm (target ≤ {TARGET_ERR * 1e3:.0f} mm), CPU at most "
             f"{worst_r:.2f}x that of F without axial dofs (target ≤ {TARGET_RATIO:g}x), a median {med_s:.0f}x faster "
             "than integrating the axial dofs. Errors: the largest distance of the tracked points (ends, midpoint) "
             "from F with integrated axial dofs over the horizon; CPU: medians of interleaved runs in the same process "
             f"({_backends(rows)}, DOP853, n_a = {rows[0]['n_axial']}, n_b = {rows[0]['n_bending']}, rtol {rows[0]['rtol']:g}).")
    return L


def _backends(rows) -> str:
    """'compiled backend' (data without backends), or which backend the variants ran on."""
    by = {}
    for r in rows:
        for lab, v in r["variants"].items():
            if v.get("backend"):
                by.setdefault(v["backend"], [])
                if lab not in by[v["backend"]]:
                    by[v["backend"]].append(lab)
    if not by:
        return "compiled backend"
    from flexbeam.bench.common import backend_name

    if len(by) == 1:
        return f"{backend_name(next(iter(by)))} backend"
    main = max(by, key=lambda b: len(by[b]))
    return f"{backend_name(main)} backend" + "".join(
        f", {' and '.join(labs)} on {backend_name(b)}" + (" (no C form)" if main == "c" and "quasistatic" in labs else "")
        for b, labs in by.items() if b != main)


ANCF_CASES = (("freespin", 0.8, 20.0), ("freespin", 1.2, 20.0), ("spinup", 0.8, 60.0))
ANCF_DEFAULT = "docs/data/axial_reduced_ancf.json"


def measure_ancf(cases=ANCF_CASES, elements=32, log=None):
    """Distance of F (default modes, n_a = 2, n_b = 4) with integrated and with reduced axial dofs from
    the Exudyn ANCF reference (flexbeam.references.crosscheck; needs the [crosscheck] extra)."""
    import flexbeam
    from flexbeam.references.ancf import simulate_ancf
    from flexbeam.references.crosscheck import compare_runs

    rows = []
    for name, fac, t_end in cases:
        sc = _scene(name, fac, 1.0, t_end)
        ac = simulate_ancf(sc, elements).columns()
        row = {"scene": name, "fac": fac, "t_end": t_end, "elements": elements}
        for lab, ax in (("integrated", "dynamic"), ("reduced", "reduced")):
            r = flexbeam.simulate(sc, "F", method="DOP853", axial=ax)
            c = compare_runs(r.columns(), ac)
            row[lab] = {"position_m": max(c["points"][p]["position"]["max"] for p in c["points"]),
                        "deflection_m": max(c["points"][p]["deflection"]["max"] for p in c["points"]
                                            if "deflection" in c["points"][p])}
        rows.append(row)
        if log:
            log("axred", f"ANCF {name} {fac}: integrated {row['integrated']['position_m']:.2e} m, "
                         f"reduced {row['reduced']['position_m']:.2e} m")
    return {"rows": rows}


def section_ancf(data) -> list[str]:
    """Markdown table of measure_ancf."""
    L = ["| case | F integrated: position / deflection | F reduced: position / deflection |", "|---|---|---|"]
    for r in data["rows"]:
        L.append(f"| {r['scene']} {r['fac']:g}, {r['t_end']:g} s | {r['integrated']['position_m']:.2g} m / "
                 f"{r['integrated']['deflection_m']:.2g} m | {r['reduced']['position_m']:.2g} m / "
                 f"{r['reduced']['deflection_m']:.2g} m |")
    L.append("")
    L.append(f"Largest distance from the ANCF reference ({data['rows'][0]['elements']} elements) of the tracked "
             "points over the run, F at its default modes (n_a = 2, n_b = 4), DOP853 (the cross-check tolerance "
             "of the tests is 1 cm).")
    return L


DOC = "docs/axial.md"
BEGIN, END = "<!-- axred:table:begin -->", "<!-- axred:table:end -->"


ANCF_BEGIN, ANCF_END = "<!-- axred:ancf:begin -->", "<!-- axred:ancf:end -->"


def doc_block(text: str, begin=BEGIN, end=END) -> str:
    """A generated block of docs/axial.md (between the markers begin and end)."""
    a, b = text.index(begin) + len(begin), text.index(end)
    return text[a:b].strip("\n")


def update_doc(path, data, begin=BEGIN, end=END, render=None) -> None:
    """Write render(data) (default: section) between the markers of the doc at `path`."""
    from flexbeam.io import atomic_write_text

    p = Path(path)
    text = p.read_text(encoding="utf-8")
    a, b = text.index(begin) + len(begin), text.index(end)
    atomic_write_text(p, text[:a] + "\n" + "\n".join((render or section)(data)) + "\n" + text[b:])


def main(argv=None) -> int:
    from flexbeam.bench.common import write_json

    ap = argparse.ArgumentParser(prog="python -m flexbeam.bench.axialred", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path(DEFAULT))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one case, 10 s")
    ap.add_argument("--ancf", action="store_true", help=f"the Exudyn cross-check instead (writes {ANCF_DEFAULT})")
    a = ap.parse_args(argv)
    if a.ancf:
        out = Path(ANCF_DEFAULT) if a.out == Path(DEFAULT) else a.out
        data = measure_ancf(log=lambda k, m: print(f"[{k}] {m}", file=sys.stderr, flush=True))
        write_json(out, data)
        if out == Path(ANCF_DEFAULT) and Path(DOC).exists():
            update_doc(DOC, data, ANCF_BEGIN, ANCF_END, section_ancf)
        print("\n".join(section_ancf(data)))
        return 0
    cases = CASES[:1] if a.quick else CASES
    rows = measure(cases, repeats=a.repeats, t_end=10.0 if a.quick else None,
                   log=lambda k, m: print(f"[{k}] {m}", file=sys.stderr, flush=True))
    data = {"rows": rows, "mode": "quick" if a.quick else "full"}
    write_json(a.out, data)
    if a.out == Path(DEFAULT) and Path(DOC).exists():
        update_doc(DOC, data)
    print("\n".join(section(data)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
