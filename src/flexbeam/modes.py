"""Beam data, assumed modes and modal integrals of the free-free beam (NumPy/SciPy only).

Conventions (SPEC §1, §3; docs/ARCHITECTURE.md "Modal integrals")
------------------------------------------------------------------
* Units: SI throughout -- lengths in m, masses in kg, areas in m², second moments in m⁴, Young's
  modulus in Pa, frequencies in rad/s.  Modal coordinates q, η therefore carry units of
  m·kg^½ (because the modes are mass-normalised, see below).
* Body coordinate: x ∈ [−L/2, L/2], measured from the centroid of the undeformed beam;
  x̄ = x + L/2 ∈ [0, L] is measured from the LEFT end.
* Axial modes: ψ_i(x) = c_a cos(iπ x̄/L), i = 1..n_a, c_a = sqrt(2/M_b).
* Bending modes: the free-free modes of SPEC eq. (21),
  φ_i ∝ ½(cosh k_i x̄ + cos k_i x̄) + (λ_i/2)(sinh k_i x̄ + sin k_i x̄), k_i = β_i/L,
  β_i the i-th positive root of cos β cosh β = 1.
* Normalisation: BOTH families are mass-normalised, ∫γ ψ_i² dV = 1 and ∫γ φ_i² dV = 1
  (γ = M_b/(L F), dV = F dx), hence Mψψ = Mφφ = I, Kψ = diag(ω_a,i²), Kφ = diag(ω_b,i²).
* Sign: φ_i(+L/2) > 0 (right end positive); then |φ_i(±L/2)| = 2/sqrt(M_b).  ψ_i keeps the sign of
  the printed formula, ψ_i(−L/2) = +sqrt(2/M_b).
* Foreshortening kernel: C(x) = ∫_{−L/2}^{x} φ'ᵀ(ξ) φ'(ξ) dξ.  The lower limit "0" of the paper's
  ∫₀ˣ is x̄ = 0, i.e. the LEFT END x = −L/2 (not the centre), so C(−L/2) = 0 and
  C(L/2) = ∫ φ'ᵀφ' dx = Rφφ/(γ I).

Numerics
--------
The printed form of (21) cancels catastrophically: cosh and λ sinh are both ~e^β/2 (2e26 at
mode 19) while their difference is O(1).  Here φ is evaluated in the equivalent form symmetric
about the beam centre (z = k x, b = β/2):

    symmetric modes (i odd):      φ ∝ cos z / cos b + cosh z / cosh b
    antisymmetric modes (i even): φ ∝ sin z / sin b + sinh z / sinh b

with the hyperbolic ratios written as e^{|z|−b}·(1 ± e^{−2|z|})/(1 ± e^{−2b}) -- no large numbers
are formed, for any number of modes.  These forms have the end value 2 and ∫φ² dx = L, so the
mass-normalised mode is that function divided by sqrt(M_b).  The roots are found from
cos β = sech β (no overflow, well conditioned).  :func:`printed_bending_modes` keeps the literal
printed formula for demonstrating the trap.

Modal integrals use composite Gauss–Legendre quadrature (16 points per panel, the number of panels
growing with the highest wavenumber); C(x) at the quadrature nodes is integrated with a nested
Gauss rule on [panel start, node], so G and Cmean follow their definitions (the closed form
G = ∫ T̂ φ'ᵀφ' dx, T̂ = γF(L²/4 − x²)/2, is left to the tests as an independent check).
Converged to ~1e-14 relative for 60 modes of either family.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

from flexbeam.errors import OptionError, ParameterError

__all__ = [
    "Beam",
    "ModalIntegrals",
    "PointEval",
    "MAX_MODES",
    "bending_roots",
    "axial_modes",
    "bending_modes",
    "printed_bending_modes",
    "first_bending_frequency",
    "bending_frequencies",
    "axial_frequencies",
    "modal_integrals",
    "point_eval",
]

#: Largest number of axial or bending modes accepted by :func:`modal_integrals`/:func:`point_eval`.
MAX_MODES = 60

_GAUSS_POINTS = 16  # Gauss–Legendre points per panel
_X_TOL = 1e-9  # relative tolerance (× L) for points just outside [−L/2, L/2]


# --------------------------------------------------------------------------------------------
# Beam
# --------------------------------------------------------------------------------------------
_UNITS = {
    "length": "m",
    "mass": "kg",
    "area": "m^2",
    "inertia": "m^4",
    "youngs_modulus": "Pa",
}


@dataclass(frozen=True)
class Beam:
    """Uniform slender beam (SI units). Defaults are the paper's beam (SPEC §6)."""

    length: float = 200.0  #: L [m]
    mass: float = 600.0  #: M_b [kg]
    area: float = 1.0  #: section area F [m^2]
    inertia: float = 1.0 / 12.0  #: section second moment I [m^4]
    youngs_modulus: float = 181.72e6  #: E [Pa]

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            unit = _UNITS[f.name]
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if ok:
                value_f = float(value)
                ok = math.isfinite(value_f) and value_f > 0.0
            if not ok:
                raise ParameterError(
                    f"beam.{f.name} = {value!r} {unit} is not physical: "
                    f"it must be a finite number > 0"
                )
            object.__setattr__(self, f.name, value_f)

    @classmethod
    def paper(cls) -> "Beam":
        """The beam of Zhao & Wu (2014): L = 200 m, M_b = 600 kg, 1 m × 1 m, E = 181.72 MPa."""
        return cls()

    @property
    def density(self) -> float:
        """γ = M_b / (L F) [kg/m^3]."""
        return self.mass / (self.length * self.area)

    @property
    def EI(self) -> float:
        """Bending stiffness E I [N m^2]."""
        return self.youngs_modulus * self.inertia

    @property
    def EA(self) -> float:
        """Axial stiffness E F [N]."""
        return self.youngs_modulus * self.area

    @property
    def J_s(self) -> float:
        """Moment of inertia of the rigid beam about its centroid, M_b L^2 / 12 [kg m^2]."""
        return self.mass * self.length**2 / 12.0


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------
def _check_beam(beam) -> Beam:
    if not isinstance(beam, Beam):
        raise ParameterError(f"beam must be a flexbeam.modes.Beam, got {type(beam).__name__}")
    return beam


