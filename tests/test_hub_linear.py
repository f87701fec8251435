"""Linearisation and Campbell diagrams of hub models (issue 24 §1): against closed forms, an
independent Ritz solution, the member description of the same structure, and the CLI."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import flexbeam
from flexbeam.errors import OptionError
from flexbeam.runtime.hub import load_hub_model
from flexbeam.scenes.hub import Appendage, Hub, kane_beam
from flexbeam.structure import Damping, LumpedBody, Member
from flexbeam.structure.modes import Beam, cantilever_roots
from flexbeam.tools.linear import campbell, linearize

EFF = {"inertial", "centrifugal", "coriolis", "foreshortening"}  # F without axial dofs and rotary inertia


def _freq(lin):
    lam = np.linalg.eigvals(lin.A)
    return np.sort(np.abs(lam.imag[lam.imag > 1e-9]))


def test_southwell_coefficient_from_the_linearised_prescribed_hub():
    """Mode 1 of a cantilever on a hub of radius 0 spun at a small Ω: ω² = ω₀² + (K − 1)Ω², K = 1.1933."""
    m = load_hub_model(Hub(), EFF, n_bending=8, appendages=(Appendage(kane_beam()),))
    small = 0.05
    w0 = _freq(linearize(m, 0.0))[0]
    ws = _freq(linearize(m, small))[0]
    K = (ws**2 - w0**2) / small**2 + 1.0
    assert abs(K - 1.1933) < 2e-3, K
    # and at rest mode 1 is the clamped-free closed form (β₁L)² √(EI/ρA L⁴)
    b = kane_beam()
    w_cf = cantilever_roots(1)[0] ** 2 * math.sqrt(b.EI / (b.mass / b.length * b.length**4))
    assert abs(w0 / w_cf - 1) < 1e-9


def test_damped_cantilever_eigenvalues_are_the_closed_form():
    """At rest, a Kelvin–Voigt cantilever (β) has λ_k = −ζ_k ω_k ± i ω_k √(1 − ζ_k²), ζ_k = β ω_k / 2,
    with ω_k the clamped-free closed form: the linearised hub model to 1e-9."""
    b = kane_beam()
    beta = 0.004
    damped = Beam(length=b.length, mass=b.mass, area=b.area, inertia=b.inertia, youngs_modulus=b.youngs_modulus,
                  damping=beta)
    m = load_hub_model(Hub(), EFF, n_bending=5, appendages=(Appendage(damped),))
    lam = np.linalg.eigvals(linearize(m, 0.0).A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)]
    w = cantilever_roots(5) ** 2 * math.sqrt(b.EI / (b.mass / b.length * b.length**4))
    z = beta * w / 2
    expect = -z * w + 1j * w * np.sqrt(1 - z * z)
    assert np.max(np.abs(lam - expect) / w) < 1e-9, (lam, expect)
    assert np.all(z[1:] > 0.01)  # the test sees the damping


def test_free_bus_with_two_damped_arms_linearised_equals_the_member_description():
    """A free bus (50 kg, 20 kg m²) with two damped arms at 0 and π, linearised at rest, has the damped
    eigenvalues of the 20 m free-free beam with the bus as a central body, linearised by the free-beam
    path (finite-element modes of the member, another generated model): the first three within 1e-6."""
    beta = 0.002
    b = kane_beam()
    arm = Beam(length=b.length, mass=b.mass, area=b.area, inertia=b.inertia, youngs_modulus=b.youngs_modulus,
               damping=beta)
    hub = load_hub_model(Hub(0.0, 50.0, 20.0), EFF, n_bending=8,
                         appendages=(Appendage(arm, 0.0), Appendage(arm, math.pi)))
    lh = np.linalg.eigvals(linearize(hub, 0.0, prescribed=False).A)
    whole = Beam(length=20.0, mass=24.0, area=b.area, inertia=b.inertia, youngs_modulus=b.youngs_modulus,
                 damping=beta)
    mem = Member.uniform(whole, bodies=(LumpedBody(10.0, 50.0, 20.0),), damping=Damping(beta=beta))
    free = flexbeam.load_model(effects=EFF | {"relief"}, n_bending=12, beam=whole, member=mem)
    lf = np.linalg.eigvals(linearize(free, 0.0, inputs=[], outputs=[]).A)

    def elastic(lam):
        lam = lam[lam.imag > 1e-6]
        return lam[np.argsort(np.abs(lam))][:3]

    a, c = elastic(lh), elastic(lf)
    assert np.max(np.abs(a - c) / np.abs(c)) < 1e-6, (a, c)
    assert np.min(-a.real / np.abs(a)) > 1e-3  # damped


def test_hub_linearisation_refuses_what_it_cannot_do():
    m = load_hub_model(Hub(0.0, 50.0, 20.0), EFF, n_bending=3, appendages=(Appendage(kane_beam()),))
    spun = linearize(m, 1.0, prescribed=False)  # a free spin: the hub centre in the rotating frame
    assert spun.states[:2] == ("xi_x", "xi_y") and "theta_dot" in spun.states
    with pytest.raises(OptionError, match="input 'point"):
        linearize(m, 1.0, prescribed=False, inputs=["point_force"])
    with pytest.raises(OptionError, match="input 'torque'"):
        linearize(m, 1.0, inputs=["torque"])
    with pytest.raises(OptionError, match="appendages 0 to 0"):
        linearize(m, 1.0, outputs=[("tip", 3)])
    lin = linearize(m, 0.0, prescribed=False, inputs=["torque"], outputs=["theta", "theta_dot", ("tip", 0)])
    assert lin.states[0] == "theta" and lin.B.shape == (lin.A.shape[0], 1)
    # B: a torque's instantaneous angular acceleration (M⁻¹)_θθ, more than the rigid 1/J about the
    # centroid (the boom lags) and less than 1/J_hub (the boom's inertia is felt at once, in part)
    acc = lin.C[1] @ lin.B[:, 0]
    assert abs(acc - np.linalg.inv(m.mass_matrix(np.zeros(m.n)))[2, 2]) < 1e-12 * acc
    b = kane_beam()
    m_tot = 50.0 + b.mass
    J_c = 20.0 + b.mass * b.length**2 / 3 - (b.mass * b.length / 2) ** 2 / m_tot  # rigid, about the centroid
    assert 1.0 / J_c < acc < 1.0 / 20.0


def test_campbell_of_a_hub_scene_from_the_cli(tmp_path):
    """`flexbeam campbell kane`: mode 1 of the CSV is the linearised hub model's at each rate, stiffening
    with the spin (F), and the command says what of the scene the diagram leaves out."""
    out = tmp_path / "c.csv"
    p = subprocess.run([sys.executable, "-m", "flexbeam.cli", "campbell", "kane", "--model", "F", "--n-axial", "0",
                        "--n-bending", "4", "--spin-rates", "0:6:4", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "leaves out the hub's own motion" in p.stderr
    rows = np.genfromtxt(out, delimiter=",", names=True)
    m1 = rows[rows["mode"] == 1]
    mdl = load_hub_model(Hub(), flexbeam.PRESETS["F"], n_axial=0, n_bending=4, appendages=(Appendage(kane_beam()),))
    expect = [_freq(linearize(mdl, w))[0] for w in m1["spin_rate"]]
    np.testing.assert_allclose(m1["frequency"], expect, rtol=1e-9)
    assert np.all(np.diff(m1["frequency"]) > 0)
    d = campbell(mdl, [0.0, 6.0])
    assert d.frequency.shape == (2, 4)


TAPERED = """
name = "tapered_boom"
t_end = 1.0
dt_out = 0.05
[hub]
motion = {kind = "constant_rate", omega = 0.0}
[[appendage]]
label = "boom"
length = 10.0
[[section]]
appendage = "boom"
x0 = 0.0
x1 = 10.0
mass_per_length = [1.5, 0.9]
EA = [3.0e7, 2.0e7]
EI = [2.0e4, 1.0e4]
"""


def _ritz_cantilever(L, mp, EI, n_poly=14, n_q=80):
    """Lowest frequencies of a cantilever with m'(s), EI(s) (callables): Rayleigh–Ritz with the
    polynomials u² P_j(2u − 1), u = s/L, j < n_poly (Legendre: well conditioned), Gauss quadrature
    (independent of flexbeam.structure)."""
    from numpy.polynomial import Legendre
    from scipy.linalg import eigh

    xg, wg = np.polynomial.legendre.leggauss(n_q)
    u = 0.5 * (xg + 1.0)
    w = 0.5 * wg * L
    s = L * u
    u2 = Legendre.fit([0.0, 0.5, 1.0], [0.0, 0.25, 1.0], 2, domain=[0, 1])
    shapes = [Legendre.basis(j, domain=[0, 1]) * u2 for j in range(n_poly)]
    phi = np.column_stack([f(u) for f in shapes])
    dd = np.column_stack([f.deriv(2)(u) for f in shapes]) / L**2
    M = (phi * (mp(s) * w)[:, None]).T @ phi
    K = (dd * (EI(s) * w)[:, None]).T @ dd
    return np.sqrt(eigh(K, M, eigvals_only=True))


def test_a_tapered_boom_on_a_hub_has_the_frequencies_of_an_independent_ritz(tmp_path):
    """[[section]] on an appendage: the boom's clamped member (finite elements) against a polynomial
    Rayleigh–Ritz of the same tapered cantilever: the first three frequencies within 1e-6."""
    from flexbeam.scenes import load_scene

    p = tmp_path / "boom.toml"
    p.write_text(TAPERED)
    sc = load_scene(p)
    assert sc.appendages[0].sections and not sc.appendages[0].is_uniform
    m = load_hub_model(sc, EFF, n_bending=6)
    got = _freq(linearize(m, 0.0))[:3]
    L = 10.0
    ref = _ritz_cantilever(L, lambda s: 1.5 + (0.9 - 1.5) * s / L, lambda s: 2.0e4 + (1.0e4 - 2.0e4) * s / L)[:3]
    np.testing.assert_allclose(got, ref, rtol=1e-6)
    uniform = load_hub_model(Hub(), EFF, n_bending=6, appendages=(Appendage(sc.appendages[0].beam),))
    assert abs(_freq(linearize(uniform, 0.0))[0] / got[0] - 1) > 1e-2  # the taper matters
    # the TOML round trip keeps the sections
    (tmp_path / "again.toml").write_text(sc.to_toml())
    again = load_scene(tmp_path / "again.toml")
    assert again.appendages[0].sections == sc.appendages[0].sections
    # and the scene runs (a spin-up of the tapered boom on the C kernels equals NumPy where a compiler exists)
    res = flexbeam.simulate(sc, EFF, n_bending=4)
    assert res.ok


@pytest.mark.parametrize("beta", [None, 0.002])
def test_free_hub_about_a_spin_equals_the_member_description(beta):
    """A free bus with two arms at 0 and π spinning freely at Ω = 1.5 rad/s, linearised in the hub's
    rotating frame (the relative equilibrium found by Newton), has the eigenvalues of the 20 m free-free
    beam with the bus as a central body linearised about the same spin by the free-beam path (another
    generated model, finite-element modes of the member, no rotating-frame transformation): the first
    three elastic ones within 1e-6, undamped and damped. The rotating frame adds the rigid translation
    of the structure, seen there at ±iΩ, which the free beam leaves out (its centroid is cyclic)."""
    w = 1.5
    b = kane_beam()
    kw = {} if beta is None else {"damping": beta}
    arm = Beam(length=b.length, mass=b.mass, area=b.area, inertia=b.inertia, youngs_modulus=b.youngs_modulus, **kw)
    hub = load_hub_model(Hub(0.0, 50.0, 20.0), EFF, n_bending=8,
                         appendages=(Appendage(arm, 0.0), Appendage(arm, math.pi)))
    lh = np.linalg.eigvals(linearize(hub, w, prescribed=False).A)
    whole = Beam(length=20.0, mass=24.0, area=b.area, inertia=b.inertia, youngs_modulus=b.youngs_modulus, **kw)
    mem = Member.uniform(whole, bodies=(LumpedBody(10.0, 50.0, 20.0),),
                         damping=Damping(beta=beta) if beta else None)
    free = flexbeam.load_model(effects=EFF | {"relief"}, n_bending=12, beam=whole, member=mem)
    lf = np.linalg.eigvals(linearize(free, w, inputs=[], outputs=[]).A)

    def elastic(lam):
        lam = lam[(lam.imag > 1e-6) & (np.abs(lam - 1j * w) > 1e-3)]
        return lam[np.argsort(np.abs(lam))][:3]

    a, c = elastic(lh), elastic(lf)
    assert np.max(np.abs(a - c) / np.abs(c)) < 1e-6, (a, c)
    assert np.sum(np.abs(lh - 1j * w) < 1e-4) == 2  # the rigid translation in the rotating frame
    lr = np.linalg.eigvals(linearize(hub, 0.0, prescribed=False).A)
    assert np.max(np.abs(elastic(lr) - a) / np.abs(a)) > 1e-3  # the spin does stiffen the arms


def test_an_asymmetric_free_bus_spins_about_its_centre_of_mass_as_the_linearisation_predicts():
    """Arms at 0 and π/2 on a free bus spinning at 1 rad/s: neither arm's axis passes through the centre
    of mass, so the relative equilibrium has the hub centre off the spin axis and the arms bent. Checked
    against the full nonlinear equations integrated in the inertial coordinates of the hub centre (no
    rotating frame): started there, the structure stays there (the rotating-frame state within 1e-7 of
    it over 10 s), and a small perturbation of the first mode of arm a follows the linearised model's
    exp(A t) to 1 % of its amplitude."""
    import scipy.integrate
    import scipy.linalg

    from flexbeam.tools.linear_hub import _J, _rot, free_spin_equilibrium

    w = 1.0
    b = kane_beam()
    m = load_hub_model(Hub(0.0, 50.0, 20.0), EFF, n_bending=4,
                       appendages=(Appendage(b, 0.0, "a"), Appendage(b, 0.5 * math.pi, "b")))
    n = m.n
    z0, res = free_spin_equilibrium(m, w)
    assert res < 1e-10
    assert np.hypot(*z0[:2]) > 0.1 and np.abs(z0[3:n]).max() > 1e-4  # off-centre and bent
    # the centre of mass at rest at the origin: zero linear momentum at the equilibrium
    nu = np.concatenate([z0[:2], [0.0], z0[3:n]])
    nud = np.concatenate([w * (_J @ z0[:2]), [w], np.zeros(n - 3)])
    M = m.mass_matrix(nu)
    assert np.abs(M[:2] @ nud).max() < 1e-9 * np.abs(M[2] @ nud)

    def inertial(t, y):
        Mi, f = m.rhs(y[:n], y[n:])
        return np.concatenate([y[n:], np.linalg.solve(Mi, f)])

    def rotating(y, t):
        th = y[2]
        R = _rot(th)
        xi = R.T @ y[:2]
        thd = y[n + 2]
        xid = R.T @ y[n:n + 2] - thd * (_J @ xi)
        return np.concatenate([xi, [th - w * t], y[3:n], xid, [thd - w], y[n + 3:]])

    ts = np.linspace(0.0, 10.0, 21)
    sol = scipy.integrate.solve_ivp(inertial, (0, 10), np.concatenate([nu, nud]), t_eval=ts, rtol=1e-11, atol=1e-12)
    drift = max(np.abs(rotating(sol.y[:, i], t) - z0).max() for i, t in enumerate(ts))
    assert drift < 1e-7, drift
    # a small perturbation of arm a's first mode against the linearised model (states without φ)
    lin = linearize(m, w, prescribed=False, outputs=["theta"])
    assert lin.states[:3] == ("xi_x", "xi_y", "phi")
    eps = 1e-4
    k = m.coordinate_names().index("eta1_1")
    y1 = np.concatenate([nu, nud])
    y1[k] += eps
    sol = scipy.integrate.solve_ivp(inertial, (0, 5), y1, t_eval=ts[:11], rtol=1e-11, atol=1e-13)
    dz0 = np.zeros(lin.A.shape[0])
    dz0[lin.states.index("eta1_1")] = eps
    worst = 0.0
    for i, t in enumerate(ts[:11]):
        lin_z = scipy.linalg.expm(lin.A * t) @ dz0
        dz = rotating(sol.y[:, i], t) - z0
        full = np.concatenate([dz[:n], dz[n:]])  # (ξ, φ, d, ξ̇, φ̇, ḋ): the linear states are the same order
        worst = max(worst, np.abs(full - lin_z).max())
    assert worst < 1e-2 * eps, worst
