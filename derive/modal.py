"""Integration over the beam: field monomials → modal integrals (SPEC §1, §2).

After separation of variables (eq. 19) w1 = ψ(x) q, w2 = φ(x) η, w2' = φ'(x) η and
w_c = −½ ηᵀ C(x) η, every term of the virtual-work density is a product of

    (rigid factor) · x^k · y^m · (weight of the variation) · (field factors)

and its volume integral ∫γ(...)dV is one of a short list of modal integrals. This module holds
that list. The integrals themselves are *numbers*, computed at run time by quadrature
(`flexbeam.structure.modes`): here they are matrix symbols with symbolic sizes n_a, n_b, so that the
generated code works for any number of modes.

Rules (each one is a fact about the centroidal floating frame or the section):
- ∫ y dA = 0 (centroidal axis): odd powers of y vanish.
- ∫γ dV = M_b, ∫γ x dV = 0 (origin at the centroid), ∫γ x² dV = J0.
- ∫γ ψ dV = ∫γ φ dV = 0: the centroid constraint (6)-(7), exact for the free-free modes.
- ∫γ w_c dV = M_b w̄_c: the mean of w_c, written with C̄ = (1/M_b)∫γ C dV (`Cbar`). The free beam's
  kinematics carry w_c − w̄_c (derive.beam.FloatingBeam, effect `relief`), so these terms come in
  pairs that cancel exactly in the body integrals (the frame stays at the deformed centroid) and
  leave C̄ only where w_c is evaluated at a point (loads, positions). Without `relief` both are
  dropped: the paper's model, recorded in `NEGLECTED`.
- Any other monomial has no modal integral here and raises `IntegrationError`: the derivation
  fails loudly instead of silently dropping a term.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

n_a, n_b = sp.symbols("n_a n_b", integer=True, nonnegative=True)
#: number of points of a point set (loads, outputs)
n_p = sp.Symbol("n_p", integer=True, nonnegative=True)


class IntegrationError(ValueError):
    """A field monomial with no rule in the modal-integral catalogue."""


def _vec(name, n):
    return sp.MatrixSymbol(name, n, 1)


# Generalized coordinates and their rates (vectors of symbolic length).
q, qd, qdd = (_vec(s, n_a) for s in ("q", "qd", "qdd"))
eta, etad, etadd = (_vec(s, n_b) for s in ("eta", "etad", "etadd"))
VECTORS = {"q": (q, qd, qdd), "eta": (eta, etad, etadd)}

# Modal integrals (numbers at run time). Rows are stored as 1×n matrix symbols.
Mb, J0 = sp.symbols("Mb J0", positive=True)
Sxpsi = sp.MatrixSymbol("Sxpsi", 1, n_a)
Sxphi = sp.MatrixSymbol("Sxphi", 1, n_b)
Mpsipsi = sp.MatrixSymbol("Mpsipsi", n_a, n_a)
Mpsiphi = sp.MatrixSymbol("Mpsiphi", n_a, n_b)
Mphiphi = sp.MatrixSymbol("Mphiphi", n_b, n_b)
Rphiphi = sp.MatrixSymbol("Rphiphi", n_b, n_b)
G = sp.MatrixSymbol("G", n_b, n_b)
Kpsi = sp.MatrixSymbol("Kpsi", n_a, n_a)
Kphi = sp.MatrixSymbol("Kphi", n_b, n_b)
#: structural damping of the modal coordinates (issue 21): D = β K + diag(2 ζ_k ω_k) (Kelvin–Voigt β
#: and modal ratios ζ_k; zero by default), so that the damping stress does the virtual work −ν̇ᵀ D δν
Dpsi = sp.MatrixSymbol("Dpsi", n_a, n_a)
Dphi = sp.MatrixSymbol("Dphi", n_b, n_b)
#: lumped rigid bodies' rotary inertia (issue 21): Σ J_j φ'(x_j) (a row) and Σ J_j φ'ᵀφ'(x_j)
Jphi = sp.MatrixSymbol("Jphi", 1, n_b)
Jphiphi = sp.MatrixSymbol("Jphiphi", n_b, n_b)
INTEGRALS = (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi)

# Integrals that the centroid constraint sets to zero for the free beam and that are real terms
# for a beam clamped to a hub (derive.beam.HUB): the zeroth and first moments of the mass, the mean
# of the foreshortening, and the hub's own mass and inertia about its centre.
S0 = sp.Symbol("S0", real=True)  # ∫γ x dV
Spsi = sp.MatrixSymbol("Spsi", 1, n_a)  # ∫γ ψ dV
Sphi = sp.MatrixSymbol("Sphi", 1, n_b)  # ∫γ φ dV
Cmean = sp.MatrixSymbol("Cmean", n_b, n_b)  # ∫γ C dV
#: free beam: C̄ = (1/M_b)∫γ C dV, the mass-weighted mean of C(x) (w̄_c = −½ ηᵀ C̄ η); a point-set
#: quantity of the generated point kernels (flexbeam.structure.modes.PointEval.Cbar)
Cbar = sp.MatrixSymbol("Cbar", n_b, n_b)
Mh, Jh = sp.symbols("Mh Jh", nonnegative=True)  # hub mass [kg], hub inertia about its centre [kg m²]
HUB_INTEGRALS = (S0, Spsi, Sphi, Cmean, Mh, Jh)
#: basis → zeroth moment ∫γ b dV (a row), clamped attachment only
ZERO_MOMENT = {"psi": Spsi, "phi": Sphi}

#: modal basis of each field, and the vector it multiplies
FIELD_BASIS = {"w1": ("psi", "q"), "w2": ("phi", "eta"), "w2p": ("dphi", "eta")}
#: (basis, basis, y power) → Gram-type integral ∫γ y^m aᵀ b dV; (a, b) order matters
PAIR = {
    ("psi", "psi", 0): Mpsipsi,
    ("psi", "phi", 0): Mpsiphi,
    ("phi", "psi", 0): Mpsiphi.T,
    ("phi", "phi", 0): Mphiphi,
    ("dphi", "dphi", 2): Rphiphi,
}
#: basis → first moment ∫γ x b dV (a row)
FIRST_MOMENT = {"psi": Sxpsi, "phi": Sxphi}

#: human-readable list of what the catalogue sets to zero and why (goes into the docs)
NEGLECTED = {
    "mean_wc": "∫γ w_c dV = −½ ηᵀ(∫γ C dV)η: mean of the foreshortening, second order; without the "
    "effect `relief` neglected as in the paper (the centroid constraint (6) is imposed on w1, w2 "
    "only); with `relief` the frame keeps the deformed centroid (u1 carries w_c − w̄_c)",
}


@dataclass(frozen=True)
class Factor:
    """One field factor at the material point: w1, w2, w2p (k-th time derivative) or w_c."""

    field: str
    order: int  # time-derivative order 0, 1, 2


def _field_vector(f: Factor):
    basis, vec = FIELD_BASIS[f.field]
    return basis, VECTORS[vec][f.order]


def wc_first_moment(order: int):
    """∫γ x d^k w_c/dt^k dV as a 1×1 matrix expression (w_c = −½ ηᵀ C(x) η)."""
    if order == 0:
        return sp.Rational(-1, 2) * eta.T * G * eta
    if order == 1:
        return -(eta.T * G * etad)
    return -(etad.T * G * etad) - eta.T * G * etadd


def wc_mean(order: int):
    """∫γ d^k w_c/dt^k dV as a 1×1 matrix expression (clamped attachment: a real term)."""
    if order == 0:
        return sp.Rational(-1, 2) * eta.T * Cmean * eta
    if order == 1:
        return -(eta.T * Cmean * etad)
    return -(etad.T * Cmean * etad) - eta.T * Cmean * etadd


def wc_mass_mean(order: int):
    """Free beam: ∫γ d^k w_c/dt^k dV = M_b d^k w̄_c/dt^k with w̄_c = −½ ηᵀ C̄ η (also the integral
    of the uniform field wm = w̄_c itself); summands kept apart, each carrying M_b."""
    if order == 0:
        return sp.Rational(-1, 2) * Mb * (eta.T * Cbar * eta)
    if order == 1:
        return -Mb * (eta.T * Cbar * etad)
    return sp.MatAdd(-Mb * (etad.T * Cbar * etad), -Mb * (eta.T * Cbar * etadd))


def integrate(k: int, m: int, factors: tuple[Factor, ...], weight: str | None, clamped: bool = False):
    """∫γ x^k y^m (weightᵀ) Π factors dV.

    clamped: the attachment of derive.beam.Description — False for the free beam at its centroid
    (the zeroth moments vanish, the mean of w_c is neglected), True for a beam clamped to a hub
    (they are the integrals S0, Spsi, Sphi, Cmean).

    weight: None for a rigid row (result 1×1, or a scalar for no fields), or the basis of the
    variation ('psi' for δw1, 'phi' for δw2, 'dphi' for δw2', 'C' for δw_c = −ηᵀC δη), in which
    case the result is a column vector for the q or η row.
    Returns a SymPy expression, or 0.
    """
    if m % 2:
        return 0  # ∫ y dA = 0
    key = (k, m, tuple((f.field, f.order) for f in factors), weight)
    # -- the mean of the foreshortening wm = w̄_c (free beam): uniform along the beam -------------
    wm = [f for f in factors if f.field == "wm"]
    if weight == "Cbar" or wm:
        if clamped or m or len(factors) > (0 if weight else 1) or (weight and weight != "Cbar"):
            raise IntegrationError(f"no modal integral for {key}: w̄_c beyond first order")
        if k == 1:
            return 0  # ∫γ x dV = 0 (centroid)
        if k:
            raise IntegrationError(f"no modal integral for {key}")
        if weight:  # ∫γ (−ηᵀ C̄ δη) dV → row η: −M_b C̄ η
            return -Mb * (Cbar * eta)
        return wc_mass_mean(wm[0].order)
    wc = [f for f in factors if f.field == "wc"]
    modal = [f for f in factors if f.field != "wc"]

    # -- foreshortening: w_c and δw_c carry their own integral G = ∫γ x C dV -----------------
    if weight == "C" or wc:
        if (weight == "C" and (wc or modal)) or (wc and (modal or len(wc) > 1 or weight)) or m:
            raise IntegrationError(f"no modal integral for {key}: w_c beyond first order")
        if k == 0 and not clamped:
            # mean of w_c, M_b w̄_c by definition of C̄ (kept with `relief`, else NEGLECTED['mean_wc'])
            return -Mb * (Cbar * eta) if weight == "C" else wc_mass_mean(wc[0].order)
        if k > 1:
            raise IntegrationError(f"no modal integral for {key}")
        if weight == "C":  # ∫γ x^k (−ηᵀ C δη) dV → row η: −G η (k = 1), −Cmean η (k = 0)
            return -((G if k else Cmean) * eta)
        return wc_first_moment(wc[0].order) if k else wc_mean(wc[0].order)

    bases = ([weight] if weight else []) + [FIELD_BASIS[f.field][0] for f in modal]
    if len(bases) == 0:
        if m:
            raise IntegrationError(f"no modal integral for {key}")
        return {0: Mb, 1: S0 if clamped else 0, 2: J0}.get(k) if k <= 2 else _fail(key)
    if len(bases) == 1:
        if m or k > 1:
            _fail(key)
        if k == 0 and not clamped:
            return 0  # centroid constraint: ∫γ ψ dV = ∫γ φ dV = 0
        row = (ZERO_MOMENT if k == 0 else FIRST_MOMENT).get(bases[0])
        if row is None:
            _fail(key)
        if weight:
            return row.T  # column for the q or η row
        return row * _field_vector(modal[0])[1]
    if len(bases) == 2 and k == 0:
        mat = PAIR.get((bases[0], bases[1], m))
        if mat is None:
            _fail(key)
        if weight:
            return mat * _field_vector(modal[0])[1]
        v1 = _field_vector(modal[0])[1]
        v2 = _field_vector(modal[1])[1]
        return v1.T * mat * v2
    _fail(key)


def _fail(key):
    raise IntegrationError(f"no modal integral for x^k y^m fields weight = {key}")


# -- strain energy: ∫ E F ψ'ᵀψ' dx = Kψ, ∫ E I φ''ᵀφ'' dx = Kφ -----------------------------------
STRAIN_PAIR = {("w1x", 0): (Kpsi, "q"), ("w2xx", 2): (Kphi, "eta")}
#: the damping matrix of each stiffness integral: the Kelvin–Voigt stress E β ε̇ integrates with the
#: same strain pair to β K; the modal ratios add diag(2 ζ ω) in the same modal coordinates
DAMPING_OF = {Kpsi: Dpsi, Kphi: Dphi}


# -- point sets: fields evaluated at material points x_j (loads, outputs) --------------------------
#: x_j (np×1), ψ(x_j) (np×na), φ(x_j) (np×nb); body components of the point forces b_x, b_y (np×1)
xP = sp.MatrixSymbol("xP", n_p, 1)
psiP = sp.MatrixSymbol("psiP", n_p, n_a)
phiP = sp.MatrixSymbol("phiP", n_p, n_b)
bx = sp.MatrixSymbol("bx", n_p, 1)
by = sp.MatrixSymbol("by", n_p, 1)
#: Σ_j b_x,j C(x_j) and Σ_j b_y,j C(x_j) (nb×nb), contracted by the generated code
Cbx = sp.MatrixSymbol("Cbx", n_b, n_b)
Cby = sp.MatrixSymbol("Cby", n_b, n_b)
ones = sp.MatrixSymbol("onesP", n_p, 1)
#: relief (free beam): the totals Σ_j b_x,j, Σ_j b_y,j of a point set and the scalar ηᵀ C̄ η, computed
#: by the generated point kernels (C̄ multiplies the total load: w̄_c is the same at every point)
sum_bx, sum_by = sp.symbols("sum_bx sum_by", real=True)
etaCbar_eta = sp.Symbol("etaCbar_eta", real=True)
#: point moments: φ'(x_j) (np×nb) and the moments m_j (np×1) [N m], positive counter-clockwise
dphiP = sp.MatrixSymbol("dphiP", n_p, n_b)
mP = sp.MatrixSymbol("m", n_p, 1)