def _check_count(name: str, n, maximum: int | None = MAX_MODES) -> int:
    if isinstance(n, bool) or not isinstance(n, numbers.Integral):
        raise OptionError(f"{name} = {n!r} is not allowed: it must be an integer"
                          + (f" in 0..{maximum}" if maximum is not None else " >= 0"))
    n = int(n)
    if n < 0 or (maximum is not None and n > maximum):
        allowed = f"0..{maximum}" if maximum is not None else ">= 0"
        raise OptionError(f"{name} = {n} is not allowed: it must be an integer in {allowed}")
    return n


def _check_deriv(deriv) -> int:
    if isinstance(deriv, bool) or not isinstance(deriv, numbers.Integral) or deriv not in (0, 1, 2):
        raise OptionError(f"deriv = {deriv!r} is not allowed: it must be 0, 1 or 2")
    return int(deriv)


def _check_x(beam: Beam, x, what: str = "x") -> np.ndarray:
    try:
        xa = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{what} = {x!r} is not an array of positions in m") from None
    if xa.ndim == 0:
        xa = xa.reshape(1)
    if xa.ndim != 1:
        raise ParameterError(f"{what} must be a scalar or a 1-D array of positions, "
                             f"got shape {xa.shape}")
    half = 0.5 * beam.length
    tol = _X_TOL * beam.length
    bad = ~np.isfinite(xa) | (np.abs(xa) > half + tol)
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        raise ParameterError(
            f"{what}[{j}] = {float(xa[j])!r} m is not on the beam: material points must lie in "
            f"[-L/2, L/2] = [{-half!r}, {half!r}] m"
        )
    return np.clip(xa, -half, half)


# --------------------------------------------------------------------------------------------
# roots and frequencies
# --------------------------------------------------------------------------------------------
def _root_equation(beta: float) -> float:
    # cos β cosh β = 1  <=>  cos β − sech β = 0 ; sech computed without overflow
    return math.cos(beta) - 2.0 * math.exp(-beta) / (1.0 + math.exp(-2.0 * beta))


