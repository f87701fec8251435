"""README's benchmark headlines, rendered from the committed benchmark data (never typed in).

    python -m flexbeam.bench.headlines            # rewrite the README section from bench/data
    python -m flexbeam.bench.headlines --check    # exit 1 (with a diff) when README disagrees

The section is the text between ``<!-- bench:headlines:begin -->`` and
``<!-- bench:headlines:end -->`` in README.md; ``make bench`` rewrites it after the report, and a
test fails when README and the committed ``bench/data/results.json`` disagree.
"""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

from flexbeam.bench.common import fmt_m, fmt_s, read_json

BEGIN = "<!-- bench:headlines:begin -->"
END = "<!-- bench:headlines:end -->"
ROOT = Path(__file__).resolve().parents[3]


def _x(v, spec=".0f"):
    return format(v, spec) + "×"


def render(results: dict) -> str:
    """The headline bullets (Markdown) from the results of a full benchmark run."""
    bl = results.get("baselines") or {}
    t1, t2 = bl.get("target_transport"), bl.get("target_freespin")
    fx, dv, wp = results.get("fixed"), results.get("derivation"), results.get("workprecision")
    L = []
    if t1:
        pairs = [h / o for h, o in zip(t1["hand_runs"], t1["ours_runs"]) if o > 0]
        s = (f"- `transport` with Sz, n_b = 4, rtol 1e-8: the integration takes {fmt_s(t1['ours_cpu_s'])} of CPU "
             f"with the compiled {'C ' if t1.get('ours_backend') == 'c' else ''}backend, **{_x(t1['ratio'])}** less than a straightforward hand-written NumPy "
             f"implementation with `solve_ivp` (target ≥ 30×"
             + (f"; interleaved pairs {min(pairs):.0f}–{max(pairs):.0f}×" if len(pairs) > 1 else "") + "). "
             f"Both need about the same evaluations ({t1['ours_nfev']} and {t1['hand_nfev']}): ours cost "
             f"{t1['ours_cpu_s'] / t1['ours_nfev'] * 1e6:.2f} µs each, the baseline's {t1['hand_cpu_s'] / t1['hand_nfev'] * 1e6:.0f} µs.")
        L.append(s)
        if "bprime_us_per_eval" in t1 and t1.get("ours_backend", "numba") != "numba":
            L.append(f"- The same hand-written right-hand side compiled with numba and run by the numba DOP853 costs "
                     f"{t1['bprime_us_per_eval']:.2f} µs per evaluation against {t1['bprime_ours_us_per_eval']:.2f} µs "
                     f"for ours on numba in the same step loop: the generated loop kernels are "
                     f"**{t1['ratio_bprime_per_eval']:.1f}×** faster than compiled hand-written NumPy code "
                     f"(target ≥ 1×).")
        elif "bprime_us_per_eval" in t1:
            L.append(f"- The same hand-written right-hand side compiled with numba and run by our compiled DOP853 costs "
                     f"{t1['bprime_us_per_eval']:.2f} µs per evaluation: the generated loop kernels are "
                     f"**{t1['ratio_bprime_per_eval']:.1f}×** faster than compiled hand-written NumPy code "
                     f"(target ≥ 1×).")
        if "kernel_ops_per_eval" in t1:
            rate = t1.get("ops_per_cycle")
            L.append(f"- One evaluation there is {t1['kernel_ops_per_eval']:.0f} floating-point operations "
                     f"(counted) in {t1['ours_us_per_eval']:.2f} µs"
                     + (f", {rate:.2f} per cycle" if rate else "")
                     + f": latency-bound, far from the arithmetic limit (target ≤ 0.5 µs: "
                     f"{'met' if t1['pass_per_eval'] else 'not met'}).")
    if fx:
        L.append(f"- End to end, the command `{fx['cli']}` costs {fmt_s(fx['cli_beyond_start_s'])} of CPU beyond "
                 f"Python's `import numpy, scipy.integrate`, **{_x(fx['ratio_e2e'], '.1f')}** less than the "
                 f"hand-written script beyond its imports (target ≥ 30×: {'met' if fx['pass_e2e'] else 'not met'}; "
                 f"≤ 0.15 s: {'met' if fx['pass_fixed'] else 'not met'}"
                 + (" — numba's import and first cache load are most of it" if fx.get("backend", "numba") == "numba"
                    else "")
                 + f"). In one process, a second run of a scene costs "
                 f"{fx['inproc_ratio']:.2f}× its integration (target ≤ 1.3×).")
    cb = results.get("cbackend")
    if cb:
        pe, w = cb["per_eval"], cb["warm"]
        s = (f"- The C backend (issue 23): a model never built before, on an empty cache, builds and runs "
             f"`{cb['cold_cli']}` in {fmt_s(cb['cold_s'])} wall (target ≤ 5 s: {'met' if cb['pass_cold'] else 'not met'}); "
             "warm, the CLI costs " + ", ".join(f"{fmt_s(v['beyond_s'])} ({k})" for k, v in w.items())
             + " of CPU beyond `import numpy, scipy.integrate` (target ≤ 0.15 s: "
             + ("met" if all(v["pass_fixed"] for v in w.values()) else "not met") + ")")
        if "ratio_c_over_numba" in pe:
            s += (f"; one right-hand-side evaluation in the step loop (transport, Sz, n_b = 4) costs "
                  f"{pe['us']['c']:.2f} µs in C against {pe['us']['numba']:.2f} µs with numba in the same run "
                  f"(**{1 / pe['ratio_c_over_numba']:.1f}×** faster)")
        L.append(s + ".")
    if t2:
        same = t2.get("pass_accuracy")
        if "c_rtol" in t2:
            L.append(f"- `freespin` 60 s with F, n_a = 3, n_b = 4, rtol 1e-8: **{_x(t2['ratio'])}** faster than Radau "
                     f"with a finite-difference Jacobian "
                     + (f"at the same integration error ({fmt_m(t2['ours_integration_error_m'])} and "
                        f"{fmt_m(t2['c_integration_error_m'])}, Radau at rtol {t2['c_rtol']:g})" if same else
                        f"(Radau at rtol {t2['c_rtol']:g}; the equal-accuracy check failed: integration errors "
                        f"{fmt_m(t2['ours_integration_error_m'])} and {fmt_m(t2['c_integration_error_m'])})")
                     + f" (target ≥ 30×); {_x(t2['ratio_c2'])} faster than Radau with the "
                     + ({"numba": "right-hand side compiled with numba", "numpy": "NumPy right-hand side"}.get(
                         t2.get("c2_backend"), "compiled right-hand side") if t2.get("ours_backend") == "c"
                        else "compiled right-hand side")
                     + " and the generated Jacobian"
                     + (" at the same integration error." if t2.get("pass_accuracy_c2") else
                        f" (equal-accuracy check failed for that one, rtol {t2['c2_rtol']:g})."))
        else:
            L.append(f"- `freespin` 60 s with F, n_a = 3, n_b = 4, rtol 1e-8: **{_x(t2['ratio'])}** faster than Radau "
                     f"with a finite-difference Jacobian (target ≥ 30×).")
    if wp and wp.get("default_method"):
        rows = wp["default_method"]
        ratios, rb = [], set()
        for r in rows:
            if r["model"] == "F" and not r["is_default"] and r["method"] == "Radau" and r.get("dop853_cpu_s"):
                ratios.append(r["cpu_s"] / r["dop853_cpu_s"])
                rb.add(r.get("backend", "numba"))
        dop_b = rows[0].get("dop853_backend", "numba")
        if ratios and dop_b == "numba":
            L.append(f"- With integrated axial dofs, the default integrator for F on the compiled backend (DOP853) is "
                     f"{min(ratios):.0f}–{max(ratios):.0f}× faster than Radau with the generated Jacobian on the "
                     "standard scenes.")
        elif ratios:
            rhs = " / ".join("compiled with numba" if b == "numba" else "NumPy" for b in sorted(rb))
            L.append(f"- With integrated axial dofs, the default integrator for F on the compiled "
                     f"{'C ' if dop_b == 'c' else ''}backend (DOP853) is "
                     f"{min(ratios):.0f}–{max(ratios):.0f}× faster than Radau with the generated Jacobian (right-hand "
                     f"side {rhs}) on the standard scenes.")
        red = [r for r in rows if r["model"] == "F" and r["is_default"] and r.get("axial") == "reduced"
               and r.get("dop853_cpu_s")]
        if red:
            gain = [r["dop853_cpu_s"] / r["cpu_s"] for r in red]
            L.append(f"- The default `axial='auto'` reduced F's axial dofs on {len(red)} of the {len({r['scene'] for r in rows})} "
                     f"standard scenes: {min(gain):.1f}–{max(gain):.1f}× less CPU than integrating them (DOP853, same "
                     f"setting), end-point error at most {fmt_m(max(r['error_m'] for r in red))} against the reference "
                     f"(integrated: at most {fmt_m(max(r['dop853_error_m'] for r in red))}).")
    nv = bl.get("naive")
    if nv:
        done = [r for r in nv["rows"] if r.get("derive_s")]
        if done and dv and dv.get("wall_median_s"):
            top = max(done, key=lambda r: r["n_b"])
            L.append(f"- The naive SymPy route (symbolic mode-shape integrals, lambdified) needs "
                     f"{fmt_s(top['derive_s'])} to derive at n_b = {top['n_b']} and grows with the mode count; "
                     f"`make derive` takes {fmt_s(dv['wall_median_s'])} for all 64 models at any mode count.")
    if wp:
        from flexbeam.bench.workprecision import cheapest

        best = dict(cheapest(wp["rows"], "transport", (1.0, 0.01)))
        b1, b2 = best.get(1.0), best.get(0.01)
        if b1 and b2:
            L.append(f"- For the paper's transport maneuver an error below 1 m costs {fmt_s(b1['cpu_s'])} "
                     f"({b1['model']}, n_b = {b1['n_b']}); below 1 cm {fmt_s(b2['cpu_s'])} ({b2['model']}, "
                     f"n_b = {b2['n_b']}).")
    return "\n".join(L) + "\n"


