"""Issue 11 §1 measured: the load-adapted basis on the point-moment scene (docs/control.md).

    python -m flexbeam.reports.load_adapted [--no-ancf] [--out docs/data/load_adapted.json] [--update-doc]

The scene (tests/test_point_moment.py, issue 11): free-free beam L = 10 m, 12 kg, A = 4e-4 m²,
I = 2e-7 m⁴, E = 7e10 Pa; a point moment M(t) = (Ω_s J_s/T)(1 − cos 2πt/T) N m at the midpoint,
T = 15 s, so that a rigid beam spins up to Ω_s (6 rad/s: the issue's 100·(6/15)(1 − cos) N m;
80 rad/s: strong dynamic stiffening, ω_1 = 24.2 rad/s).  Observable: the tip deflection relative
to the midpoint tangent, v = −sin φ_m (x_r − x_m) + cos φ_m (y_r − y_m), its minimum over [0, 15] s.

Measured: model F (2 axial modes) with n plain free-free modes and with the load-adapted basis of
n shapes (n − 1 modes + the static-correction shape of the midpoint moment); the converged answer
is established twice, independently:

* F with the load-adapted basis and many shapes (``N_REF``), next to the slow 1/n convergence of
  the plain modes;
* Exudyn's geometrically exact ANCF beam (:func:`flexbeam.references.ancf.simulate_ancf`), which takes no
  point moment: a pair of body-frame forces ±M/(2d) at x = ±d stands in for it.  The pair differs
  from the moment by O(d) in this observable (the midpoint tangent sits inside the pair), so two
  pair widths d are run and extrapolated linearly to d → 0; a finer mesh checks the mesh error.

Writes ``docs/data/load_adapted.json``; :func:`render_markdown` turns it into the section of
docs/control.md between the ``load-adapted`` markers (tests/test_load_adapted.py checks that the
doc matches the data).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from flexbeam.structure.modes import Beam

BEAM = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
T_SPIN = 15.0  #: duration of the moment pulse [s]
SPIN_RATES = (6.0, 80.0)  #: rigid spin at the end of the pulse [rad/s]
N_PLAIN = (4, 8, 12, 20)
N_ADAPTED = (2, 4, 6, 8, 12)
#: shapes of the converged load-adapted reference.  (30 shapes at the default tolerances moves min v
#: by 3e-4 relative at 6 rad/s: the absolute tolerance 1e-8 is loose for the tiny high-mode
#: amplitudes; with rtol 1e-10, atol 1e-12 the 30-shape value equals the 20-shape one to 1e-6, at
#: 20x the cost.)
N_REF = 20
TARGET_REL = 0.01
TARGET_SHAPES = 8
ANCF_ELEMENTS = (8, 16)  #: mesh and refined mesh
ANCF_WIDTHS = (0.01, 0.005)  #: half-widths d of the force pair [m]
ANCF_T_END = 8.0  #: the minimum is reached before (7.45 s at 6 rad/s, 5.45 s at 80 rad/s)
DATA = Path("docs/data/load_adapted.json")
DOC = Path("docs/control.md")
BEGIN, END = "<!-- load-adapted:begin (python -m flexbeam.reports.load_adapted --update-doc) -->", \
    "<!-- load-adapted:end -->"


def moment_profile(spin_rate: float):
    """M(t) = (Ω_s J_s/T)(1 − cos 2πt/T): a rigid beam reaches Ω_s at t = T."""
    from flexbeam.scenes.profiles import CosineTorque

    return CosineTorque(spin_rate * BEAM.J_s / T_SPIN, T_SPIN)


def moment_scene(spin_rate: float = 6.0, t_end: float = 15.0):
    from flexbeam.scenes import PointMoment, Scene

    return Scene(name="wheel", description="point moment at the midpoint (issue 11 section 1)",
                 beam=BEAM, t_end=t_end, dt_out=0.05,
                 point_moments=(PointMoment(0.0, moment_profile(spin_rate), "wheel"),))


def pair_scene(spin_rate: float, d: float, t_end: float = ANCF_T_END):
    """The moment as body-frame forces ±M/(2d) at x = ±d (for the ANCF beam)."""
    from flexbeam.scenes import PointForce, Scene

    M = moment_profile(spin_rate)
    return Scene(name="wheel_pair", description=f"force pair +-M/(2d), d = {d:g} m", beam=BEAM,
                 t_end=t_end, dt_out=0.05,
                 point_forces=(PointForce(-d, "body", fy=M.scaled(-1 / (2 * d))),
                               PointForce(d, "body", fy=M.scaled(1 / (2 * d)))))


def tip_deflection(result, model) -> np.ndarray:
    """v(t) = −sin φ_m (x_r − x_m) + cos φ_m (y_r − y_m), φ_m = θ + φ'(0)·η the midpoint tangent."""
    c = result.columns()
    dphi = model.points([0.0]).dphi[0]
    eta = np.stack([c[f"eta{k + 1}"] for k in range(model.n_bending)], axis=1)
    ph = c["theta"] + eta @ dphi
    return -np.sin(ph) * (c["xr"] - c["xm"]) + np.cos(ph) * (c["yr"] - c["ym"])


