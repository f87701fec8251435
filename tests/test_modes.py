"""Tests of flexbeam.structure.modes: roots, stable mode shapes, orthogonality, frequencies, modal integrals.

Reference values are published/analytic numbers only (β_i from the literature, ω_1 = 1.25667 rad/s
of SPEC §6, closed-form integrals) or independent computations done here (own quadrature, own
stable formula, multiprecision evaluation of the printed formula).
"""

import math

import numpy as np
import pytest
import scipy.linalg

from flexbeam.errors import FlexbeamError, OptionError, ParameterError
from flexbeam.structure.modes import (
    Beam,
    ModalIntegrals,
    PointEval,
    axial_frequencies,
    axial_modes,
    bending_frequencies,
    bending_modes,
    bending_roots,
    first_bending_frequency,
    modal_integrals,
    point_eval,
    printed_bending_modes,
)

BEAM = Beam.paper()
L = BEAM.length
GAMMA = BEAM.density


def gauss(a, b, n=400):
    """Own (global) Gauss–Legendre rule on [a, b], independent of the module's composite rule."""
    t, w = np.polynomial.legendre.leggauss(n)
    return a + 0.5 * (b - a) * (t + 1.0), 0.5 * (b - a) * w


def weighted_gram(a, w, b=None):
    b = a if b is None else b
    return (a * w[:, None]).T @ b


def rel_offdiag(K):
    d = np.sqrt(np.abs(np.diag(K)))
    R = K / np.outer(d, d)
    return np.abs(R - np.diag(np.diag(R))).max()


def stable_left_end_form(beam, n, x, deriv=0):
    """Independent stable evaluation of the printed (21) around the LEFT end (exponential form).

    ½(cosh z + λ sinh z) = ¼[(1+λ) e^z + (1−λ) e^{−z}],  z = k x̄ ∈ [0, β],
    E = e^β (1+λ) = 2(cos β − sin β − e^{−β}) / (1 − e^{−2β} − 2 sin β e^{−β}),
    (1+λ) e^z = E e^{z−β},  λ = −1 + E e^{−β}.  Normalised by (−1)^{i+1}·2/sqrt(M_b).
    """
    beta = bending_roots(n)
    k = beta / beam.length
    em = np.exp(-beta)
    E = 2.0 * (np.cos(beta) - np.sin(beta) - em) / (1.0 - em**2 - 2.0 * np.sin(beta) * em)
    lam = -1.0 + E * em
    z = np.outer(np.asarray(x) + 0.5 * beam.length, k)
    grow = E * np.exp(z - beta)
    decay = (1.0 - lam) * np.exp(-z)
    if deriv == 0:
        f = 0.25 * (grow + decay) + 0.5 * np.cos(z) + 0.5 * lam * np.sin(z)
    elif deriv == 1:
        f = 0.25 * (grow - decay) - 0.5 * np.sin(z) + 0.5 * lam * np.cos(z)
    else:
        f = 0.25 * (grow + decay) - 0.5 * np.cos(z) - 0.5 * lam * np.sin(z)
    sign = np.where(np.arange(1, n + 1) % 2 == 1, 1.0, -1.0)
    return f * k**deriv * sign * 2.0 / math.sqrt(beam.mass)


# ------------------------------------------------------------------------------------ roots
def test_roots_published_values():
    beta = bending_roots(3)
    np.testing.assert_allclose(beta, [4.7300408, 7.8532046, 10.9956078], rtol=0, atol=1e-7)


def test_roots_residual_and_count_50():
    beta = bending_roots(50)
    assert beta.shape == (50,)
    # residual of cos β cosh β = 1, scaled by cosh β (the equation's natural size)
    # (limited by the rounding of β itself: |δβ| <= ulp(β)/2, i.e. ~1.4e-14 at β = 160)
    resid = (np.cos(beta) * np.cosh(beta) - 1.0) / np.cosh(beta)
    assert np.all(np.abs(resid) < 4e-16 * beta)
    # first roots: the product residual itself is small (it grows like cosh β · ulp)
    assert np.abs(np.cos(beta[:3]) * np.cosh(beta[:3]) - 1.0).max() < 1e-10
    # factored form: tan(β/2) = −tanh(β/2) for odd i, = +tanh(β/2) for even i
    i = np.arange(1, 51)
    t, th = np.tan(beta / 2), np.tanh(beta / 2)
    assert np.abs(np.where(i % 2 == 1, t + th, t - th)).max() < 1e-12
    # no root missed: cos β − sech β changes sign exactly 50 times in (0.1, β_50 + 1)
    grid = np.linspace(0.1, beta[-1] + 1.0, 200001)
    f = np.cos(grid) - 1.0 / np.cosh(grid)
    assert np.count_nonzero(np.diff(np.sign(f)) != 0) == 50
    assert np.all(np.diff(beta) > 0)


def test_roots_asymptotic():
    beta = bending_roots(50)
    i = np.arange(1, 51)
    centre = (i + 0.5) * np.pi
    pred = (-1.0) ** (i + 1) * 2.0 * np.exp(-centre)  # β − (i+½)π ≈ ∓2 e^{−(i+½)π}
    delta = beta - centre
    assert np.all(np.abs(delta) <= 2.1 * np.exp(-centre) + 4e-15 * beta)
    # next-order term is O(pred²)
    assert np.all(np.abs(delta[:6] - pred[:6]) < 2.0 * pred[:6] ** 2 + 4e-16 * beta[:6])
    assert np.abs(beta[20:] - centre[20:]).max() < 1e-13 * beta[-1]


