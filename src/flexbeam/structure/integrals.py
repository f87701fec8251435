"""Modes, modal integrals and modal damping of a :class:`~flexbeam.structure.member.Member`.

:func:`member_modes` solves the finite-element eigenproblems (flexbeam.structure.fe) and returns a
:class:`MemberModes`: the :class:`flexbeam.structure.modes.ModalIntegrals` of the member (same fields, same
definitions as flexbeam.structure.modes, lumped bodies included), the modal damping matrices, the
frequencies and ``point_eval(xs)`` (a :class:`flexbeam.structure.modes.PointEval` by FE interpolation).

Definitions with lumped bodies (m_j, J_j at x_j, frame coordinate x):

* every mass-weighted integral gets Σ m_j (·)(x_j): J0 (+ Σ J_j too), Sxpsi, Sxphi, Spsi, Sphi,
  Mpsipsi, Mphiphi, Mpsiphi, G, Cmean, S0; Mb = total mass;
* Rphiphi = ∫ γI φ'ᵀφ' ds + Σ J_j φ'ᵀφ'(x_j);
* the eigenproblem's mass includes the lumped rotary inertias (not the section's γI: the
  Euler–Bernoulli modes of flexbeam.structure.modes), so the modes are normalised to
  Mphiphi + Σ J_j φ'ᵀφ'(x_j) = I (= Mphiphi when no body has an inertia) and Mpsipsi = I;
  Kphi = diag(ω_b²), Kpsi = diag(ω_a²);
* free-free: the elastic modes are M-orthogonal to the rigid modes: Spsi = Sphi = 0 and
  Sxphi + Σ J_j φ'(x_j) = 0 (:attr:`MemberModes.rotary_first_moment` is the second term).

Signs as flexbeam.structure.modes: bending modes positive at the right end (free-free) / tip (clamped-free);
axial modes positive at the left end (free-free) / rising from the root (clamped-free).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

from flexbeam.errors import OptionError, ParameterError
from flexbeam.structure.modes import MAX_MODES, Basis, ModalIntegrals, PointEval, damping_matrix
from flexbeam.structure import fe
from flexbeam.structure.member import Member

__all__ = ["MemberModes", "ModalDamping", "member_modes", "DEFAULT_RTOL", "elements_for"]

#: default target relative error of the eigenvalues ω² of the highest mode asked for (the
#: frequencies' is half of it; the integrals reach about the same, docs/structure.md)
DEFAULT_RTOL = 1e-10
#: largest automatic mesh (elements)
MAX_ELEMENTS = 100_000
#: eigenvalue error of the elements ≈ C (k h)^4 (k: local wavenumber of the highest mode, h the
#: element length); measured on the uniform free-free beam: 1/770 (Hermite cubic, bending) and
#: 1/720 (quadratic, axial); tests/test_structure_modes.py::test_mesh_rule_meets_rtol_and_...
_C_BENDING = 1.0 / 720.0
_C_AXIAL = 1.0 / 720.0


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _sym(a):
    return 0.5 * (a + a.T)


def _gram(a, w, b=None):
    if b is None:
        return _sym((a * w[:, None]).T @ a)
    return (a * w[:, None]).T @ b


@dataclass(frozen=True, eq=False)
class ModalDamping:
    """Damping matrices of the modal coordinates (mass-normalised modes): D = β K + diag(2 ζ_k ω_k)
    (ζ_k the member's modal ratios), so that M ν̈ + D ν̇ + K ν = Q per member."""

    Dpsi: np.ndarray  #: (na, na)
    Dphi: np.ndarray  #: (nb, nb)

    def zeta(self, frequencies: dict) -> dict:
        """Damping ratios ζ_k = D_kk / (2 ω_k) per family."""
        return {"axial": np.diag(self.Dpsi) / (2.0 * frequencies["axial"]),
                "bending": np.diag(self.Dphi) / (2.0 * frequencies["bending"])}


@dataclass(frozen=True, eq=False)
class MemberModes:
    """Modes of a member on a finite-element mesh (see the module docstring)."""

    member: Member
    mesh: fe.Mesh
    integrals: ModalIntegrals
    damping: ModalDamping
    frequencies: dict  #: {"axial": (na,), "bending": (nb,)} [rad/s]
    #: (nb,) Σ J_j φ'(x_j): free-free, Sxphi + this = 0 (orthogonality to the rigid rotation)
    rotary_first_moment: np.ndarray
    _Vb: np.ndarray  #: (2 nn, nb) bending dof vectors
    _Va: np.ndarray  #: (2 ne + 1, na) axial dof vectors

    @property
    def n_axial(self) -> int:
        return self.integrals.n_axial

    @property
    def n_bending(self) -> int:
        return self.integrals.n_bending

    def _to_s(self, xs, what="xs") -> np.ndarray:
        try:
            x = np.asarray(xs, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{what} = {xs!r} is not an array of positions in m") from None
        if x.ndim == 0:
            x = x.reshape(1)
        if x.ndim != 1:
            raise ParameterError(f"{what} must be a scalar or a 1-D array of positions, got shape "
                                 f"{x.shape}")
        lo, hi = self.member.domain()
        tol = 1e-9 * self.member.length
        bad = ~np.isfinite(x) | (x < lo - tol) | (x > hi + tol)
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            raise ParameterError(f"{what}[{j}] = {float(x[j])!r} m is not on the member: material "
                                 f"points lie in [{lo!r}, {hi!r}] m (frame coordinate x)")
        x = np.clip(x, lo, hi)
        return x, np.clip(x - self.member.offset, 0.0, self.member.length)

    def _eval(self, s: np.ndarray):
        e, xi = self.mesh.locate(s)
        h = self.mesh.h[e]
        bd, ad = self.mesh.bending_dofs()[e], self.mesh.axial_dofs()[e]
        Vb, Va = self._Vb[bd], self._Va[ad]  # (P, 4, nb), (P, 3, na)
        phi = np.einsum("pa,pak->pk", fe.hermite(xi, h, 0), Vb)
        dphi = np.einsum("pa,pak->pk", fe.hermite(xi, h, 1), Vb)
        psi = np.einsum("pa,pak->pk", fe.lagrange2(xi, h, 0), Va)
        return phi, dphi, psi

    def C_at(self, s: np.ndarray) -> np.ndarray:
        """C(s_p) = ∫_0^{s_p} φ'ᵀφ' ds (member coordinate from the left end / root), (P, nb, nb):
        whole elements by their Gauss rule (cumulated), the partial one by a 3-point rule (exact:
        φ' is quadratic per element)."""
        s = np.asarray(s, dtype=float)
        nb = self._Vb.shape[1]
        if nb == 0 or s.size == 0:
            return np.zeros((s.size, nb, nb))
        _, sq, wq = fe.quadrature(self.mesh)
        e, _ = self.mesh.locate(s)
        # whole elements before each point: cumulate element blocks between the points' elements
        # (memory ~ points × nb², not elements × nb²)
        starts = {}
        acc = np.zeros((nb, nb))
        prev = 0
        for ek in np.unique(e):
            if ek > prev:
                d = self._eval(sq[prev:ek].ravel())[1]
                acc = acc + _gram(d, wq[prev:ek].ravel())
            starts[int(ek)] = acc
            prev = ek
        a = self.mesh.nodes[e]
        t, w = fe._gauss01(3)
        length = s - a
        ds = self._eval((a[:, None] + length[:, None] * t[None, :]).ravel())[1]
        ds = ds.reshape(s.size, t.size, nb)
        part = np.einsum("pja,pj,pjb->pab", ds, length[:, None] * w[None, :], ds)
        return np.array([starts[int(ek)] for ek in e]) + part

    def point_eval(self, xs) -> PointEval:
        """ψ, φ, φ' and C at frame coordinates ``xs`` [m] (FE interpolation)."""
        x, s = self._to_s(xs)
        phi, dphi, psi = self._eval(s)
        return PointEval(x=_readonly(x), psi=_readonly(psi), phi=_readonly(phi),
                         dphi=_readonly(dphi), C=_readonly(self.C_at(s)),
                         basis=self.integrals.basis)


def _check_count(name, n) -> int:
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 0 <= int(n) <= MAX_MODES:
        raise OptionError(f"{name} = {n!r} is not allowed: it must be an integer in 0..{MAX_MODES}")
    return int(n)


def elements_for(member: Member, omega_b: float, omega_a: float, rtol: float):
    """Largest element length per section for eigenvalue error <= rtol at the frequencies
    omega_b (bending) and omega_a (axial) [rad/s] (rule C (k h)^4 <= rtol, local wavenumber k)."""
    kh_b = (rtol / _C_BENDING) ** 0.25
    kh_a = (rtol / _C_AXIAL) ** 0.25

    def size(sec):
        k = 1e-300
        for mp, ei, ea in zip(sec.mass_per_length, sec.EI, sec.EA):
            if omega_b > 0.0:
                k = max(k, (omega_b**2 * mp / ei) ** 0.25 / kh_b)
            if omega_a > 0.0:
                k = max(k, omega_a * math.sqrt(mp / ea) / kh_a)
        return 1.0 / k

    return size


def _solve(member: Member, mesh: fe.Mesh, na: int, nb: int, refine: bool = True):
    mats = fe.assemble(member, mesh)
    clamped = member.attachment == "clamped-free"
    fb = (0, 1) if clamped else ()
    fa = (0,) if clamped else ()
    rb = None if clamped else fe.rigid_modes(mesh, "bending")
    ra = None if clamped else fe.rigid_modes(mesh, "axial")
    lam_b, Vb = fe.solve_modes(mats["Kb"], mats["Mb"], nb, fb, rb,
                               fe.Operator(member, mesh, "bending") if refine else None)
    lam_a, Va = fe.solve_modes(mats["Ka"], mats["Ma"], na, fa, ra,
                               fe.Operator(member, mesh, "axial") if refine else None)
    # signs as flexbeam.structure.modes
    ref_b = Vb[-2]  # w at the right end / tip
    ref_a = (4.0 * Va[1] - Va[2]) if clamped else Va[0]  # slope at the root / value at the left end
    for V, ref in ((Vb, ref_b), (Va, ref_a)):
        big = np.abs(V).max(axis=0, initial=0.0)
        weak = np.abs(ref) < 1e-6 * big  # (never for a free end or a clamped root; a guard)
        idx = np.argmax(np.abs(V), axis=0)
        ref = np.where(weak, V[idx, np.arange(V.shape[1])], ref)
        V *= np.where(ref < 0.0, -1.0, 1.0)
    return mats, lam_b, Vb, lam_a, Va


def _load_adapted(member: Member, mesh: fe.Mesh, mats, lam_b, Vb, stations):
    """The member's load-adapted bending basis: the first nb − ns modes and one static-correction shape
    per point-moment station s_j (member coordinate), turned by a Rayleigh–Ritz solve in their span into
    nb M-orthonormal shapes with diagonal K (as flexbeam.structure.modes does for the uniform beam).
    The static shape of a unit moment at s_j is K u = f_j with f_j the consistent load (the shape
    functions' slopes at s_j); on a free-free member the load is self-equilibrated first (inertial
    relief: the rigid-body part of f_j goes to the frame's acceleration) and u is kept M-orthogonal
    to the rigid motions. Returns (Ritz eigenvalues ω², shapes (n_dofs, nb))."""
    import scipy.linalg
    import scipy.sparse.linalg

    nb, ns = Vb.shape[1], len(stations)
    if ns > nb:
        raise OptionError(f"the load-adapted basis has {ns} station shape(s) but n_bending = {nb}: ask for "
                          f"n_bending >= {ns} (each station takes one bending shape)")
    m = nb - ns
    K, M = mats["Kb"], mats["Mb"]
    n = K.shape[0]
    F = np.zeros((n, ns))
    for j, sj in enumerate(stations):
        e, xi = mesh.locate(np.array([float(sj)]))
        F[mesh.bending_dofs()[e[0]], j] = fe.hermite(xi, mesh.h[e], 1)[0]
    if member.attachment == "free-free":
        R = fe.rigid_modes(mesh, "bending")
        MR = M @ R
        RMR = R.T @ MR
        F = F - MR @ np.linalg.solve(RMR, R.T @ F)  # self-equilibrated
        A = (K + scipy.sparse.csc_matrix(MR @ MR.T)).tocsc()
        U = scipy.sparse.linalg.spsolve(A, F).reshape(n, ns)
        U = U - R @ np.linalg.solve(RMR, MR.T @ U)
    else:  # clamped root: w(0) = w'(0) = 0
        free = np.arange(2, n)
        U = np.zeros((n, ns))
        U[free] = scipy.sparse.linalg.spsolve(K[free][:, free].tocsc(), F[free]).reshape(free.size, ns)
    Vm = Vb[:, :m]
    U = U - Vm @ (Vm.T @ (M @ U))
    norm = np.sqrt(np.einsum("ij,ij->j", U, M @ U))
    if np.any(norm <= 1e-10 * np.abs(U).max(initial=1.0)):
        raise OptionError(f"the station shapes at s = {tuple(stations)} m are (nearly) in the span of the first {m} "
                          "modes of the member: use fewer stations or fewer modes")
    G = np.hstack([Vm, U / norm])
    Kg, Mg = G.T @ (K @ G), G.T @ (M @ G)
    lam, V = scipy.linalg.eigh(0.5 * (Kg + Kg.T), 0.5 * (Mg + Mg.T))
    W = G @ V
    W *= np.where(W[-2] < 0.0, -1.0, 1.0)  # positive at the right end / tip
    return np.maximum(lam, 0.0), W


def member_modes(member: Member, n_axial: int, n_bending: int, rtol: float = DEFAULT_RTOL,
                 n_elements: int | None = None, moment_stations=()) -> MemberModes:
    """Modes and modal integrals of ``member``: ``n_axial`` axial, ``n_bending`` bending modes.

    Mesh: automatic for a relative error <= ``rtol`` of ω² of the highest mode asked (a coarse
    solve estimates its frequency, then every section gets elements short enough for its local
    wavenumber; the integrals reach about the same accuracy, tests/test_structure_modes.py), or
    ``n_elements`` elements in all (spread by length; nodes at every break and lumped body).
    ``moment_stations``: member coordinates s [m] of point moments: the last bending modes are replaced
    by one load-adapted (static-correction) shape each (:func:`_load_adapted`: on a free-free member the
    load is self-equilibrated first; on a clamped one the root takes it).
    """
    if not isinstance(member, Member):
        raise ParameterError(f"member_modes needs a flexbeam.structure.Member, got {member!r}")
    na, nb = _check_count("n_axial", n_axial), _check_count("n_bending", n_bending)
    if isinstance(rtol, bool) or not isinstance(rtol, numbers.Real) or not 1e-12 <= rtol < 1e-1:
        raise OptionError(f"rtol = {rtol!r} is not allowed: it must be a number in [1e-12, 0.1) "
                          "(the relative error of ω² of the highest mode)")
    if n_elements is None:
        coarse = fe.make_mesh(member, max(16, 4 * (max(na, nb) + 2)))
        _, lb, _, la, _ = _solve(member, coarse, na, nb, refine=False)
        wb = math.sqrt(lb[-1]) if nb else 0.0
        wa = math.sqrt(la[-1]) if na else 0.0
        mesh = fe.make_mesh(member, elements_for(member, wb, wa, float(rtol)))
        if mesh.n_elements > MAX_ELEMENTS:
            raise OptionError(f"rtol = {rtol!r} with {na} axial and {nb} bending modes needs "
                              f"{mesh.n_elements} elements (more than {MAX_ELEMENTS}): ask for a "
                              "larger rtol or fewer modes")
    else:
        if isinstance(n_elements, bool) or not isinstance(n_elements, numbers.Integral) \
                or n_elements < 1:
            raise OptionError(f"n_elements = {n_elements!r} is not allowed: it must be an integer "
                              ">= 1 (or None for the automatic mesh)")
        mesh = fe.make_mesh(member, int(n_elements))
    mats, lam_b, Vb, lam_a, Va = _solve(member, mesh, na, nb)
    stations = tuple(float(v) for v in moment_stations)
    if stations:
        bad = [v for v in stations if not -1e-9 * member.length <= v <= member.length * (1 + 1e-9)]
        if bad:
            raise ParameterError(f"moment station s = {bad[0]:g} m is off the member [0, {member.length:g}] m")
        lam_b, Vb = _load_adapted(member, mesh, mats, lam_b, Vb, stations)
    out = _integrals(member, mesh, mats, lam_b, Vb, lam_a, Va)
    if stations and member.attachment == "free-free":  # (a clamped member's basis stays 'clamped-free':
        half = 0.5 * member.length                      # HubModel.stations records its stations)
        basis = Basis.load_adapted([v - half for v in stations])
        out = dataclasses.replace(out, integrals=dataclasses.replace(out.integrals, basis=basis))
    return out


def _integrals(member, mesh, mats, lam_b, Vb, lam_a, Va) -> MemberModes:
    na, nb = Va.shape[1], Vb.shape[1]
    off = member.offset
    xi, sq, wq = fe.quadrature(mesh)
    ne, nq = sq.shape
    mp = fe.section_values(member, mesh, sq, "mass_per_length").ravel()
    rot = fe.section_values(member, mesh, sq, "rotary").ravel()
    ei = fe.section_values(member, mesh, sq, "EI").ravel()
    ea = fe.section_values(member, mesh, sq, "EA").ravel()
    h = np.repeat(mesh.h, nq)
    xq = sq.ravel() + off
    w = wq.ravel()
    bd = np.repeat(mesh.bending_dofs(), nq, axis=0)
    ad = np.repeat(mesh.axial_dofs(), nq, axis=0)
    xiq = np.tile(xi, ne)
    Vbq, Vaq = Vb[bd], Va[ad]
    phi, dphi, ddphi = (np.einsum("pa,pak->pk", fe.hermite(xiq, h, d), Vbq) for d in (0, 1, 2))
    psi, dpsi = (np.einsum("pa,pak->pk", fe.lagrange2(xiq, h, d), Vaq) for d in (0, 1))

    # lumped bodies: values at their nodes (exact: nodal dofs)
    bn = np.array(mesh.body_nodes, dtype=int)
    bm = np.array([b.mass for b in member.bodies])
    bJ = np.array([b.inertia for b in member.bodies])
    bx = mesh.nodes[bn] + off if bn.size else np.zeros(0)
    phi_b, dphi_b, psi_b = Vb[2 * bn], Vb[2 * bn + 1], Va[2 * bn]

    gm = mp * w
    J0 = float(np.sum(gm * xq**2) + np.sum(bm * bx**2) + np.sum(bJ))
    Sxpsi = (gm * xq) @ psi + (bm * bx) @ psi_b
    Sxphi = (gm * xq) @ phi + (bm * bx) @ phi_b
    Spsi = gm @ psi + bm @ psi_b
    Sphi = gm @ phi + bm @ phi_b
    S0 = 0.0 if member.attachment == "free-free" else float(np.sum(gm * xq) + np.sum(bm * bx))
    Mpsipsi = _gram(psi, gm) + _gram(psi_b, bm)
    Mphiphi = _gram(phi, gm) + _gram(phi_b, bm)
    Mpsiphi = _gram(psi, gm, phi) + _gram(psi_b, bm, phi_b)
    Rphiphi = _gram(dphi, rot * w)  # the sections' γI (effect `rotary`); the bodies' J: Jphi, Jphiphi
    Kpsi = _gram(dpsi, ea * w)
    Kphi = _gram(ddphi, ei * w)

    # G = Σ_q v_q C(s_q) (v = m' x w) + Σ_j m_j x_j C(s_j); Cmean likewise with v = m' w.
    # C(s_q) = Σ_{elements before} ∫ φ'ᵀφ' + ∫_{element start}^{s_q} φ'ᵀφ' (3-point nested rule).
    t3, w3 = fe._gauss01(3)
    d = (sq - mesh.nodes[:-1, None]).ravel()  # partial lengths
    ysub = (np.repeat(mesh.nodes[:-1], nq)[:, None] + d[:, None] * t3[None, :]).ravel()
    esub = np.repeat(np.arange(ne), nq * 3)
    xisub = (ysub - mesh.nodes[esub]) / mesh.h[esub]
    dphi_sub = np.einsum("pa,pak->pk", fe.hermite(xisub, mesh.h[esub], 1),
                         Vb[mesh.bending_dofs()[esub]])

    def weighted_C(v):  # Σ_q v_q C(s_q), v (ne*nq,)
        ve = v.reshape(ne, nq).sum(axis=1)
        later = np.cumsum(ve[::-1])[::-1] - ve  # Σ over later elements
        wmain = (wq * later[:, None]).ravel()
        wsub = (v * d)[:, None] * w3[None, :]
        return _gram(dphi, wmain) + _gram(dphi_sub, wsub.ravel())

    modes_tmp = MemberModes(member, mesh, None, None, {}, None, Vb, Va)
    Cb = modes_tmp.C_at(mesh.nodes[bn]) if bn.size else np.zeros((0, nb, nb))
    G = weighted_C(gm * xq) + np.einsum("j,jab->ab", bm * bx, Cb)
    Cmean = weighted_C(gm) + np.einsum("j,jab->ab", bm, Cb)

    freq = {"axial": _readonly(np.sqrt(lam_a)), "bending": _readonly(np.sqrt(lam_b))}
    dmp = member.damping

    # the one damping rule (flexbeam.structure.modes.damping_matrix) in the member's shapes, whose mass is
    # the FE mass: the sections' and bodies' translation, and the bodies' rotary inertia
    D = ModalDamping(Dpsi=damping_matrix(Kpsi, Mpsipsi, dmp.beta, dmp.axial),
                     Dphi=damping_matrix(Kphi, Mphiphi + _gram(dphi_b, bJ), dmp.beta, dmp.bending))
    I = ModalIntegrals(
        L=float(member.length), Mb=float(member.mass), J0=J0,
        Sxpsi=_readonly(Sxpsi), Sxphi=_readonly(Sxphi),
        Mpsipsi=_readonly(Mpsipsi), Mphiphi=_readonly(Mphiphi), Rphiphi=_readonly(Rphiphi),
        Mpsiphi=_readonly(Mpsiphi), G=_readonly(_sym(G)), Kpsi=_readonly(Kpsi),
        Kphi=_readonly(Kphi), Cmean=_readonly(_sym(Cmean)), n_axial=na, n_bending=nb,
        S0=S0, Spsi=_readonly(Spsi), Sphi=_readonly(Sphi),
        basis=Basis(family=member.attachment, root=member.root), Dpsi=D.Dpsi, Dphi=D.Dphi,
        Jphi=_readonly(bJ @ dphi_b), Jphiphi=_readonly(_gram(dphi_b, bJ)),
    )
    for a in (Vb, Va):
        a.setflags(write=False)
    return MemberModes(member=member, mesh=mesh, integrals=I, damping=D, frequencies=freq,
                       rotary_first_moment=_readonly(bJ @ dphi_b), _Vb=Vb, _Va=Va)