@functools.lru_cache(maxsize=None)
def _root(i: int) -> float:
    centre = (i + 0.5) * math.pi
    from scipy.optimize import brentq  # here, not at import: scipy.optimize costs ~0.3 s to import

    return brentq(_root_equation, centre - 0.25 * math.pi, centre + 0.25 * math.pi,
                  xtol=1e-15, rtol=4.0 * np.finfo(float).eps, maxiter=200)


def bending_roots(n: int) -> np.ndarray:
    """First ``n`` positive roots β_i of cos β cosh β = 1 (4.7300408, 7.8532046, 10.9956078, ...).

    Each root is bracketed in (i + 1/2)π ± π/4 and solved by Brent's method on
    cos β − sech β = 0 (relative accuracy ~1e-16).  Returns a new float array of shape (n,).
    """
    n = _check_count("n", n, maximum=None)
    return np.array([_root(i) for i in range(1, n + 1)], dtype=float)


def bending_frequencies(beam: Beam, n: int) -> np.ndarray:
    """Free-free bending frequencies ω_i = (β_i/L)^2 sqrt(EI/(γF)) [rad/s], shape (n,)."""
    beam = _check_beam(beam)
    beta = bending_roots(n)
    return (beta / beam.length) ** 2 * math.sqrt(beam.EI / (beam.density * beam.area))


def first_bending_frequency(beam: Beam) -> float:
    """ω_1 = (β_1/L)^2 sqrt(EI/(γF)); 1.25667 rad/s for the paper's beam (the critical spin rate)."""
    return float(bending_frequencies(beam, 1)[0])


def axial_frequencies(beam: Beam, n: int) -> np.ndarray:
    """Free-free axial frequencies ω_i = (iπ/L) sqrt(E/γ) [rad/s], shape (n,)."""
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    i = np.arange(1, n + 1, dtype=float)
    return i * math.pi / beam.length * math.sqrt(beam.youngs_modulus / beam.density)


# --------------------------------------------------------------------------------------------
# mode shapes
# --------------------------------------------------------------------------------------------
def axial_modes(beam: Beam, n: int, x, deriv: int = 0) -> np.ndarray:
    """Mass-normalised axial modes ψ_i = sqrt(2/M_b) cos(iπ x̄/L) (or their x-derivatives).

    ``x`` in [−L/2, L/2] (scalar or 1-D); returns shape (len(x), n).
    """
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    deriv = _check_deriv(deriv)
    x = _check_x(beam, x)
    L = beam.length
    c = math.sqrt(2.0 / beam.mass)
    k = np.arange(1, n + 1, dtype=float) * math.pi / L
    arg = np.outer(x + 0.5 * L, k)
    if deriv == 0:
        return c * np.cos(arg)
    if deriv == 1:
        return -c * k * np.sin(arg)
    return -c * k**2 * np.cos(arg)


def _mode_symmetry(beta: np.ndarray) -> np.ndarray:
    """True where mode is symmetric about the centre (tan(β/2) = −tanh(β/2)); i odd."""
    b = 0.5 * beta
    t, th = np.tan(b), np.tanh(b)
    return np.abs(t + th) < np.abs(t - th)


def bending_modes(beam: Beam, n: int, x, deriv: int = 0) -> np.ndarray:
    """Mass-normalised free-free bending modes φ_i (``deriv`` = 0, 1, 2 for φ, φ', φ'').

    Numerically stable for any number of modes (centre-symmetric exponential form, see the module
    docstring). Sign: φ_i(+L/2) > 0.  ``x`` in [−L/2, L/2]; returns shape (len(x), n).
    """
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    deriv = _check_deriv(deriv)
    x = _check_x(beam, x)
    L = beam.length
    beta = bending_roots(n)
    k = beta / L
    b = 0.5 * beta  # (n,)
    sym = _mode_symmetry(beta)  # (n,)
    z = np.outer(x, k)  # (np, n), |z| <= b
    az = np.abs(z)
    sgn = np.sign(z)
    growth = np.exp(az - b)  # e^{|z|-b} <= 1
    e2z = np.exp(-2.0 * az)
    e2b = np.exp(-2.0 * b)
    cosh_part = growth * (1.0 + e2z)  # 2 cosh z e^{-b}
    sinh_part = sgn * growth * (-np.expm1(-2.0 * az))  # 2 sinh z e^{-b}
    ch_den = 1.0 + e2b  # 2 cosh b e^{-b}
    sh_den = -np.expm1(-2.0 * b)  # 2 sinh b e^{-b}
    cb, sb = np.cos(b), np.sin(b)
    cz, sz = np.cos(z), np.sin(z)

    if deriv == 0:
        f_sym = cz / cb + cosh_part / ch_den
        f_anti = sz / sb + sinh_part / sh_den
    elif deriv == 1:
        f_sym = -sz / cb + sinh_part / ch_den
        f_anti = cz / sb + cosh_part / sh_den
    else:
        f_sym = -cz / cb + cosh_part / ch_den
        f_anti = -sz / sb + sinh_part / sh_den
    out = np.where(sym, f_sym, f_anti)
    return out * (k**deriv / math.sqrt(beam.mass))


