"""Tests of flexbeam.structure: member descriptions and their finite-element modes and integrals.

References are independent of the finite elements: the analytic modes of flexbeam.structure.modes (uniform
beam), a closed-form frequency equation (free-free beam with a central lumped body, derived in
the docstring of :func:`central_body_frequencies`), a transfer-matrix solution of piecewise-uniform
beams (matrix exponential of the first-order field equations, scipy.linalg.expm) and own Simpson
quadrature of the interpolated modes.
"""

import math
import re

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from scipy.optimize import brentq

from flexbeam.errors import OptionError, ParameterError
from flexbeam.structure.modes import Basis, Beam, ModalIntegrals, PointEval, modal_integrals, point_eval
from flexbeam.structure import Damping, LumpedBody, Member, MemberModes, Section, member_modes

BEAM = Beam.paper()
NA, NB = 3, 6  # mode counts of the oracle comparison

FIELDS = ("J0", "Sxpsi", "Sxphi", "Mpsipsi", "Mphiphi", "Rphiphi", "Mpsiphi", "G", "Kpsi", "Kphi",
          "Cmean", "S0", "Spsi", "Sphi")


def rel_err(a, b, scale):
    """Normwise relative error; against a (near-)zero reference relative to ``scale``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    nb = np.linalg.norm(b)
    return np.linalg.norm(a - b) / (nb if nb > 1e-10 * scale else scale)


def field_scale(name, I):
    sq = math.sqrt(I.Mb)
    return {"Sxpsi": sq * I.L, "Sxphi": sq * I.L, "Spsi": sq, "Sphi": sq, "S0": I.Mb * I.L,
            "J0": I.J0}.get(name, 1.0)


# ------------------------------------------------------------------------------------------
# uniform member vs the analytic modes
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("family,root", [("free-free", 0.0), ("clamped-free", 7.5)])
def test_uniform_member_matches_analytic_modes(family, root):
    member = Member.uniform(BEAM, attachment=family, root=root)
    mm = member_modes(member, NA, NB, rtol=1e-9)
    basis = Basis(family, root=root)
    ref = modal_integrals(BEAM, NA, NB, basis=basis)
    I = mm.integrals
    assert isinstance(mm, MemberModes) and isinstance(I, ModalIntegrals)
    assert I.basis == basis and (I.n_axial, I.n_bending) == (NA, NB)
    assert I.L == ref.L and I.Mb == pytest.approx(ref.Mb, rel=1e-14)
    errs = {f: rel_err(getattr(I, f), getattr(ref, f), field_scale(f, ref)) for f in FIELDS}
    assert max(errs.values()) <= 1e-8, errs
    if family == "free-free":
        from flexbeam.structure.modes import axial_frequencies, bending_frequencies
        wa, wb = axial_frequencies(BEAM, NA), bending_frequencies(BEAM, NB)
    else:
        from flexbeam.structure.modes import cantilever_frequencies, clamped_axial_frequencies
        wa, wb = clamped_axial_frequencies(BEAM, NA), cantilever_frequencies(BEAM, NB)
    np.testing.assert_allclose(mm.frequencies["bending"], wb, rtol=1e-9)
    np.testing.assert_allclose(mm.frequencies["axial"], wa, rtol=1e-9)

    # point_eval: same shapes and (signs included) the same values as flexbeam.structure.modes (between
    # nodes φ' is interpolated by the cubic: O(h³), ~1e-7 of its peak here)
    lo, hi = member.domain()
    xs = np.array([lo, lo + 0.3 * BEAM.length, 0.5 * (lo + hi), hi])
    P = mm.point_eval(xs)
    Q = point_eval(BEAM, xs, NA, NB, basis=basis)
    assert isinstance(P, PointEval) and P.basis == basis
    for f in ("x", "psi", "phi", "dphi", "C"):
        a, b = getattr(P, f), getattr(Q, f)
        assert a.shape == b.shape, f
        np.testing.assert_allclose(a, b, rtol=0, atol=3e-6 * np.abs(b).max(), err_msg=f)


def test_doc_accuracy_table_is_what_the_code_gives():
    """docs/structure.md's accuracy table, recomputed: each row's element count exactly, and its
    frequency and worst-integral errors to the two digits shown (10 %), with the field named."""
    from pathlib import Path

    from flexbeam.structure.modes import axial_frequencies, bending_frequencies

    doc = (Path(__file__).resolve().parents[1] / "docs" / "structure.md").read_text()
    rows = re.findall(r"^\| (1e-\d+) \| (\d+) \| ([0-9.e-]+) \| ([0-9.e-]+) \((\w+)\) \|$", doc, re.M)
    assert len(rows) >= 3, "the accuracy table of docs/structure.md was not found"
    member = Member.uniform(BEAM)
    ref = modal_integrals(BEAM, NA, NB)
    w = np.concatenate([bending_frequencies(BEAM, NB), axial_frequencies(BEAM, NA)])
    for rtol, n_el, f_err, i_err, field in rows:
        mm = member_modes(member, NA, NB, rtol=float(rtol))
        assert mm.mesh.n_elements == int(n_el), (rtol, mm.mesh.n_elements)
        wf = np.concatenate([mm.frequencies["bending"], mm.frequencies["axial"]])
        assert np.abs(wf / w - 1).max() == pytest.approx(float(f_err), rel=0.1), rtol
        errs = {f: rel_err(getattr(mm.integrals, f), getattr(ref, f), field_scale(f, ref)) for f in FIELDS}
        worst = max(errs, key=errs.get)
        assert (worst, errs[worst]) == (field, pytest.approx(float(i_err), rel=0.1)), (rtol, errs)


def test_mesh_rule_meets_rtol_and_converges_as_h4():
    """The automatic mesh keeps the error of ω² below the stated rtol (bending and axial, each
    driving the mesh on its own); the error falls as h⁴."""
    from flexbeam.structure.modes import axial_frequencies, bending_frequencies

    member = Member.uniform(BEAM)
    wb, wa = bending_frequencies(BEAM, 4), axial_frequencies(BEAM, 4)
    for rtol in (1e-5, 1e-7):
        for na, nb, ref, fam in ((0, 4, wb, "bending"), (4, 0, wa, "axial")):
            mm = member_modes(member, na, nb, rtol=rtol)
            err = np.abs((mm.frequencies[fam] / ref) ** 2 - 1.0).max()
            assert 1e-2 * rtol <= err <= rtol, (fam, rtol, err, mm.mesh.n_elements)
    e = [np.abs(member_modes(member, 0, 4, n_elements=n).frequencies["bending"] / wb - 1).max()
         for n in (20, 40)]
    assert 12.0 < e[0] / e[1] < 20.0, e


def test_runtime_does_not_import_sympy():
    import subprocess
    import sys

    code = ("import sys\nfrom flexbeam.structure.modes import Beam\n"
            "from flexbeam.structure import Member, member_modes\n"
            "member_modes(Member.uniform(Beam()), 1, 2, n_elements=10)\n"
            "assert 'sympy' not in sys.modules, 'sympy imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------------------
# free-free beam with a central lumped body: closed form
# ------------------------------------------------------------------------------------------
def central_body_frequencies(L, mp, EI, m0, J0, n):
    """First n bending frequencies of a uniform free-free beam (L, m' = mp, EI) carrying at its
    middle a body of mass m0 and rotary inertia J0.

    Half beam ξ ∈ [0, a], a = L/2, w = A cos kξ + B sin kξ + C cosh kξ + D sinh kξ,
    k⁴ = ω² m'/EI; free end: w''(a) = w'''(a) = 0.  At the middle, from the virtual work of
    ½ m0 ẇ(0)² + ½ J0 ẇ'(0)²:  EI[w''']₋⁺ = ω² m0 w(0),  EI[w'']₋⁺ = −ω² J0 w'(0).
    Symmetric modes (w' (0) = 0, w''' odd):      D − B = k μ (A + C),        μ = m0/(2m');
    antisymmetric modes (w(0) = 0, w'' odd):     C − A = −k³ ρ (B + D),      ρ = J0/(2m').
    The frequencies are the zeros of the 4×4 determinants, found by brentq on a scan.
    """
    a = 0.5 * L
    mu, rho = m0 / (2.0 * mp), J0 / (2.0 * mp)

    def ends(k):
        c, s, ch, sh = math.cos(k * a), math.sin(k * a), math.cosh(k * a), math.sinh(k * a)
        return [[-c, -s, ch, sh], [s, -c, sh, ch]]

    def det_sym(k):
        return np.linalg.det(np.array([[0, 1, 0, 1], [-k * mu, -1, -k * mu, 1]] + ends(k)))

    def det_anti(k):
        return np.linalg.det(np.array([[1, 0, 1, 0], [-1, k**3 * rho, 1, k**3 * rho]] + ends(k)))

    roots = []
    ks = np.linspace(0.2 / L, (n + 2) * math.pi / L, 4000)
    for f in (det_sym, det_anti):
        v = np.array([f(k) for k in ks])
        for i in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
            roots.append(brentq(f, ks[i], ks[i + 1], xtol=1e-15, rtol=1e-15))
    k = np.sort(roots)[:n]
    return k**2 * math.sqrt(EI / mp)


def test_closed_form_reproduces_free_free_roots():
    """The closed form itself: without the body it gives the free-free roots of cos β cosh β = 1."""
    from flexbeam.structure.modes import bending_frequencies

    w = central_body_frequencies(BEAM.length, BEAM.mass / BEAM.length, BEAM.EI, 0.0, 0.0, 6)
    np.testing.assert_allclose(w, bending_frequencies(BEAM, 6), rtol=1e-12)


@pytest.mark.parametrize("m0,J0", [(300.0, 0.0), (300.0, 2.0e5), (1200.0, 5.0e5)])
def test_central_lumped_body_frequencies(m0, J0):
    L, mp = BEAM.length, BEAM.mass / BEAM.length
    member = Member.uniform(BEAM, bodies=[LumpedBody(0.5 * L, m0, J0)])
    mm = member_modes(member, 0, 6, rtol=1e-7)
    ref = central_body_frequencies(L, mp, BEAM.EI, m0, J0, 6)
    np.testing.assert_allclose(mm.frequencies["bending"], ref, rtol=1e-6)
    assert member.centroid == pytest.approx(0.5 * L, rel=1e-15)


# ------------------------------------------------------------------------------------------
# non-uniform members: transfer matrices (an independent method) and a finer mesh
# ------------------------------------------------------------------------------------------
def expm(A):
    """Matrix exponential by scaling and squaring of a Taylor series (small matrices, own code)."""
    s = max(0, int(math.ceil(math.log2(max(np.abs(A).sum(axis=0).max(), 1e-300)))) + 1)
    B = A / 2.0**s
    E = T = np.eye(A.shape[0])
    for k in range(1, 20):
        T = T @ B / k
        E = E + T
    for _ in range(s):
        E = E @ E
    return E


def transfer_frequencies(member, n, kind):
    """Frequencies of a piecewise-uniform member by transfer matrices (no finite elements).

    Bending state (w, θ = w', M = EI w'', V = M'): w' = θ, θ' = M/EI, M' = V, V' = ω² m' w;
    across a body (m_j, J_j): V += ω² m_j w, M −= ω² J_j θ.  Axial state (u, N = EA u'):
    u' = N/EA, N' = −ω² m' u; across a body N −= ω² m_j u.  Free end: M = V = 0 (N = 0); clamped
    root: w = θ = 0 (u = 0).  The state is scaled by the wavenumber k0 of the first piece (entries
    of order one); each piece is the exponential of its constant field matrix.
    """
    clamped = member.attachment == "clamped-free"
    cuts = sorted({s.x0 for s in member.sections} | {b.x for b in member.bodies}
                  | {member.length})
    s0 = member.sections[0]
    m0, ei0, ea0 = s0.mass_per_length[0], s0.EI[0], s0.EA[0]

    def jump(Y, pos, w2, k0):
        for b in member.bodies:
            if abs(b.x - pos) < 1e-12:
                if kind == "bending":
                    Y[3] += w2 * b.mass * Y[0] / (ei0 * k0**3)
                    Y[2] -= w2 * b.inertia * Y[1] / (ei0 * k0)
                else:
                    Y[1] -= w2 * b.mass * Y[0] / (ea0 * k0)
        return Y

    def end_value(w):
        w2 = w * w
        if kind == "bending":
            k0 = (w2 * m0 / ei0) ** 0.25
            Y = np.array([[0, 0], [0, 0], [1, 0], [0, 1]]) if clamped else \
                np.array([[1, 0], [0, 1], [0, 0], [0, 0]])
        else:
            k0 = w * math.sqrt(m0 / ea0)
            Y = np.array([[0], [1]]) if clamped else np.array([[1], [0]])
        Y = Y.astype(float)
        pos = 0.0
        for cut in cuts[1:]:
            Y = jump(Y, pos, w2, k0)
            sec = next(s for s in member.sections if s.x0 <= pos < s.x1)
            mp, ei, ea = sec.mass_per_length[0], sec.EI[0], sec.EA[0]
            if kind == "bending":
                A = np.array([[0, 1, 0, 0], [0, 0, ei0 / ei, 0], [0, 0, 0, 1], [mp / m0, 0, 0, 0]])
            else:
                A = np.array([[0, ea0 / ea], [-mp / m0, 0]])
            Y = expm(A * (k0 * (cut - pos))) @ Y
            pos = cut
        Y = jump(Y, pos, w2, k0)
        return np.linalg.det(Y[2:]) if kind == "bending" else Y[1, 0]

    grid = np.geomspace(1e-2, 3e2, 400)
    v = np.array([end_value(w) for w in grid])
    roots = [brentq(end_value, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15)
             for i in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)]
    assert len(roots) >= n, roots
    return np.array(roots[:n])


def three_piece_member(attachment="free-free", bodies=()):
    """A 10 m member of three pieces (values of order one, no rigid-body root near the scan)."""
    secs = (Section(0.0, 3.0, 2.0, 400.0, 5.0), Section(3.0, 7.5, 1.2, 250.0, 2.0),
            Section(7.5, 10.0, 0.6, 150.0, 0.8, radius_of_gyration=0.05))
    return Member(10.0, secs, bodies=tuple(bodies), attachment=attachment)


@pytest.mark.parametrize("attachment,bodies", [
    ("free-free", (LumpedBody(4.0, 3.0, 0.5), LumpedBody(10.0, 1.0, 0.1))),
    ("clamped-free", (LumpedBody(10.0, 2.0, 0.2),)),
])
def test_non_uniform_member_vs_transfer_matrices(attachment, bodies):
    member = three_piece_member(attachment, bodies)
    mm = member_modes(member, 3, 5, rtol=1e-8)
    np.testing.assert_allclose(mm.frequencies["bending"],
                               transfer_frequencies(member, 5, "bending"), rtol=1e-6)
    np.testing.assert_allclose(mm.frequencies["axial"],
                               transfer_frequencies(member, 3, "axial"), rtol=1e-6)


@pytest.mark.slow
def test_non_uniform_member_vs_finer_mesh():
    """The integrals converge: the automatic mesh against one four times finer (slow)."""
    member = three_piece_member("free-free", (LumpedBody(4.0, 3.0, 0.5),))
    a = member_modes(member, 3, 5, rtol=1e-9).integrals
    b = member_modes(member, 3, 5, n_elements=4 * member_modes(member, 3, 5).mesh.n_elements
                     ).integrals
    for f in FIELDS:
        assert rel_err(getattr(a, f), getattr(b, f), field_scale(f, b)) <= 1e-8, f


# ------------------------------------------------------------------------------------------
# centroid constraint, mass normalisation, integrals by own quadrature
# ------------------------------------------------------------------------------------------
def simpson_integrals(mm, n=2001):
    """∫m'(·) over each section by Simpson on point_eval values, bodies added (independent)."""
    member = mm.member
    off = member.offset
    out = {"S": 0.0, "Sx": 0.0, "M": 0.0, "MJ": 0.0, "J0": 0.0, "Sphi": 0.0, "Sxphi": 0.0,
           "Spsi": 0.0, "Rot": 0.0, "G": 0.0, "Cmean": 0.0, "R": 0.0, "Mpsiphi": 0.0}
    for sec in member.sections:
        s = np.linspace(sec.x0, sec.x1, n)
        P = mm.point_eval(s + off)
        mp = sec.value("mass_per_length", s)
        x = s + off
        simp = lambda y: scipy.integrate.simpson(y, x=s, axis=0)  # noqa: E731
        out["S"] += simp(mp)
        out["Sx"] += simp(mp * x)
        out["J0"] += simp(mp * x**2)
        out["Sphi"] = out["Sphi"] + simp(mp[:, None] * P.phi)
        out["Spsi"] = out["Spsi"] + simp(mp[:, None] * P.psi)
        out["Sxphi"] = out["Sxphi"] + simp((mp * x)[:, None] * P.phi)
        out["M"] = out["M"] + simp(mp[:, None, None] * P.phi[:, :, None] * P.phi[:, None, :])
        out["Mpsiphi"] = out["Mpsiphi"] + simp(mp[:, None, None] * P.psi[:, :, None]
                                               * P.phi[:, None, :])
        out["G"] = out["G"] + simp((mp * x)[:, None, None] * P.C)
        out["Cmean"] = out["Cmean"] + simp(mp[:, None, None] * P.C)
        rot = sec.value("rotary", s)
        out["R"] = out["R"] + simp(rot[:, None, None] * P.dphi[:, :, None] * P.dphi[:, None, :])
    for b in member.bodies:
        P = mm.point_eval([b.x + off])
        x = b.x + off
        out["S"] += b.mass
        out["Sx"] += b.mass * x
        out["J0"] += b.mass * x**2 + b.inertia
        out["Sphi"] = out["Sphi"] + b.mass * P.phi[0]
        out["Spsi"] = out["Spsi"] + b.mass * P.psi[0]
        out["Sxphi"] = out["Sxphi"] + b.mass * x * P.phi[0]
        out["M"] = out["M"] + b.mass * np.outer(P.phi[0], P.phi[0])
        out["MJ"] = out["MJ"] + b.inertia * np.outer(P.dphi[0], P.dphi[0])
        out["Mpsiphi"] = out["Mpsiphi"] + b.mass * np.outer(P.psi[0], P.phi[0])
        out["G"] = out["G"] + b.mass * x * P.C[0]
        out["Cmean"] = out["Cmean"] + b.mass * P.C[0]
        out["Rot"] = out["Rot"] + b.inertia * P.dphi[0]
    return out


def test_centroid_constraint_and_normalisation_with_lumped_bodies():
    bodies = (LumpedBody(2.0, 4.0, 1.5), LumpedBody(6.0, 2.5, 0.0), LumpedBody(10.0, 1.0, 0.3))
    member = three_piece_member("free-free", bodies)
    mm = member_modes(member, 3, 5, rtol=1e-9)
    I = mm.integrals
    q = simpson_integrals(mm)
    sq, L = math.sqrt(member.mass), member.length
    # the frame is at the centroid of the whole member, bodies included
    assert abs(q["Sx"]) <= 1e-12 * member.mass * L
    assert q["S"] == pytest.approx(member.mass, rel=1e-12) and I.Mb == pytest.approx(q["S"])
    assert I.J0 == pytest.approx(q["J0"], rel=1e-10)
    # centroid constraint ∫m'φ + Σ m_j φ(x_j) = 0, ∫m'ψ + Σ m_j ψ(x_j) = 0 (own quadrature and I)
    for v in (q["Sphi"], q["Spsi"], I.Sphi, I.Spsi):
        assert np.abs(v).max() <= 1e-9 * sq
    # first moment (orthogonality to the rigid rotation w = x, w' = 1): Sxphi + Σ J_j φ'(x_j) = 0
    np.testing.assert_allclose(mm.rotary_first_moment, q["Rot"], atol=1e-10 * sq * L)
    assert np.abs(q["Sxphi"] + q["Rot"]).max() <= 1e-9 * sq * L
    assert np.abs(I.Sxphi + mm.rotary_first_moment).max() <= 1e-9 * sq * L
    assert np.abs(I.Sxphi).max() > 1e-3 * sq * L  # the bodies' inertia matters here
    # mass normalisation including the bodies: Mφφ + Σ J φ'ᵀφ' = I, Mψψ = I
    np.testing.assert_allclose(q["M"] + q["MJ"], np.eye(5), atol=1e-9)
    np.testing.assert_allclose(I.Mphiphi, q["M"], atol=1e-9)
    np.testing.assert_allclose(I.Mpsipsi, np.eye(3), atol=1e-12)
    # the other mass-weighted integrals with the bodies, by the same own quadrature
    for f in ("G", "Cmean", "Mpsiphi"):
        assert rel_err(getattr(I, f), q[f], 1.0) <= 1e-8, f
    assert rel_err(I.Rphiphi, q["R"], 1.0) <= 1e-8  # the sections' γI only (effect `rotary`)
    # the bodies' rotary inertia in their own integrals (derive.virtual_work.integrate_lumped_rotary)
    np.testing.assert_allclose(I.Jphi, q["Rot"], atol=1e-10 * sq * L)
    np.testing.assert_allclose(I.Jphiphi, q["MJ"], atol=1e-9)
    np.testing.assert_allclose(I.Kphi, np.diag(mm.frequencies["bending"] ** 2),
                               atol=1e-10 * mm.frequencies["bending"][-1] ** 2)


def test_signs_match_flexbeam_modes():
    """Bending modes positive at the right end / tip; axial positive at the left end / rising
    from the root (the conventions of flexbeam.structure.modes)."""
    for att in ("free-free", "clamped-free"):
        member = three_piece_member(att, (LumpedBody(5.0, 1.0, 0.2),))
        mm = member_modes(member, 3, 5, n_elements=60)
        lo, hi = member.domain()
        P = mm.point_eval([lo, lo + 1e-3, hi])
        assert np.all(P.phi[2] > 0)
        if att == "free-free":
            assert np.all(P.psi[0] > 0)
        else:
            assert np.all(P.psi[1] > 0) and np.abs(P.psi[0]).max() == 0.0


# ------------------------------------------------------------------------------------------
# damping
# ------------------------------------------------------------------------------------------
def test_damping_matrices():
    beta = 0.01
    member = three_piece_member("free-free", (LumpedBody(10.0, 1.0, 0.1),))
    member = Member(member.length, member.sections, member.bodies,
                    Damping(beta=beta, bending=(0.02, 0.0, 0.05), axial=(0.01,)))
    mm = member_modes(member, 2, 4, n_elements=80)
    w = mm.frequencies
    D = mm.damping
    for Dm in (D.Dphi, D.Dpsi):
        assert np.abs(Dm - np.diag(np.diag(Dm))).max() <= 1e-12 * np.abs(Dm).max()
    np.testing.assert_allclose(np.diag(D.Dphi) / (2 * w["bending"]),
                               beta * w["bending"] / 2 + np.array([0.02, 0.0, 0.05, 0.0]),
                               rtol=1e-12)
    np.testing.assert_allclose(np.diag(D.Dpsi) / (2 * w["axial"]),
                               beta * w["axial"] / 2 + np.array([0.01, 0.0]), rtol=1e-12)
    z = D.zeta(w)
    assert z["bending"][1] == pytest.approx(beta * w["bending"][1] / 2, rel=1e-12)
    # off by default
    plain = member_modes(three_piece_member(), 2, 4, n_elements=80)
    assert not plain.damping.Dphi.any() and not plain.damping.Dpsi.any()


# ------------------------------------------------------------------------------------------
# description: tabulated sections, errors
# ------------------------------------------------------------------------------------------
def test_tabulated_member_is_linear_between_stations():
    tab = Member.tabulated([0.0, 4.0, 10.0], mass_per_length=[2.0, 1.0, 1.0], EA=[300, 200, 200],
                           EI=[4.0, 2.0, 2.0])
    assert tab.mass == pytest.approx(0.5 * (2 + 1) * 4 + 6.0)
    assert tab.sections[0].value("EI", 1.0) == pytest.approx(3.5)
    # a piece linear in m', EI: the frequencies converge (h⁴) as the mesh is refined
    f = [member_modes(tab, 1, 3, n_elements=n).frequencies["bending"] for n in (40, 80, 160)]
    d1, d2 = np.abs(f[1] - f[0]).max(), np.abs(f[2] - f[1]).max()
    assert 10.0 < d1 / d2 < 22.0


def shooting_frequencies(member, n, kind):
    """Frequencies of a member with properties varying along it, by shooting: the field equations
    of :func:`transfer_frequencies` integrated with solve_ivp (DOP853, rtol 1e-11) from the left
    end (free-free), the end condition's determinant solved by brentq.  No lumped bodies."""
    assert not member.bodies

    knots = np.array([s.x0 for s in member.sections] + [member.length])
    table = {name: np.array([getattr(s, name)[0] for s in member.sections]
                            + [getattr(member.sections[-1], name)[1]])
             for name in ("mass_per_length", "EA", "EI")}

    def prop(name, s):  # the table, interpolated linearly by np.interp
        return float(np.interp(s, knots, table[name]))

    def end_value(w):
        w2 = w * w
        if kind == "bending":
            def f(s, y):
                y = y.reshape(4, 2)
                return np.array([y[1], y[2] / prop("EI", s), y[3],
                                 w2 * prop("mass_per_length", s) * y[0]]).ravel()
            y0 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]]).ravel()
        else:
            def f(s, y):
                return np.array([y[1] / prop("EA", s), -w2 * prop("mass_per_length", s) * y[0]])
            y0 = np.array([1.0, 0.0])
        cuts = [s.x0 for s in member.sections] + [member.length]
        y = y0
        for a, b in zip(cuts[:-1], cuts[1:]):  # one solve per piece (kinks at the table points)
            y = scipy.integrate.solve_ivp(f, (a, b), y, method="DOP853", rtol=1e-11,
                                          atol=1e-13).y[:, -1]
        return np.linalg.det(y.reshape(4, 2)[2:]) if kind == "bending" else y[1]

    grid = np.geomspace(0.1, 2.5, 25) if kind == "bending" else np.geomspace(1.0, 10.0, 15)
    v = np.array([end_value(w) for w in grid])
    roots = [brentq(end_value, grid[i], grid[i + 1], xtol=1e-12, rtol=1e-11)
             for i in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)]
    assert len(roots) >= n, roots
    return np.array(roots[:n])