def test_roots_multiprecision():
    mpmath = pytest.importorskip("mpmath")
    beta = bending_roots(25)
    with mpmath.workdps(40):
        for i, b in enumerate(beta, start=1):
            ref = mpmath.findroot(lambda s: mpmath.cos(s) - mpmath.sech(s), (i + 0.5) * mpmath.pi)
            assert abs(float(ref) - b) <= 1e-13 * b


# ------------------------------------------------------------------------------------ shapes
def test_bending_modes_match_multiprecision_printed_formula():
    """The printed formula is right in exact arithmetic: evaluate it in 50 digits."""
    mpmath = pytest.importorskip("mpmath")
    n = 25
    xs = np.array([-100.0, -73.3, -12.5, 0.0, 41.0, 88.8, 99.0, 100.0])
    phi = bending_modes(BEAM, n, xs)
    amp = 2.0 / math.sqrt(BEAM.mass)
    with mpmath.workdps(50):
        for i in range(1, n + 1):
            b = mpmath.findroot(lambda s: mpmath.cos(s) - mpmath.sech(s), (i + 0.5) * mpmath.pi)
            lam = -(mpmath.cosh(b) - mpmath.cos(b)) / (mpmath.sinh(b) - mpmath.sin(b))
            for j, x in enumerate(xs):
                z = b / L * (mpmath.mpf(float(x)) + L / 2)
                val = (mpmath.cosh(z) + mpmath.cos(z)) / 2 + lam / 2 * (mpmath.sinh(z) + mpmath.sin(z))
                ref = float(val) * (-1) ** (i + 1) * amp
                assert abs(phi[j, i - 1] - ref) < 1e-12 * amp, (i, x)


def test_bending_modes_match_independent_stable_form():
    x = np.linspace(-L / 2, L / 2, 801)
    amp = 2.0 / math.sqrt(BEAM.mass)
    for deriv in (0, 1, 2):
        mine = bending_modes(BEAM, 40, x, deriv=deriv)
        ref = stable_left_end_form(BEAM, 40, x, deriv=deriv)
        scale = amp * (bending_roots(40) / L) ** deriv
        assert np.all(np.abs(mine - ref).max(axis=0) < 1e-11 * scale)


def test_sign_and_end_values():
    phi = bending_modes(BEAM, 50, [-L / 2, L / 2])
    amp = 2.0 / math.sqrt(BEAM.mass)
    assert phi.shape == (2, 50)
    np.testing.assert_allclose(phi[1], amp, rtol=1e-12)  # right end positive
    np.testing.assert_allclose(phi[0], amp * (-1.0) ** np.arange(50), rtol=1e-12)
    # free ends: φ'' = 0 there (and φ''' = 0 is the eigen-condition); check φ''
    d2 = bending_modes(BEAM, 50, [-L / 2, L / 2], deriv=2)
    k2 = (bending_roots(50) / L) ** 2
    assert np.abs(d2 / (k2 * amp)).max() < 1e-12
    assert np.all(np.isfinite(bending_modes(BEAM, 60, np.linspace(-L / 2, L / 2, 11))))


def test_derivative_consistency_finite_differences():
    rng = np.random.default_rng(12345)
    x = rng.uniform(-0.45 * L, 0.45 * L, size=25)
    n, h = 12, 1e-3
    f = lambda xx: bending_modes(BEAM, n, xx)
    d1 = bending_modes(BEAM, n, x, deriv=1)
    d2 = bending_modes(BEAM, n, x, deriv=2)
    fd1 = (f(x + h) - f(x - h)) / (2 * h)
    fd2 = (f(x + h) - 2 * f(x) + f(x - h)) / h**2
    k = bending_roots(n) / L
    amp = 2.0 / math.sqrt(BEAM.mass)
    assert np.all(np.abs(fd1 - d1).max(axis=0) < 1e-6 * amp * k)
    assert np.all(np.abs(fd2 - d2).max(axis=0) < 1e-4 * amp * k**2)
    # axial
    g = lambda xx: axial_modes(BEAM, 6, xx)
    np.testing.assert_allclose((g(x + h) - g(x - h)) / (2 * h), axial_modes(BEAM, 6, x, 1),
                               atol=1e-8)
    np.testing.assert_allclose((g(x + h) - 2 * g(x) + g(x - h)) / h**2, axial_modes(BEAM, 6, x, 2),
                               atol=1e-7)


def test_shapes_and_empty():
    assert bending_modes(BEAM, 0, [0.0, 1.0]).shape == (2, 0)
    assert axial_modes(BEAM, 0, [0.0]).shape == (1, 0)
    assert bending_modes(BEAM, 3, 0.0).shape == (1, 3)
    assert bending_roots(0).shape == (0,)


# ------------------------------------------------------------------------------------ orthogonality
@pytest.mark.parametrize("nb", [20, 30])
def test_bending_orthogonality(nb):
    I = modal_integrals(BEAM, 0, nb)
    assert np.abs(I.Mphiphi - np.eye(nb)).max() < 1e-10
    d = np.diag(I.Kphi)
    off = I.Kphi - np.diag(d)
    assert np.all(np.abs(off).max(axis=1) < 1e-10 * d)
    # the same by our own quadrature
    x, w = gauss(-L / 2, L / 2, 500)
    phi = bending_modes(BEAM, nb, x)
    assert np.abs(weighted_gram(phi, GAMMA * BEAM.area * w) - np.eye(nb)).max() < 1e-10


