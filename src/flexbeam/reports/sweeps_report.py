"""The numbers of docs/sweeps.md's fidelity map, rendered from the committed data (issue 25).

    python -m flexbeam.reports.sweeps_report [--update-doc]
    python -m flexbeam.reports.sweeps_report --from-sweep DIR   # copy a sweep's results into docs/data

The data, all written by ``flexbeam sweep --preset fidelity --workers 2 --out DIR --check-advisor``
(and ``... --check-advisor --tol-rel 0.1 --tol-abs 1``), copied by ``--from-sweep DIR``:

* docs/data/fidelity_map_sweep.json: the sweep's record (DIR/sweep.json: spec, counts, times);
* docs/data/fidelity_map_results.csv: DIR/results.csv, one row per run, only the columns used here;
* docs/data/fidelity_map_advisor.csv, fidelity_map_advisor_rel0.1_abs1.csv: DIR/advisor*.csv.

Sections (between ``<!-- sweeps:NAME:begin ... -->`` and ``<!-- sweeps:NAME:end -->``): ``cost`` (the
record and the runs' backend, method, compile time), ``table`` (``flexbeam plot-sweep --summary``
of the results), ``map`` (the bullets), ``advisor``, ``advisor-picks`` and ``advisor-loose`` (the two advisor checks).
Nothing is measured here: the sweep is the measurement.  tests/test_sweeps_report.py checks
doc == render(data), and that the data hold every run of the preset's grid.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from flexbeam.reports import docsections
from flexbeam.reports.stability_report import write_atomic

DATA = Path("docs/data/fidelity_map_sweep.json")
RESULTS = Path("docs/data/fidelity_map_results.csv")
ADVISOR = Path("docs/data/fidelity_map_advisor.csv")
ADVISOR_LOOSE = Path("docs/data/fidelity_map_advisor_rel0.1_abs1.csv")
LOOSE_NAME = "advisor_rel0.1_abs1.csv"
DOC = Path("docs/sweeps.md")
SECTIONS = ("cost", "table", "map", "advisor", "advisor-picks", "advisor-loose")
#: the columns of DIR/results.csv kept in docs/data/fidelity_map_results.csv
RESULT_COLUMNS = ("fac", "T_e", "model", "role", "status", "cpu_s", "compile_s", "method", "backend",
                  "peak_deflection", "ref_distance", "ref_theta_error")
#: the columns of DIR/advisor*.csv kept
ADVISOR_COLUMNS = ("fac", "T_e", "effects", "n_axial", "n_bending", "tolerance", "predicted_error",
                   "actual_error", "within", "peak_deflection", "advice_cpu", "advised_cpu",
                   "reference_cpu", "cpu_ratio", "advised_status", "reference_status")
_LETTERS = {"axial": "a", "inertial": "i", "centrifugal": "c", "coriolis": "k",
            "foreshortening": "f", "rotary": "r"}
_NAMES = {"aickfr": "F itself", "aickf": "F without the rotary inertia", "ickf": "F without axial dofs",
          "ickfr": "F without axial dofs", "-": "no effects at all", "ick": "Sz-like",
          "ickr": "Sz", "aick": "Z-like", "aickr": "Z", "f": "dynamic stiffening only"}


def _begin(name: str) -> str:
    return f"<!-- sweeps:{name}:begin (python -m flexbeam.reports.sweeps_report --update-doc) -->"


def _end(name: str) -> str:
    return f"<!-- sweeps:{name}:end -->"


# --------------------------------------------------------------------------------------------
# the data
# --------------------------------------------------------------------------------------------
def _read_csv(path) -> list[dict]:
    from flexbeam.tools.sweep.client import read_results
    return read_results(path)[1]


def copy_from_sweep(directory: Path, root: Path = Path(".")) -> list[Path]:
    """DIR of a fidelity sweep (with both advisor checks) → the compact files under docs/data."""
    directory = Path(directory)
    out = []
    rec = json.loads((directory / "sweep.json").read_text())
    write_atomic(root / DATA, json.dumps(rec, indent=1) + "\n")
    out.append(root / DATA)
    for src, dst, cols in ((directory / "results.csv", RESULTS, RESULT_COLUMNS),
                           (directory / "advisor.csv", ADVISOR, ADVISOR_COLUMNS),
                           (directory / LOOSE_NAME, ADVISOR_LOOSE, ADVISOR_COLUMNS)):
        with open(src, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([r[c] for c in cols])
        write_atomic(root / dst, buf.getvalue())
        out.append(root / dst)
    return out


def load(root: Path = Path(".")) -> dict:
    return {"record": json.loads((root / DATA).read_text()), "results": _read_csv(root / RESULTS),
            "advisor": _read_csv(root / ADVISOR), "advisor_loose": _read_csv(root / ADVISOR_LOOSE),
            "results_path": root / RESULTS}


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _g(x: float, d: int = 2) -> str:
    """Two decimals, or one significant digit below 0.01."""
    return f"{x:.{d}f}" if abs(x) >= 0.01 else f"{x:.1g}"


def _span(a, b, fmt="{:g}", unit="") -> str:
    return f"{fmt.format(a)}{unit}" if fmt.format(a) == fmt.format(b) else f"{fmt.format(a)}–{fmt.format(b)}{unit}"


class _Map:
    def __init__(self, rows):
        self.rows = [r for r in rows if r.get("role") == "run"]
        self.facs = sorted({r["fac"] for r in self.rows})
        self.tes = sorted({r["T_e"] for r in self.rows})
        self.by = {(r["model"], r["fac"], r["T_e"]): r for r in self.rows}

    def v(self, model, fac, te, col="ref_distance"):
        return self.by[(model, fac, te)][col]

    def within_up_to(self, model, te, thr=1.0):
        """The largest fac up to which (every fac below included) the model is within thr of F."""
        last = None
        for f in self.facs:
            if self.v(model, f, te) < thr:
                last = f
            else:
                break
        return last

    def beyond_from(self, models, te, thr=100.0):
        """The smallest fac from which on (every fac above included) all the models are beyond thr."""
        first = None
        for f in reversed(self.facs):
            if all(self.v(m, f, te) > thr for m in models):
                first = f
            else:
                break
        return first


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------
def _cost(record: dict, rows: list[dict]) -> str:
    counts = record["counts"]
    status = (f"all `{next(iter(counts))}`" if len(counts) == 1
              else ", ".join(f"{n} `{k}`" for k, n in sorted(counts.items())))
    grid = " × ".join(f"{len(g['values'])} {g['key']}" for g in record["spec"]["grid"])
    models = len(record["spec"]["models"])
    # a resumed sweep (the advisor checks rerun the command) keeps its sessions: the ones that ran
    sessions = [x for x in record.get("sessions", [record]) if x.get("ran")]
    wall = sum(x["wall_s"] for x in sessions)
    ran = sum(x["ran"] for x in sessions)
    main = max(sessions, key=lambda x: x["ran"])
    where = (f"{len(sessions)} sessions" if len(sessions) > 1 else "")
    cluster = "local cluster" if main["scheduler"] == "local" else f"cluster at {main['scheduler']}"
    backends = sorted({r["backend"] for r in rows})
    methods = sorted({r["method"] for r in rows})
    comp = [r["compile_s"] for r in rows if isinstance(r.get("compile_s"), float)]
    built = sum(c > 0.5 for c in comp)
    kernels = (f"{sum(comp):.0f} s of the runs' time was compiling ({built} runs built a kernel: the run\n"
               "started with an empty kernel cache)" if built else
               "the compiled kernels were already in the disk cache")
    return (
        f"**Cost of the map** (from the record): {record['runs']} runs ({grid} × {models} models), {status}, "
        + ("run" if ran == record["runs"] else f"{ran} of them run")
        + f" in {wall:.0f} s of wall time{' in ' + where if where else ''} on the\n"
        f"{cluster} of {main['workers']} workers, {record['cpu_s_total']:.0f} s of integration CPU time in total "
        f"(backend {', '.join(backends)}, {', '.join(methods)} for every\n"
        f"model); {kernels}.\n")


def _table(results_path) -> str:
    from flexbeam.tools.sweepplot import summary_table
    return summary_table(results_path)


def _map(rows: list[dict], record: dict) -> str:
    M = _Map(rows)
    te = M.tes
    # above the critical rate
    onset = {t: M.beyond_from(("Z", "Sz"), t) for t in te}
    common = max(onset.values())
    early = sorted({f for f in onset.values() if f < common})
    early_txt = "; ".join(f"from {f:g} at T_e = " + ", ".join(f"{t:g}" for t in te if onset[t] == f) + " s"
                          for f in early)
    defl = [M.v(m, common, t, "peak_deflection") for m in ("Z", "Sz") for t in te]
    f_defl = max(M.v("F", f, t, "peak_deflection") for f in M.facs for t in te)
    # below it
    z = {t: M.within_up_to("Z", t) for t in te}
    z_late = [z[t] for t in te if t >= 50]
    low = {m: {t: M.within_up_to(m, t) for t in te} for m in ("Sz", "Un")}
    lo_t, hi_t = te[0], te[-1]
    lo = min(low[m][lo_t] for m in low)
    hi = max(low[m][hi_t] for m in low)

    def _fac(x):
        return "none" if x is None else f"{x:g}"
    # the paper's cases
    marks = record["spec"]["marks"]
    (m1, m2) = marks[0], marks[1]
    f1, t1, f2, t2 = m1["fac"], m1["T_e"], m2["fac"], m2["T_e"]
    sz1, z1 = M.v("Sz", f1, t1), M.v("Z", f1, t1)
    th1 = M.v("Sz", f1, t1, "ref_theta_error")
    d2 = [M.v(m, f2, t2) for m in ("Z", "Sz")]
    th2 = [M.v(m, f2, t2, "ref_theta_error") for m in ("Z", "Sz")]
    pd2 = [M.v(m, f2, t2, "peak_deflection") for m in ("Z", "Sz")]
    pdF2 = M.v("F", f2, t2, "peak_deflection")
    # F without axial dofs
    fna = [M.v("F-noaxial", f, t) for f in M.facs for t in te]
    fna1 = [M.within_up_to("F-noaxial", t) for t in te]
    cpu = {m: np.median([r["cpu_s"] for r in M.rows if r["model"] == m]) * 1e3 for m in ("F-noaxial", "Sz", "F")}
    fna_th = M.v("F-noaxial", f1, t1, "ref_theta_error")
    return (
        "* **Above the critical rate the zero-order models fail**: Z and Sz are more than 100 m from F from\n"
        f"  fac = {common:g} on at every spin-up time" + (f" ({early_txt})" if early else "")
        + f"; at fac {common:g} their end deflection\n"
        f"  reaches {_span(min(defl), max(defl), '{:.0f}')} m (F: below {math.ceil(f_defl):d} m anywhere on the map). "
        "The boundary is vertical: it is the spin\n"
        "  rate, not how fast it is reached, that matters (SPEC §4: K55 loses definiteness at θ̇ = ω₁).\n"
        "* **Below it, the maneuver time matters**: the distance to F grows with the spin rate and\n"
        f"  shrinks with the spin-up time; Z stays within 1 m of F up to fac {_fac(z[20.0])} for T_e = 20 s and up to\n"
        f"  {_span(min(z_late), max(z_late))} for T_e ≥ 50 s; Sz and Un only up to fac {_fac(lo)} (T_e = {lo_t:g} s) "
        f"to {_fac(hi)} (T_e = {hi_t:g} s). Much of these distances is\n"
        "  the frame angle drifting (at the ends, 100 m from the centroid, 0.01 rad is 1 m): the `ref_theta_error`\n"
        "  column has it.\n"
        f"* **The paper's two cases**: at fac {f1:g}, T_e = {t1:g} s, Sz is {sz1:.2g} m from F (frame angle {th1:.2g} rad\n"
        f"  off) and Z {z1:.2g} m; at fac {f2:g} both are {_span(min(d2), max(d2), '{:.0f}')} m off "
        f"(the frame angle {_span(min(th2), max(th2), '{:.3g}')} rad off) with a "
        f"{_span(min(pd2), max(pd2), '{:.0f}')} m end deflection where F\n"
        f"  has {pdF2:.3g} m — the paper's qualitative result, and two points of this map.\n"
        f"* **F without axial dofs** is the cheap model that stays close: within {max(fna):.3g} m of F everywhere\n"
        f"  (within 1 m up to fac {_span(min(fna1), max(fna1))}), at about the cost of Sz ({cpu['F-noaxial']:.0f} ms "
        f"and {cpu['Sz']:.0f} ms against F's {cpu['F']:.0f} ms per run). What it\n"
        "  misses is the axial stretch's effect on the moment of inertia (the Sxψ q term of m33), which\n"
        f"  makes the frame angle drift: {fna_th:.2g} rad at fac {f1:g}, T_e = {t1:g} s.\n")


def _code(r) -> str:
    eff = str(r.get("effects") or "").split(";")
    return "".join(_LETTERS[e] for e in _LETTERS if e in eff) or "-"


def _pts(k: int) -> str:
    return f"{k} point" if k == 1 else f"{k} points"


def _where(rs) -> str:
    f = sorted({r["fac"] for r in rs})
    t = sorted({r["T_e"] for r in rs})
    return f"fac {_span(f[0], f[-1])}, T_e = {_span(t[0], t[-1], unit=' s')}"


def _accuracy(rows) -> tuple[str, dict]:
    from flexbeam.tools.advisor import SAFETY
    n = len(rows)
    ok = [r for r in rows if r["within"] in ("true", "True", True)]
    rat = np.array([r["actual_error"] / r["tolerance"] for r in rows])
    mp = np.array([r["actual_error"] / r["predicted_error"] for r in rows])
    cr = np.array([r["cpu_ratio"] for r in rows])
    under = int((mp > 1).sum())
    within = f"**all {n} grid points**" if len(ok) == n else f"**{len(ok)} of {n} grid points**"
    s = {"n": n, "within": within, "rat": rat, "mp": mp, "cr": cr, "under": under,
         "adv": sum(r["advised_cpu"] for r in rows), "ref": sum(r["reference_cpu"] for r in rows),
         "advice": sum(r["advice_cpu"] for r in rows), "safety": SAFETY, "all_ok": len(ok) == n}
    return within, s


def _advisor(rows, map_rows) -> str:
    _, s = _accuracy(rows)
    tol = [r["tolerance"] for r in rows]
    codes = Counter(_code(r) for r in rows)
    zero_order = [c for c in codes if "f" not in c]
    groups = []
    for c, k in codes.most_common():
        rs = [r for r in rows if _code(r) == c]
        groups.append(f"`{c}` ({_NAMES.get(c, c)}, {_pts(k)}, {_where(rs)})")
    ax = [r for r in rows if "a" in _code(r)]
    na = Counter(int(r["n_axial"]) for r in ax)
    na_main = na.most_common(1)[0][0]
    na_other = "; ".join(f"{v} at {_pts(k)} ({_where([r for r in ax if int(r['n_axial']) == v])})"
                         for v, k in sorted(na.items()) if v != na_main)
    nb = Counter(int(r["n_bending"]) for r in rows)
    nb_lo, nb_hi = min(nb), max(nb)
    M = _Map(map_rows)
    zero_min = min(M.v(m, f, t) for m in ("Un", "Z", "Sz") for f in M.facs for t in M.tes)
    under = (f"; the {s['under']} points where it underestimates were still inside" if s["under"] and s["all_ok"]
             else f"; it underestimates at {s['under']} points" if s["under"] else "")
    txt = (
        f"With the advisor's default tolerance, max(1 % of the peak deflection, 1 cm) "
        f"({_span(min(tol) * 100, max(tol) * 100, '{:.2g}')} cm over this\n"
        f"map), the advised configuration was within the tolerance of the reference at {s['within']}\n"
        f"(DIR/advisor.csv of that run): the actual error was {_g(np.median(s['rat']))} of the tolerance at the median "
        f"and {_g(s['rat'].max())} at the\nworst point; "
        f"measured / predicted error median {_g(np.median(s['mp']))}, range {_g(s['mp'].min())}–{_g(s['mp'].max())} "
        f"(the\nadvisor accepts a configuration when {s['safety']:g} × its "
        f"prediction is within the tolerance{under}).\nThe advised runs took {_g(np.median(s['cr']))} of the "
        f"reference's CPU time at the median (range {_g(s['cr'].min())}–{_g(s['cr'].max())}):\n"
        f"{s['adv']:.3g} s against {s['ref']:.3g} s over the map, plus {s['advice']:.3g} s for the {s['n']} advices "
        "themselves.\n")
    return txt, (
        ("At a centimetre the advisor never picks a zero-order model" if not zero_order else
         f"At a centimetre the advisor picks a zero-order model at {sum(codes[c] for c in zero_order)} points")
        + ": the advice is\n" + ";\n".join(groups) + ".\n"
        f"Axial modes: {na_main} at {na[na_main]} of the {len(ax)} points with axial dofs"
        + (f", {na_other}" if na_other else "") + "; bending modes: "
        f"from {nb_lo} ({nb[nb_lo]} points, {_where([r for r in rows if int(r['n_bending']) == nb_lo])}) to "
        f"{nb_hi} ({_pts(nb[nb_hi])}).\n"
        + ("That agrees with the map above: Un, Z and Sz are never within 10 cm of F (n_b = 4) anywhere on it "
           f"(closest: {zero_min:.2g} m).\n" if zero_min >= 0.1 else
           f"Un, Z or Sz come within 10 cm of F (n_b = 4) on the map above (closest: {zero_min:.2g} m).\n"))


#: the map's model that a zero-order advice is like (its effects, with the rotary inertia or not)
_LIKE = {"ick": "Sz", "ickr": "Sz", "aick": "Z", "aickr": "Z"}


def _advisor_loose(rows, map_rows) -> str:
    _, s = _accuracy(rows)
    M = _Map(map_rows)
    zo = [r for r in rows if _code(r) in _LIKE]
    zo_ok = sum(M.v(_LIKE[_code(r)], r["fac"], r["T_e"]) < 1.0 for r in zo)
    zo_txt = (f"The zero-order advices ({', '.join(f'`{c}`' for c in sorted({_code(r) for r in zo}))}) "
              f"are all at fac ≤ {max(r['fac'] for r in zo):g}; at {zo_ok} of their {len(zo)} points the "
              "map above has the model they are like (Sz for `ick`, Z for `aick`) within 1 m of F.\n"
              if zo else "")
    tol = [r["tolerance"] for r in rows]
    pd = max(r["peak_deflection"] for r in rows)
    codes = Counter(_code(r) for r in rows)
    groups = []
    for c, k in codes.most_common():
        rs = [r for r in rows if _code(r) == c]
        nbs = Counter(int(r["n_bending"]) for r in rs)
        extra = (f", estimated peak deflection below {max(r['peak_deflection'] for r in rs):.2g} m" if c == "-" else
                 f", bending modes {_span(min(nbs), max(nbs))}")
        groups.append(f"`{c}` ({_NAMES.get(c, c)}, {_pts(k)}, {_where(rs)}{extra})")
    facs = sorted({r["fac"] for r in rows})
    f_from = None
    for f in reversed(facs):  # the smallest fac from which on every advice has dynamic stiffening
        if all("f" in _code(r) for r in rows if r["fac"] == f):
            f_from = f
        else:
            break
    stiff = [r for r in rows if f_from is not None and r["fac"] >= f_from]
    few = sum(int(r["n_bending"]) <= 4 for r in stiff)
    stiff_txt = (f"Every advice from fac {f_from:g} on has dynamic stiffening (`f`): {_pts(len(stiff))}, "
                 f"{few} of them with at most 4 bending modes.\n" if stiff else "")
    tol_txt = (f"{tol[0]:g} m everywhere on this map" if len(set(tol)) == 1 else
               f"{min(tol):.2g}–{max(tol):.2g} m over this map")
    return (
        f"With a looser tolerance, max(10 % of the peak deflection, 1 m) ({tol_txt}: the\n"
        f"advisor's estimate of the peak deflection stays below {math.ceil(pd):d} m), the advice changes over the map, "
        f"and is within the tolerance at {s['within']}\n"
        f"(actual / tolerance median {_g(np.median(s['rat']))}, largest {_g(s['rat'].max())}; "
        f"measured / predicted error median {_g(np.median(s['mp']))}, range "
        f"{_g(s['mp'].min())}–{_g(s['mp'].max())}). The advice:\n" + ";\n".join(groups) + ".\n" + zo_txt + stiff_txt +
        f"The advised runs took {_g(np.median(s['cr']))} of the reference's CPU time at the median "
        f"({s['adv']:.3g} s against {s['ref']:.3g} s over the map), and the {s['n']} advices {s['advice']:.3g} s.\n")


def render_sections(data: dict) -> dict[str, str]:
    adv, adv2 = _advisor(data["advisor"], data["results"])
    return {"cost": _cost(data["record"], data["results"]),
            "table": _table(data["results_path"]),
            "map": _map(data["results"], data["record"]),
            "advisor": adv,
            "advisor-picks": adv2,
            "advisor-loose": _advisor_loose(data["advisor_loose"], data["results"])}


def doc_sections(text: str) -> dict[str, str]:
    """name → text between the markers (ValueError naming the first missing marker)."""
    return docsections.read(text, SECTIONS, _begin, _end, "docs/sweeps.md")


def render_doc(text: str, data) -> str:
    return docsections.replace(text, render_sections(data), _begin, _end)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.sweeps_report", description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=Path("."), help="the repository (default .)")
    ap.add_argument("--from-sweep", type=Path, metavar="DIR",
                    help="first copy DIR/sweep.json, results.csv, advisor.csv and "
                         f"{LOOSE_NAME} into docs/data (only the columns used)")
    ap.add_argument("--update-doc", action="store_true", help=f"re-render the marked sections of {DOC}")
    args = ap.parse_args(argv)
    if args.from_sweep:
        for p in copy_from_sweep(args.from_sweep, args.root):
            print(f"wrote {p}")
    data = load(args.root)
    if args.update_doc:
        write_atomic(args.root / DOC, render_doc((args.root / DOC).read_text(), data))
    for name, md in render_sections(data).items():
        print(f"[{name}]\n{md}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
