"""Finite elements of a :class:`~flexbeam.structure.member.Member` (NumPy/SciPy only).

* bending: Hermite cubic elements, dofs (w, w') at every node; consistent mass ∫ m' NᵀN ds,
  stiffness ∫ EI N''ᵀN'' ds, section rotary inertia ∫ γI N'ᵀN' ds (kept apart: not in the
  eigenproblem, as the Euler–Bernoulli modes of flexbeam.structure.modes; it is the integral Rφφ);
* axial: quadratic (3-node) Lagrange elements, mass ∫ m' NᵀN, stiffness ∫ EA N'ᵀN';
* lumped bodies at nodes: the mass on w and u, the rotary inertia on w' (in the eigenproblem);
* element integrals by 5-point Gauss–Legendre (exact: properties are linear per element, the
  integrands are polynomials of degree <= 7).

Nodes sit at every end, section break and lumped body (Member.breaks); each segment between two
breaks gets elements of equal length.  The eigenproblem (:func:`solve_modes`): shift-invert
Lanczos, refined in long double by :class:`Operator` (strain-form K v, M v), rigid content
projected out, a final Rayleigh–Ritz step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexbeam.errors import OptionError, SolverError

__all__ = ["Mesh", "make_mesh", "hermite", "lagrange2", "assemble", "solve_modes", "Operator",
           "rigid_modes", "quadrature", "section_values", "GAUSS"]

#: Gauss–Legendre points per element (exact to degree 9)
GAUSS = 5


def _gauss01(n: int):
    t, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (t + 1.0), 0.5 * w


def hermite(xi: np.ndarray, h: np.ndarray, deriv: int) -> np.ndarray:
    """Hermite cubic shape functions (w0, w0', w1, w1') of elements of lengths ``h`` at local
    ξ ∈ [0, 1], ``deriv``-th derivative in s; broadcast shape (..., 4)."""
    xi = np.asarray(xi, dtype=float)
    h = np.asarray(h, dtype=float)
    if deriv == 0:
        n = [1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3,
             h * (-xi**2 + xi**3)]
    elif deriv == 1:
        n = [(-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / h,
             -2 * xi + 3 * xi**2]
    elif deriv == 2:
        n = [(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2, (-2 + 6 * xi) / h]
    else:
        raise OptionError(f"deriv = {deriv!r}: Hermite elements give 0, 1 or 2")
    return np.stack(np.broadcast_arrays(*n), axis=-1)


def lagrange2(xi: np.ndarray, h: np.ndarray, deriv: int) -> np.ndarray:
    """Quadratic Lagrange shape functions (start, middle, end) at ξ, shape (..., 3)."""
    xi = np.asarray(xi, dtype=float)
    h = np.asarray(h, dtype=float)
    if deriv == 0:
        n = [(1 - xi) * (1 - 2 * xi), 4 * xi * (1 - xi), xi * (2 * xi - 1)]
    elif deriv == 1:
        n = [(4 * xi - 3) / h, (4 - 8 * xi) / h, (4 * xi - 1) / h]
    else:
        raise OptionError(f"deriv = {deriv!r}: axial elements give 0 or 1")
    return np.stack(np.broadcast_arrays(*n), axis=-1)


@dataclass(frozen=True, eq=False)
class Mesh:
    """Element mesh in member coordinates s: ``nodes`` (ne+1,), element ``section`` index (ne,),
    lumped-body node indices ``body_nodes``."""

    nodes: np.ndarray
    section: np.ndarray
    body_nodes: tuple

    @property
    def n_elements(self) -> int:
        return self.nodes.size - 1

    @property
    def h(self) -> np.ndarray:
        return np.diff(self.nodes)

    def bending_dofs(self) -> np.ndarray:
        """(ne, 4) global bending dofs (w, w') of each element's two nodes."""
        e = np.arange(self.n_elements)
        return np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)

    def axial_dofs(self) -> np.ndarray:
        """(ne, 3) global axial dofs: node e → 2e, middle of e → 2e + 1, node e+1 → 2e + 2."""
        e = np.arange(self.n_elements)
        return np.stack([2 * e, 2 * e + 1, 2 * e + 2], axis=1)

    def locate(self, s: np.ndarray):
        """Element index and local ξ of member coordinates s (clipped into [0, L])."""
        e = np.clip(np.searchsorted(self.nodes, s, side="right") - 1, 0, self.n_elements - 1)
        xi = np.clip((s - self.nodes[e]) / self.h[e], 0.0, 1.0)
        return e, xi


def make_mesh(member, sizes) -> Mesh:
    """Mesh with nodes at member.breaks(); ``sizes`` is a function (section) -> largest element
    length in it, or an int: the total number of elements (spread by length, >= 1 per segment)."""
    brk = np.array(member.breaks())
    L = member.length
    starts = np.array([s.x0 for s in member.sections])
    parts, secs = [], []
    for a, b in zip(brk[:-1], brk[1:]):
        k = int(np.clip(np.searchsorted(starts, 0.5 * (a + b), side="right") - 1, 0,
                        len(starts) - 1))
        if isinstance(sizes, (int, np.integer)):
            n = max(1, math.ceil(int(sizes) * (b - a) / L - 1e-9))
        else:
            n = max(1, math.ceil((b - a) / sizes(member.sections[k]) - 1e-9))
        parts.append(np.linspace(a, b, n + 1)[:-1])
        secs.extend([k] * n)
    nodes = np.concatenate(parts + [np.array([L])])
    body_nodes = tuple(int(np.argmin(np.abs(nodes - b.x))) for b in member.bodies)
    nodes.setflags(write=False)
    sec = np.array(secs)
    sec.setflags(write=False)
    return Mesh(nodes, sec, body_nodes)


def quadrature(mesh: Mesh, n: int = GAUSS):
    """Gauss points of every element: (xi (n,), s (ne, n), weights (ne, n))."""
    xi, w = _gauss01(n)
    h = mesh.h
    s = mesh.nodes[:-1, None] + h[:, None] * xi[None, :]
    return xi, s, h[:, None] * w[None, :]


def section_values(member, mesh: Mesh, s: np.ndarray, name: str) -> np.ndarray:
    """Property ``name`` at points s (ne, n) of each element (its own section)."""
    out = np.empty_like(s)
    for k, sec in enumerate(member.sections):
        sel = mesh.section == k
        out[sel] = sec.value(name, s[sel])
    return out


def _scatter(n: int, dofs: np.ndarray, ke: np.ndarray):
    import scipy.sparse

    ne, m = dofs.shape
    rows = np.repeat(dofs, m, axis=1).ravel()
    cols = np.tile(dofs, (1, m)).ravel()
    return scipy.sparse.coo_matrix((ke.reshape(ne, m * m).ravel(), (rows, cols)),
                                   shape=(n, n)).tolil()


def assemble(member, mesh: Mesh) -> dict:
    """Global matrices: bending M_b (translational + lumped bodies), K_b, R_b (section rotary),
    axial M_a, K_a (lumped masses included in the M's)."""
    xi, s, w = quadrature(mesh)
    h = mesh.h[:, None]
    mp = section_values(member, mesh, s, "mass_per_length")
    N0, N1, N2 = (hermite(xi[None, :], h, d) for d in (0, 1, 2))
    L0, L1 = (lagrange2(xi[None, :], h, d) for d in (0, 1))
    ei = section_values(member, mesh, s, "EI")
    ea = section_values(member, mesh, s, "EA")
    rot = section_values(member, mesh, s, "rotary")

    def el(a, c):  # Σ_q c_q a_qᵀ a_q per element
        return np.einsum("eqi,eq,eqj->eij", a, c, a)

    nb, na = 2 * mesh.nodes.size, 2 * mesh.n_elements + 1
    bd, ad = mesh.bending_dofs(), mesh.axial_dofs()
    Mb = _scatter(nb, bd, el(N0, mp * w))
    Kb = _scatter(nb, bd, el(N2, ei * w))
    Rb = _scatter(nb, bd, el(N1, rot * w))
    Ma = _scatter(na, ad, el(L0, mp * w))
    Ka = _scatter(na, ad, el(L1, ea * w))
    for b, node in zip(member.bodies, mesh.body_nodes):
        Mb[2 * node, 2 * node] += b.mass
        Mb[2 * node + 1, 2 * node + 1] += b.inertia
        Ma[2 * node, 2 * node] += b.mass
    out = {"Mb": Mb, "Kb": Kb, "Rb": Rb, "Ma": Ma, "Ka": Ka}
    return {k: v.tocsc() for k, v in out.items()}


def rigid_modes(mesh: Mesh, kind: str) -> np.ndarray:
    if kind == "bending":
        r = np.zeros((2 * mesh.nodes.size, 2))
        r[0::2, 0] = 1.0
        r[0::2, 1] = mesh.nodes - 0.5 * mesh.nodes[-1]
        r[1::2, 1] = 1.0
        return r
    return np.ones((2 * mesh.n_elements + 1, 1))


class Operator:
    """K v and M v of one family, applied element by element in extended precision (80-bit
    long double): K v = Σ_e Bᵀ (EI w (B v)) with B the curvature (strain) at the Gauss points, so a
    smooth v loses no digits to the cancellation of the assembled matrix (used to refine the
    eigenvectors, see :func:`solve_modes`)."""

    def __init__(self, member, mesh: Mesh, kind: str):
        xi, s, w = quadrature(mesh)
        ld = np.longdouble
        h = mesh.h.astype(ld)[:, None]
        xi = xi.astype(ld)[None, :]
        mp = section_values(member, mesh, s, "mass_per_length")
        if kind == "bending":
            self.N = np.ascontiguousarray(hermite(xi, h, 0))
            self.B = np.ascontiguousarray(hermite(xi, h, 2))
            stiff = section_values(member, mesh, s, "EI")
            self.dofs = mesh.bending_dofs()
            self.size = 2 * mesh.nodes.size
            lump = [(2 * n, b.mass) for b, n in zip(member.bodies, mesh.body_nodes)]
            lump += [(2 * n + 1, b.inertia) for b, n in zip(member.bodies, mesh.body_nodes)]
        else:
            self.N = np.ascontiguousarray(lagrange2(xi, h, 0))
            self.B = np.ascontiguousarray(lagrange2(xi, h, 1))
            stiff = section_values(member, mesh, s, "EA")
            self.dofs = mesh.axial_dofs()
            self.size = 2 * mesh.n_elements + 1
            lump = [(2 * n, b.mass) for b, n in zip(member.bodies, mesh.body_nodes)]
        self.cm = (mp * w).astype(ld)
        self.ck = (stiff * w).astype(ld)
        self.lump_dofs = np.array([d for d, _ in lump], dtype=int)
        self.lump_vals = np.array([v for _, v in lump], dtype=ld)

    def _apply(self, S, c, V):
        Ve = V[self.dofs]  # (ne, m, k)
        f = np.matmul(S, Ve) * c[:, :, None]  # (ne, nq, k): strain × EI w at the Gauss points
        c = np.matmul(np.swapaxes(S, 1, 2), f)  # (ne, m, k) element contributions
        out = np.zeros((self.size, V.shape[1]), dtype=np.longdouble)
        ne, m, k = c.shape
        if m == 4:  # Hermite: element e owns rows 2e .. 2e+3 (blocks overlap by one node)
            out[:2 * ne] += c[:, :2].reshape(2 * ne, k)
            out[2:] += c[:, 2:].reshape(2 * ne, k)
        else:  # quadratic: rows 2e, 2e+1, 2e+2
            out[0:-1:2] += c[:, 0]
            out[1::2] += c[:, 1]
            out[2::2] += c[:, 2]
        return out

    def K(self, V):
        return self._apply(self.B, self.ck, V)

    def M(self, V):
        out = self._apply(self.N, self.cm, V)
        if self.lump_dofs.size:
            np.add.at(out, self.lump_dofs, self.lump_vals[:, None] * V[self.lump_dofs])
        return out


def solve_modes(K, M, n: int, fixed: tuple, rigid: np.ndarray | None, op: Operator | None = None):
    """The ``n`` lowest elastic modes of K v = ω² M v (K, M sparse).

    ``fixed``: dofs held at 0 (clamped root).  ``rigid`` (free-free): the exact rigid-body modes.

    1. shift-invert Lanczos (scipy.sparse.linalg.eigsh about a negative shift σ: K − σM is regular
       even with rigid modes) for n + rigid + guard modes;
    2. with ``op`` (extended-precision K v, M v): a few steps of subspace inverse iteration whose
       solves are refined by residuals in long double.  Double-precision eigensolvers lose
       ~eps·λ_max/λ_n (the assembled K cancels: ~1e-7 at 1000 elements), the refined ones keep
       ~1e-12;
    3. rigid content removed by M-orthogonal projection, and a Rayleigh–Ritz step in the span,
       so VᵀMV = I and VᵀKV = diag(ω²) to round-off, every mode M-orthogonal to the rigid modes.

    Returns (ω² (n,), V (N, n)).
    """
    import scipy.linalg
    import scipy.sparse.linalg

    N = K.shape[0]
    free = np.setdiff1d(np.arange(N), np.array(fixed, dtype=int))
    Kf, Mf = K[free][:, free].tocsc(), M[free][:, free].tocsc()
    nr = 0 if rigid is None else rigid.shape[1]
    if n + nr > free.size - 2:
        raise OptionError(f"{n} modes asked of a mesh with {free.size - nr} elastic dofs: use a "
                          "finer mesh (more elements) or fewer modes")
    if n == 0:
        return np.zeros(0), np.zeros((N, 0))
    guard = min(max(4, n // 2 + 2), free.size - 2 - n - nr)
    k = n + nr + guard
    sigma = -_shift(Kf, Mf, nr)
    if free.size <= 80:
        lam, V = scipy.linalg.eigh(Kf.toarray(), Mf.toarray())
        lam, V = lam[:k], V[:, :k]
    else:
        lam, V = scipy.sparse.linalg.eigsh(Kf, k=k, M=Mf, sigma=sigma, which="LM", tol=0.0,
                                           ncv=min(free.size, max(2 * k + 1, k + 20)))
        order = np.argsort(lam)
        lam, V = lam[order], V[:, order]

    if op is not None and free.size > 80:
        ld = np.longdouble

        def full(X):
            out = np.zeros((N, X.shape[1]), dtype=ld)
            out[free] = X
            return out

        def Kld(X):
            return op.K(full(X))[free]

        def Mld(X):
            return op.M(full(X))[free]

        lu = scipy.sparse.linalg.splu((Kf - sigma * Mf).tocsc())

        def solve(Bm):  # (K − σM) X = Bm with two refinement steps (residuals in long double)
            X = lu.solve(np.asarray(Bm, dtype=float)).astype(ld)
            for _ in range(2):
                R = Bm - (Kld(X) - sigma * Mld(X))
                X = X + lu.solve(np.asarray(R, dtype=float)).astype(ld)
            return X

        def ritz(Z):
            MZ = Mld(Z)
            scale = 1.0 / np.sqrt(np.einsum("ik,ik->k", Z, MZ))
            Z, MZ = Z * scale[None, :], MZ * scale[None, :]
            A = np.asarray(Z.T @ Kld(Z), dtype=float)
            B = np.asarray(Z.T @ MZ, dtype=float)
            lam, Y = scipy.linalg.eigh(0.5 * (A + A.T), 0.5 * (B + B.T))
            return lam, Z @ Y.astype(ld)

        Vl = V.astype(ld)
        prev = None
        for _ in range(12):
            lam, Vl = ritz(solve(Mld(Vl)))
            if prev is not None and np.max(np.abs(lam[nr:n + nr] - prev[nr:n + nr])
                                           / lam[n + nr - 1]) < 1e-15:
                break
            prev = lam
        Vl = Vl[:, nr:n + nr]
        if rigid is not None:
            R = rigid[free].astype(ld)
            MR = Mld(R)
            C = np.linalg.solve(np.asarray(R.T @ MR, dtype=float), np.eye(nr)).astype(ld)
            Vl = Vl - R @ (C @ (MR.T @ Vl))
        lam, Vl = ritz(Vl)
        V = np.asarray(Vl, dtype=float)
    else:
        V = V[:, nr:n + nr]
        if rigid is not None:
            R = rigid[free]
            MR = Mf @ R
            V = V - R @ np.linalg.solve(R.T @ MR, MR.T @ V)
        A = V.T @ (Kf @ V)
        B = V.T @ (Mf @ V)
        lam, Y = scipy.linalg.eigh(0.5 * (A + A.T), 0.5 * (B + B.T))
        V = V @ Y
    if nr and not np.all(lam > 1e-12 * lam[-1]):
        raise SolverError("a free-free member has more than the rigid-body zero-frequency modes "
                          "(is it one connected beam?); check the sections' stiffnesses")
    out = np.zeros((N, n))
    out[free] = V
    return lam, out


def _shift(K, M, nr: int) -> float:
    """A positive number of the order of the lowest elastic eigenvalues (the shift is −it): the
    median diagonal ratio K_ii/M_ii (~ the element scale EI/(m' h⁴)) divided by ne⁴ (ne ≈ dofs/2
    elements), i.e. ~ EI/(m' L⁴); any positive value is correct, this one converges fast."""
    d = K.diagonal() / M.diagonal()
    n = K.shape[0]
    return float(np.median(d)) / (n / 2.0) ** 4