def test_printed_formula_fails_in_double_precision():
    """The numerical trap: the literal printed formula loses all accuracy from mode ~12 on."""
    nb = 20
    x, w = gauss(-L / 2, L / 2, 500)
    pr = printed_bending_modes(BEAM, nb, x, normalise=True)
    M = weighted_gram(pr, GAMMA * BEAM.area * w)
    err = np.abs(M - np.eye(nb))
    # fine for the low modes (so the formula itself is right) ...
    assert err[:5, :5].max() < 1e-9
    # ... broken for every mode >= 12
    assert np.all(err[11:].max(axis=1) > 1e-2)
    assert err.max() > 0.1
    # pointwise: at mode 12 the error is of the order of the mode's amplitude
    amp = 2.0 / math.sqrt(BEAM.mass)
    xs = np.linspace(-L / 2, L / 2, 2001)
    pw = np.abs(printed_bending_modes(BEAM, nb, xs, normalise=True)
                - bending_modes(BEAM, nb, xs)).max(axis=0) / amp
    assert pw[:6].max() < 1e-6
    assert np.all(pw[11:] > 0.5)
    # bare (unnormalised) printed formula: φ(x̄ = 0) = 1
    np.testing.assert_allclose(printed_bending_modes(BEAM, 5, [-L / 2])[0], 1.0, rtol=1e-12)


# ------------------------------------------------------------------------------------ frequencies
def test_frequencies_from_generalized_eigenproblem():
    nb = 20
    I = modal_integrals(BEAM, 0, nb)
    w2 = scipy.linalg.eigh(I.Kphi, I.Mphiphi, eigvals_only=True)
    omega = np.sqrt(w2)
    beta = bending_roots(nb)
    ref = (beta / L) ** 2 * math.sqrt(BEAM.EI / (GAMMA * BEAM.area))
    np.testing.assert_allclose(omega, ref, rtol=1e-9)
    np.testing.assert_allclose(bending_frequencies(BEAM, nb), ref, rtol=1e-14)


def test_first_frequency_paper_beam():
    w1 = first_bending_frequency(BEAM)
    assert round(w1, 5) == 1.25667
    assert abs(w1 - 1.2566) < 1e-4
    # SPEC §6 derived numbers
    assert GAMMA == pytest.approx(3.0)
    assert BEAM.EI == pytest.approx(1.5143e7, rel=1e-4)
    assert BEAM.EA == pytest.approx(1.8172e8)
    assert BEAM.J_s == pytest.approx(2.0e6)
    assert Beam.paper() == Beam()


def test_axial_modes():
    na = 15
    I = modal_integrals(BEAM, na, 0)
    assert np.abs(I.Mpsipsi - np.eye(na)).max() < 1e-12
    i = np.arange(1, na + 1)
    ref = (i * np.pi / L) ** 2 * BEAM.youngs_modulus / GAMMA
    np.testing.assert_allclose(np.diag(I.Kpsi), ref, rtol=1e-12)
    assert np.abs(I.Kpsi - np.diag(np.diag(I.Kpsi))).max() < 1e-12 * ref.max()
    np.testing.assert_allclose(axial_frequencies(BEAM, na) ** 2, ref, rtol=1e-13)
    assert axial_frequencies(BEAM, 1)[0] == pytest.approx(122.25, abs=0.01)
    # analytic Sxψ = γF c ((−1)^i − 1) L²/(iπ)², c = sqrt(2/M_b)
    c = math.sqrt(2.0 / BEAM.mass)
    sx = GAMMA * BEAM.area * c * ((-1.0) ** i - 1.0) * L**2 / (i * np.pi) ** 2
    np.testing.assert_allclose(I.Sxpsi, sx, rtol=0, atol=1e-10 * np.abs(sx).max())


# ------------------------------------------------------------------------------------ integrals
def test_G_definition_vs_centrifugal_tension_form():
    nb = 20
    I = modal_integrals(BEAM, 0, nb)
    G = I.G
    assert np.abs(G - G.T).max() < 1e-14 * np.abs(G).max()
    ev = np.linalg.eigvalsh(G)
    assert ev.min() > -1e-12 * ev.max()
    x, w = gauss(-L / 2, L / 2, 500)
    d = bending_modes(BEAM, nb, x, deriv=1)
    T_hat = GAMMA * BEAM.area * (L**2 / 4 - x**2) / 2
    G_ref = weighted_gram(d, w * T_hat)
    assert np.abs(G - G_ref).max() < 1e-10 * np.abs(G_ref).max()
    # Cmean = ∫γF C dx = ∫γF (L/2 − x) φ'ᵀφ' dx (integration by parts)
    C_ref = weighted_gram(d, w * GAMMA * BEAM.area * (L / 2 - x))
    assert np.abs(I.Cmean - C_ref).max() < 1e-10 * np.abs(C_ref).max()
    # rotary inertia
    R_ref = weighted_gram(d, w * GAMMA * BEAM.inertia)
    assert np.abs(I.Rphiphi - R_ref).max() < 1e-12 * np.abs(R_ref).max()


def test_dynamic_stiffening_mode1():
    I = modal_integrals(BEAM, 0, 3)
    ratio = I.G[0, 0] / I.Mphiphi[0, 0]
    assert ratio == pytest.approx(3.05, abs=0.01)
    w1 = first_bending_frequency(BEAM)
    zero_order = I.Kphi[0, 0] - w1**2 * I.Mphiphi[0, 0]
    assert abs(zero_order) < 1e-9 * I.Kphi[0, 0]
    assert I.Kphi[0, 0] + w1**2 * (I.G[0, 0] - I.Mphiphi[0, 0]) > 2.0 * I.Kphi[0, 0]


def test_centroid_and_first_moments():
    na, nb = 12, 25
    I = modal_integrals(BEAM, na, nb)
    assert I.J0 == pytest.approx(BEAM.mass * L**2 / 12, rel=1e-13)
    assert I.Mb == BEAM.mass and I.L == L
    assert np.abs(I.Sxphi).max() < 1e-10 * math.sqrt(I.J0)
    x, w = gauss(-L / 2, L / 2, 500)
    dm = GAMMA * BEAM.area * w
    scale = math.sqrt(BEAM.mass)  # |∫γψ dV| <= sqrt(M_b) by Cauchy–Schwarz
    assert np.abs(dm @ axial_modes(BEAM, na, x)).max() < 1e-12 * scale
    assert np.abs(dm @ bending_modes(BEAM, nb, x)).max() < 1e-12 * scale
    Mpf = weighted_gram(axial_modes(BEAM, na, x), dm, bending_modes(BEAM, nb, x))
    assert np.abs(I.Mpsiphi - Mpf).max() < 1e-12


