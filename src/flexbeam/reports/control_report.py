"""The measured numbers of docs/control.md outside the load-adapted table (issue 25 point 6).

    python -m flexbeam.reports.control_report [--out docs/data/control_linearization.json] [--update-doc] [--render-only]

* ``linearisation``: the closed-form checks of "What the linearisation shows" — r = R₁₁, ω₁, ω̃₁,
  σ(Ω) of Sz, the nonlinear Sz run's fitted growth against the linearisation, the F branch shift
  by the axial dofs, G₁₁ and F's mode 1 at the top of the Campbell grid (a few seconds on NumPy);
  stored in ``docs/data/control_linearization.json``;
* ``load-adapted-summary``: the paragraph after the load-adapted table, rendered from
  ``docs/data/load_adapted.json`` (measured by ``python -m flexbeam.reports.load_adapted``).

Both are rendered between ``<!-- control:NAME:begin ... -->`` / ``<!-- control:NAME:end -->``
markers; tests/test_control_report.py checks doc == render(data) and recomputes the linearisation.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flexbeam.reports import docsections
import numpy as np

from flexbeam.reports.stability_report import _e, write_atomic

DATA = Path("docs/data/control_linearization.json")
LOAD_ADAPTED = Path("docs/data/load_adapted.json")
DOC = Path("docs/control.md")
SECTIONS = ("linearisation", "load-adapted-summary")
N_BENDING = 4
TOP_RATE = 2.5  #: [rad/s]: the top of the default Campbell grid
CAMPBELL_RATES = (0.0, TOP_RATE, 11)  #: linspace arguments of the branch-shift comparison
F_NO_AXIAL = ("inertial", "centrifugal", "coriolis", "foreshortening", "rotary")
#: the nonlinear check (tests/test_linear.py::test_growth_rate_matches_a_nonlinear_run)
NONLINEAR = {"fac": 1.3, "perturbation": 1e-4, "t_end": 10.0, "n_bending": 2, "rtol": 1e-10, "atol": 1e-12,
             "window": (4.0, 10.0)}


def _begin(name: str) -> str:
    return f"<!-- control:{name}:begin (python -m flexbeam.reports.control_report --update-doc) -->"


def _end(name: str) -> str:
    return f"<!-- control:{name}:end -->"


def nonlinear_growth(model: str = "Sz", **kw) -> dict:
    """Fit of the log of the tip deflection (rotating frame) of Sz on ``freespin`` above the critical
    rate, against the linearisation's growth rate at the start spin rate."""
    import flexbeam
    from flexbeam.tools.linear import campbell
    from flexbeam.scenes import builtin_scene

    p = {**NONLINEAR, **kw}
    scene = builtin_scene("freespin", fac=p["fac"], perturbation=p["perturbation"], t_end=p["t_end"])
    res = flexbeam.simulate(scene, model, n_bending=p["n_bending"], backend="numpy", rtol=p["rtol"], atol=p["atol"])
    if not res.ok:
        raise RuntimeError(f"nonlinear Sz run failed: {res.message}")
    c = res.columns()
    th = c["theta"]
    v = -np.sin(th) * (c["xr"] - c["xc"]) + np.cos(th) * (c["yr"] - c["yc"])
    win = (c["t"] >= p["window"][0]) & (c["t"] <= p["window"][1])
    slope = float(np.polyfit(c["t"][win], np.log(np.abs(v[win])), 1)[0])
    sigma = float(campbell(res.model, [scene.initial.omega]).growth_rate[0, 0])
    return {**p, "window": list(p["window"]), "fitted": slope, "linearised": sigma}


def linearisation_numbers() -> dict:
    """The cheap, model-only numbers (no time integration)."""
    import flexbeam
    from flexbeam.tools.linear import campbell

    sz = flexbeam.load_model("Sz", n_bending=N_BENDING)
    fx = flexbeam.load_model(F_NO_AXIAL, n_bending=N_BENDING)
    fF = flexbeam.load_model("F", n_axial=2, n_bending=N_BENDING)
    W = np.linspace(*CAMPBELL_RATES[:2], int(CAMPBELL_RATES[2]))
    d, dF = campbell(fx, W), campbell(fF, W)
    return {"n_bending": N_BENDING, "r": float(sz.integrals.Rphiphi[0, 0]),
            "omega1": float(sz.frequencies["bending"][0]), "omega1_rotary": float(sz.critical_spin_rate),
            "top_rate": TOP_RATE, "sigma_top": float(campbell(sz, [TOP_RATE]).growth_rate[0, 0]),
            "G11": float(fx.integrals.G[0, 0]), "campbell_rates": list(CAMPBELL_RATES),
            "axial_branch_shift": float(np.max(np.abs(dF.frequency / d.frequency - 1))),
            "F_mode1_top": float(dF.frequency[-1, 0])}


def measure() -> dict:
    return {"command": "python -m flexbeam.reports.control_report", "backend": "numpy",
            **linearisation_numbers(), "nonlinear": nonlinear_growth()}