INTRO_BEGIN = "<!-- bench:intro:begin -->"
INTRO_END = "<!-- bench:intro:end -->"


def render_intro(results: dict) -> str:
    """The cost sentence of README's introduction (inline)."""
    t1 = (results.get("baselines") or {}).get("target_transport") or {}
    rows = (results.get("workprecision") or {}).get("default_method") or []
    f = next((r for r in rows if r["scene"] == "transport" and r["model"] == "F" and r["is_default"]), None)
    s = f"the paper's transport maneuver (230 s, 4 bending modes) in {fmt_s(t1['ours_cpu_s'])} of CPU" if t1 else ""
    if f:
        s += f" with the simplified zero-order model, {fmt_s(f['cpu_s'])} with the first-order model and {f['n_a']} axial modes"
        if f.get("axial") == "reduced":
            s += " (reduced to their slow manifold, the default where its error bound holds)"
    return s


def _splice_one(text: str, begin: str, end: str, body: str, sep: str) -> str:
    if begin not in text or end not in text:
        raise ValueError(f"README has no {begin} ... {end} section")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return head + begin + sep + body + end + tail


def splice(readme: str, body: str, intro: str | None = None) -> str:
    """README text with the headline section (and, when given, the intro sentence) replaced."""
    out = _splice_one(readme, BEGIN, END, body, "\n")
    if intro is not None and INTRO_BEGIN in out:
        out = _splice_one(out, INTRO_BEGIN, INTRO_END, intro, "")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.bench.headlines", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=ROOT / "bench" / "data" / "results.json")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md")
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 with a diff when they differ")
    args = ap.parse_args(argv)
    results = read_json(args.data)
    if results.get("config", {}).get("mode") != "full":
        print(f"{args.data} is not from a full run (make bench): README headlines come from the full report only",
              file=sys.stderr)
        return 2
    old = args.readme.read_text()
    new = splice(old, render(results), render_intro(results))
    if args.check:
        if new != old:
            sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), new.splitlines(True), "README.md", "rendered"))
            return 1
        return 0
    if new != old:
        from flexbeam.io import atomic_write_text

        atomic_write_text(args.readme, new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