def test_quadrature_converged():
    a = modal_integrals(BEAM, 30, 40)
    b = modal_integrals(BEAM, 30, 40, n_quad=150)
    for name in ("Mpsipsi", "Mphiphi", "Rphiphi", "Mpsiphi", "G", "Kpsi", "Kphi", "Cmean",
                 "Sxpsi"):
        A, B = getattr(a, name), getattr(b, name)
        assert np.abs(A - B).max() <= 1e-13 * np.abs(B).max(), name
    assert np.abs(modal_integrals(BEAM, 0, 60).Mphiphi - np.eye(60)).max() < 1e-12


def test_modal_integrals_structure_cache_readonly():
    I = modal_integrals(BEAM, 2, 3)
    assert isinstance(I, ModalIntegrals)
    assert (I.n_axial, I.n_bending) == (2, 3)
    shapes = dict(Sxpsi=(2,), Sxphi=(3,), Mpsipsi=(2, 2), Mphiphi=(3, 3), Rphiphi=(3, 3),
                  Mpsiphi=(2, 3), G=(3, 3), Kpsi=(2, 2), Kphi=(3, 3), Cmean=(3, 3))
    for name, shape in shapes.items():
        arr = getattr(I, name)
        assert arr.shape == shape and arr.dtype == np.float64
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[...] = 0.0
    assert modal_integrals(BEAM, 2, 3) is I  # cached
    with pytest.raises(AttributeError):
        I.G = None
    E = modal_integrals(BEAM, 0, 0)
    assert E.Mpsipsi.shape == (0, 0) and E.Mpsiphi.shape == (0, 0) and E.G.shape == (0, 0)
    assert modal_integrals(BEAM, 0, 4).Mpsiphi.shape == (0, 4)
    assert modal_integrals(BEAM, 4, 0).Mpsiphi.shape == (4, 0)
    assert modal_integrals(BEAM, 0, 4).Sxpsi.shape == (0,)


# ------------------------------------------------------------------------------------ point_eval
def test_point_eval_consistency():
    xs = np.array([-L / 2, -63.0, 0.0, 17.5, L / 2])
    na, nb = 3, 8
    P = point_eval(BEAM, xs, na, nb)
    assert isinstance(P, PointEval)
    assert P.psi.shape == (5, na) and P.phi.shape == (5, nb) and P.dphi.shape == (5, nb)
    assert P.C.shape == (5, nb, nb) and P.x.shape == (5,)
    np.testing.assert_array_equal(P.psi, axial_modes(BEAM, na, xs))
    np.testing.assert_array_equal(P.phi, bending_modes(BEAM, nb, xs))
    np.testing.assert_array_equal(P.dphi, bending_modes(BEAM, nb, xs, deriv=1))
    assert np.all(P.C[0] == 0.0)  # C(−L/2) = 0: lower limit at the left end
    for j, xj in enumerate(xs[1:], start=1):
        x, w = gauss(-L / 2, xj, 300)
        d = bending_modes(BEAM, nb, x, deriv=1)
        ref = weighted_gram(d, w)
        assert np.abs(P.C[j] - ref).max() < 1e-12 * np.abs(ref).max()
    I = modal_integrals(BEAM, na, nb)
    np.testing.assert_allclose(P.C[-1], I.Rphiphi / (GAMMA * BEAM.inertia), rtol=0,
                               atol=1e-12 * np.abs(P.C[-1]).max())
    assert not P.C.flags.writeable
    # tolerance at the ends
    assert point_eval(BEAM, [L / 2 * (1 + 1e-12)], 0, 2).x[0] == L / 2


# ------------------------------------------------------------------------------------ errors
def test_beam_validation():
    with pytest.raises(ParameterError, match="length"):
        Beam(length=-1)
    with pytest.raises(ParameterError, match=r"beam\.length = -3\.0 m .*finite number > 0"):
        Beam(length=-3.0)
    for field in ("mass", "area", "inertia", "youngs_modulus"):
        for bad in (0.0, float("nan"), float("inf"), "1"):
            with pytest.raises(ParameterError, match=field):
                Beam(**{field: bad})
    assert issubclass(ParameterError, ValueError) and issubclass(ParameterError, FlexbeamError)
    assert hash(Beam(length=200)) == hash(Beam())


def test_option_validation():
    with pytest.raises(OptionError, match="n_bending"):
        modal_integrals(BEAM, 2, -1)
    with pytest.raises(OptionError, match="n_axial"):
        modal_integrals(BEAM, 61, 2)
    with pytest.raises(OptionError, match="n_bending"):
        modal_integrals(BEAM, 2, 2.0)
    with pytest.raises(OptionError, match="n_bending"):
        point_eval(BEAM, [0.0], 0, -1)
    with pytest.raises(OptionError, match="deriv"):
        bending_modes(BEAM, 2, [0.0], deriv=3)
    with pytest.raises(ParameterError, match=r"xs\[1\] = 150\.0"):
        point_eval(BEAM, [0.0, 150.0], 1, 1)
    with pytest.raises(ParameterError):
        modal_integrals("beam", 1, 1)