def render_sections(data: dict, load_adapted: dict) -> dict[str, str]:
    s = {}
    nl = data["nonlinear"]
    d = data
    s["linearisation"] = (
        f"- **The paper's beam** (n_b = {d['n_bending']}): r = {_e(d['r'], 2)}, ω̃_1 = {d['omega1_rotary']:.5f} rad/s\n"
        f"  (ω_1 = {d['omega1']:.5f} rad/s), and σ = {d['sigma_top']:.3f} 1/s at Ω = {d['top_rate']:g} rad/s.\n"
        f"- **The nonlinear run agrees.** Sz (n_b = {nl['n_bending']}) on `freespin` at fac = {nl['fac']:g} with a "
        f"{1e3 * nl['perturbation']:g} mm perturbation: the log\n"
        f"  of the tip deflection (rotating frame) over {nl['window'][0]:g}–{nl['window'][1]:g} s has slope "
        f"{nl['fitted']:.5f} 1/s; the linearisation gives\n"
        f"  {nl['linearised']:.5f} 1/s (`test_growth_rate_matches_a_nonlinear_run`, tolerance 5e-4).\n"
        "- **F: the G term.** Foreshortening adds Ω² G to K55: ω² solves det(Kφ + Ω²(G − Mφφ − Rφφ) −\n"
        "  ω²(Mφφ + Rφφ)) = 0 exactly without axial dofs; with 2 axial modes the stretch and the Coriolis\n"
        f"  coupling to q shift the bending branches by at most {_e(d['axial_branch_shift'])} (relative, "
        f"n_b = {d['n_bending']}, Ω ≤ {d['campbell_rates'][1]:g} rad/s;\n"
        "  `test_f_branch_has_the_G_term` allows 1e-3). For one mode,\n"
        f"  ω_1(Ω)² ≈ ω̃_1² + Ω²(G₁₁ − 1 − r)/(1 + r) with G₁₁ = {d['G11']:.2f}: stiffened, never unstable. With\n"
        f"  n_a = 2, n_b = {d['n_bending']} mode 1 is at {d['F_mode1_top']:.3f} rad/s at Ω = {d['top_rate']:g} rad/s.\n")
    la = load_adapted
    cases = la["cases"]
    ref_n = la["n_ref"]

    def err(v, ref):
        return 100 * abs(v / ref - 1)

    worst = max(((err(e["v_min"], c["reference_F"]), int(n), c["spin_rate"]) for c in cases
                 for n, e in c["load_adapted"].items() if int(n) != ref_n))
    ancf = max(err(c["ancf"]["extrapolated"], c["reference_F"]) for c in cases if "ancf" in c)
    top_plain = max(int(n) for n in cases[0]["plain"])
    plain = " / ".join(f"{err(c['plain'][str(top_plain)]['v_min'], c['reference_F']):.1f} %" for c in cases)
    rates = [c["spin_rate"] for c in cases]
    from flexbeam.reports.load_adapted import BEAM
    from flexbeam.structure.modes import first_bending_frequency

    omega1 = first_bending_frequency(BEAM)
    adapted = sorted(int(n) for n in cases[0]["load_adapted"])
    small = [n for n in adapted if n <= la["target"]["max_shapes"]]
    ref6 = f"{cases[0]['reference_F']:.6f}".replace("-", "−")
    s["load-adapted-summary"] = (
        f"So the {100 * la['target']['rel']:g} % target holds with {small[0]} to {small[-1]} shapes at both spin "
        f"rates, {rates[-1]:g} rad/s included ({rates[-1] / omega1:.1f} ω_1: the\n"
        f"first shape's stiffening dominates; the worst load-adapted point is {worst[0]:.2f} % with {worst[1]} "
        f"shapes at {worst[2]:g} rad/s),\n"
        f"and the two converged answers, F with {ref_n} load-adapted shapes and the extrapolated ANCF beam, agree\n"
        f"to {ancf:.2f} % or better — the issue's \"about −0.0195 m for a geometrically exact beam\" is "
        f"{ref6} m. The plain\n"
        f"modes converge like 1/n ({plain} off with {top_plain} modes).\n")
    if not all(err(c["load_adapted"][str(n)]["v_min"], c["reference_F"]) <= 100 * la["target"]["rel"]
               for c in cases for n in small):
        raise ValueError("docs/data/load_adapted.json no longer meets the target the summary states")
    return s


def doc_sections(text: str) -> dict[str, str]:
    """name → text between the markers (ValueError naming the first missing marker)."""
    return docsections.read(text, SECTIONS, _begin, _end, "docs/control.md")


def render_doc(text: str, data, load_adapted) -> str:
    return docsections.replace(text, render_sections(data, load_adapted), _begin, _end)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.control_report", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DATA, help=f"JSON data file (default {DATA})")
    ap.add_argument("--update-doc", action="store_true", help=f"re-render the marked sections of {DOC}")
    ap.add_argument("--render-only", action="store_true", help="no runs: re-render from --out")
    args = ap.parse_args(argv)
    if args.render_only:
        data = json.loads(args.out.read_text())
    else:
        data = measure()
        write_atomic(args.out, json.dumps(data, indent=1) + "\n")
    la = json.loads(LOAD_ADAPTED.read_text())
    if args.update_doc:
        write_atomic(DOC, render_doc(DOC.read_text(), data, la))
    for name, md in render_sections(data, la).items():
        print(f"[{name}]\n{md}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
