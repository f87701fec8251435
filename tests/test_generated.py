"""Generated models against independent hand-written terms and against physics (issue 2).

Three layers, as in sympy.physics.mechanics' own tests:
1. generated M, K, Q, loads, points == hand-written corrected (26) (tests/handwritten.py),
   at seeded random states, with random modal integrals (symmetric where physics says so);
2. consistency between forms: kinetic energy derived from the velocity field == ½ν̇ᵀMν̇,
   generated Jacobians == finite differences, loads == virtual work of the point positions;
3. physics: dE/dt = 0 and dH/dt = 0 exactly (to round-off) with no loads, free-free
   frequencies, the critical spin rate of the zero-order model.
"""

from __future__ import annotations

import importlib
import itertools
from types import SimpleNamespace

import numpy as np
import pytest

import flexbeam_generated as gen
from flexbeam.structure.modes import Beam, first_bending_frequency, modal_integrals, point_eval

import handwritten as hw

EFFECTS = hw.EFFECTS
ALL_SETS = [frozenset(c) for r in range(8) for c in itertools.combinations(EFFECTS, r)
            if "relief" not in c or "foreshortening" in c]  # relief is the mean of w_c: 64 + 32 sets
#: the sets whose modules carry the numba loop kernels (not relief: NumPy backend only)
LOOP_SETS = [s for s in ALL_SETS if "relief" not in s]


def module(effects):
    return importlib.import_module("flexbeam_generated." + gen.MODULES[frozenset(effects)])


def sym(rng, n, scale=1.0):
    a = rng.standard_normal((n, n))
    return scale * (a + a.T) / 2


def random_integrals(rng, na, nb):
    """Random modal integrals: symmetric where the definition is (Gram matrices, G, K)."""
    return SimpleNamespace(
        L=200.0,
        Mb=rng.uniform(100, 1000),
        J0=rng.uniform(1e5, 1e6),
        Sxpsi=rng.standard_normal(na),
        Sxphi=rng.standard_normal(nb),
        Mpsipsi=sym(rng, na) + 3 * np.eye(na),
        Mphiphi=sym(rng, nb) + 3 * np.eye(nb),
        Rphiphi=sym(rng, nb, 0.1),
        Mpsiphi=rng.standard_normal((na, nb)),
        G=sym(rng, nb),
        Kpsi=sym(rng, na, 10.0),
        Kphi=sym(rng, nb, 10.0),
        Dpsi=spd(rng, na, 0.3),
        Dphi=spd(rng, nb, 0.3),
        Jphi=rng.standard_normal(nb),
        Jphiphi=spd(rng, nb, 0.2),
    )


def spd(rng, n, scale=1.0):
    """A random symmetric positive semi-definite matrix (a damping matrix D = β K + modal ratios)."""
    a = rng.standard_normal((n, n))
    return scale * a @ a.T


def random_points(rng, na, nb, npts=4):
    C = np.array([sym(rng, nb) for _ in range(npts)]).reshape(npts, nb, nb)
    return SimpleNamespace(
        x=rng.uniform(-100, 100, npts),
        psi=rng.standard_normal((npts, na)),
        phi=rng.standard_normal((npts, nb)),
        dphi=rng.standard_normal((npts, nb)),
        C=C,
        Cbar=sym(rng, nb),
    )


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


def sizes(effects, n):
    return (n if "axial" in effects else 0), n