# ==================================================================================== Basis
# The runtime basis (flexbeam.structure.modes.Basis): the default is the plain free-free basis above,
# bit-identical; the clamped-free family (a beam clamped at x = r to a hub, issue 13) is checked
# against closed forms and multiprecision evaluations of the textbook cantilever modes.
from flexbeam.structure.modes import (  # noqa: E402
    Basis,
    basis_axial_modes,
    basis_bending_modes,
    basis_frequencies,
    cantilever_frequencies,
    cantilever_roots,
    clamped_axial_frequencies,
    clamped_axial_modes,
    clamped_bending_modes,
)

#: Kane, Ryan & Banerjee's beam (issue 13): L = 10 m, ρA = 1.2 kg/m, EA = 2.8e7 N, EI = 1.4e4 N m²
KANE = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
ROOT = 0.5  # a hub radius r [m], so that x = r .. r + L differs from x̄
CLAMPED = Basis("clamped-free", root=ROOT)


def _mp_cantilever_root(mpmath, i):
    # 1 + cos β cosh β = 0 in the well-scaled form cos β + sech β = 0
    return mpmath.findroot(lambda s: mpmath.cos(s) + mpmath.sech(s), (i - 0.5) * mpmath.pi)


def test_basis_default_and_validation():
    assert Basis() == Basis("free-free", (), 0.0) and hash(Basis()) == hash(Basis())
    assert Basis().is_default and not CLAMPED.is_default
    assert Basis.load_adapted([0.0, -1.0]).stations == (("moment", -1.0), ("moment", 0.0))
    assert Basis(stations=(("moment", 1.0), ("moment", 1.0))).stations == (("moment", 1.0),)
    assert CLAMPED.domain(KANE) == (ROOT, ROOT + 10.0)
    assert Basis().domain(KANE) == (-5.0, 5.0)
    with pytest.raises(OptionError, match="family 'pinned' is unknown"):
        Basis("pinned")
    with pytest.raises(OptionError, match="only for family 'clamped-free'"):
        Basis(root=1.0)
    with pytest.raises(ParameterError, match="hub radius"):
        Basis("clamped-free", root=-1.0)
    with pytest.raises(OptionError, match="free-free family only"):
        Basis("clamped-free", stations=(("moment", 1.0),))
    with pytest.raises(OptionError, match="kind 'torque' is unknown"):
        Basis(stations=(("torque", 1.0),))
    with pytest.raises(OptionError, match="pair"):
        Basis(stations=(1.0,))
    with pytest.raises(OptionError, match="basis must be"):
        modal_integrals(KANE, 0, 2, basis="clamped")
    # the default basis is the same cache entry, and the integrals record their basis
    I = modal_integrals(KANE, 2, 3)
    assert modal_integrals(KANE, 2, 3, basis=Basis()) is I and I.basis == Basis()
    assert I.S0 == 0.0 and I.Spsi.shape == (2,) and I.Sphi.shape == (3,)
    assert np.abs(I.Sphi).max() < 1e-13 * math.sqrt(KANE.mass)
    assert np.abs(I.Spsi).max() < 1e-13 * math.sqrt(KANE.mass)
    assert point_eval(KANE, [0.0], 1, 2).basis == Basis()


def test_cantilever_roots_published_and_multiprecision():
    mpmath = pytest.importorskip("mpmath")
    beta = cantilever_roots(40)
    # Blevins, Formulas for natural frequency and mode shape, table 8-1
    np.testing.assert_allclose(beta[:5], [1.87510407, 4.69409113, 7.85475744, 10.99554073,
                                          14.13716839], rtol=0, atol=1e-8)
    with mpmath.workdps(40):
        for i in (1, 2, 3, 7, 20, 40):
            assert abs(float(_mp_cantilever_root(mpmath, i)) - beta[i - 1]) <= 1e-13 * beta[i - 1]
    # asymptotically β_i → (2i − 1)π/2; roots increasing, none missed
    assert np.abs(beta[20:] - (np.arange(21, 41) - 0.5) * np.pi).max() < 1e-13 * beta[-1]
    grid = np.linspace(0.1, beta[-1] + 1.0, 200001)
    f = np.cos(grid) + 1.0 / np.cosh(grid)
    assert np.count_nonzero(np.diff(np.sign(f)) != 0) == 40


def test_clamped_frequencies_closed_forms():
    nb, na = 12, 6
    I = modal_integrals(KANE, na, nb, basis=CLAMPED)
    # Kane's beam: ω_1 = 1.8751² sqrt(EI/(ρA L⁴)) = 3.80 rad/s (issue 13)
    EI, rhoA, Lk = 1.4e4, 1.2, 10.0
    w1 = 1.8751041**2 * math.sqrt(EI / (rhoA * Lk**4))
    assert cantilever_frequencies(KANE, 1)[0] == pytest.approx(w1, rel=1e-7)
    assert round(w1, 2) == 3.80
    w = np.sqrt(scipy.linalg.eigh(I.Kphi, I.Mphiphi, eigvals_only=True))
    np.testing.assert_allclose(w, cantilever_roots(nb) ** 2 * math.sqrt(EI / (rhoA * Lk**4)),
                               rtol=1e-10)
    # axial: ω_i = (2i − 1)π/(2L) sqrt(EA/ρA)
    wa = np.sqrt(scipy.linalg.eigh(I.Kpsi, I.Mpsipsi, eigvals_only=True))
    ref = (2 * np.arange(1, na + 1) - 1) * np.pi / (2 * Lk) * math.sqrt(2.8e7 / rhoA)
    np.testing.assert_allclose(wa, ref, rtol=1e-10)
    np.testing.assert_allclose(clamped_axial_frequencies(KANE, na), ref, rtol=1e-13)
    fr = basis_frequencies(KANE, na, nb, CLAMPED)
    np.testing.assert_allclose(fr["bending"], w, rtol=1e-10)
    np.testing.assert_allclose(fr["axial"], ref, rtol=1e-13)