def printed_bending_modes(beam: Beam, n: int, x, normalise: bool = False) -> np.ndarray:
    """The bending modes evaluated LITERALLY as printed in the paper (eq. 21) -- numerically unsafe.

    φ_i = ½(cosh k x̄ + cos k x̄) + (λ_i/2)(sinh k x̄ + sin k x̄),
    λ_i = −(cosh β − cos β)/(sinh β − sin β), x̄ = x + L/2.  In double precision this loses all
    accuracy from about mode 12 on (cancellation of numbers ~e^β).  With ``normalise=True`` the
    exact constant (−1)^{i+1}·2/sqrt(M_b) is applied, so that in exact arithmetic the result equals
    :func:`bending_modes`.  Only for demonstrating the trap; use :func:`bending_modes`.
    """
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    x = _check_x(beam, x)
    L = beam.length
    beta = bending_roots(n)
    k = beta / L
    lam = -(np.cosh(beta) - np.cos(beta)) / (np.sinh(beta) - np.sin(beta))
    kx = np.outer(x + 0.5 * L, k)
    phi = 0.5 * (np.cosh(kx) + np.cos(kx)) + 0.5 * lam * (np.sinh(kx) + np.sin(kx))
    if normalise:
        sign = np.where(np.arange(1, n + 1) % 2 == 1, 1.0, -1.0)
        phi = phi * (sign * 2.0 / math.sqrt(beam.mass))
    return phi


# --------------------------------------------------------------------------------------------
# quadrature
# --------------------------------------------------------------------------------------------
def _default_panels(beam: Beam, n_axial: int, n_bending: int) -> int:
    # highest wavenumber × L over both families; <= 6 rad of the mode (12 of a product) per panel.
    # 16-point panels reach 1e-14 at ~12 rad per mode (measured), so this keeps a margin of ~2.
    omega = max(n_axial * math.pi, (n_bending + 0.5) * math.pi if n_bending else 0.0)
    return 8 + math.ceil(omega / 6.0)


@functools.lru_cache(maxsize=None)
def _legendre(points: int):
    """Gauss–Legendre nodes and weights on [-1, 1] (computed once per point count)."""
    t, w = np.polynomial.legendre.leggauss(points)
    t.flags.writeable = False
    w.flags.writeable = False
    return t, w


def _gauss_rule(a: float, b: float, panels: int, points: int = _GAUSS_POINTS):
    """Composite Gauss–Legendre rule on [a, b] with equal panels.

    Returns (edges (panels+1,), nodes (panels, points), weights (panels, points)).
    """
    t, w = _legendre(points)
    edges = np.linspace(a, b, panels + 1)
    h = np.diff(edges)[:, None]
    nodes = edges[:-1, None] + 0.5 * h * (1.0 + t[None, :])
    weights = 0.5 * h * w[None, :]
    return edges, nodes, weights