def modal_min(spin_rate: float, n_bending: int, basis: str, backend: str = "auto") -> dict:
    """min v of model F (2 axial modes) with ``n_bending`` shapes of the 'free-free' or
    'load-adapted' basis."""
    from flexbeam.runtime.model import load_model
    from flexbeam.runtime.simulate import scene_basis, simulate

    sc = moment_scene(spin_rate)
    m = load_model("F", n_axial=2, n_bending=n_bending, beam=BEAM, basis=scene_basis(sc, basis))
    r = simulate(sc, m, backend=backend, compile_notice=False, axial="dynamic")
    if r.status != "success":
        raise RuntimeError(f"F run failed ({basis}, n = {n_bending}, {spin_rate} rad/s): {r.message}")
    v = tip_deflection(r, m)
    i = int(np.argmin(v))
    c = r.columns()
    return {"v_min": float(v[i]), "t_min": float(c["t"][i]), "omega_end": float(c["omega"][-1])}


def ancf_min(spin_rate: float, elements: int, d: float) -> dict:
    """min v of the ANCF beam (N = ``elements``, even: a node at the midpoint) under the pair."""
    from flexbeam.references.ancf import simulate_ancf

    r = simulate_ancf(pair_scene(spin_rate, d), elements=elements)
    if not r.ok:
        raise RuntimeError(f"ANCF run failed ({elements} el, d = {d}): {r.message}")
    Q, k, N = r.Q, elements // 2, elements
    phm = np.arctan2(Q[:, 4 * k + 3], Q[:, 4 * k + 2])  # slope r' of the midpoint node
    v = -np.sin(phm) * (Q[:, 4 * N] - Q[:, 4 * k]) + np.cos(phm) * (Q[:, 4 * N + 1] - Q[:, 4 * k + 1])
    i = int(np.argmin(v))
    return {"elements": elements, "d": d, "v_min": float(v[i]), "t_min": float(r.t[i]),
            "step": r.step, "cpu_time": r.cpu_time}


def measure(ancf: bool = True, log=print) -> dict:
    cases = []
    for om in SPIN_RATES:
        case = {"spin_rate": om, "moment_amplitude": om * BEAM.J_s / T_SPIN,
                "plain": {}, "load_adapted": {}}
        for n in N_PLAIN:
            case["plain"][str(n)] = modal_min(om, n, "free-free")
            log(f"{om:g} rad/s plain {n}: {case['plain'][str(n)]['v_min']:.6g} m")
        for n in N_ADAPTED + (N_REF,):
            case["load_adapted"][str(n)] = modal_min(om, n, "load-adapted")
            log(f"{om:g} rad/s load-adapted {n}: {case['load_adapted'][str(n)]['v_min']:.6g} m")
        case["reference_F"] = case["load_adapted"][str(N_REF)]["v_min"]
        if ancf:
            runs = []
            for N in ANCF_ELEMENTS:
                for d in ANCF_WIDTHS if N == ANCF_ELEMENTS[0] else ANCF_WIDTHS[-1:]:
                    runs.append(ancf_min(om, N, d))
                    log(f"{om:g} rad/s ANCF {N} el d = {d}: {runs[-1]['v_min']:.6g} m")
            (d1, v1), (d2, v2) = [(r["d"], r["v_min"]) for r in runs[:2]]
            extrap = v2 + (v2 - v1) * d2 / (d1 - d2)  # linear in d through the two widths
            mesh = runs[2]["v_min"] - runs[1]["v_min"]  # refined mesh, same width
            case["ancf"] = {"runs": runs, "extrapolated": extrap, "mesh_change": mesh}
        cases.append(case)
    return {
        "command": "python -m flexbeam.reports.load_adapted",
        "beam": {"length": BEAM.length, "mass": BEAM.mass, "area": BEAM.area,
                 "inertia": BEAM.inertia, "youngs_modulus": BEAM.youngs_modulus},
        "model": "F, 2 axial modes", "t_pulse": T_SPIN, "n_ref": N_REF,
        "target": {"rel": TARGET_REL, "max_shapes": TARGET_SHAPES},
        "cases": cases,
    }