@pytest.mark.parametrize("nb", [12, 40])
def test_clamped_orthonormal_and_diagonal_stiffness(nb):
    I = modal_integrals(KANE, 8, nb, basis=CLAMPED)
    assert I.basis == CLAMPED
    assert np.abs(I.Mphiphi - np.eye(nb)).max() < 1e-11
    assert np.abs(I.Mpsipsi - np.eye(8)).max() < 1e-12
    assert rel_offdiag(I.Kphi) < 1e-10
    np.testing.assert_allclose(np.diag(I.Kphi), cantilever_frequencies(KANE, nb) ** 2, rtol=1e-10)
    # the same by an own global Gauss rule, on [r, r + L]
    x, w = gauss(ROOT, ROOT + KANE.length, 600)
    phi = clamped_bending_modes(KANE, nb, x, root=ROOT)
    gF = KANE.density * KANE.area
    assert np.abs(weighted_gram(phi, gF * w) - np.eye(nb)).max() < 1e-11
    d2 = clamped_bending_modes(KANE, nb, x, deriv=2, root=ROOT)
    assert rel_offdiag(weighted_gram(d2, KANE.EI * w)) < 1e-10


def test_clamped_boundary_conditions_40_modes():
    n = 40
    Lk = KANE.length
    amp = 2.0 / math.sqrt(KANE.mass)
    k = cantilever_roots(n) / Lk
    ends = [ROOT, ROOT + Lk]
    vals = [clamped_bending_modes(KANE, n, ends, deriv=d, root=ROOT) for d in range(4)]
    for d in range(4):
        assert np.all(np.isfinite(vals[d]))
    # root: φ(r) = φ'(r) = 0 ; free tip: φ'' = φ''' = 0 ; tip value +2/sqrt(M_b) (sign convention)
    assert np.abs(vals[0][0] / amp).max() < 1e-13
    assert np.abs(vals[1][0] / (amp * k)).max() < 1e-13
    assert np.abs(vals[2][1] / (amp * k**2)).max() < 1e-12
    assert np.abs(vals[3][1] / (amp * k**3)).max() < 1e-12
    np.testing.assert_allclose(vals[0][1], amp, rtol=1e-12)
    # the curvature at the root is 2 k² (printed form: φ'' = k²(cosh + cos − σ(sinh + sin)))
    np.testing.assert_allclose(np.abs(vals[2][0]), 2 * k**2 / math.sqrt(KANE.mass), rtol=1e-12)
    psi = clamped_axial_modes(KANE, n, ends, root=ROOT)
    dpsi = clamped_axial_modes(KANE, n, ends, deriv=1, root=ROOT)
    assert np.abs(psi[0]).max() == 0.0
    assert np.abs(dpsi[1]).max() < 1e-12 * np.abs(dpsi[0]).max()
    # dispatch through the basis
    np.testing.assert_array_equal(basis_bending_modes(KANE, n, ends, 1, CLAMPED), vals[1])
    np.testing.assert_array_equal(basis_axial_modes(KANE, 3, ends, 0, CLAMPED),
                                  clamped_axial_modes(KANE, 3, ends, root=ROOT))


def test_clamped_modes_match_multiprecision_printed_form():
    """The textbook form cosh − cos − σ(sinh − sin), evaluated in 120 digits (40 modes: it
    cancels ~e^β/2 ≈ 1e53 against σ e^β/2, so 50 digits would not do)."""
    mpmath = pytest.importorskip("mpmath")
    n = 40
    Lk = KANE.length
    xb = np.array([0.0, 0.37, 2.5, 5.0, 7.77, 9.9, 10.0])
    amp = 1.0 / math.sqrt(KANE.mass)
    mine = [clamped_bending_modes(KANE, n, xb + ROOT, deriv=d, root=ROOT) for d in (0, 1, 2)]
    with mpmath.workdps(120):
        for i in (1, 2, 3, 10, 25, 40):
            b = _mp_cantilever_root(mpmath, i)
            s = (mpmath.cosh(b) + mpmath.cos(b)) / (mpmath.sinh(b) + mpmath.sin(b))
            tip = mpmath.cosh(b) - mpmath.cos(b) - s * (mpmath.sinh(b) - mpmath.sin(b))
            sgn = 1 if tip > 0 else -1
            kk = b / Lk
            for j, xx in enumerate(xb):
                z = kk * mpmath.mpf(float(xx))
                refs = [mpmath.cosh(z) - mpmath.cos(z) - s * (mpmath.sinh(z) - mpmath.sin(z)),
                        kk * (mpmath.sinh(z) + mpmath.sin(z) - s * (mpmath.cosh(z) - mpmath.cos(z))),
                        kk**2 * (mpmath.cosh(z) + mpmath.cos(z) - s * (mpmath.sinh(z) + mpmath.sin(z)))]
                for d in range(3):
                    ref = float(refs[d]) * sgn * amp
                    assert abs(mine[d][j, i - 1] - ref) < 1e-12 * amp * float(kk) ** d, (i, xx, d)