def _nested_rule(edges: np.ndarray, nodes: np.ndarray, weights: np.ndarray,
                 points: int = _GAUSS_POINTS):
    """Quadrature for the running integral ∫_{a}^{x_q} f(ξ) dξ at every node x_q of a panel rule.

    ∫_a^{x_q} f = Σ_{earlier panels} (panel rule) + ∫_{panel start}^{x_q} f (its own ``points``-
    point Gauss rule).  Returns the extra points Y_sub (panels, p, points) and a function
    ``weights_for(v)`` giving (W_main (panels, p), W_sub (panels, p, points)) such that

        Σ_q v_q ∫_a^{x_q} f  ≈  Σ W_main f(nodes) + Σ W_sub f(Y_sub).
    """
    t, w = np.polynomial.legendre.leggauss(points)
    starts = edges[:-1, None]
    d = nodes - starts  # partial lengths (panels, p)
    y_sub = starts[:, :, None] + 0.5 * d[:, :, None] * (1.0 + t[None, None, :])

    def weights_for(v: np.ndarray):
        panel_sum = v.sum(axis=1)  # V_p
        later = np.cumsum(panel_sum[::-1])[::-1] - panel_sum  # Σ_{p' > p} V_p'
        w_main = weights * later[:, None]
        w_sub = (v * 0.5 * d)[:, :, None] * w[None, None, :]
        return w_main, w_sub

    return y_sub, weights_for


def _sym(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + a.T)