@pytest.mark.parametrize("preset", ["Un", "Z", "Sz", "F", "FR"])
@pytest.mark.parametrize("n", [1, 3, 6])
def test_presets_equal_handwritten(preset, n):
    rng = np.random.default_rng(1000 + 10 * n + len(preset))
    eff = frozenset(gen.PRESETS[preset])
    assert eff == frozenset(hw.PRESETS[preset])
    mod = module(eff)
    na, nb = sizes(eff, n)
    for _ in range(3):
        I = random_integrals(rng, na, nb)
        nu, nud, nudd = (rng.standard_normal(3 + na + nb) for _ in range(3))
        assert rel(mod.mass_matrix(nu, I), hw.mass_matrix(nu, I, eff)) < 1e-12
        assert rel(mod.stiffness(nud, I), hw.stiffness(nud, I, eff)) < 1e-12
        assert rel(mod.forces(nu, nud, I), hw.forces(nu, nud, I, eff)) < 1e-12
        M, f = mod.rhs(nu, nud, I)
        assert rel(M @ nudd - f, hw.residual(nu, nud, nudd, I, eff)) < 1e-12
        assert rel(mod.dissipation(nud, I), hw.dissipation(nud, I, eff)) < 1e-12
        P = random_points(rng, na, nb)
        b = rng.standard_normal((4, 2))
        ref = hw.load_projection(nu, P.x, P.psi, P.phi, P.C, b, eff, Cbar=P.Cbar)
        assert rel(mod.load_projection_body(nu, P, b), ref) < 1e-12
        assert rel(mod.point_positions(nu, P), hw.point_positions(nu, P.x, P.psi, P.phi, P.C, eff, Cbar=P.Cbar)) < 1e-12


@pytest.mark.parametrize("effects", ALL_SETS, ids=lambda s: gen.MODULES[s])
def test_every_effect_set_equals_handwritten(effects):
    """All 96 combinations are selections of the same derived terms, as the hand-written rule says."""
    rng = np.random.default_rng(7)
    mod = module(effects)
    assert mod.EFFECTS == effects
    na, nb = sizes(effects, 3)
    I = random_integrals(rng, na, nb)
    nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
    assert rel(mod.mass_matrix(nu, I), hw.mass_matrix(nu, I, effects)) < 1e-12
    assert rel(mod.stiffness(nud, I), hw.stiffness(nud, I, effects)) < 1e-12
    Q = hw.forces(nu, nud, I, effects)
    assert np.max(np.abs(mod.forces(nu, nud, I) - Q)) <= 1e-12 * max(1.0, np.max(np.abs(Q)))
    P = random_points(rng, na, nb)
    b = rng.standard_normal((4, 2))
    assert rel(mod.load_projection_body(nu, P, b), hw.load_projection(nu, P.x, P.psi, P.phi, P.C, b, effects, Cbar=P.Cbar)) < 1e-12
    assert rel(mod.point_positions(nu, P), hw.point_positions(nu, P.x, P.psi, P.phi, P.C, effects, Cbar=P.Cbar)) < 1e-12


def nonsymmetric_integrals(rng, na, nb):
    """Random integrals whose square matrices are NOT symmetric: the generated and the hand-written
    terms must agree for any matrices, so a G used where Gᵀ belongs (or any transpose) shows."""
    I = random_integrals(rng, na, nb)
    for name, n in (("Mpsipsi", na), ("Mphiphi", nb), ("Rphiphi", nb), ("G", nb), ("Kpsi", na),
                    ("Kphi", nb), ("Dpsi", na), ("Dphi", nb), ("Jphiphi", nb)):
        setattr(I, name, getattr(I, name) + 0.5 * rng.standard_normal((n, n)))
    return I


def _all_terms(mod, eff, I, P, nu, nud, b):
    """(generated, hand-written) pairs of every term for one state."""
    Qh = hw.forces(nu, nud, I, eff)
    return {
        "M": (mod.mass_matrix(nu, I), hw.mass_matrix(nu, I, eff)),
        "K": (mod.stiffness(nud, I), hw.stiffness(nud, I, eff)),
        "Q": (mod.forces(nu, nud, I), Qh),
        "loads": (mod.load_projection_body(nu, P, b),
                  hw.load_projection(nu, P.x, P.psi, P.phi, P.C, b, eff, Cbar=P.Cbar)),
        "points": (mod.point_positions(nu, P), hw.point_positions(nu, P.x, P.psi, P.phi, P.C, eff, Cbar=P.Cbar)),
    }


