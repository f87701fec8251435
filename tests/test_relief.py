"""Inertial relief (issue 22): the mean of the foreshortening on the free beam.

Physics checks that need no ANCF reference:
* the small-oscillation frequencies of a towed beam (a dead force P along the axis at one end)
  from the generated FR model equal those of a beam whose tension falls linearly from P at the
  loaded end to 0 at the free end: the eigenvalues of diag(0, Kφ) + P ∫ w'ᵀ w' (ξ+L/2)/L dξ over
  the basis (rigid rotation x, modes φ) with the mass diag(J0, I), computed here by quadrature;
  the paper's F (the whole beam carrying P) misses them;
* the output points of FR have their mass centroid at the frame origin (the true centroid);
* the ANCF runs of the must-show (slow).
The doc section rendered from docs/data/relief.json equals the data (test_doc_matches_data).
"""

import importlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexbeam import load_model
from flexbeam.errors import OptionError
from flexbeam.structure.modes import Beam, bending_modes
from flexbeam.scenes import builtin_scene

ROOT = Path(__file__).resolve().parents[1]
#: no axial dofs, no rotary inertia: the comparison basis is the plain Euler-Bernoulli beam
EFF = {"inertial", "centrifugal", "coriolis", "foreshortening"}


def _gauss(a, b, panels=400, k=8):
    g, w = np.polynomial.legendre.leggauss(k)
    edges = np.linspace(a, b, panels + 1)
    h = np.diff(edges)[:, None]
    x = (edges[:-1, None] + 0.5 * h * (g + 1)).ravel()
    return x, (0.5 * h * w).ravel()


def _linear_towed(m, P):
    """ω of the (θ, η) subsystem of model m linearized at rest under a dead force P along X at x = L/2."""
    mod, I = m.module, m.integrals
    n, nb = m.n, m.n_bending
    nu = np.zeros(n)
    pts = m.points([0.5 * m.beam.length])
    fi = np.array([[P, 0.0]])
    J = mod.load_jacobian(nu, pts, np.zeros((1, 2)), fi)
    K = mod.stiffness(np.zeros(n), I) - J
    M = mod.mass_matrix(nu, I)
    keep = [2] + list(range(3 + m.n_axial, n))
    w2 = np.linalg.eigvals(np.linalg.solve(M[np.ix_(keep, keep)], K[np.ix_(keep, keep)]))
    assert np.max(np.abs(w2.imag)) < 1e-9 * np.max(np.abs(w2))
    return np.sort(np.sqrt(w2.real))


def _falling_tension(beam, nb, P):
    """The same by quadrature: basis (x, φ_1..φ_nb), tension N(ξ) = P (ξ + L/2)/L."""
    L = beam.length
    x, w = _gauss(-L / 2, L / 2)
    mu = beam.mass / L
    B = np.column_stack([x, bending_modes(beam, nb, x)])
    dB = np.column_stack([np.ones_like(x), bending_modes(beam, nb, x, deriv=1)])
    ddB = np.column_stack([np.zeros_like(x), bending_modes(beam, nb, x, deriv=2)])
    EI = beam.youngs_modulus * beam.inertia
    Mq = (B * (mu * w)[:, None]).T @ B
    Kq = (ddB * (EI * w)[:, None]).T @ ddB + (dB * (P * (x + L / 2) / L * w)[:, None]).T @ dB
    w2 = np.linalg.eigvals(np.linalg.solve(Mq, Kq))
    return np.sort(np.sqrt(w2.real))


@pytest.mark.parametrize("P", [2000.0, 10000.0])
def test_towed_frequencies_are_those_of_a_linearly_falling_tension(P):
    beam = Beam.paper()
    nb = 4
    ref = _falling_tension(beam, nb, P)
    fr = _linear_towed(load_model(effects=EFF | {"relief"}, n_bending=nb), P)
    assert np.allclose(fr, ref, rtol=1e-6), (fr, ref)
    # the paper's F stiffens as if the whole beam carried P: its first bending frequency is off
    f = _linear_towed(load_model(effects=EFF, n_bending=nb), P)
    assert abs(f[1] / ref[1] - 1) > 0.05
    # sanity of the reference itself: with P -> 0 the bending frequencies are the free-free ones
    assert np.allclose(_falling_tension(beam, nb, 1e-9)[1:], np.sqrt(np.diag(load_model(effects=EFF, n_bending=nb).integrals.Kphi)), rtol=1e-8)