def _gram(a: np.ndarray, w: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Σ_q w_q a_qᵀ b_q  (a: (nq, m), b: (nq, n))."""
    if b is None:
        return _sym((a * w[:, None]).T @ a)
    return (a * w[:, None]).T @ b


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)  # own copy
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------------
# modal integrals
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ModalIntegrals:
    """Modal integrals of SPEC §2 for mass-normalised modes (read-only float64 arrays, SI units).

    ``G`` and ``Cmean`` use C(x) = ∫_{−L/2}^{x} φ'ᵀφ' dξ (lower limit at the LEFT end).
    """

    L: float  #: beam length [m]
    Mb: float  #: beam mass [kg]
    J0: float  #: ∫γ x² dV [kg m²]
    Sxpsi: np.ndarray  #: (na,)  ∫γ x ψ dV
    Sxphi: np.ndarray  #: (nb,)  ∫γ x φ dV (≈ 0 for exact free-free modes)
    Mpsipsi: np.ndarray  #: (na,na) ∫γ ψᵀψ dV (= I)
    Mphiphi: np.ndarray  #: (nb,nb) ∫γ φᵀφ dV (= I)
    Rphiphi: np.ndarray  #: (nb,nb) γ I ∫ φ'ᵀφ' dx (rotary inertia)
    Mpsiphi: np.ndarray  #: (na,nb) ∫γ ψᵀφ dV
    G: np.ndarray  #: (nb,nb) ∫γ x C(x) dV (dynamic stiffening)
    Kpsi: np.ndarray  #: (na,na) ∫ E F ψ'ᵀψ' dx
    Kphi: np.ndarray  #: (nb,nb) ∫ E I φ''ᵀφ'' dx
    Cmean: np.ndarray  #: (nb,nb) ∫γ C(x) dV (diagnostic: mean of w_c)
    n_axial: int
    n_bending: int


def modal_integrals(beam: Beam, n_axial: int, n_bending: int, n_quad: int | None = None
                    ) -> ModalIntegrals:
    """Modal integrals for ``n_axial`` axial and ``n_bending`` bending modes (each 0..60).

    Composite Gauss–Legendre quadrature with ``n_quad`` panels of 16 points (default: grows with
    the highest mode number, converged to ~1e-14 relative).  Results are cached per
    (beam, n_axial, n_bending, n_quad); the returned object and its arrays are immutable.
    """
    beam = _check_beam(beam)
    na = _check_count("n_axial", n_axial)
    nb = _check_count("n_bending", n_bending)
    if n_quad is not None:
        n_quad = _check_count("n_quad", n_quad, maximum=None)
        if n_quad < 1:
            raise OptionError(f"n_quad = {n_quad} is not allowed: it must be an integer >= 1 "
                              "(number of quadrature panels) or None")
    return _modal_integrals(beam, na, nb, n_quad)


@functools.lru_cache(maxsize=128)
def _modal_integrals(beam: Beam, na: int, nb: int, n_quad: int | None) -> ModalIntegrals:
    L = beam.length
    gam = beam.density
    F = beam.area
    panels = n_quad if n_quad is not None else _default_panels(beam, na, nb)
    edges, nodes2, weights2 = _gauss_rule(-0.5 * L, 0.5 * L, panels)
    x, w = nodes2.ravel(), weights2.ravel()

    psi = axial_modes(beam, na, x)
    dpsi = axial_modes(beam, na, x, deriv=1)
    phi = bending_modes(beam, nb, x)
    dphi = bending_modes(beam, nb, x, deriv=1)
    ddphi = bending_modes(beam, nb, x, deriv=2)

    J0 = float(np.sum(w * gam * F * x**2))
    Sxpsi = (gam * F * w * x) @ psi
    Sxphi = (gam * F * w * x) @ phi
    Mpsipsi = _gram(psi, gam * F * w)
    Mphiphi = _gram(phi, gam * F * w)
    Rphiphi = _gram(dphi, gam * beam.inertia * w)
    Mpsiphi = _gram(psi, gam * F * w, phi)
    Kpsi = _gram(dpsi, beam.EA * w)
    Kphi = _gram(ddphi, beam.EI * w)

    # G = Σ_q (γ F x_q w_q) C(x_q),  Cmean = Σ_q (γ F w_q) C(x_q),
    # with C(x_q) = ∫_{-L/2}^{x_q} φ'ᵀφ' dξ by the nested Gauss rule (definition, not T̂).
    y_sub, weights_for = _nested_rule(edges, nodes2, weights2)
    dphi_sub = bending_modes(beam, nb, y_sub.ravel(), deriv=1)
    dphi_all = np.concatenate([dphi, dphi_sub])
    G, Cmean = (
        _gram(dphi_all, np.concatenate([wm.ravel(), ws.ravel()]))
        for wm, ws in (weights_for(gam * F * nodes2 * weights2), weights_for(gam * F * weights2))
    )

    return ModalIntegrals(
        L=float(L), Mb=float(beam.mass), J0=J0,
        Sxpsi=_readonly(Sxpsi), Sxphi=_readonly(Sxphi),
        Mpsipsi=_readonly(Mpsipsi.reshape(na, na)), Mphiphi=_readonly(Mphiphi.reshape(nb, nb)),
        Rphiphi=_readonly(Rphiphi.reshape(nb, nb)), Mpsiphi=_readonly(Mpsiphi.reshape(na, nb)),
        G=_readonly(G.reshape(nb, nb)), Kpsi=_readonly(Kpsi.reshape(na, na)),
        Kphi=_readonly(Kphi.reshape(nb, nb)), Cmean=_readonly(Cmean.reshape(nb, nb)),
        n_axial=na, n_bending=nb,
    )


# --------------------------------------------------------------------------------------------
# point evaluation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PointEval:
    """Mode values at material points x_j (read-only arrays)."""

    x: np.ndarray  #: (np,) positions [m]
    psi: np.ndarray  #: (np, na) ψ(x_j)
    phi: np.ndarray  #: (np, nb) φ(x_j)
    dphi: np.ndarray  #: (np, nb) φ'(x_j)
    C: np.ndarray  #: (np, nb, nb) C(x_j) = ∫_{−L/2}^{x_j} φ'ᵀφ' dξ


def _C_at(beam: Beam, nb: int, xs: np.ndarray) -> np.ndarray:
    L = beam.length
    out = np.zeros((xs.size, nb, nb))
    if nb == 0:
        return out
    full = _default_panels(beam, 0, nb)
    for j, xj in enumerate(xs):
        frac = (xj + 0.5 * L) / L
        if frac <= 0.0:
            continue  # C(−L/2) = 0 exactly
        panels = max(1, math.ceil(full * frac))
        _, nodes, weights = _gauss_rule(-0.5 * L, float(xj), panels)
        d = bending_modes(beam, nb, nodes.ravel(), deriv=1)
        out[j] = _gram(d, weights.ravel())
    return out


def point_eval(beam: Beam, xs, n_axial: int, n_bending: int) -> PointEval:
    """ψ, φ, φ' and C at the material points ``xs`` (each in [−L/2, L/2], m)."""
    beam = _check_beam(beam)
    na = _check_count("n_axial", n_axial)
    nb = _check_count("n_bending", n_bending)
    x = _check_x(beam, xs, what="xs")
    return PointEval(
        x=_readonly(x),
        psi=_readonly(axial_modes(beam, na, x)),
        phi=_readonly(bending_modes(beam, nb, x)),
        dphi=_readonly(bending_modes(beam, nb, x, deriv=1)),
        C=_readonly(_C_at(beam, nb, x)),
    )