def test_clamped_first_moments_closed_forms():
    mpmath = pytest.importorskip("mpmath")
    na, nb = 5, 20
    I = modal_integrals(KANE, na, nb, basis=CLAMPED)
    gF = KANE.density * KANE.area
    Lk, r = KANE.length, ROOT
    assert I.S0 == pytest.approx(gF * ((r + Lk) ** 2 - r**2) / 2, rel=1e-13)
    assert I.J0 == pytest.approx(gF * ((r + Lk) ** 3 - r**3) / 3, rel=1e-13)
    # ∫ψ_i dx̄ = sqrt(2/M_b) 2L/((2i − 1)π)
    i = np.arange(1, na + 1)
    np.testing.assert_allclose(I.Spsi, gF * math.sqrt(2 / KANE.mass) * 2 * Lk / ((2 * i - 1) * np.pi),
                               rtol=1e-12)
    # ∫ (cosh z − cos z − σ(sinh z − sin z)) dx̄ = 2σ/k (using cos β cosh β = −1)
    ref = []
    with mpmath.workdps(40):
        for j in range(1, nb + 1):
            b = _mp_cantilever_root(mpmath, j)
            s = (mpmath.cosh(b) + mpmath.cos(b)) / (mpmath.sinh(b) + mpmath.sin(b))
            tip = mpmath.cosh(b) - mpmath.cos(b) - s * (mpmath.sinh(b) - mpmath.sin(b))
            ref.append(float((1 if tip > 0 else -1) * 2 * s * Lk / b))
    np.testing.assert_allclose(I.Sphi, gF * np.array(ref) / math.sqrt(KANE.mass), rtol=1e-11)
    # first moments about the hub centre, by an own rule
    x, w = gauss(r, r + Lk, 600)
    np.testing.assert_allclose(I.Sxphi, (gF * w * x) @ clamped_bending_modes(KANE, nb, x, root=r),
                               rtol=0, atol=1e-12 * math.sqrt(KANE.mass) * (r + Lk))
    np.testing.assert_allclose(I.Sxpsi, (gF * w * x) @ clamped_axial_modes(KANE, na, x, root=r),
                               rtol=0, atol=1e-12 * math.sqrt(KANE.mass) * (r + Lk))


def test_clamped_G_and_Cmean_by_parts():
    """G = ∫γF x C dx with C(x) = ∫_r^x φ'ᵀφ' (root-based) equals ∫ T̂ φ'ᵀφ' dx with
    T̂(x) = ∫_x^{r+L} γF ξ dξ = γF((r + L)² − x²)/2 (integration by parts; T̂(tip) = C(r) = 0);
    likewise Cmean = ∫ γF (r + L − x) φ'ᵀφ' dx."""
    nb = 20
    I = modal_integrals(KANE, 0, nb, basis=CLAMPED)
    gF = KANE.density * KANE.area
    tip = ROOT + KANE.length
    x, w = gauss(ROOT, tip, 600)
    d = clamped_bending_modes(KANE, nb, x, deriv=1, root=ROOT)
    G_ref = weighted_gram(d, w * gF * (tip**2 - x**2) / 2)
    C_ref = weighted_gram(d, w * gF * (tip - x))
    assert np.abs(I.G - G_ref).max() < 1e-12 * np.abs(G_ref).max()
    assert np.abs(I.Cmean - C_ref).max() < 1e-12 * np.abs(C_ref).max()
    # mode 1 of Kane's beam stiffens: G_11 > 0 (rotation raises the frequency)
    assert I.G[0, 0] > 0


def test_clamped_point_eval():
    nb, na = 6, 2
    xs = [ROOT, ROOT + 3.3, ROOT + KANE.length]
    P = point_eval(KANE, xs, na, nb, basis=CLAMPED)
    assert P.basis == CLAMPED
    assert np.all(P.C[0] == 0.0)  # C(r) = 0: lower limit at the root
    np.testing.assert_array_equal(P.phi, clamped_bending_modes(KANE, nb, xs, root=ROOT))
    np.testing.assert_array_equal(P.psi, clamped_axial_modes(KANE, na, xs, root=ROOT))
    x, w = gauss(ROOT, xs[1], 300)
    d = clamped_bending_modes(KANE, nb, x, deriv=1, root=ROOT)
    ref = weighted_gram(d, w)
    assert np.abs(P.C[1] - ref).max() < 1e-12 * np.abs(ref).max()
    I = modal_integrals(KANE, na, nb, basis=CLAMPED)
    np.testing.assert_allclose(P.C[2], I.Rphiphi / (KANE.density * KANE.inertia), rtol=0,
                               atol=1e-12 * np.abs(P.C[2]).max())
    with pytest.raises(ParameterError, match=r"\[r, r \+ L\]"):
        point_eval(KANE, [0.0], na, nb, basis=CLAMPED)  # x = 0 is inside the hub
    with pytest.raises(OptionError, match="deriv"):
        clamped_bending_modes(KANE, 2, [ROOT], deriv=4, root=ROOT)


# ------------------------------------------------------------------------ load-adapted (issue 11 §1)
def _split_rule(a, b, cuts, n=200):
    """Own Gauss rule on [a, b], split at the cuts (the curvature of a station shape jumps)."""
    pts = [a] + sorted(c for c in cuts if a < c < b) + [b]
    xs, ws = zip(*(gauss(p, q, n) for p, q in zip(pts[:-1], pts[1:])))
    return np.concatenate(xs), np.concatenate(ws)