def test_output_centroid_is_the_frame_origin_with_relief():
    """∫γ r dV / M_b of FR's points (dense quadrature) is (x_b, y_b); F's is off along the axis by the mean of w_c."""
    beam = Beam.paper()
    rng = np.random.default_rng(22)
    x, w = _gauss(-beam.length / 2, beam.length / 2, panels=60, k=8)
    mu = beam.mass / beam.length
    for eff, expect_zero in ((EFF | {"relief", "axial"}, True), (EFF | {"axial"}, False)):
        m = load_model(effects=eff, n_axial=2, n_bending=4)
        nu = np.zeros(m.n)
        nu[:3] = (3.0, -2.0, 0.4)
        nu[3 + m.n_axial:] = rng.standard_normal(m.n_bending) * 8.0  # metres of end deflection
        r = m.module.point_positions(nu, m.points(x))
        c = (r * (mu * w)[:, None]).sum(axis=0) / beam.mass
        off = float(np.hypot(*(c - nu[:2])))
        eta = nu[3 + m.n_axial:]
        mean_wc = 0.5 * eta @ np.asarray(m.integrals.Cmean) @ eta / beam.mass
        assert mean_wc > 0.01
        if expect_zero:
            assert off < 1e-9 * beam.length
        else:
            assert off == pytest.approx(mean_wc, rel=1e-6)


def test_relief_needs_foreshortening_and_presets():
    with pytest.raises(OptionError, match="needs 'foreshortening'"):
        load_model(effects={"inertial", "relief"})
    assert load_model("FR").effects == load_model("F").effects | {"relief"}


def test_towed_scene_parameters_are_checked():
    sc = builtin_scene("towed", force=10000.0, push=1.0)
    assert sc.point_forces[0].x == -0.5 * sc.beam.length and "pushed" in sc.description
    assert builtin_scene("towed", body=1.0).point_forces[0].frame == "body"
    with pytest.raises(Exception, match="body"):
        builtin_scene("towed", body=0.5)


def test_doc_matches_data():
    from flexbeam.reports import relief
    data = json.loads((ROOT / relief.DATA).read_text())
    assert relief.doc_section((ROOT / relief.DOC).read_text()) == relief.render_markdown(data)


def test_figure_is_drawn_from_the_committed_data(tmp_path):
    """The relief figure renders from docs/data/relief.json without error, and the doc references the
    committed figure file (docs/figures/relief_errors.png)."""
    pytest.importorskip("matplotlib")
    from flexbeam.reports import relief
    data = json.loads((ROOT / relief.DATA).read_text())
    out = relief.render_figure(data, tmp_path / "relief.png")
    assert out.stat().st_size > 10_000
    series = relief.render_series(data, tmp_path / "series.png")
    assert series.stat().st_size > 10_000
    for fig in (relief.FIGURE, relief.SERIES_FIGURE):
        assert (ROOT / fig).is_file()
        rel = fig.relative_to(relief.DOC.parent).as_posix()
        assert f"]({rel})" in (ROOT / relief.DOC).read_text()
    # every towed or pushed case keeps its time series: ANCF, F and FR, as long as the time axis
    for name, c in data["towed"].items():
        sr = c["series"]
        assert {"t", "ANCF"} <= set(sr) and any(k.startswith("FR,") for k in sr) and any(k.startswith("F,") for k in sr)
        assert all(len(v) == len(sr["t"]) for v in sr.values()), name


