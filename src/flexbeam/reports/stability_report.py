"""The measured numbers of docs/stability.md (issue 25 point 6): run, store, render.

    python -m flexbeam.reports.stability_report [--out docs/data/stability.json] [--update-doc] [--render-only]

Runs the cases the doc quotes (the paper's beam, n_bending = 4, n_axial = 2, the default
tolerances unless a case says otherwise), writes ``docs/data/stability.json`` atomically with the
settings used, and renders the doc's numbered tables and paragraphs between
``<!-- stability:NAME:begin ... -->`` / ``<!-- stability:NAME:end -->`` markers.
tests/test_stability_report.py checks doc == render(data), the data against the doc's claims, and
recomputes the linearised growth rates from the generated M and K.

Backends: F runs on the compiled backend (backend 'auto': C where a C compiler exists, built once per
model and cached; NumPy otherwise, and for the static condensation, which has no C form; the data
measured before the C backend named numba); the short zero-order runs and the stiff Radau run on NumPy.  Every CPU time in the data and the doc carries the backend that measured it.

The long Radau run of ``freespin`` (600 s, rtol 1e-6, minutes of CPU) is not measured here: the doc quotes
only the bound its slow test asserts (tests/test_stability.py::test_stiff_axial_implicit_long).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

from flexbeam.reports import docsections
from flexbeam.io import atomic_write_text as write_atomic

import numpy as np

DATA = Path("docs/data/stability.json")
DOC = Path("docs/stability.md")
N_BENDING, N_AXIAL = 4, 2
#: 'auto': the C backend where a C compiler exists and the run has a C form, else NumPy
#: ($FLEXBEAM_BACKEND overrides it); numba is an optional backend (backend='numba')
COMPILED, PLAIN = "auto", "numpy"
FIT_WINDOW = (0.3, 3.0)  #: mode-1 deflection [m] between which the exponential rate is fitted
SPINUP_PERTURBATION = 1e-4  #: [m]: the growth is measured at steady spin (see the doc)
SPINUP_FIT = (0.05, 3.0)
#: marker names, in the doc's order
SECTIONS = ("supercritical", "prediction", "warnings", "critical", "many-modes", "radau",
            "quasistatic", "quasistatic-coriolis", "long-run", "validity")


def _begin(name: str) -> str:
    return f"<!-- stability:{name}:begin (python -m flexbeam.reports.stability_report --update-doc) -->"


def _end(name: str) -> str:
    return f"<!-- stability:{name}:end -->"


# ----------------------------------------------------------------------------------- measures
def rel_drift(x, start: int = 0) -> float:
    """(max − min)/|x[start]| of x[start:]: the relative drift of a conserved quantity."""
    x = np.asarray(x)[start:]
    return float((x.max() - x.min()) / abs(x[0]))


def linear_growth_rate(model, theta_dot: float) -> float:
    """Largest real eigenvalue of the generated model linearised about a steady spin θ̇ (axial dofs
    at their static stretch), from the generated residual Jacobians."""
    n = model.n
    nu, nud = np.zeros(n), np.zeros(n)
    nud[2] = theta_dot
    if model.n_axial:
        K = model.stiffness(nud)
        Q = model.forces(nu, nud)
        iq = slice(3, 3 + model.n_axial)
        nu[iq] = np.linalg.solve(K[iq, iq], Q[iq])
    M, f = model.rhs(nu, nud)
    nudd = np.linalg.solve(M, f)
    Jp, Jv = model.residual_jacobians(nu, nud, nudd)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(M, Jp)
    A[n:, n:] = -np.linalg.solve(M, Jv)
    return float(np.max(np.linalg.eigvals(A).real))


def rotary_corrected_frequency(model) -> float:
    """First bending frequency with rotary inertia, from the generated M and K at rest."""
    n, nb = model.n, model.n_bending
    M = model.mass_matrix(np.zeros(n))[n - nb:, n - nb:]
    K = model.stiffness(np.zeros(n))[n - nb:, n - nb:]
    return float(np.sqrt(np.min(np.linalg.eigvals(np.linalg.solve(M, K)).real)))


def fitted_growth(res, lo: float, hi: float, t_min: float = 0.0) -> tuple[float, float]:
    """Exponential rate of the mode-1 deflection (at the end) while it grows from ``lo`` to ``hi``
    metres after ``t_min``, and the mean spin rate over that window."""
    col = res.columns()
    tip = res.model.points([0.5 * res.model.beam.length]).phi[0, 0]
    d = np.abs(col["eta1"] * tip)
    d[col["t"] < t_min] = 0.0
    i0, i1 = int(np.argmax(d > lo)), int(np.argmax(d > hi))
    if not 0 < i0 < i1:
        raise RuntimeError(f"the deflection did not grow through {lo}..{hi} m")
    slope = np.polyfit(col["t"][i0:i1], np.log(d[i0:i1]), 1)[0]
    return float(slope), float(np.mean(col["omega"][i0:i1]))


def _circle_deviation(res, t_from: float = 0.0) -> float:
    """Largest |distance of the right end from the centre − L/2| [m] from ``t_from`` on."""
    c = res.columns()
    d = np.hypot(c["xr"] - c["xc"], c["yr"] - c["yc"])
    k = c["t"] >= t_from
    return float(np.max(np.abs(d[k] - 0.5 * res.model.beam.length)))


def _end_error(a, b) -> float:
    """Largest end-point distance [m] between two runs (max over the run and both ends)."""
    ca, cb = a.columns(), b.columns()
    k = min(len(ca["t"]), len(cb["t"]))
    return float(max(np.max(np.hypot(ca["x" + e][:k] - cb["x" + e][:k], ca["y" + e][:k] - cb["y" + e][:k]))
                     for e in "lr"))


def _mismatch(a, b) -> float:
    """max |a − b| / max |b| over the common samples (angular momenta of two runs)."""
    k = min(len(a), len(b))
    return float(np.max(np.abs(np.asarray(a[:k]) - b[:k])) / np.max(np.abs(b[:k])))


def _first_warning(res, text: str):
    times = [t for t, m in res.warnings if text in m]
    return float(min(times)) if times else None


def _ok(res, what: str):
    if not res.ok and res.status != "diverged":
        raise RuntimeError(f"{what}: {res.status}: {res.message}")
    return res


def measure(log=print) -> dict:
    import flexbeam
    from flexbeam.structure.modes import first_bending_frequency
    from flexbeam.scenes import builtin_scene

    sim = flexbeam.simulate
    F = dict(n_axial=N_AXIAL, n_bending=N_BENDING)
    out: dict = {}

    # -- supercritical F, 600 s
    sup = {}
    for scene in ("freespin", "spinup"):
        sc = builtin_scene(scene, fac=1.2, t_end=600.0)
        r = _ok(sim(sc, "F", backend=COMPILED, compile_notice=False, **F), f"{scene} F")
        t_end_load = sc.load_end_time()
        i0 = int(np.argmax(r.t >= t_end_load))
        sup[scene] = {"model": "F", "fac": 1.2, "t_end": 600.0, "backend": r.backend, "method": r.method,
                      "status": r.status, "load_end_time": t_end_load,
                      "circle_deviation": _circle_deviation(r, t_end_load),
                      "energy_drift": rel_drift(r.energy, i0),
                      "angular_momentum_drift": rel_drift(r.angular_momentum, i0),
                      "cpu_time": r.cpu_time, "warnings": len(r.warnings)}
        log(f"{scene} F 600 s: {sup[scene]}")
    out["supercritical"] = sup

    # -- zero-order growth rates
    growth = {}
    beam = None
    for model in ("Z", "Sz"):
        sc = builtin_scene("freespin", fac=1.2, t_end=40.0, dt_out=0.05)
        beam = sc.beam
        r = _ok(sim(sc, model, n_bending=N_BENDING, backend=PLAIN), f"freespin {model}")
        slope, om = fitted_growth(r, *FIT_WINDOW)
        growth[f"freespin {model}"] = {
            "scene": "freespin", "model": model, "fac": 1.2, "t_end": 40.0, "backend": r.backend,
            "fit_window": list(FIT_WINDOW), "fitted": slope, "omega": om,
            "predicted": linear_growth_rate(r.model, om),
            "rotary_frequency": rotary_corrected_frequency(r.model),
            "warning_not_pd": _first_warning(r, "not positive definite"),
            "warning_deflection": _first_warning(r, "exceeds 5% of L")}
        log(f"freespin {model}: {growth[f'freespin {model}']}")
    sc = builtin_scene("spinup", fac=1.2, t_end=45.0, dt_out=0.05, perturbation=SPINUP_PERTURBATION)
    r = _ok(sim(sc, "Sz", n_bending=N_BENDING, backend=PLAIN), "spinup Sz")
    slope, om = fitted_growth(r, *SPINUP_FIT, t_min=sc.load_end_time() + 3.0)
    growth["spinup Sz"] = {"scene": "spinup", "model": "Sz", "fac": 1.2, "t_end": 45.0, "backend": r.backend,
                           "perturbation": SPINUP_PERTURBATION, "fit_window": list(SPINUP_FIT),
                           "fit_after": sc.load_end_time() + 3.0, "fitted": slope, "omega": om,
                           "predicted": linear_growth_rate(r.model, om)}
    log(f"spinup Sz: {growth['spinup Sz']}")
    out["growth"] = growth
    out["omega1"] = first_bending_frequency(beam)
    out["omega1_rotary"] = growth["freespin Sz"]["rotary_frequency"]

    # -- exactly critical
    sc = builtin_scene("spinup", fac=1.0, t_end=120.0)
    eff = ("inertial", "centrifugal", "coriolis")  # Sz without rotary inertia
    r = _ok(sim(sc, effects=set(eff), n_bending=N_BENDING, backend=PLAIN), "critical")
    c = r.columns()
    d = np.abs(c["eta1"]) * r.model.points([0.5 * sc.beam.length]).phi[0, 0]
    window = (40.0, 120.0)
    late = c["t"] > window[0]
    env = np.maximum.accumulate(d[late])
    crit = {"scene": "spinup", "fac": 1.0, "effects": list(eff), "t_end": 120.0, "backend": r.backend,
            "status": r.status, "window": list(window),
            "loglog_slope": float(np.polyfit(np.log(c["t"][late]), np.log(env), 1)[0]),
            "final_envelope": float(env[-1]), "rotary": {}}
    for model in ("Z", "Sz"):
        r = _ok(sim(builtin_scene("freespin", fac=1.0, t_end=60.0), model, n_bending=N_BENDING,
                    backend=PLAIN), f"fac 1 {model}")
        e = r.columns()["eta1"]
        crit["rotary"][model] = {"status": r.status, "t_end": 60.0,
                                 "rate": linear_growth_rate(r.model, float(r.columns()["omega"][0])),
                                 "eta1_growth": float(np.max(np.abs(e)) / abs(e[0]))}
    log(f"critical: {crit}")
    out["critical"] = crit

    # -- many modes
    r = _ok(sim(builtin_scene("freespin", fac=0.8, t_end=2.0), "F", n_axial=10, n_bending=20,
                backend=PLAIN), "many modes")
    out["many_modes"] = {"n_axial": 10, "n_bending": 20, "scene": "freespin", "fac": 0.8, "t_end": 2.0,
                         "backend": r.backend, "highest_axial_frequency": float(r.model.frequencies["axial"][-1]),
                         "energy_drift": rel_drift(r.energy)}
    log(f"many modes: {out['many_modes']}")

    # -- Radau on the stiff transport
    sc = builtin_scene("transport", t_end=230.0)
    r = _ok(sim(sc, "F", method="Radau", backend=PLAIN, axial="dynamic", **F), "Radau transport")
    out["radau_transport"] = {"scene": "transport", "t_end": 230.0, "model": "F", "method": r.method,
                              "backend": r.backend, "rtol": r.rtol, "status": r.status, "nfev": r.nfev,
                              "njev": r.njev, "nlu": r.nlu, "nsteps": r.nsteps, "cpu_time": r.cpu_time}
    log(f"Radau: {out['radau_transport']}")

    # -- quasi-static axial dofs vs dynamic ones
    qs_rows = []
    for scene, kw in (("freespin", {"fac": 0.8, "t_end": 60.0}), ("transport", {}),
                      ("spinup", {"fac": 0.8, "t_end": 60.0})):
        sc = builtin_scene(scene, **kw)
        eq = _ok(sim(sc, "F", method="DOP853", axial="dynamic-equilibrium", backend=COMPILED,
                     compile_notice=False, **F), f"{scene} dyn-eq")
        dyn = _ok(sim(sc, "F", method="DOP853", axial="dynamic", backend=COMPILED, compile_notice=False, **F),
                  f"{scene} dyn")
        qs = _ok(sim(sc, "F", axial="quasistatic", backend=COMPILED, compile_notice=False, **F), f"{scene} qs")
        be = qs.backend if qs.backend == dyn.backend else f"{qs.backend} / {dyn.backend}"
        row = {"scene": scene, **kw, "t_end": sc.t_end, "backend": be,
               "error_vs_equilibrium_start": _end_error(qs, eq), "error_vs_unstretched_start": _end_error(qs, dyn),
               "cpu_quasistatic": qs.cpu_time, "cpu_dynamic": dyn.cpu_time,
               "angular_momentum_mismatch": _mismatch(qs.angular_momentum, dyn.angular_momentum)}
        qs_rows.append(row)
        log(f"quasistatic: {row}")
    out["quasistatic"] = qs_rows

    # -- long run
    sc = builtin_scene("freespin", fac=0.8, t_end=2000.0)
    r = _ok(sim(sc, "F", backend=COMPILED, axial="dynamic", compile_notice=False, **F), "2000 s")
    out["long_run"] = {"scene": "freespin", "fac": 0.8, "t_end": 2000.0, "model": "F", "axial": "dynamic",
                       "method": r.method, "backend": r.backend, "status": r.status,
                       "energy_drift": rel_drift(r.energy), "angular_momentum_drift": rel_drift(r.angular_momentum),
                       "cpu_time": r.cpu_time}
    log(f"long run: {out['long_run']}")

    # -- leaving the range of validity
    mF = flexbeam.load_model("F", **F)
    sc = builtin_scene("freespin", fac=5.0, t_end=30.0)
    r = _ok(sim(sc, "F", backend=COMPILED, compile_notice=False, **F), "fac 5")
    out["validity"] = {"first_axial_frequency": float(mF.frequencies["axial"][0]),
                       "high_spin": {"fac": 5.0, "t_end": 30.0, "backend": r.backend, "status": r.status,
                                     "circle_deviation": _circle_deviation(r), "energy_drift": rel_drift(r.energy)}}
    log(f"validity: {out['validity']}")

    return {"command": "python -m flexbeam.reports.stability_report",
            "settings": {"beam": "paper (flexbeam.structure.modes.Beam())", "n_bending": N_BENDING, "n_axial": N_AXIAL,
                         "rtol": "simulate's default unless a case says otherwise",
                         "machine": f"{platform.machine()}, {os.cpu_count()} cores",
                         "python": platform.python_version()},
            **out}


# ----------------------------------------------------------------------------------- rendering
def _e(x: float, digits: int = 1) -> str:
    """1.9e-8 style (no '+', no leading zeros in the exponent)."""
    m, ex = f"{x:.{digits}e}".split("e")
    return f"{m}e{int(ex)}"


def _int(n: int) -> str:
    """120 696 style."""
    return f"{n:,}".replace(",", " ")


def _pct(a: float, b: float, digits: int = 1) -> str:
    v = 100 * (a / b - 1)
    s = f"{v:+.{digits}f}".replace("-", "−")
    return s + " %"


def _cpu(x: float, backend: str) -> str:
    return f"{x:.2g} s CPU ({backend})" if x < 10 else f"{x:.0f} s CPU ({backend})"


def _mm_or_m(x: float) -> str:
    if x < 1e-3:
        return f"{1e3 * x:.2g} mm"
    if x < 1.0:
        return f"{1e3 * x:.2g} mm" if x < 0.01 else f"{x:.2g} m"
    return f"{x:.2g} m"


def render_sections(data: dict) -> dict[str, str]:
    """name → markdown for each marker pair of docs/stability.md."""
    s = {}
    fs, su = data["supercritical"]["freespin"], data["supercritical"]["spinup"]
    g = data["growth"]
    gz, gs, gu = g["freespin Z"], g["freespin Sz"], g["spinup Sz"]
    rows = [
        "| run | result |", "|---|---|",
        f"| `freespin` F, {fs['t_end']:g} s | bounded: the ends stay within {100 * fs['circle_deviation']:.2g} cm "
        f"of the 100 m circle; energy drift {_e(fs['energy_drift'])}, angular momentum "
        f"{_e(fs['angular_momentum_drift'])} (relative); {_cpu(fs['cpu_time'], fs['backend'])} |",
        f"| `spinup` F, {su['t_end']:g} s | bounded ({100 * su['circle_deviation']:.2g} cm); after the torque ends, "
        f"energy drift {_e(su['energy_drift'])}, angular momentum {_e(su['angular_momentum_drift'])}; "
        f"{_cpu(su['cpu_time'], su['backend'])} |",
        f"| `freespin` Z | mode 1 grows at {gz['fitted']:.4f} /s fitted; linearised prediction "
        f"{gz['predicted']:.4f} /s ({_pct(gz['fitted'], gz['predicted'])}) |",
        f"| `freespin` Sz | {gs['fitted']:.4f} /s fitted; {gs['predicted']:.4f} /s predicted "
        f"({_pct(gs['fitted'], gs['predicted'])}) |",
        f"| `spinup` Sz (perturbation {_e(gu['perturbation'], 0).replace('.0', '')} m) | {gu['fitted']:.4f} /s "
        f"fitted after the torque ends; {gu['predicted']:.4f} /s predicted ({_pct(gu['fitted'], gu['predicted'], 2)}) |",
    ]
    s["supercritical"] = "\n".join(rows) + "\n"
    lo, hi = gs["fit_window"]
    s["prediction"] = (
        "The prediction is derived, not typed: the largest real eigenvalue of the generated model linearised\n"
        "about the steady spin (the generated residual Jacobian), which equals √(θ̇² − ω̃₁²) with ω̃₁ the\n"
        "first bending frequency *with rotary inertia* from the generated mass and stiffness (ω̃₁ = "
        f"{data['omega1_rotary']:.6f}\n"
        f"rad/s, against ω₁ = {data['omega1']:.6f} rad/s without). The fit uses the mode-1 deflection between "
        f"{lo:g} m and {hi:g} m.\n"
        "With the scene's default 0.1 m perturbation, the `spinup` growth happens during the torque ramp, where\n"
        f"θ̇ still changes; the test therefore seeds it with {_e(gu['perturbation'], 0).replace('.0', '')} m "
        "so that the growth is measured at steady spin.\n")
    wz, ws = gz["warning_deflection"], gs["warning_deflection"]
    npd = [x["warning_not_pd"] for x in (gz, gs)]
    s["warnings"] = (
        "They are flagged by warnings with their time: effective stiffness not positive\n"
        f"definite (from t = {min(npd):g} in `freespin` fac {gs['fac']:g}) and deflection beyond 5 % of L "
        f"(t = {wz:.1f} s for Z, {ws:.1f} s for Sz there).\n")
    c = data["critical"]
    rz, rs = c["rotary"]["Z"], c["rotary"]["Sz"]
    s["critical"] = (
        "At θ̇ = ω₁ exactly, with the zero-order model *without* rotary inertia (whose critical rate is ω₁), the\n"
        "mode-1 stiffness vanishes: the run completes without solver failure and the deflection grows at most\n"
        f"polynomially (log–log slope of the envelope {c['loglog_slope']:.2f} over {c['window'][0]:g}–"
        f"{c['window'][1]:g} s; the test asserts < 2). With rotary inertia, fac = 1 is slightly\n"
        f"supercritical (ω̃₁ < ω₁): the derived rate is tiny, λ = {rz['rate']:.4g} /s (Z), "
        f"{rs['rate']:.4g} /s (Sz), and both finish cleanly\n"
        f"(over {rz['t_end']:g} s of `freespin` fac 1 the largest |η₁| is {rz['eta1_growth']:.2f} (Z) and "
        f"{rs['eta1_growth']:.2f} (Sz) times its start value).\n")
    mm = data["many_modes"]
    s["many-modes"] = (
        f"n_bending = {mm['n_bending']} and n_axial = {mm['n_axial']} (highest axial frequency "
        f"{_e(mm['highest_axial_frequency'], 2)} rad/s) build and simulate (energy drift\n"
        f"{_e(mm['energy_drift'])} over {mm['t_end']:g} s of `freespin` fac {mm['fac']:g}; the test asserts < 1e-7).\n")
    ra = data["radau_transport"]
    s["radau"] = "\n".join([
        "| run | method | result |", "|---|---|---|",
        f"| `transport` F, {ra['t_end']:g} s | Radau + generated analytic Jacobian | success; "
        f"{_int(ra['nfev'])} f-evaluations, {ra['njev']} Jacobians, {_int(ra['nlu'])} LU, {_int(ra['nsteps'])} steps, "
        f"{_cpu(ra['cpu_time'], ra['backend'])} |",
        "| `freespin` F, 600 s | Radau + generated analytic Jacobian, rtol 1e-6 | success; energy drift < 1e-4 "
        "(the slow test's bound; too long a run for the report script) |",
        "| `transport` F, 5 s | Radau + finite-difference Jacobian | runs (the benchmark's baseline c) |",
    ]) + "\n"
    rows = ["| scene | vs dynamic F from the same equilibrium start | vs dynamic F from an unstretched start "
            "| CPU quasi-static / dynamic |", "|---|---|---|---|"]
    for r in data["quasistatic"]:
        breathing = " (the breathing it removes)" if r["scene"] == "freespin" else ""
        name = f"`{r['scene']}`" + (f" fac {r['fac']:g}, {r['t_end']:g} s" if "fac" in r else "")
        rows.append(f"| {name} | {_mm_or_m(r['error_vs_equilibrium_start'])} | "
                    f"{_mm_or_m(r['error_vs_unstretched_start'])}{breathing} | {r['cpu_quasistatic']:.2g} s / "
                    f"{r['cpu_dynamic']:.2g} s ({r['backend']}) |")
    s["quasistatic"] = "\n".join(rows) + "\n"
    q = {r["scene"]: r for r in data["quasistatic"]}
    fq, sq = q["freespin"], q["spinup"]
    s["quasistatic-coriolis"] = (
        "The quasi-static model sets q̇ = 0 as well as q̈ = 0, so it also drops the Coriolis terms that involve q̇:\n"
        "−2θ̇(Sxψ + qᵀMψψ)q̇ in Q_θ and −2θ̇Mφψq̇ in Q_η. At steady spin q̇ ≈ 0 and this costs nothing "
        f"({_mm_or_m(fq['error_vs_equilibrium_start'])}\n"
        "above); while the beam stretches during a spin-up it unbalances the angular momentum (by up to "
        f"{_e(sq['angular_momentum_mismatch'])} relative) and\n"
        f"the end points drift by {_mm_or_m(sq['error_vs_unstretched_start'])} after {sq['t_end']:g} s "
        f"(fac {sq['fac']:g}): use the dynamic axial dofs when the end positions\n"
        "must be right to better than that in a spin-up.\n")
    lr = data["long_run"]
    s["long-run"] = (
        f"`freespin` fac {lr['fac']:g} for {lr['t_end']:g} s, F with its axial dofs integrated "
        f"(`axial=\"{lr['axial']}\"`, {lr['method']}): energy drift {_e(lr['energy_drift'])}, angular\n"
        f"momentum {_e(lr['angular_momentum_drift'])} (relative); {_cpu(lr['cpu_time'], lr['backend'])}.\n")
    v = data["validity"]
    hs = v["high_spin"]
    s["validity"] = (
        "The result records, with the time it happened: the effective stiffness K(θ̇) of the deformation dofs\n"
        f"losing positive definiteness (Z/Sz above ω̃₁; F near the first axial frequency, "
        f"{v['first_axial_frequency']:.1f} rad/s — tested at\n"
        "fac 100), and the deflection passing 5 % of L. No NaN or inf is ever written: non-finite states stop the\n"
        "run with status `diverged`, and the CSV writer drops non-finite rows and says so in the meta file. "
        f"F at\n{hs['fac']:g} ω₁ runs and stays bounded ({hs['t_end']:g} s: ends within "
        f"{_mm_or_m(hs['circle_deviation'])} of the circle, energy drift {_e(hs['energy_drift'])}).\n")
    assert set(s) == set(SECTIONS)
    return s


def doc_sections(text: str) -> dict[str, str]:
    """name → text between the markers (ValueError naming the first missing marker)."""
    return docsections.read(text, SECTIONS, _begin, _end, "docs/stability.md")


def render_doc(text: str, data) -> str:
    return docsections.replace(text, render_sections(data), _begin, _end)



def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.stability_report", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DATA, help=f"JSON data file (default {DATA})")
    ap.add_argument("--update-doc", action="store_true", help=f"re-render the marked sections of {DOC}")
    ap.add_argument("--render-only", action="store_true", help="no runs: re-render from --out")
    args = ap.parse_args(argv)
    if args.render_only:
        data = json.loads(args.out.read_text())
    else:
        t0 = time.perf_counter()
        data = measure(log=lambda s: print(s, file=sys.stderr, flush=True))
        data["wall_time"] = round(time.perf_counter() - t0, 1)
        write_atomic(args.out, json.dumps(data, indent=1) + "\n")
    if args.update_doc:
        write_atomic(DOC, render_doc(DOC.read_text(), data))
    for name, md in render_sections(data).items():
        print(f"[{name}]\n{md}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