@pytest.mark.parametrize("xs", [0.0, 1.7, -5.0, 5.0])
def test_station_shape_is_the_static_response(xs):
    """s solves EI s'''' = (unit moment at xs) − γF x/J_s weakly: ∫EI s''φ'' dx = φ'(xs) for every
    free-free mode φ (whose first moment vanishes); no rigid part; free ends; curvature jump −1/EI."""
    from flexbeam.structure.modes import _station_shapes

    Lk = KANE.length
    x, w = _split_rule(-Lk / 2, Lk / 2, [xs])
    s = _station_shapes(KANE, (xs,), x, 0)[:, 0]
    s2 = _station_shapes(KANE, (xs,), x, 2)[:, 0]
    phi2 = bending_modes(KANE, 12, x, deriv=2)
    rhs = bending_modes(KANE, 12, [xs], deriv=1)[0]
    np.testing.assert_allclose((KANE.EI * w * s2) @ phi2, rhs, rtol=0, atol=1e-12 * np.abs(rhs).max())
    gF = KANE.density * KANE.area
    scale = np.sqrt((gF * w) @ s**2) * math.sqrt(KANE.mass)
    assert abs((gF * w) @ s) < 1e-13 * scale
    assert abs((gF * w * x) @ s) < 1e-13 * scale * Lk
    # free ends: no shear, and no bending moment except where the moment itself is applied
    ends = np.array([-Lk / 2, Lk / 2])
    assert np.abs(_station_shapes(KANE, (xs,), ends, 3)).max() < 1e-12 / (KANE.EI * Lk)
    away = ends[np.abs(ends - xs) > 0.0]
    assert np.abs(_station_shapes(KANE, (xs,), away, 2)).max() < 1e-12 / KANE.EI
    if abs(xs) < Lk / 2:
        h = 1e-9
        jump = _station_shapes(KANE, (xs,), np.array([xs + h, xs - h]), 2)[:, 0]
        assert jump[0] - jump[1] == pytest.approx(-1.0 / KANE.EI, rel=1e-6)


@pytest.mark.parametrize("stations,nb", [((0.0,), 1), ((0.0,), 8), ((-2.0, 3.1), 8), ((0.0,), 30)])
def test_load_adapted_basis_orthonormal_diagonal_centroid(stations, nb):
    B = Basis.load_adapted(stations)
    I = modal_integrals(KANE, 2, nb, basis=B)
    assert I.basis == B
    assert np.abs(I.Mphiphi - np.eye(nb)).max() < 1e-12
    assert rel_offdiag(I.Kphi) < 1e-12
    # by an own quadrature, split at the stations
    x, w = _split_rule(-KANE.length / 2, KANE.length / 2, stations)
    gF = KANE.density * KANE.area
    phi = basis_bending_modes(KANE, nb, x, basis=B)
    d2 = basis_bending_modes(KANE, nb, x, deriv=2, basis=B)
    assert np.abs(weighted_gram(phi, gF * w) - np.eye(nb)).max() < 1e-12
    np.testing.assert_allclose(weighted_gram(d2, KANE.EI * w), I.Kphi, rtol=0,
                               atol=1e-11 * np.abs(I.Kphi).max())
    assert np.abs((gF * w) @ phi).max() < 1e-12 * math.sqrt(KANE.mass)  # the centroid constraint
    assert np.abs((gF * w * x) @ phi).max() < 1e-12 * math.sqrt(KANE.mass) * KANE.length
    # the exact free-free modes are in the span: the first n − n_s Ritz frequencies are theirs
    m = nb - len(stations)
    w_ritz = np.sqrt(np.diag(I.Kphi))
    np.testing.assert_allclose(w_ritz[:m], bending_frequencies(KANE, m), rtol=1e-10)
    np.testing.assert_allclose(basis_frequencies(KANE, 2, nb, B)["bending"], w_ritz, rtol=1e-14)
    assert np.all(np.diff(w_ritz) > 0)
    # positive at the right end (sign convention)
    assert np.all(basis_bending_modes(KANE, nb, [KANE.length / 2], basis=B) > 0)


def test_load_adapted_basis_static_tip_deflection_closed_form():
    """Quasi-static response to a unit midpoint moment with inertia relief: the load-adapted basis
    (one shape) gets the tip deflection relative to the midpoint tangent exactly; the plain modes
    converge slowly.  Closed form: v = ∫_0^{L/2} (L/2 − x) m(x)/EI dx with the bending moment
    m(x) = −(12/L³)(x³/6 − xL²/8 − L³/24) − 1 on the right half (γF/J_s = 12/L³):
    ∫(L/2 − x)x³ = L⁵/640, ∫(L/2 − x)x = L³/48, ∫(L/2 − x) = L²/8, so
    v = (1/EI)(−(12/L³)(L⁵/3840 − L⁵/384 − L⁵/192) − L²/8) = (1/EI)(29/320 − 40/320)L²
      = −11 L²/(320 EI)."""
    Lk = KANE.length
    ref = -11.0 * Lk**2 / (320.0 * KANE.EI)

    def static_v(basis, nb):
        I = modal_integrals(KANE, 0, nb, basis=basis)
        P = point_eval(KANE, [0.0, Lk / 2], 0, nb, basis=basis)
        eta = np.linalg.solve(I.Kphi, P.dphi[0])  # K η = φ'(0)ᵀ·1 N m
        return (P.phi[1] - P.phi[0] - Lk / 2 * P.dphi[0]) @ eta

    for nb in (1, 2, 8):
        assert static_v(Basis.load_adapted([0.0]), nb) == pytest.approx(ref, rel=1e-10)
    ns = np.array([4, 8, 16, 32])
    plain = [static_v(Basis(), nb) for nb in ns]
    err = np.abs(np.array(plain) / ref - 1)
    # plain modes converge like 1/n (the slope under a concentrated moment): 4.4 % at 32 modes
    slope = np.polyfit(np.log(ns), np.log(err), 1)[0]
    assert -1.2 < slope < -0.8 and err[-1] > 0.03


def test_load_adapted_errors():
    with pytest.raises(ParameterError, match=r"x = 6\.0 m\) is not on the beam"):
        modal_integrals(KANE, 0, 4, basis=Basis.load_adapted([6.0]))
    with pytest.raises(OptionError, match="2 station shape.*n_bending = 1"):
        modal_integrals(KANE, 0, 1, basis=Basis.load_adapted([0.0, 1.0]))
    with pytest.raises(OptionError, match="n_bending = 1"):
        point_eval(KANE, [0.0], 0, 1, basis=Basis.load_adapted([0.0, 1.0]))
    with pytest.raises(OptionError, match="n_quad"):
        modal_integrals(KANE, 0, 4, 20)