def _err(v, ref):
    return abs(v / ref - 1.0)


def render_markdown(data: dict) -> str:
    """The docs/control.md section (between the markers) for the data of :func:`measure`."""
    ref_n = data["n_ref"]
    tgt = data["target"]
    out = []
    for case in data["cases"]:
        om, ref = case["spin_rate"], case["reference_F"]
        out.append(f"**Ω_s = {om:g} rad/s** (moment amplitude {case['moment_amplitude']:.4g} N m; "
                   f"the beam ends at {case['load_adapted'][str(ref_n)]['omega_end']:.4g} rad/s). "
                   f"Converged F answer (load-adapted, {ref_n} shapes): min v = {ref:.6f} m.")
        out.append("")
        out.append("| shapes n | plain modes: min v [m] | error | load-adapted: min v [m] | error |")
        out.append("|---:|---:|---:|---:|---:|")
        ns = sorted({int(k) for k in case["plain"]} | {int(k) for k in case["load_adapted"]})
        for n in ns:
            p = case["plain"].get(str(n))
            a = case["load_adapted"].get(str(n))
            cells = [str(n)]
            for e in (p, a):
                if e is None:
                    cells += ["", ""]
                elif e is a and n == ref_n:
                    cells += [f"{e['v_min']:.6f}", "(reference)"]
                else:
                    cells += [f"{e['v_min']:.6f}", f"{100 * _err(e['v_min'], ref):.2f} %"]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
        if "ancf" in case:
            an = case["ancf"]
            runs = ", ".join(f"{r['v_min']:.6f} m ({r['elements']} elements, d = {r['d']:g} m)"
                             for r in an["runs"])
            out.append(f"Exudyn ANCF (geometrically exact, force pair ±M/(2d)): {runs}; "
                       f"extrapolated to d → 0: **{an['extrapolated']:.6f} m**, "
                       f"{100 * _err(an['extrapolated'], ref):.2f} % from the converged F answer "
                       f"(mesh refinement changes it by {abs(an['mesh_change']):.1e} m).")
            out.append("")
        best = [n for n in sorted(int(k) for k in case["load_adapted"]) if n <= tgt["max_shapes"]
                and all(_err(case["load_adapted"][str(m)]["v_min"], ref) <= tgt["rel"]
                        for m in case["load_adapted"] if n <= int(m) <= tgt["max_shapes"])]
        verdict = (f"met, from n = {best[0]} shapes on" if best
                   else f"NOT met with <= {tgt['max_shapes']} shapes")
        out.append(f"Target (within {100 * tgt['rel']:g} % with at most {tgt['max_shapes']} bending "
                   f"shapes): {verdict}.")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def doc_section(text: str) -> str:
    """The text between the markers of ``text`` (ValueError if absent)."""
    i, j = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[i:j].strip("\n") + "\n"


def update_doc(data: dict, doc: Path = DOC) -> None:
    text = doc.read_text()
    i, j = text.index(BEGIN) + len(BEGIN), text.index(END)
    doc.write_text(text[:i] + "\n" + render_markdown(data) + text[j:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.load_adapted", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DATA, help=f"JSON data file (default {DATA})")
    ap.add_argument("--no-ancf", action="store_true", help="skip the Exudyn ANCF reference runs")
    ap.add_argument("--update-doc", action="store_true", help=f"re-render the section of {DOC}")
    ap.add_argument("--render-only", action="store_true", help="no runs: re-render the doc from --out")
    args = ap.parse_args(argv)
    if args.render_only:
        data = json.loads(args.out.read_text())
    else:
        t0 = time.perf_counter()
        data = measure(ancf=not args.no_ancf, log=lambda s: print(s, file=sys.stderr, flush=True))
        data["wall_time"] = round(time.perf_counter() - t0, 1)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    if args.update_doc:
        update_doc(data)
    print(render_markdown(data))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