def test_tabulated_member_vs_shooting():
    """Linearly tabulated (tapered) properties against an ODE shooting solution."""
    tab = Member.tabulated([0.0, 4.0, 10.0], mass_per_length=[2.0, 1.4, 1.0],
                           EA=[300.0, 220.0, 150.0], EI=[4.0, 2.5, 1.5])
    mm = member_modes(tab, 2, 3, rtol=1e-8)
    np.testing.assert_allclose(mm.frequencies["bending"], shooting_frequencies(tab, 3, "bending"),
                               rtol=1e-6)
    np.testing.assert_allclose(mm.frequencies["axial"], shooting_frequencies(tab, 2, "axial"),
                               rtol=1e-6)


@pytest.mark.parametrize("make,match", [
    (lambda: Section(0, 1, 1.0, 1.0, -5.0), r"EI = -5.0 N m\^2 is not physical"),
    (lambda: Section(0, 1, 0.0, 1.0, 1.0), "mass_per_length = 0.0 kg/m is not physical"),
    (lambda: Section(2, 1, 1.0, 1.0, 1.0), "needs x1 > x0"),
    (lambda: Section(0, 1, 1.0, 1.0, 1.0, rotary=0.1, radius_of_gyration=0.1), "not both"),
    (lambda: Member(10.0, (Section(0, 4, 1, 1, 1), Section(5, 10, 1, 1, 1))),
     r"gap between s = 4 and 5 m"),
    (lambda: Member(10.0, (Section(0, 4, 1, 1, 1),)), "must end at x1 = L"),
    (lambda: Member(10.0, ()), "non-empty list"),
    (lambda: Member(10.0, (Section(0, 10, 1, 1, 1),), bodies=(LumpedBody(11.0, 1.0),)),
     "off the member"),
    (lambda: LumpedBody(1.0, -2.0), "mass = -2.0 kg is not physical"),
    (lambda: LumpedBody(1.0), "neither mass nor inertia"),
    (lambda: Damping(beta=-0.1), "beta = -0.1 s is not physical"),
    (lambda: Damping(bending=0.02), "must be a list of ratios"),
    (lambda: Member(10.0, (Section(0, 10, 1, 1, 1),), attachment="pinned"), "unknown"),
    (lambda: Member(10.0, (Section(0, 10, 1, 1, 1),), root=1.0), "only for attachment"),
    (lambda: Member.tabulated([0, 5], [1.0], [1, 1], [1, 1]), "one value per station"),
])
def test_input_errors_are_clear(make, match):
    with pytest.raises(ParameterError if "unknown" not in match and "only for" not in match
                       else OptionError, match=match):
        make()


def test_member_modes_option_errors():
    member = three_piece_member()
    with pytest.raises(OptionError, match="n_bending = 61"):
        member_modes(member, 0, 61)
    with pytest.raises(OptionError, match="rtol"):
        member_modes(member, 0, 2, rtol=0.0)
    from flexbeam.structure import integrals

    with pytest.MonkeyPatch.context() as mp:  # the guard against huge automatic meshes
        mp.setattr(integrals, "MAX_ELEMENTS", 50)
        with pytest.raises(OptionError, match="larger rtol or fewer modes"):
            member_modes(member, 0, 4, rtol=1e-10)
    with pytest.raises(OptionError, match="n_elements"):
        member_modes(member, 0, 2, n_elements=0)
    with pytest.raises(OptionError, match="finer mesh"):
        member_modes(member, 0, 12, n_elements=3)
    mm = member_modes(member, 1, 2, n_elements=20)
    with pytest.raises(ParameterError, match="not on the member"):
        mm.point_eval([member.domain()[1] + 1.0])