def _mismatch(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("effects", ALL_SETS, ids=lambda s: gen.MODULES[s])
def test_every_effect_set_equals_handwritten_nonsymmetric(effects):
    """All 96 sets, three states each, with non-symmetric modal matrices, C(x) and C̄."""
    rng = np.random.default_rng(11)
    mod = module(effects)
    na, nb = sizes(effects, 3)
    for _ in range(3):
        I = nonsymmetric_integrals(rng, na, nb)
        P = random_points(rng, na, nb)
        P.C = P.C + rng.standard_normal(P.C.shape)
        P.Cbar = P.Cbar + rng.standard_normal(P.Cbar.shape)
        nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
        b = rng.standard_normal((4, 2))
        for term, (g, h) in _all_terms(mod, effects, I, P, nu, nud, b).items():
            assert _mismatch(g, h) < 1e-12, term


@pytest.mark.parametrize("name", ["G", "Kphi", "Mphiphi", "Rphiphi", "Mpsipsi", "Kpsi", "Dphi", "Dpsi", "Jphiphi", "C", "Cbar"])
def test_nonsymmetric_pass_catches_a_transpose(name):
    """The mutation the symmetric-only comparison could not see: a transposed matrix agrees with
    the hand-written terms when the matrices are symmetric and disagrees when they are not."""
    eff = frozenset(gen.PRESETS["FR"])
    mod = module(eff)
    na, nb = 3, 3

    def worst(make):
        rng = np.random.default_rng(5)
        I = make(rng, na, nb)
        P = random_points(rng, na, nb)
        if make is nonsymmetric_integrals:
            P.C = P.C + rng.standard_normal(P.C.shape)
            P.Cbar = P.Cbar + rng.standard_normal(P.Cbar.shape)
        nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
        b = rng.standard_normal((4, 2))
        It, Pt = SimpleNamespace(**vars(I)), SimpleNamespace(**vars(P))
        if name == "C":
            Pt.C = np.ascontiguousarray(np.transpose(P.C, (0, 2, 1)))
        elif name == "Cbar":
            Pt.Cbar = np.ascontiguousarray(P.Cbar.T)
        else:
            setattr(It, name, np.ascontiguousarray(getattr(I, name).T))
        gen_t = {k: g for k, (g, _) in _all_terms(mod, eff, It, Pt, nu, nud, b).items()}
        ref = {k: h for k, (_, h) in _all_terms(mod, eff, I, P, nu, nud, b).items()}
        return max(_mismatch(gen_t[k], ref[k]) for k in ref)

    assert worst(random_integrals) < 1e-12  # symmetric matrices: the transpose is invisible
    assert worst(nonsymmetric_integrals) > 1e-6  # non-symmetric ones: it shows


def _integral_args(I):
    return (I.Mb, I.J0, I.Sxpsi, I.Sxphi, I.Mpsipsi, I.Mpsiphi, I.Mphiphi, I.Rphiphi, I.G, I.Kpsi, I.Kphi, I.Dpsi,
            I.Dphi, I.Jphi, I.Jphiphi)


@pytest.mark.parametrize("effects", LOOP_SETS, ids=lambda s: gen.MODULES[s])
def test_loop_kernels_equal_handwritten(effects):
    """The allocation-free loop kernels of the compiled backend (_rhs_into,
    _load_projection_body_into), run as plain Python, equal the hand-written terms; the output
    arrays are overwritten completely (pre-filled with NaN), at several mode counts."""
    rng = np.random.default_rng(11)
    mod = module(effects)
    for n_modes, npts in ((1, 1), (3, 4), (5, 2)):
        na, nb = sizes(effects, n_modes)
        n = 3 + na + nb
        I = random_integrals(rng, na, nb)
        nu, nud = rng.standard_normal(n), rng.standard_normal(n)
        M, f = np.full((n, n), np.nan), np.full(n, np.nan)
        assert mod._rhs_into(nu, nud, *_integral_args(I), M, f) is None
        assert rel(M, hw.mass_matrix(nu, I, effects)) < 1e-12
        f_ref = -hw.residual(nu, nud, np.zeros(n), I, effects)  # f = Q - K nu
        assert np.max(np.abs(f - f_ref)) <= 1e-12 * max(1.0, np.max(np.abs(f_ref)))
        P = random_points(rng, na, nb, npts)
        b = rng.standard_normal((npts, 2))
        F = np.full(n, np.nan)
        mod._load_projection_body_into(nu, P.x, P.psi, P.phi, P.C, b[:, 0].copy(), b[:, 1].copy(), F)
        assert rel(F, hw.load_projection(nu, P.x, P.psi, P.phi, P.C, b, effects)) < 1e-12


def test_mass_matrix_symmetric_and_kinetic_energy_from_velocity_field():
    """M from virtual work is symmetric (m43 = m34ᵀ, m53 = m35ᵀ were derived separately) and
    ½ν̇ᵀMν̇ equals the kinetic energy derived directly from ½∫γ v·v dV."""
    rng = np.random.default_rng(3)
    for effects in ALL_SETS:
        mod = module(effects)
        na, nb = sizes(effects, 4)
        I = random_integrals(rng, na, nb)
        nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
        M = mod.mass_matrix(nu, I)
        assert np.allclose(M, M.T, rtol=0, atol=1e-13 * np.abs(M).max())
        T = mod.kinetic_energy(nu, nud, I)
        assert abs(T - 0.5 * nud @ M @ nud) <= 1e-12 * abs(T)


def _energy_rates(mod, I, nu, nud):
    """(dE/dt, dH/dt) with no loads, exactly: Ṁν̇ = (∂(Mw)/∂ν at w = ν̇) ν̇ from the generated Jacobian."""
    M, f = mod.rhs(nu, nud, I)
    nudd = np.linalg.solve(M, f)
    Jw, _ = mod.residual_jacobians(nu, nud, nud, I)
    J0, _ = mod.residual_jacobians(nu, nud, np.zeros_like(nud), I)
    Mdot_nud = (Jw - J0) @ nud
    K0 = mod.stiffness(np.zeros_like(nud), I)  # ∇U = K(θ̇ = 0) ν
    Pd = mod.dissipation(nud, I)  # the damping's power: dE/dt = −ν̇ᵀDν̇ without loads
    dE = nud @ (M @ nudd) + 0.5 * nud @ Mdot_nud + nud @ (K0 @ nu) + Pd
    dH = M[2] @ nudd + Mdot_nud[2]
    scale_E = abs(nud @ M @ nudd) + abs(nud @ K0 @ nu) + abs(nud @ Mdot_nud) + abs(Pd)
    scale_H = abs(M[2] @ nudd) + abs(Mdot_nud[2])
    return dE / max(scale_E, 1e-300), dH / max(scale_H, 1e-300)


@pytest.mark.parametrize("preset", ["Un", "Z", "Sz", "F"])
def test_energy_and_angular_momentum_rates_vanish(preset):
    rng = np.random.default_rng(11)
    eff = gen.PRESETS[preset]
    mod = module(eff)
    for n in (1, 3, 6):
        na, nb = sizes(eff, n)
        I = random_integrals(rng, na, nb)
        for _ in range(5):
            nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
            dE, dH = _energy_rates(mod, I, nu, nud)
            assert abs(dE) < 1e-13
            assert abs(dH) < 1e-13


def test_non_lagrangian_combination_is_detected():
    """Coriolis without the inertial coupling is not derivable from an energy: dE/dt ≠ 0."""
    rng = np.random.default_rng(5)
    mod = module({"coriolis", "axial"})
    I = random_integrals(rng, 3, 3)
    nu, nud = rng.standard_normal(9), rng.standard_normal(9)
    dE, _ = _energy_rates(mod, I, nu, nud)
    assert abs(dE) > 1e-6


@pytest.mark.parametrize("preset", ["Un", "Z", "Sz", "F"])
def test_residual_jacobians_match_finite_differences(preset):
    rng = np.random.default_rng(21)
    eff = gen.PRESETS[preset]
    mod = module(eff)
    na, nb = sizes(eff, 3)
    I = random_integrals(rng, na, nb)
    nu, nud, nudd = (rng.standard_normal(3 + na + nb) for _ in range(3))

    def R(nu_, nud_):
        M, f = mod.rhs(nu_, nud_, I)
        return M @ nudd - f

    Jp, Jv = mod.residual_jacobians(nu, nud, nudd, I)
    # along one coordinate R is at most quadratic: central differences are exact up to rounding
    h = 1e-2
    n = len(nu)
    for J, which in ((Jp, 0), (Jv, 1)):
        fd = np.zeros((n, n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            if which == 0:
                fd[:, k] = (R(nu + e, nud) - R(nu - e, nud)) / (2 * h)
            else:
                fd[:, k] = (R(nu, nud + e) - R(nu, nud - e)) / (2 * h)
        assert np.allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("preset", ["Un", "Z", "Sz", "F"])
def test_loads_are_the_virtual_work_of_the_point_positions(preset):
    """F = Σ (∂r_j/∂ν)ᵀ f_j with r_j from the generated point kinematics (dead loads)."""
    rng = np.random.default_rng(31)
    eff = gen.PRESETS[preset]
    mod = module(eff)
    beam = Beam.paper()
    na, nb = sizes(eff, 3)
    xs = (-100.0, -30.0, 55.0, 100.0)
    P = point_eval(beam, xs, na, nb)
    nu = 0.3 * rng.standard_normal(3 + na + nb)
    fi = rng.standard_normal((len(xs), 2))
    fb = np.zeros_like(fi)
    F = mod.load_projection(nu, P, fb, fi)
    h = 1e-6
    ref = np.zeros_like(F)
    for k in range(len(nu)):
        e = np.zeros_like(nu)
        e[k] = h
        dr = (mod.point_positions(nu + e, P) - mod.point_positions(nu - e, P)) / (2 * h)
        ref[k] = np.sum(dr * fi)
    if "inertial" in eff:
        assert np.allclose(F, ref, rtol=1e-7, atol=1e-7 * np.abs(ref).max())
    else:
        # Un: the moment arm is the undeformed x_j (SPEC §5); all other rows agree
        mask = np.ones_like(F, bool)
        mask[2] = False
        assert np.allclose(F[mask], ref[mask], rtol=1e-7, atol=1e-7 * np.abs(ref).max())
        assert np.isclose(F[2], np.sum(np.array(xs) * (fi @ np.array([[-np.sin(nu[2])], [np.cos(nu[2])]]))[:, 0]))
    # load Jacobian (including the rotation of dead loads into the body frame)
    J = mod.load_jacobian(nu, P, fb, fi)
    fd = np.zeros_like(J)
    for k in range(len(nu)):
        e = np.zeros_like(nu)
        e[k] = h
        fd[:, k] = (mod.load_projection(nu + e, P, fb, fi) - mod.load_projection(nu - e, P, fb, fi)) / (2 * h)
    assert np.allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_free_free_frequencies_from_generated_model():
    """Linearised at rest without rotary inertia: ω_i = (β_i/L)² √(EI/γF), i ≤ 20, to 1e-9."""
    from flexbeam.structure.modes import bending_roots

    beam = Beam.paper()
    I = modal_integrals(beam, 0, 20)
    mod = module(set())
    nu = np.zeros(23)
    M = mod.mass_matrix(nu, I)[3:, 3:]
    K = mod.stiffness(np.zeros(23), I)[3:, 3:]
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    beta = bending_roots(20)
    exact = (beta / beam.length) ** 2 * np.sqrt(beam.EI / (beam.density * beam.area))
    assert np.max(np.abs(w - exact) / exact) < 1e-9
    assert abs(w[0] - 1.2566) < 1e-4
    assert abs(first_bending_frequency(beam) - w[0]) < 1e-12 * w[0]


def test_critical_spin_rate_zero_order_vs_first_order():
    """Zero-order K55[0,0] = Kφ11 − θ̇² Mφφ11 vanishes at θ̇ = ω_1 (no rotary inertia); first order does not."""
    beam = Beam.paper()
    I = modal_integrals(beam, 2, 4)
    w1 = first_bending_frequency(beam)
    nud = np.zeros(3 + 2 + 4)
    nud[2] = w1
    Z_no_rot = module({"axial", "inertial", "centrifugal", "coriolis"})
    F_no_rot = module({"axial", "inertial", "centrifugal", "coriolis", "foreshortening"})
    kz = Z_no_rot.stiffness(nud, I)[5, 5]
    kf = F_no_rot.stiffness(nud, I)[5, 5]
    assert abs(kz) < 1e-10 * I.Kphi[0, 0]
    assert kf > 3.0 * I.Kphi[0, 0]  # ≈ 3.05 θ̇² per unit modal mass: Kane's dynamic stiffening
    assert abs(kf / (w1**2) - I.G[0, 0]) < 1e-10 * I.G[0, 0]


def test_shape_checks_give_clear_errors():
    mod = module(gen.PRESETS["F"])
    I = modal_integrals(Beam.paper(), 2, 3)
    with pytest.raises(ValueError, match=r"nu must have shape \(8,\)"):
        mod.mass_matrix(np.zeros(7), I)
    Sz = module(gen.PRESETS["Sz"])
    with pytest.raises(ValueError, match="no axial dofs"):
        Sz.mass_matrix(np.zeros(8), I)


# -- point moments (issue 11 §1) -----------------------------------------------------------------

@pytest.mark.parametrize("effects", ALL_SETS, ids=lambda s: gen.MODULES[s])
def test_point_moment_equals_handwritten(effects):
    """load_projection_moment and its loop kernel _load_projection_moment_into (run as plain
    Python, output pre-filled with NaN) equal the hand-written m (δθ + φ'(x_j) δη), at several
    mode and point counts."""
    rng = np.random.default_rng(13)
    mod = module(effects)
    for n_modes, npts in ((1, 1), (3, 4), (5, 2)):
        na, nb = sizes(effects, n_modes)
        n = 3 + na + nb
        nu = rng.standard_normal(n)
        P = random_points(rng, na, nb, npts)
        m = rng.standard_normal(npts)
        ref = hw.load_projection_moment(nu, P.dphi, m, effects)
        assert rel(mod.load_projection_moment(nu, P, m), ref) < 1e-12
        if "relief" in effects:
            assert not hasattr(mod, "_load_projection_moment_into")  # no loop kernels (NumPy backend only)
            continue
        F = np.full(n, np.nan)
        assert mod._load_projection_moment_into(nu, P.x, P.psi, P.phi, P.dphi, m, F) is None
        assert rel(F, ref) < 1e-12


@pytest.mark.parametrize("preset", ["Un", "Sz", "F"])
def test_point_moment_is_the_limit_of_a_force_couple(preset):
    """Physics, independent of the moment's own derivation: a couple of body-transverse forces
    ±m/(2δ) at x_0 ± δ (generated load_projection_body on the real mode shapes) tends to the
    point moment at x_0 as δ → 0, with an O(δ²) error (halving δ quarters it)."""
    mod = importlib.import_module("flexbeam_generated." + {"Un": "eom_ar", "Sz": "eom_acr", "F": "eom_aickfr"}[preset])
    beam = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    na, nb = (2 if "axial" in mod.EFFECTS else 0), 4
    n = 3 + na + nb
    nu = np.zeros(n)
    nu[2] = 0.7  # any frame angle: the moment does not depend on it
    x0, m = 1.3, 2.5
    Pm = point_eval(beam, np.array([x0]), na, nb)
    Fm = mod.load_projection_moment(nu, Pm, np.array([m]))
    assert Fm[2] == pytest.approx(m) and np.allclose(Fm[:2], 0.0)
    errs = []
    for d in (0.02, 0.01):
        P = point_eval(beam, np.array([x0 - d, x0 + d]), na, nb)
        b = np.array([[0.0, -m / (2 * d)], [0.0, m / (2 * d)]])
        errs.append(np.max(np.abs(mod.load_projection_body(nu, P, b) - Fm)) / np.max(np.abs(Fm)))
    assert errs[1] < 1e-3
    assert 3.0 < errs[0] / errs[1] < 5.0


def test_point_moment_shape_error_is_clear():
    mod = module(frozenset())
    P = random_points(np.random.default_rng(1), 0, 2, 3)
    with pytest.raises(ValueError, match=r"m must have shape \(n_points,\) = \(3,\)"):
        mod.load_projection_moment(np.zeros(5), P, np.zeros(2))
