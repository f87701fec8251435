"""Reduced axial dofs (issue 14, derive/axial.py, simulate(axial='reduced')).

The generated systems are compared with a hand-written transcription of the F model's q rows and
with finite differences of the full generated right-hand side; the rate q̇ with the derivative of
the stretch along the motion; whole runs with the integrated axial dofs (compiled backend).
"""

import importlib
import math

from pathlib import Path

import numpy as np
import pytest

import flexbeam
import flexbeam_generated as gen
from flexbeam.errors import OptionError
from flexbeam.runtime.model import load_model
from flexbeam.scenes import builtin_defaults, builtin_scene

from conftest import COMPILED, requires_cc

NOAX = frozenset({"inertial", "centrifugal", "coriolis", "foreshortening", "rotary"})


def _random_state(mdl, rng, scale=1e-2):
    n = mdl.n
    nu = rng.normal(size=n) * scale
    nud = rng.normal(size=n) * scale
    nu[2] = rng.normal()
    nud[2] = 0.3 + 0.1 * rng.normal()
    return nu, nud


def test_generated_reduced_system_matches_handwritten_F():
    """q rows by hand (the derivative of K44 q = θ̇² Sxψ + 2θ̇ Mψφ η̇ + θ̈ Mψφ η along the motion);
    rows r from the full generated M, f and a finite difference of f in q̇ (not from derive/axial.py)."""
    mdl = load_model("F", n_axial=3, n_bending=4)
    I = mdl.integrals
    rng = np.random.default_rng(14)
    na, n = 3, mdl.n
    iq, ie = slice(3, 3 + na), slice(3 + na, n)
    for _ in range(5):
        nu, nud = _random_state(mdl, rng)
        nudd = rng.normal(size=n) * 1e-2
        thd, thdd = nud[2], nudd[2]
        q, eta, etad = nu[iq], nu[ie], nud[ie]
        A = I.Kpsi - thd**2 * I.Mpsipsi
        b = thd**2 * I.Sxpsi + 2 * thd * I.Mpsiphi @ etad + thdd * I.Mpsiphi @ eta
        As, bs = mdl.module.stretch(nu, nud, nudd, I)
        np.testing.assert_allclose(As[iq, iq], A, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(bs[iq], b, rtol=1e-12, atol=1e-14)
        S, g = mdl.module.reduced_system(nu, nud, I)
        # rate rows: d/dt (A q − b) with θ⃛ = 0: θ̈ (−2θ̇ Mψψ q − 2θ̇ Sxψ − 3 Mψφ η̇) − 2θ̇ Mψφ η̈ + A q̇
        np.testing.assert_allclose(S[iq, 2], -2 * thd * (I.Mpsipsi @ q + I.Sxpsi) - 3 * I.Mpsiphi @ etad, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(S[iq, ie], -2 * thd * I.Mpsiphi, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(S[iq, iq], A, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(S[iq, :2], 0.0)
        np.testing.assert_allclose(g[iq], 0.0)
        # rows r: the full mass matrix, the q̇ column −∂f_r/∂q̇, f_r at q̇ = 0
        r = [0, 1, 2] + list(range(3 + na, n))
        nud0 = nud.copy()
        nud0[iq] = 0.0
        M, f0 = mdl.rhs(nu, nud0)
        np.testing.assert_allclose(S[np.ix_(r, r)], M[np.ix_(r, r)], rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(g[r], f0[r], rtol=1e-12, atol=1e-14)
        for k in range(na):
            e = nud0.copy()
            e[3 + k] = 1.0
            dfk = mdl.rhs(nu, e)[1] - f0  # f is affine in q̇
            np.testing.assert_allclose(S[r, 3 + k], -dfk[r], rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("effects", ["F", "Z", "Un", frozenset({"axial", "centrifugal", "coriolis", "inertial", "foreshortening"})])
def test_reduced_loop_kernels_match_numpy_kernels(effects):
    mdl = load_model(effects, n_axial=2, n_bending=3)
    mod = mdl.module
    I = mdl.integrals
    rng = np.random.default_rng(3)
    args = (I.Mb, I.J0, I.Sxpsi, I.Sxphi, I.Mpsipsi, I.Mpsiphi, I.Mphiphi, I.Rphiphi, I.G, I.Kpsi, I.Kphi, I.Dpsi, I.Dphi, I.Jphi, I.Jphiphi)
    for _ in range(3):
        nu, nud = _random_state(mdl, rng)
        nudd = rng.normal(size=mdl.n)
        M, f = np.full((mdl.n, mdl.n), 7.0), np.full(mdl.n, 7.0)
        mod._reduced_system_into(nu, nud, *args, M, f)
        S, g = mod.reduced_system(nu, nud, I)
        np.testing.assert_allclose(M, S, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(f, g, rtol=1e-13, atol=1e-14)
        mod._stretch_into(nu, nud, nudd, *args, M, f)
        A, b = mod.stretch(nu, nud, nudd, I)
        np.testing.assert_allclose(M, A, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(f, b, rtol=1e-13, atol=1e-14)


def test_every_axial_model_has_the_reduced_kernels():
    for eff, name in gen.MODULES.items():
        mod = importlib.import_module("flexbeam_generated." + name)
        assert hasattr(mod, "reduced_system") == ("axial" in eff), name


def test_rate_is_the_derivative_of_the_stretch_along_the_motion():
    """q̇ of the reduced system = d q_s/dt by a central difference along (ν̇_r, ν̈_r): checks the
    symbolic differentiation (up to the dropped θ⃛ term, O(η θ⃛), and O(h²))."""
    from flexbeam.runtime.simulate import _Loads, _ReducedRHS

    sc = builtin_scene("freespin", fac=0.8)
    mdl = load_model("F", n_axial=3, n_bending=4, beam=sc.beam)
    red = _ReducedRHS(mdl, _Loads(sc, mdl), 3)
    rng = np.random.default_rng(5)
    for _ in range(3):
        nu, nud = _random_state(mdl, rng, 1e-3)
        nud[2] = 0.05
        yr = np.concatenate([nu[red.r], nud[red.r]])
        full, fnud, fnudd = red.solve(0.0, yr)
        h = 1e-4
        ydot = np.concatenate([fnud[red.r], fnudd[red.r]])
        qp = red.solve(0.0, yr + h * ydot)[0][3:6]
        qm = red.solve(0.0, yr - h * ydot)[0][3:6]
        np.testing.assert_allclose(fnud[3:6], (qp - qm) / (2 * h), rtol=2e-3, atol=1e-3 * np.abs(fnud[3:6]).max())


def test_reduced_refuses_what_it_cannot_carry():
    sc = builtin_scene("freespin", fac=0.8)
    with pytest.raises(OptionError, match="n_axial = 0"):
        flexbeam.simulate(sc, NOAX, axial="reduced", t_end=0.1)
    with pytest.raises(OptionError, match="reduced"):
        flexbeam.simulate(sc, "F", axial="reduce", t_end=0.1)


@requires_cc
def test_reduced_numpy_and_compiled_agree():
    sc = builtin_scene("spinup", fac=0.8, t_end=5.0)
    kw = dict(n_axial=2, n_bending=3, axial="reduced", rtol=1e-9)
    a = flexbeam.simulate(sc, "F", backend="numpy", **kw)
    b = flexbeam.simulate(sc, "F", backend=COMPILED, **kw)
    assert a.ok and b.ok and b.backend == COMPILED and "reduced" in b.method_reason
    np.testing.assert_allclose(a.nu, b.nu, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(a.nud[:, 3:5], b.nud[:, 3:5], rtol=1e-5, atol=1e-9)
    assert np.abs(b.nud[:, 3:5]).max() > 0  # the rate is kept (the static condensation reports 0)


def _point_error(a, b):
    return max(float(np.max(np.hypot(*(a.points[p] - b.points[p]).T))) for p in b.points)


CASES = [("freespin", 0.8, 1), ("freespin", 1.2, 1), ("spinup", 0.8, 1),
         ("freespin", 0.8, 10), ("freespin", 1.2, 10), ("spinup", 0.8, 10)]


@pytest.mark.slow
@requires_cc
@pytest.mark.parametrize("scene,fac,e_scale", CASES)
def test_reduced_within_1cm_of_integrated_axial_dofs(scene, fac, e_scale):
    """Issue 14 target: 60 s, n_b = 6, rtol 1e-9, tracked points within 1 cm of F with 3 integrated
    axial dofs, for the paper's beam and a 10x stiffer one; the model without axial dofs (and the
    static condensation) are far off on the same runs, so the check can fail."""
    E = builtin_defaults(scene)["beam.youngs_modulus"] * e_scale
    sc = builtin_scene(scene, fac=fac, **{"beam.youngs_modulus": E})
    kw = dict(n_bending=6, rtol=1e-9, backend=COMPILED)
    ref = flexbeam.simulate(sc, "F", n_axial=3, **kw)
    red = flexbeam.simulate(sc, "F", n_axial=3, axial="reduced", **kw)
    noax = flexbeam.simulate(sc, NOAX, **kw)
    assert ref.ok and red.ok and noax.ok
    assert _point_error(red, ref) < 0.01
    assert _point_error(noax, ref) > 0.1
    assert red.nfev < 1.5 * noax.nfev  # no stiff modes left: the step of the slow motion


def test_initial_layer_numpy_short_run():
    """freespin 1.2 (5 s, NumPy backend): the reduced run with the closed-form initial layer stays
    within 2.5 mm of the integrated axial dofs (1.6 mm measured); the slow manifold alone is off by the layer's
    amplitude (the integrated axial dofs vibrate about the stretch), so the check can fail."""
    S = importlib.import_module("flexbeam.runtime.simulate")

    sc = builtin_scene("freespin", fac=1.2, t_end=5.0)
    kw = dict(n_axial=2, n_bending=4, rtol=1e-9, backend="numpy")
    ref = flexbeam.simulate(sc, "F", method="DOP853", axial="dynamic", **kw)
    red = flexbeam.simulate(sc, "F", axial="reduced", **kw)
    assert ref.ok and red.ok and "initial layer" in red.method_reason and "angular momentum" in red.method_reason
    e = _point_error(red, ref)
    orig = S._add_initial_layer
    try:
        S._add_initial_layer = lambda *a: None
        bare = flexbeam.simulate(sc, "F", axial="reduced", **kw)
    finally:
        S._add_initial_layer = orig
    e_bare = _point_error(bare, ref)
    assert e < 2.5e-3 and e_bare > 4 * e
    # the slow manifold keeps the scene's angular momentum (the reduced equations conserve it)
    H0 = ref.angular_momentum[0]
    assert np.max(np.abs(bare.angular_momentum - H0)) < 1e-6 * abs(H0)


def test_auto_reduces_where_the_bound_holds():
    mdl = load_model("F", n_axial=2, n_bending=4)
    from flexbeam.runtime.simulate import axial_reduction_check

    ok, why, eps = axial_reduction_check(mdl, builtin_scene("freespin", fac=0.8))
    assert ok and 0.005 < eps < 0.02 and "O(ε²)" in why  # 1.005 / 122.25
    ok, why, _ = axial_reduction_check(mdl, builtin_scene("freespin", fac=0.8, **{"beam.youngs_modulus": 181.72e6 / 400}))
    assert ok  # ω_a1 / 20, still ε < 0.25 at 0.8 ω_1
    ok, why, _ = axial_reduction_check(load_model("F", n_axial=2, n_bending=10), builtin_scene("freespin", fac=0.8))
    assert ok  # 61.1 rad/s = 0.4998 ω_a1
    ok, why, _ = axial_reduction_check(load_model("F", n_axial=2, n_bending=11), builtin_scene("freespin", fac=0.8))
    assert not ok and "bending mode" in why
    sc = builtin_scene("endpulse")  # a transverse pulse: no axial component in the body frame? (dead load: it rotates)
    ok, why, _ = axial_reduction_check(mdl, sc)
    assert not ok and "jumps" in why
    r = flexbeam.simulate(builtin_scene("freespin", fac=0.8, t_end=0.5), "F", n_axial=2, axial="auto")
    assert "axial='auto': reduced" in r.method_reason


def test_the_default_is_auto_and_says_what_it_chose():
    """simulate()'s default axial='auto': reduced on a slow free spin, integrated where the bound
    does not hold (a jumping axial load), 'none' without axial dofs; Result.axial and the meta say it."""
    r = flexbeam.simulate(builtin_scene("freespin", fac=0.8, t_end=0.5), "F", n_axial=2)
    assert r.axial == "reduced" and r.meta()["axial"] == "reduced" and "axial='auto': reduced" in r.method_reason
    ref = flexbeam.simulate(builtin_scene("freespin", fac=0.8, t_end=0.5), "F", n_axial=2, axial="dynamic")
    assert ref.axial == "dynamic" and "axial='auto'" not in ref.method_reason
    assert _point_error(r, ref) < 1e-3  # the same motion, to the reduction's error
    p = flexbeam.simulate(builtin_scene("endpulse", t_end=0.5), "F", n_axial=2)
    assert p.axial == "dynamic" and "axial='auto': integrated" in p.method_reason and "jumps" in p.method_reason
    n = flexbeam.simulate(builtin_scene("freespin", fac=0.8, t_end=0.5), "Sz")
    assert n.axial == "none" and n.meta()["axial"] == "none"


@pytest.mark.parametrize("fac", [0.8, 1.2])
def test_reduced_output_with_the_layer_conserves_energy_and_angular_momentum(fac):
    """The closed-form initial layer breathes the stretch; the output's θ̇ follows it at constant
    angular momentum (θ̇ J(q_s + δq) = θ̇_s J(q_s)). Without that the energy of the output state
    oscillated by 5e-4 (fac 0.8) to 1.2e-3 (fac 1.2) relative: ½θ̇²δJ unbalanced, first order in δq."""
    sc = builtin_scene("freespin", fac=fac, t_end=20.0)
    red = flexbeam.simulate(sc, "F", n_axial=2, axial="reduced")
    assert "initial layer" in red.method_reason
    E, H = red.energy, red.angular_momentum
    assert np.max(np.abs(E / E[0] - 1.0)) < 1e-8 and np.max(np.abs(H / H[0] - 1.0)) < 1e-8
    ref = flexbeam.simulate(sc, "F", n_axial=2, axial="dynamic")
    assert E[0] == pytest.approx(ref.energy[0], rel=1e-8) and H[0] == pytest.approx(ref.angular_momentum[0], rel=1e-8)


def test_docs_state_the_bound_the_code_uses():
    from flexbeam.runtime.simulate import REDUCED_BENDING_MAX, REDUCED_EPS_MAX

    root = Path(__file__).resolve().parents[1]
    readme, doc = (root / "README.md").read_text(), (root / "docs/axial.md").read_text()
    assert f"first axial frequency ≤ {REDUCED_EPS_MAX:g}" in readme
    assert f"/ ω_a1\n  ≤ {REDUCED_EPS_MAX:g}" in doc and f"at most {REDUCED_BENDING_MAX:g} ω_a1" in doc


def test_spin_rate_bound_covers_the_rate_a_spin_up_reaches():
    """A spin-up from rest starts at θ̇ = 0: the bound counts the rate the torque gives (the old
    check looked at the initial rate only and would have reduced a spin-up to any rate)."""
    from flexbeam.runtime.simulate import axial_reduction_check, spin_rate_bound

    sc = builtin_scene("spinup", fac=0.8, t_end=30.0)
    r = flexbeam.simulate(sc, "F", n_axial=2, axial="dynamic")
    top = float(np.max(np.abs(r.nud[:, 2])))
    b = spin_rate_bound(sc)
    assert top <= b <= 1.1 * top  # an upper bound, and a tight one for a body couple
    assert spin_rate_bound(builtin_scene("freespin", fac=0.8)) == pytest.approx(0.8 * 1.2566, rel=1e-3)
    mdl = load_model("F", n_axial=2, n_bending=4)
    ok, why, eps = axial_reduction_check(mdl, builtin_scene("spinup", fac=30.0))  # to 37.7 rad/s = 0.31 ω_a1
    assert not ok and eps > 0.25 and "not slow enough" in why


def test_references_stay_integrated():
    """The advisor's reference, the cross-check and a sweep's reference integrate the axial dofs
    whatever the default."""
    import inspect

    from flexbeam.references import crosscheck

    from flexbeam.tools import sweep
    assert inspect.signature(crosscheck.run_model).parameters["axial"].default == "dynamic"
    spec = sweep.SweepSpec(scene="freespin", models=sweep.parse_models("Sz,F"), grid=[sweep.parse_grid("fac=0.8")],
                           base_set={"t_end": 1.0})
    spec.reference = sweep.parse_reference("F:n_bending=6", spec.models)
    plan = sweep.plan(spec, Path("unused"))
    roles = {(r.role, r.task.label): r.task.axial for r in plan.runs}
    assert roles[("run", "F")] == "auto" and roles[("reference", "F")] == "dynamic"
    assert roles[("run", "Sz")] == "dynamic"  # no axial dofs: one run id whatever the option


def test_docs_table_matches_data():
    import json
    from pathlib import Path

    from flexbeam.bench.axialred import doc_block, section

    root = Path(__file__).resolve().parents[1]
    data = json.loads((root / "docs/data/axial_reduced.json").read_text())
    assert doc_block((root / "docs/axial.md").read_text()) == "\n".join(section(data))
    for r in data["rows"]:  # the targets of issue 14, from the measured data
        assert r["variants"]["reduced"]["err_m"] <= 0.01 and r["ratio_reduced_to_noaxial"] <= 3.0
        assert r["variants"]["no axial dofs"]["err_m"] > 0.1


def test_advisor_offers_the_reduced_axial_dofs():
    """freespin 0.8: the cheapest configuration within 1 cm keeps the axial stretch (the model
    without axial dofs loses phase) and reduces it; a scene whose axial loads jump is refused."""
    adv = flexbeam.advise(builtin_scene("freespin", fac=0.8))
    assert "axial" in adv.effects and adv.axial == "reduced"
    assert adv.simulate_kwargs()["axial"] == "reduced" and "(reduced)" in adv.summary()
    assert any("axial dofs reduced" in r and "ε" in r for r in adv.reasons)
    from flexbeam.tools.advisor import _reduction_check

    sc = builtin_scene("endpulse")
    ok, why, _ = _reduction_check(sc, sc.beam, 2, 4)
    assert not ok and "jumps" in why


def test_docs_ancf_table_matches_data():
    """The reduced axial dofs keep F's agreement with the geometrically exact beam (Exudyn ANCF):
    within the cross-check's 1 cm where F is (else within 5 % of F's distance), and at most 2x F's
    own distance + 2 mm (measured data)."""
    import json
    from pathlib import Path

    from flexbeam.bench.axialred import ANCF_BEGIN, ANCF_END, doc_block, section_ancf

    root = Path(__file__).resolve().parents[1]
    data = json.loads((root / "docs/data/axial_reduced_ancf.json").read_text())
    assert doc_block((root / "docs/axial.md").read_text(), ANCF_BEGIN, ANCF_END) == "\n".join(section_ancf(data))
    for r in data["rows"]:
        red, ref = r["reduced"]["position_m"], r["integrated"]["position_m"]
        assert red <= max(0.01, 1.05 * ref) and red <= 2 * ref + 0.002


@pytest.mark.slow
def test_reduced_against_ancf_live():
    pytest.importorskip("exudyn")
    from flexbeam.bench.axialred import measure_ancf

    r = measure_ancf((("freespin", 1.2, 20.0),))["rows"][0]
    assert r["reduced"]["position_m"] <= 0.01
    assert r["reduced"]["position_m"] <= 2 * r["integrated"]["position_m"] + 0.002


def test_cli_model_auto_runs_the_reduced_axial_dofs(tmp_path, capsys):
    import json

    from flexbeam.cli import main

    out = tmp_path / "auto.csv"
    assert main(["simulate", "freespin", "--set", "t_end=10", "--model", "auto", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "(reduced)" in err
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    assert "axial dofs reduced" in meta["method_reason"] and meta["n_axial"] >= 1
    assert main(["simulate", "freespin", "--set", "t_end=1", "--model", "F", "--axial", "auto", "--out", str(out)]) == 0
    assert "axial='auto': reduced" in json.loads(out.with_suffix(".meta.json").read_text())["method_reason"]
    # the CLI's default is auto too; --axial dynamic integrates
    assert main(["simulate", "freespin", "--set", "t_end=1", "--model", "F", "--out", str(out)]) == 0
    assert json.loads(out.with_suffix(".meta.json").read_text())["axial"] == "reduced"
    assert main(["simulate", "freespin", "--set", "t_end=1", "--model", "F", "--axial", "dynamic", "--out", str(out)]) == 0
    assert json.loads(out.with_suffix(".meta.json").read_text())["axial"] == "dynamic"


@pytest.mark.slow
@requires_cc
def test_error_scales_as_eps_squared():
    """The reduction is a singular perturbation in ε = ω/ω_a1: on the spin-up (θ̇ varies, so q̈_s ≠ 0),
    an axially softer beam (area / 4 and / 16: ω_a1 / 2 and / 4, bending and mass unchanged) moves
    the tracked points from the integrated run by ≈ 4x and 16x (measured 4.1x, 18x)."""
    A = builtin_defaults("spinup")["beam.area"]
    errs = []
    for f in (1.0, 0.25, 0.0625):
        sc = builtin_scene("spinup", fac=0.8, **{"beam.area": A * f})
        kw = dict(n_axial=2, n_bending=4, rtol=1e-11, atol=1e-11, backend=COMPILED)
        ref = flexbeam.simulate(sc, "F", method="DOP853", axial="dynamic", **kw)
        red = flexbeam.simulate(sc, "F", axial="reduced", **kw)
        errs.append(_point_error(red, ref))
    r1, r2 = errs[1] / errs[0], errs[2] / errs[1]
    assert 2.5 < r1 < 6.5 and 2.5 < r2 < 6.5, errs