def test_chord_offset_and_frequency_helpers():
    from flexbeam.reports.relief import chord_offset, frequency

    t = np.linspace(0.0, 40.0, 4001)
    d = 0.3 * np.sin(1.7 * t + 0.2)
    cols = {"xl": -np.ones_like(t), "yl": np.zeros_like(t), "xr": np.ones_like(t), "yr": 2 * np.ones_like(t),
            "xm": np.zeros_like(t), "ym": np.ones_like(t) + d * math.sqrt(2)}
    assert np.allclose(chord_offset(cols), d, atol=1e-12)
    assert frequency(t, d) == pytest.approx(1.7, rel=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("force", [2000.0, 10000.0])
def test_towed_follows_ancf(force):
    """Must-show (issue 22): FR (8 bending modes) follows ANCF's midpoint chord offset to 2 % of its
    peak and its frequency to 0.5 %; the paper's F misses both. Recomputed here (ANCF 32 elements,
    40 s; a few minutes on the NumPy backend)."""
    pytest.importorskip("exudyn")
    from flexbeam.reports import relief
    c = relief.towed_case({"force": force}, bending=(8,), log=lambda *a: None)
    fr, f = c["models"]["FR, n_bending = 8"], c["models"]["F, n_bending = 8"]
    assert fr["offset_error"] < 0.02 and fr["omega_error"] < 0.005
    assert f["offset_error"] > 0.02 and f["omega_error"] > 0.005


# -- the advisor's relief channel ----------------------------------------------------------------------

def test_advisor_keeps_relief_for_a_towed_beam_and_not_for_a_side_pulse():
    from flexbeam.tools import advisor
    towed = advisor.advise(builtin_scene("towed", force=2000.0, t_end=10.0), reference="FR")
    assert "relief" in towed.effects
    assert towed.kept["relief (dynamics)"] > towed.tolerance
    ch = dict(advisor.LAST_CHANNELS)
    assert ch["frequency (relief)"] > towed.tolerance
    # pushed from behind: the paper's F has no geometric stiffness there at all (C(-L/2) = 0); relief has -P C̄
    pushed = advisor.advise(builtin_scene("towed", force=2000.0, push=1.0, t_end=10.0), reference="FR")
    assert {"foreshortening", "relief"} <= pushed.effects
    side = advisor.advise(builtin_scene("endpulse", t_end=5.0), reference="FR")
    assert "relief" not in side.effects
    assert side.omitted["relief (dynamics)"] < side.tolerance
    # against the paper's F (the default reference) the towed beam's relief error is reported, not chosen
    plain = advisor.advise(builtin_scene("towed", force=2000.0, t_end=10.0))
    assert "relief" not in plain.effects and plain.omitted["relief (dynamics)"] > plain.tolerance
    assert any("reference='FR'" in r for r in plain.reasons)
    with pytest.raises(OptionError, match="reference"):
        advisor.advise(builtin_scene("endpulse", t_end=1.0), reference="G")


@pytest.mark.slow
@pytest.mark.parametrize("label", [
    "towed 2 kN, 10 s",
    # was a strict xfail (0.022 m at n_b = 2 against 0.01 m): the truncation channel used F's geometric
    # stiffness, which vanishes for a push at x = -L/2; against FR it now uses K_g + K_g(relief) -> n_b = 4
    "pushed 2 kN from behind, 10 s",
])
def test_relief_validation_cases_within_tolerance(label):
    """The advice on the towed and pushed beams, run against the new reference FR (REFERENCE_AXIAL / REFERENCE_BENDING modes)."""
    from flexbeam.tools.advisor_check import RELIEF_CASES, run_case

    row = run_case(label, dict(RELIEF_CASES)[label](), reference="FR")
    assert row["reference_status"] == "success"
    assert row["actual_error"] <= row["tolerance"], row


#: the commit before issue 22 (branch point of `relief`): its generated modules are "today's equations"
BEFORE = "3e17fce"


@pytest.mark.parametrize("preset", ["Un", "Z", "Sz", "F"])
def test_paper_presets_equal_the_generated_code_before_relief(preset):
    """The paper's four presets give exactly the equations generated before issue 22 (the module text
    of that commit, from git), at seeded states: M, K, Q, the loads, the point positions."""
    import shutil
    import subprocess
    import types

    import flexbeam_generated as gen

    name = gen.MODULES[gen.PRESETS[preset]]
    if shutil.which("git") is None:
        pytest.skip("git not available")
    proc = subprocess.run(["git", "show", f"{BEFORE}:generated/{name}.py"], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode:
        pytest.skip(f"commit {BEFORE} not in this clone")
    old = types.ModuleType(f"old_{name}")
    exec(compile(proc.stdout, f"{BEFORE}:{name}.py", "exec"), old.__dict__)
    new = importlib.import_module(f"flexbeam_generated.{name}")
    m = load_model(preset, n_bending=4)
    rng = np.random.default_rng(2022)
    P = m.points([-100.0, -30.0, 55.0, 100.0])
    for _ in range(3):
        nu, nud = rng.standard_normal(m.n), rng.standard_normal(m.n)
        b = rng.standard_normal((4, 2)) * 100.0
        for f, args in (("mass_matrix", (nu, m.integrals)), ("stiffness", (nud, m.integrals)),
                        ("forces", (nu, nud, m.integrals)), ("load_projection_body", (nu, P, b)),
                        ("load_jacobian_body", (nu, P, b)), ("point_positions", (nu, P))):
            assert np.array_equal(getattr(new, f)(*args), getattr(old, f)(*args)), f


@pytest.mark.slow
@pytest.mark.parametrize("fac", [0.8, 1.2])
def test_spinup_along_axis_offset_against_ancf_falls_below_1_cm(fac):
    """Must-show (issue 22): on the spin-ups the points' along-axis offset from ANCF (the uncompensated
    mean of w_c of the paper's F: 4-8 cm) falls below 1 cm with relief. Recomputed here (ANCF 32
    elements, 30 s; F and FR with 12 bending modes)."""
    pytest.importorskip("exudyn")
    from flexbeam.reports import relief
    c = relief.spinup_case(fac, log=lambda *a: None)
    fr = c["models"][f"FR, n_bending = {relief.SPINUP_BENDING[0]}"]["axial_offset"]
    f = c["models"][f"F, n_bending = {relief.SPINUP_BENDING[0]}"]["axial_offset"]
    assert fr < 0.01 and f > 0.03, (fr, f)
