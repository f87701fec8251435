"""The measured numbers of docs/control.md outside the load-adapted table (issue 25 point 6).

    python -m flexbeam.reports.control_report [--out docs/data/control_linearization.json] [--update-doc] [--render-only]

* ``linearisation``: the closed-form checks of "What the linearisation shows" — r = R₁₁, ω₁, ω̃₁,
  σ(Ω) of Sz, the nonlinear Sz run's fitted growth against the linearisation, the F branch shift
  by the axial dofs, G₁₁ and F's mode 1 at the top of the Campbell grid (a few seconds on NumPy);
  stored in ``docs/data/control_linearization.json``;
* ``load-adapted-summary``: the paragraph after the load-adapted table, rendered from
  ``docs/data/load_adapted.json`` (measured by ``python -m flexbeam.reports.load_adapted``);
* ``slew``: the bullets of "The `slew` scene: what the rigid tuning misses" — the residual
  vibration of the right end after 80 s per bending mode on Un/Sz/F for several bandwidths with the
  frame sensor, the middle and quarter-span star trackers (spillover) and the notch, the end
  deflections and the final attitude error: the runs of tests/test_control.py's slew tests plus the
  bandwidth scans (18 runs of 120 s on the C backend, a few seconds); stored under ``"slew"`` in
  ``docs/data/control_linearization.json``.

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
SECTIONS = ("linearisation", "load-adapted-summary", "slew")
N_BENDING = 4
TOP_RATE = 2.5  #: [rad/s]: the top of the default Campbell grid
CAMPBELL_RATES = (0.0, TOP_RATE, 11)  #: linspace arguments of the branch-shift comparison
F_NO_AXIAL = ("inertial", "centrifugal", "coriolis", "foreshortening", "rotary")
#: the nonlinear check (tests/test_linear.py::test_growth_rate_matches_a_nonlinear_run)
NONLINEAR = {"fac": 1.3, "perturbation": 1e-4, "t_end": 10.0, "n_bending": 2, "rtol": 1e-10, "atol": 1e-12,
             "window": (4.0, 10.0)}


#: the slew runs: key -> (model, scene parameters, integration method or None for the default).
#: "F/frame/1.5", "Un|Sz/frame/1.5/DOP853" and "F/frame/0.1" are
#: test_slew_flexible_models_expose_what_the_rigid_tuning_misses; "*/frame|middle|notch/0.5" are
#: test_slew_spillover_with_a_tangent_sensor_away_from_the_actuator_and_the_notch[Sz], [F]
SLEW_T_RESIDUAL = 80.0  #: [s]: the residual vibration is measured after this time (as the tests do)
SLEW_SCAN = (0.05, 0.1, 0.2, 0.5, 1.0, 1.5)  #: [rad/s]: the bandwidths of the frame-sensor scan on Sz
SLEW_SPILL_SCAN = (0.05, 0.1)  #: [rad/s]: lower bandwidths with the middle tracker on Sz
MIDDLE = {"tangent_sensor": 1.0, "sensor_x": 0.0}


def slew_runs() -> dict[str, tuple]:
    runs = {"F/frame/0.1": ("F", {"bandwidth": 0.1}, None), "F/frame/1.5": ("F", {"bandwidth": 1.5}, None),
            "Un/frame/1.5/DOP853": ("Un", {"bandwidth": 1.5}, "DOP853"),
            "Sz/frame/1.5/DOP853": ("Sz", {"bandwidth": 1.5}, "DOP853")}
    for wc in SLEW_SCAN:
        runs[f"Sz/frame/{wc:g}"] = ("Sz", {"bandwidth": wc}, None)
    for model in ("Sz", "F"):
        runs[f"{model}/frame/0.5"] = (model, {"bandwidth": 0.5}, None)
        runs[f"{model}/middle/0.5"] = (model, {"bandwidth": 0.5, **MIDDLE}, None)
        runs[f"{model}/notch/0.5"] = (model, {"bandwidth": 0.5, **MIDDLE, "notch": "omega2"}, None)
    for wc in SLEW_SPILL_SCAN:
        runs[f"Sz/middle/{wc:g}"] = ("Sz", {"bandwidth": wc, **MIDDLE}, None)
    runs["Sz/quarter/0.5"] = ("Sz", {"bandwidth": 0.5, "tangent_sensor": 1.0, "sensor_x": 50.0}, None)
    return runs


def slew_run(model: str, params: dict, method=None, backend: str = "c") -> dict:
    """One slew run: the residual vibration amplitude of the right end after SLEW_T_RESIDUAL per
    bending mode, max |φ_k(L/2) η̇_k| / ω_k [m] (tests/test_control.py's ``_residual``), the peak end
    deflection φ(±L/2)·η during the slew and over the run, the final attitude error, the first warning."""
    import flexbeam
    from flexbeam.scenes import builtin_scene

    kw = {"n_axial": 2} if model == "F" else {}
    if method:
        kw["method"] = method
    p = dict(params)
    if p.get("notch") == "omega2":  # the notch at the model's own omega_2
        axial = {"n_axial": kw["n_axial"]} if "n_axial" in kw else {}
        p["notch"] = float(flexbeam.load_model(model, n_bending=N_BENDING, **axial).frequencies["bending"][1])
    sc = builtin_scene("slew", **p)
    r = flexbeam.simulate(sc, model, n_bending=N_BENDING, backend=backend, **kw)
    if not r.ok:
        raise RuntimeError(f"slew run {model} {p} failed: {r.message}")
    m = r.model
    w = m.frequencies["bending"]
    L = m.beam.length
    ends = m.points([-0.5 * L, 0.5 * L]).phi
    eta, etad = r.nu[:, 3 + m.n_axial:], r.nud[:, 3 + m.n_axial:]
    late = r.t >= SLEW_T_RESIDUAL
    during = r.t <= sc.controllers[0].reference.t1
    defl = np.abs(eta @ ends.T).max(axis=1)
    return {"model": model, "params": p, "method": method, "backend": r.backend, "status": r.status,
            "omega": [float(x) for x in w],
            "residual": [float(x) for x in np.abs(etad[late]).max(axis=0) / w * np.abs(ends[1])],
            "peak_deflection_slew": float(defl[during].max()), "peak_deflection": float(defl.max()),
            "final_angle_error": float(abs(r.nu[-1, 2] - sc.controllers[0].reference(r.t[-1]))),
            "first_warning": ([float(r.warnings[0][0]), r.warnings[0][1]] if r.warnings else None)}


def slew_numbers(keys=None) -> dict:
    runs = slew_runs()
    return {"n_bending": N_BENDING, "n_axial_F": 2, "t_residual": SLEW_T_RESIDUAL,
            "runs": {k: slew_run(*runs[k]) for k in (keys or runs)}}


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
            **linearisation_numbers(), "nonlinear": nonlinear_growth(), "slew": slew_numbers()}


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
    s["slew"] = render_slew(data["slew"])
    return s


def _mm(v: float) -> str:
    return f"{1e3 * v:.3f}" if v < 1e-3 else f"{1e3 * v:.2f}"


def _m(v: float) -> str:
    return f"{v:.2g}" if v < 10 else f"{v:.0f}"


def _both(values, fmt, unit: str) -> str:
    """'x unit on Sz and F' when both render alike, else 'x unit on Sz and y unit on F'."""
    a, b = (fmt(v) for v in values)
    return f"{a}{unit} on Sz and F" if a == b else f"{a}{unit} on Sz and {b}{unit} on F"


def render_slew(d: dict) -> str:
    """The bullets of "The `slew` scene: what the rigid tuning misses" from the measured runs."""
    R = d["runs"]
    r2 = {k: v["residual"][1] for k, v in R.items()}  # mode 2 (antisymmetric): the residual the text quotes
    frame = [v for k, v in R.items() if "/frame/" in k]
    sym = max(max(v["residual"][0], v["residual"][2]) for v in frame)
    w2 = R["Sz/frame/1.5"]["omega"][1]
    ratio = r2["F/frame/1.5"] / r2["F/frame/0.1"]
    scan = [r2[f"Sz/frame/{wc:g}"] for wc in SLEW_SCAN]
    monotone = all(a <= b for a, b in zip(scan, scan[1:])) or all(a >= b for a, b in zip(scan, scan[1:]))
    if monotone or ratio <= 2.0:
        raise ValueError("the slew data no longer show what the text states (non-monotone scan, > 2x)")
    spill = [R[f"{m}/middle/0.5"] for m in ("Sz", "F")]
    if any(v["first_warning"] is None for v in spill):
        raise ValueError("the middle-tracker slew runs no longer warn: the text says they do")
    swing = [v["peak_deflection"] for v in spill]
    warn = [v["first_warning"][0] for v in spill]
    spill_ratio = min(r2[f"{m}/middle/0.5"] / r2[f"{m}/frame/0.5"] for m in ("Sz", "F"))
    spill_x = f"{spill_ratio:.1e}".replace("e+0", "e")
    q = R["Sz/quarter/0.5"]["residual"]
    if not q[3] > q[1]:
        raise ValueError("the quarter-span tracker no longer destabilises mode 4 rather than mode 2")
    notch = [R[f"{m}/notch/0.5"] for m in ("Sz", "F")]
    notch_ratio = max(r2[f"{m}/notch/0.5"] / r2[f"{m}/frame/0.5"] for m in ("Sz", "F"))
    low = [r2[f"Sz/middle/{wc:g}"] for wc in SLEW_SPILL_SCAN]
    end_err = f"{max(v['final_angle_error'] for v in notch):.0e}".replace("e-0", "e-")
    qs = [R["F/frame/1.5"]["peak_deflection_slew"], R["F/frame/0.1"]["peak_deflection_slew"]]
    return (
        f"- **The couple excites the antisymmetric bending modes** (mode 2, {w2:.2f} rad/s, and mode 4); the\n"
        "  symmetric modes 1 and 3 (φ(−x) = φ(x)) are not excited at all by the couple or the rotation (their\n"
        f"  residual is at most {sym:.0e} m in the frame-sensor runs: round-off). During the slew the right end deflects\n"
        f"  quasi-statically by {100 * qs[0]:.1f} cm (F, ω_c = 1.5 rad/s) to {100 * qs[1]:.1f} cm (ω_c = 0.1 rad/s): "
        "the couple bends the beam; after\n"
        f"  it, mode 2 keeps vibrating undamped: with the frame sensor {_mm(r2['Un/frame/1.5/DOP853'])} mm at the "
        "right end on Un,\n"
        f"  {_mm(r2['Sz/frame/1.5/DOP853'])} mm on Sz and {_mm(r2['F/frame/1.5'])} mm on F (its axial dofs), "
        f"for ω_c = 1.5 rad/s, and {_mm(r2['F/frame/0.1'])} mm on F for ω_c = 0.1 rad/s: the\n"
        f"  lower bandwidth leaves {ratio:.1f}x less (`test_slew_flexible_models_expose_what_the_rigid_tuning_misses`,\n"
        "  which asserts > 2x). The residual\n"
        "  vibration depends on the bandwidth weakly and not monotonically here (measured on Sz: "
        f"{', '.join(_mm(v) for v in scan)} mm\n"
        f"  for ω_c = {', '.join(f'{wc:g}' for wc in SLEW_SCAN)} rad/s): most of it is the reference's own θ̈ "
        "applied through the couple.\n"
        "- **Spillover: a star tracker away from the actuator destabilises the loop.** With the tangent angle\n"
        "  at the middle (`tangent_sensor=1, sensor_x=0`) the PD feeds mode 2 back with the wrong sign\n"
        "  (φ₂'(0) is opposite to the end couple's participation): mode 2 grows until the actuator saturates\n"
        f"  and the ends swing by {_both(swing, _m, ' m')}, far beyond the small-deformation "
        f"range (the runs warn at {_both(warn, lambda v: f'{v:.0f}', ' s')};\n"
        f"  ω_c = 0.5 rad/s; mode 2 ends {spill_x}x above the frame-sensor vibration or more, "
        "the test asserts > 1000x).\n"
        "  The sampled linearisation (`flexbeam.linearize` + ZOH) predicts it: a discrete pole outside the unit "
        "circle.\n"
        "  A **lower bandwidth does not fix this** for an undamped beam, it only slows the growth (measured on\n"
        f"  Sz: the tip vibration after {d['t_residual']:g} s is {_m(low[0])} m at ω_c = {SLEW_SPILL_SCAN[0]:g} "
        f"rad/s, {_m(low[1])} m at {SLEW_SPILL_SCAN[1]:g}); a quarter-span tracker\n"
        f"  (x = 50 m) destabilises mode 4 instead ({_m(q[3])} m against {_m(q[1])} m of mode 2 after "
        f"{d['t_residual']:g} s, ω_c = 0.5 rad/s).\n"
        f"- **A notch fixes it**: `notch={notch[0]['params']['notch']:.3f}` (ω₂ of the model) removes mode 2 from "
        "the loop; the residual\n"
        f"  vibration is back near the frame-sensor level ({_mm(r2['Sz/notch/0.5'])} mm on Sz, "
        f"{_mm(r2['F/notch/0.5'])} mm on F after {d['t_residual']:g} s; at most\n"
        f"  {notch_ratio:.1f}x the frame sensor's, < 5x asserted), the peak end deflection is "
        f"{100 * max(v['peak_deflection'] for v in notch):.1f} cm and the slew ends within\n"
        f"  {end_err} rad "
        "(`test_slew_spillover_with_a_tangent_sensor_away_from_the_actuator_and_the_notch[Sz]`, `[F]`).\n")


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
