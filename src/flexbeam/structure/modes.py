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

Bases (:class:`Basis`)
----------------------
Everything above is the default ``Basis()`` (plain free-free modes); its results are unchanged,
bit for bit.  ``Basis("clamped-free", root=r)``: a beam clamped at x = r to a rigid hub, the frame
is the hub frame, x ∈ [r, r + L], x̄ = x − r; cantilever bending modes (β_i roots of
1 + cos β cosh β = 0, 1.8751, 4.6941, ...; decaying-exponential form, stable for any number of
modes, tip positive) and axial modes sqrt(2/M_b) sin((2i − 1)π x̄/2L); C(x) = ∫_r^x φ'ᵀφ' dξ
(C(r) = 0), moments about the hub centre.  ``Basis(stations=(("moment", x_s), ...))``: free-free
with load-adapted (static-correction) shapes for point moments at the stations, see
:func:`basis_bending_modes`.  :class:`ModalIntegrals` and :class:`PointEval` record their basis.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

from flexbeam.errors import OptionError, ParameterError

__all__ = [
    "Beam",
    "Basis",
    "FAMILIES",
    "cantilever_roots",
    "cantilever_frequencies",
    "clamped_axial_frequencies",
    "clamped_axial_modes",
    "clamped_bending_modes",
    "basis_axial_modes",
    "basis_bending_modes",
    "basis_frequencies",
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
    #: stiffness-proportional (Kelvin–Voigt) damping β [s]: mode k gets ζ_k = β ω_k / 2 (0: undamped)
    damping: float = 0.0
    #: modal damping ratios ζ_1, ζ_2, … of the bending modes (added to β's; missing ones are 0)
    modal_damping: tuple = ()

    def __post_init__(self) -> None:
        _check_damping(self)
        for f in fields(self):
            if f.name not in _UNITS:
                continue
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

    @property
    def is_damped(self) -> bool:
        return self.damping > 0.0 or any(z > 0.0 for z in self.modal_damping)

    def undamped(self) -> "Beam":
        """The same beam without damping (its modes and modal integrals are the same)."""
        return Beam(self.length, self.mass, self.area, self.inertia, self.youngs_modulus)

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



def _check_damping(beam) -> None:
    b = beam.damping
    if isinstance(b, bool) or not isinstance(b, numbers.Real) or not math.isfinite(float(b)) or b < 0.0:
        raise ParameterError(f"beam.damping = {b!r} s is not physical: the Kelvin–Voigt coefficient β must "
                             "be a finite number >= 0 (mode k then has the damping ratio ζ_k = β ω_k / 2; 0: undamped)")
    object.__setattr__(beam, "damping", float(b))
    z = beam.modal_damping
    if isinstance(z, (numbers.Real, str)) or z is None:
        z = (z,) if isinstance(z, numbers.Real) and not isinstance(z, bool) else z
    try:
        zs = tuple(z)
    except TypeError:
        zs = None
    if zs is None or any(isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v))
                         or not 0.0 <= float(v) < 1.0 for v in zs):
        raise ParameterError(f"beam.modal_damping = {beam.modal_damping!r} is not physical: give the damping "
                             "ratios of the bending modes 1, 2, … as a list of numbers in [0, 1), e.g. [0.005, 0.01]")
    object.__setattr__(beam, "modal_damping", tuple(float(v) for v in zs))


def damping_matrix(K, M, beta: float, ratios=()) -> np.ndarray:
    """The structural damping D = β K + M V diag(2 ζ_k ω_k) Vᵀ M in some shapes with stiffness K and
    mass M: the modal ratios ζ_k go to the Ritz modes of (K, M) (V mass-normalised, ascending ω_k);
    = β K + diag(2 ζ_k ω_k) when the shapes are the modes themselves. The one rule for every basis and
    structure (uniform beams, load-adapted shapes, members: flexbeam.structure.integrals)."""
    K, M = np.asarray(K, float), np.asarray(M, float)
    D = beta * K
    n = K.shape[0]
    if n and any(z > 0.0 for z in ratios):
        zeta = np.zeros(n)
        k = min(n, len(ratios))
        zeta[:k] = ratios[:k]
        lam, V = _sym_eig(K, M)
        om = np.sqrt(np.clip(lam, 0.0, None))
        MV = M @ V
        D = D + (MV * (2.0 * zeta * om)) @ MV.T
    return _readonly(0.5 * (D + D.T))


def damping_matrices(beam: "Beam", I: "ModalIntegrals") -> tuple:
    """(Dpsi, Dphi) of the structural damping of ``beam`` in the shapes of ``I`` (:func:`damping_matrix`:
    β K plus the modal ratios of the bending shapes' own Ritz modes; a load-adapted basis damps its Ritz
    modes the same way)."""
    return (damping_matrix(I.Kpsi, I.Mpsipsi, beam.damping),
            damping_matrix(I.Kphi, I.Mphiphi, beam.damping, beam.modal_damping))


def _sym_eig(K, M):
    """Eigenpairs of K v = λ M v (M symmetric positive definite), V mass-normalised, λ ascending."""
    Lc = np.linalg.cholesky(0.5 * (M + M.T))
    Li = np.linalg.inv(Lc)
    A = Li @ (0.5 * (K + K.T)) @ Li.T
    lam, W = np.linalg.eigh(0.5 * (A + A.T))
    return lam, Li.T @ W


# --------------------------------------------------------------------------------------------
# Basis: which assumed shapes (runtime description shared with derive/'s beam description)
# --------------------------------------------------------------------------------------------
#: Mode families of :class:`Basis`.
FAMILIES = ("free-free", "clamped-free")
#: Kinds of load stations a basis can be adapted to.
STATION_KINDS = ("moment",)


@dataclass(frozen=True)
class Basis:
    """The assumed shapes of a model (frozen and hashable: a cache key).

    * ``family = "free-free"`` (default): floating frame at the centroid, body coordinate
      x ∈ [−L/2, L/2]; free-free bending modes and cos axial modes (module docstring).
      ``stations`` (tuple of (kind, x), kind "moment") adds one load-adapted (static-correction)
      shape per station, see :func:`basis_bending_modes`; ``Basis()`` is the plain modal basis.
    * ``family = "clamped-free"``: root clamped to a rigid hub at x = ``root`` (hub radius r, m),
      frame = hub frame, body coordinate x ∈ [r, r + L], x̄ = x − r; cantilever bending modes and
      axial modes sin((2i−1)π x̄/2L) (:func:`clamped_bending_modes`, :func:`clamped_axial_modes`).
      No stations (yet).

    Stations are kept sorted and unique.  Positions are checked against the beam when integrals
    are made (:func:`modal_integrals`), since the basis does not know the beam.
    """

    family: str = "free-free"
    stations: tuple = ()
    root: float = 0.0  #: clamped-free only: hub radius r [m] (x of the root)

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise OptionError(f"basis family {self.family!r} is unknown: choose one of "
                              f"{', '.join(repr(f) for f in FAMILIES)}")
        root = self.root
        if isinstance(root, bool) or not isinstance(root, numbers.Real) or not math.isfinite(root) \
                or root < 0.0:
            raise ParameterError(f"basis root = {root!r} m is not allowed: the hub radius must be a "
                                 "finite number >= 0")
        if self.family == "free-free" and root != 0.0:
            raise OptionError(f"basis root = {root!r} m is only for family 'clamped-free' (the hub "
                              "radius); the free-free frame is at the centroid: leave root at 0")
        object.__setattr__(self, "root", float(root))
        try:
            raw = tuple(self.stations)
        except TypeError:
            raise OptionError(f"basis stations = {self.stations!r} must be a tuple of (kind, x) "
                              "pairs, e.g. (('moment', 0.0),)") from None
        out = set()
        for st in raw:
            ok = isinstance(st, (tuple, list)) and len(st) == 2
            if ok:
                kind, x = st
                ok = isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)
            if not ok:
                raise OptionError(f"basis station {st!r} must be a pair (kind, x) with x a finite "
                                  "position in m, e.g. ('moment', 0.0)")
            if kind not in STATION_KINDS:
                raise OptionError(f"basis station kind {kind!r} is unknown: supported kinds are "
                                  f"{', '.join(repr(k) for k in STATION_KINDS)}")
            out.add((str(kind), float(x) + 0.0))  # + 0.0: -0.0 -> 0.0
        if out and self.family != "free-free":
            raise OptionError(f"load-adapted stations are implemented for the free-free family "
                              f"only, not for {self.family!r}: drop the stations")
        object.__setattr__(self, "stations", tuple(sorted(out, key=lambda t: (t[1], t[0]))))

    @classmethod
    def load_adapted(cls, moment_stations) -> "Basis":
        """Free-free basis with one static-correction shape per point-moment station x [m]."""
        return cls(stations=tuple(("moment", float(x)) for x in moment_stations))

    @property
    def is_default(self) -> bool:
        """True for the plain free-free modal basis ``Basis()``."""
        return self.family == "free-free" and not self.stations

    @property
    def station_positions(self) -> tuple:
        return tuple(x for _, x in self.stations)

    def domain(self, beam: "Beam") -> tuple:
        """Body-coordinate interval of the material points (lo, hi) [m]."""
        if self.family == "clamped-free":
            return self.root, self.root + beam.length
        return -0.5 * beam.length, 0.5 * beam.length

    def describe(self) -> str:
        """Short text, e.g. 'free-free', 'free-free + moment stations at x = 0 m',
        'clamped-free (root at x = 0.5 m)'."""
        if self.family == "clamped-free":
            return f"clamped-free (root at x = {self.root:g} m)"
        if not self.stations:
            return "free-free"
        return ("free-free + load-adapted shapes for moment stations at x = "
                + ", ".join(f"{x:g}" for x in self.station_positions) + " m")

    def to_dict(self) -> dict:
        """JSON-able description (run metadata)."""
        return {"family": self.family, "stations": [list(st) for st in self.stations],
                "root": self.root}


_DEFAULT_BASIS = Basis()


def _check_basis(basis) -> Basis:
    if basis is None:
        return _DEFAULT_BASIS
    if not isinstance(basis, Basis):
        raise OptionError(f"basis must be a flexbeam.structure.modes.Basis or None, got {basis!r}")
    return basis


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------
def _check_beam(beam) -> Beam:
    if not isinstance(beam, Beam):
        raise ParameterError(f"beam must be a flexbeam.structure.modes.Beam, got {type(beam).__name__}")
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


def _check_x(beam: Beam, x, what: str = "x", domain: tuple | None = None) -> np.ndarray:
    try:
        xa = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{what} = {x!r} is not an array of positions in m") from None
    if xa.ndim == 0:
        xa = xa.reshape(1)
    if xa.ndim != 1:
        raise ParameterError(f"{what} must be a scalar or a 1-D array of positions, "
                             f"got shape {xa.shape}")
    tol = _X_TOL * beam.length
    if domain is not None:
        lo, hi = domain
        bad = ~np.isfinite(xa) | (xa < lo - tol) | (xa > hi + tol)
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            raise ParameterError(
                f"{what}[{j}] = {float(xa[j])!r} m is not on the beam: material points of the "
                f"clamped beam must lie in [r, r + L] = [{lo!r}, {hi!r}] m"
            )
        return np.clip(xa, lo, hi)
    half = 0.5 * beam.length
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
# clamped-free family (beam clamped at x = r to a hub; issue 13)
# --------------------------------------------------------------------------------------------
def _cantilever_equation(beta: float) -> float:
    # 1 + cos β cosh β = 0  <=>  cos β + sech β = 0 ; sech computed without overflow
    return math.cos(beta) + 2.0 * math.exp(-beta) / (1.0 + math.exp(-2.0 * beta))


@functools.lru_cache(maxsize=None)
def _cantilever_root(i: int) -> float:
    centre = (i - 0.5) * math.pi
    from scipy.optimize import brentq

    return brentq(_cantilever_equation, centre - 0.25 * math.pi, centre + 0.25 * math.pi,
                  xtol=1e-15, rtol=4.0 * np.finfo(float).eps, maxiter=200)


def cantilever_roots(n: int) -> np.ndarray:
    """First ``n`` positive roots β_i of 1 + cos β cosh β = 0 (1.8751041, 4.6940911, 7.8547574, ...).

    Bracketed in (i − 1/2)π ± π/4, Brent's method on cos β + sech β = 0.  Shape (n,).
    """
    n = _check_count("n", n, maximum=None)
    return np.array([_cantilever_root(i) for i in range(1, n + 1)], dtype=float)


def cantilever_frequencies(beam: Beam, n: int) -> np.ndarray:
    """Clamped-free bending frequencies ω_i = (β_i/L)^2 sqrt(EI/(γF)) [rad/s], shape (n,)."""
    beam = _check_beam(beam)
    beta = cantilever_roots(n)
    return (beta / beam.length) ** 2 * math.sqrt(beam.EI / (beam.density * beam.area))


def clamped_axial_frequencies(beam: Beam, n: int) -> np.ndarray:
    """Clamped-free axial frequencies ω_i = ((2i − 1)π/2L) sqrt(E/γ) [rad/s], shape (n,)."""
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    i = np.arange(1, n + 1, dtype=float)
    return (2.0 * i - 1.0) * math.pi / (2.0 * beam.length) * math.sqrt(beam.youngs_modulus
                                                                     / beam.density)


def _check_root(root) -> float:
    if isinstance(root, bool) or not isinstance(root, numbers.Real) or not math.isfinite(root) \
            or root < 0.0:
        raise ParameterError(f"root = {root!r} m is not allowed: the hub radius must be a finite "
                             "number >= 0")
    return float(root)


def clamped_axial_modes(beam: Beam, n: int, x, deriv: int = 0, root: float = 0.0) -> np.ndarray:
    """Mass-normalised clamped-free axial modes ψ_i = sqrt(2/M_b) sin((2i − 1)π x̄/2L), x̄ = x − r.

    ``x`` in [r, r + L] (``root`` = r); ψ_i(r) = 0, ψ_i'(r + L) = 0.  Shape (len(x), n).
    """
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    deriv = _check_deriv(deriv)
    root = _check_root(root)
    x = _check_x(beam, x, domain=(root, root + beam.length))
    c = math.sqrt(2.0 / beam.mass)
    k = (2.0 * np.arange(1, n + 1, dtype=float) - 1.0) * math.pi / (2.0 * beam.length)
    arg = np.outer(x - root, k)
    if deriv == 0:
        return c * np.sin(arg)
    if deriv == 1:
        return c * k * np.cos(arg)
    return -c * k**2 * np.sin(arg)


def clamped_bending_modes(beam: Beam, n: int, x, deriv: int = 0, root: float = 0.0) -> np.ndarray:
    """Mass-normalised cantilever (clamped at x = r, free at x = r + L) bending modes.

    φ_i ∝ cosh z − cos z − σ_i (sinh z − sin z), z = k_i x̄, x̄ = x − r, k_i = β_i/L,
    σ_i = (cosh β_i + cos β_i)/(sinh β_i + sin β_i), β_i the roots of 1 + cos β cosh β = 0.
    Evaluated STABLY for any number of modes in the decaying-exponential form

        cosh z − σ sinh z = A e^{z} + B e^{−z},   B = (1 + σ)/2 (≈ 1),
        A e^{z} = e^{z−β} (sin β − cos β − e^{−β}) / D,   D = 1 − e^{−2β} + 2 sin β e^{−β},
        σ = (1 + e^{−2β} + 2 cos β e^{−β}) / D,

    (no number larger than ~2 is formed; the printed form cancels e^β/2 against σ e^β/2).
    ∫₀ᴸ (that function)² dx̄ = L, so the mass-normalised mode is it divided by sqrt(M_b).
    Sign: tip positive, φ_i(r + L) > 0 (then φ_i(r + L) = 2/sqrt(M_b)).
    ``deriv`` = 0..3 (the shape and its first three x-derivatives), ``x`` in [r, r + L];
    shape (len(x), n).
    """
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    if isinstance(deriv, bool) or not isinstance(deriv, numbers.Integral) or deriv not in (0, 1, 2, 3):
        raise OptionError(f"deriv = {deriv!r} is not allowed: it must be 0, 1, 2 or 3")
    root = _check_root(root)
    x = _check_x(beam, x, domain=(root, root + beam.length))
    beta = cantilever_roots(n)
    k = beta / beam.length
    eb = np.exp(-beta)
    sb, cb = np.sin(beta), np.cos(beta)
    D = 1.0 - eb * eb + 2.0 * sb * eb
    sigma = (1.0 + eb * eb + 2.0 * cb * eb) / D
    a_coef = (sb - cb - eb) / D  # A e^{z} = a_coef e^{z − β}
    B = 0.5 * (1.0 + sigma)
    # sign so that the tip value is positive: f(β) = A e^β + B e^{−β} − cos β + σ sin β
    tip = a_coef + B * eb - cb + sigma * sb
    sign = np.where(tip > 0.0, 1.0, -1.0)
    z = np.outer(x - root, k)  # 0 <= z <= β
    grow = a_coef * np.exp(z - beta)
    decay = B * np.exp(-z)
    cz, sz = np.cos(z), np.sin(z)
    if deriv == 0:
        f = grow + decay - cz + sigma * sz
    elif deriv == 1:
        f = grow - decay + sz + sigma * cz
    elif deriv == 2:
        f = grow + decay + cz - sigma * sz
    else:
        f = grow - decay - sz - sigma * cz
    return f * (sign * k**deriv / math.sqrt(beam.mass))


# --------------------------------------------------------------------------------------------
# load-adapted (static-correction) shapes of the free-free beam
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=64)
def _station_polys(beam: Beam, xs: float):
    """The static shape s(x) for a unit point moment at x = xs with inertia relief, rigid part
    removed, as two polynomials (x < xs, x >= xs) in x [m per N m].

    Load: the moment M = 1 (virtual work M δw'(xs)) plus the d'Alembert load of the rigid-body
    angular acceleration M/J_s it causes, p(x) = −γF x/J_s (J_s = M_b L²/12): self-equilibrated.
    Bending moment from the free left end, m(x) = −(γF/J_s)(x³/6 − xL²/8 − L³/24) − H(x − xs)
    (m(±L/2) = 0), EI s'' = m; then s + a + b x with ∫γ s dV = ∫γ x s dV = 0.
    """
    P = np.polynomial.Polynomial
    L, EI = beam.length, beam.EI
    gF = beam.density * beam.area
    m_dist = P([L**3 / 24.0, L**2 / 8.0, 0.0, -1.0 / 6.0]) * (gF / beam.J_s)
    left = (m_dist / EI).integ(2)
    right = left - P([-xs, 1.0]) ** 2 / (2.0 * EI)
    lo, hi = -0.5 * L, 0.5 * L

    def integral(k):  # ∫ x^k s dx over the beam
        xk = P([0.0] * k + [1.0])
        a = (xk * left).integ()
        b = (xk * right).integ()
        return (a(xs) - a(lo)) + (b(hi) - b(xs))

    a0 = -integral(0) / L
    b1 = -integral(1) / (L**3 / 12.0)
    rigid = P([a0, b1])
    return left + rigid, right + rigid


def _station_shapes(beam: Beam, stations: tuple, x: np.ndarray, deriv: int) -> np.ndarray:
    out = np.empty((x.size, len(stations)))
    for j, xs in enumerate(stations):
        left, right = _station_polys(beam, xs)
        if deriv:
            left, right = left.deriv(deriv), right.deriv(deriv)
        out[:, j] = np.where(x < xs, left(x), right(x))
    return out


@functools.lru_cache(maxsize=64)
def _ritz(beam: Beam, nb: int, stations: tuple):
    """Rayleigh–Ritz in span{φ_1..φ_m, s_1..s_ns} (m = nb − ns): returns (m, Cproj, scale, V).

    The station shapes enter with their first-m-mode content removed, r_j = (s_j − Σ c_ij φ_i)
    / scale_j (same span, well conditioned); V (nb, nb) solves K v = ω² M v with VᵀMV = I, the
    sign of each column chosen so that the shape is positive at the right end x = +L/2.
    """
    import scipy.linalg

    ns = len(stations)
    m = nb - ns
    gF = beam.density * beam.area
    panels = _default_panels(beam, 0, nb)
    _, nodes2, weights2 = _gauss_rule_breaks(-0.5 * beam.length, 0.5 * beam.length, panels,
                                             stations)
    x, w = nodes2.ravel(), weights2.ravel()
    phi = bending_modes(beam, m, x)
    S = _station_shapes(beam, stations, x, 0)
    Cproj = (phi * (gF * w)[:, None]).T @ S  # (m, ns): the modes are mass-normalised
    R = S - phi @ Cproj
    scale = np.sqrt(np.einsum("qj,q,qj->j", R, gF * w, R))
    if np.any(scale <= 1e-10 * np.sqrt(np.einsum("qj,q,qj->j", S, gF * w, S))):
        raise OptionError(f"the station shapes at x = {stations} m are (nearly) in the span of the "
                          f"first {m} free-free modes: use fewer stations or fewer modes")
    d2 = bending_modes(beam, m, x, deriv=2)
    g = np.hstack([phi, R / scale])
    g2 = np.hstack([d2, (_station_shapes(beam, stations, x, 2) - d2 @ Cproj) / scale])
    Mg = _gram(g, gF * w)
    Kg = _gram(g2, beam.EI * w)
    _, V = scipy.linalg.eigh(Kg, Mg)
    xr = np.array([0.5 * beam.length])
    phi_r = bending_modes(beam, m, xr)
    end = np.hstack([phi_r, (_station_shapes(beam, stations, xr, 0) - phi_r @ Cproj) / scale]) @ V
    V = V * np.where(end[0] < 0.0, -1.0, 1.0)
    for a in (Cproj, scale, V):
        a.setflags(write=False)
    return m, Cproj, scale, V


def _check_stations(beam: Beam, basis: Basis, nb: int) -> None:
    if not basis.stations:
        return
    half = 0.5 * beam.length
    for kind, xs in basis.stations:
        if abs(xs) > half:
            raise ParameterError(f"basis station ({kind!r}, x = {xs!r} m) is not on the beam: "
                                 f"stations must lie in [-L/2, L/2] = [{-half!r}, {half!r}] m")
    ns = len(basis.stations)
    if ns > nb:
        raise OptionError(f"the load-adapted basis has {ns} station shape(s) but n_bending = {nb}: "
                          f"ask for n_bending >= {ns} (each station takes one bending shape)")


def basis_bending_modes(beam: Beam, n: int, x, deriv: int = 0, basis: Basis | None = None
                        ) -> np.ndarray:
    """The ``n`` bending shapes of ``basis`` (or their x-derivatives), shape (len(x), n).

    * plain free-free: :func:`bending_modes`; clamped-free: :func:`clamped_bending_modes`.
    * free-free + stations (load-adapted): the first n − n_s free-free modes and one static
      shape per station (:func:`_station_polys`), turned by a Rayleigh–Ritz solve in their span into
      n mass-orthonormal shapes with diagonal stiffness (Mφφ = I, Kφ = diag(ω²) to quadrature
      accuracy); each positive at x = +L/2.  Every shape satisfies ∫γφ dV = ∫γ x φ dV = 0.
      The curvature (deriv = 2) jumps at the stations.
    """
    basis = _check_basis(basis)
    if basis.family == "clamped-free":
        return clamped_bending_modes(beam, n, x, deriv, root=basis.root)
    if not basis.stations:
        return bending_modes(beam, n, x, deriv)
    beam = _check_beam(beam)
    n = _check_count("n", n, maximum=None)
    deriv = _check_deriv(deriv)
    _check_stations(beam, basis, n)
    x = _check_x(beam, x)
    stations = basis.station_positions
    m, Cproj, scale, V = _ritz(beam, n, stations)
    phi = bending_modes(beam, m, x, deriv)
    g = np.hstack([phi, (_station_shapes(beam, stations, x, deriv) - phi @ Cproj) / scale])
    return g @ V


def basis_axial_modes(beam: Beam, n: int, x, deriv: int = 0, basis: Basis | None = None
                      ) -> np.ndarray:
    """The ``n`` axial shapes of ``basis``: :func:`axial_modes` (free-free, with or without
    stations) or :func:`clamped_axial_modes`; shape (len(x), n)."""
    basis = _check_basis(basis)
    if basis.family == "clamped-free":
        return clamped_axial_modes(beam, n, x, deriv, root=basis.root)
    return axial_modes(beam, n, x, deriv)


def basis_frequencies(beam: Beam, n_axial: int, n_bending: int, basis: Basis | None = None) -> dict:
    """Non-rotating frequencies [rad/s] of the shapes of ``basis``: {"axial": (na,), "bending": (nb,)}.

    Load-adapted bending shapes: the Rayleigh–Ritz frequencies sqrt(diag Kφ) (the first ones close
    to the free-free ω_i, the station shapes adding higher ones).
    """
    basis = _check_basis(basis)
    if basis.family == "clamped-free":
        return {"axial": clamped_axial_frequencies(beam, n_axial),
                "bending": cantilever_frequencies(beam, n_bending)}
    out = {"axial": axial_frequencies(beam, n_axial), "bending": bending_frequencies(beam, n_bending)}
    if basis.stations:
        I = modal_integrals(beam, n_axial, n_bending, basis=basis)
        out["bending"] = np.sqrt(np.diag(I.Kphi) / np.diag(I.Mphiphi))
    return out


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


def _gauss_rule_breaks(a: float, b: float, panels: int, breaks=()):
    """Composite Gauss–Legendre rule on [a, b] with panel edges at the ``breaks`` inside (a, b).

    Without breaks inside, exactly :func:`_gauss_rule`.  Otherwise each sub-interval gets a share
    of ``panels`` proportional to its length (at least one); same returns as :func:`_gauss_rule`.
    """
    cuts = sorted({float(v) for v in breaks if a < v < b})
    if not cuts:
        return _gauss_rule(a, b, panels)
    pts = [a] + cuts + [b]
    t, w = _legendre(_GAUSS_POINTS)
    parts = []
    for lo, hi in zip(pts[:-1], pts[1:]):
        k = max(1, math.ceil(panels * (hi - lo) / (b - a)))
        parts.append(np.linspace(lo, hi, k + 1)[:-1])
    edges = np.concatenate(parts + [np.array([b])])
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

    ``G`` and ``Cmean`` use C(x) = ∫_{lo}^{x} φ'ᵀφ' dξ with lo the LEFT end x = −L/2 (free-free)
    or the root x = r (clamped-free, C(r) = 0).  Moments (J0, Sx·, S0) are about the frame origin:
    the centroid (free-free) or the hub centre (clamped-free).
    """

    L: float  #: beam length [m]
    Mb: float  #: beam mass [kg]
    J0: float  #: ∫γ x² dV [kg m²] about the frame origin
    Sxpsi: np.ndarray  #: (na,)  ∫γ x ψ dV
    Sxphi: np.ndarray  #: (nb,)  ∫γ x φ dV (≈ 0 for exact free-free modes)
    Mpsipsi: np.ndarray  #: (na,na) ∫γ ψᵀψ dV (= I)
    Mphiphi: np.ndarray  #: (nb,nb) ∫γ φᵀφ dV (= I)
    Rphiphi: np.ndarray  #: (nb,nb) γ I ∫ φ'ᵀφ' dx (rotary inertia)
    Mpsiphi: np.ndarray  #: (na,nb) ∫γ ψᵀφ dV
    G: np.ndarray  #: (nb,nb) ∫γ x C(x) dV (dynamic stiffening)
    Kpsi: np.ndarray  #: (na,na) ∫ E F ψ'ᵀψ' dx
    Kphi: np.ndarray  #: (nb,nb) ∫ E I φ''ᵀφ'' dx
    Cmean: np.ndarray  #: (nb,nb) ∫γ C(x) dV (free-free: diagnostic mean of w_c; hub: a true term)
    n_axial: int
    n_bending: int
    S0: float = 0.0  #: ∫γ x dV [kg m] (0 for the free-free frame at the centroid)
    Spsi: np.ndarray = None  #: (na,) ∫γ ψ dV (zeros if not given)
    Sphi: np.ndarray = None  #: (nb,) ∫γ φ dV (≈ 0 free-free: the centroid constraint)
    basis: Basis = _DEFAULT_BASIS  #: the basis the integrals were made with
    Dpsi: np.ndarray = None  #: (na,na) axial damping β Kψ [kg/s] (zeros: undamped)
    Dphi: np.ndarray = None  #: (nb,nb) bending damping β Kφ + modal ratios [kg/s] (zeros: undamped)
    #: (nb,) Σ J_j φ'(x_j): the lumped bodies' rotary inertia coupling θ and η (zeros: no bodies)
    Jphi: np.ndarray = None
    #: (nb,nb) Σ J_j φ'ᵀφ'(x_j): the lumped bodies' rotary inertia of the η dofs (zeros: no bodies)
    Jphiphi: np.ndarray = None

    def __post_init__(self) -> None:
        if self.Jphi is None:
            object.__setattr__(self, "Jphi", _readonly(np.zeros(self.n_bending)))
        if self.Jphiphi is None:
            object.__setattr__(self, "Jphiphi", _readonly(np.zeros((self.n_bending, self.n_bending))))
        if self.Dpsi is None:
            object.__setattr__(self, "Dpsi", _readonly(np.zeros((self.n_axial, self.n_axial))))
        if self.Dphi is None:
            object.__setattr__(self, "Dphi", _readonly(np.zeros((self.n_bending, self.n_bending))))
        if self.Spsi is None:
            object.__setattr__(self, "Spsi", _readonly(np.zeros(self.n_axial)))
        if self.Sphi is None:
            object.__setattr__(self, "Sphi", _readonly(np.zeros(self.n_bending)))


def modal_integrals(beam: Beam, n_axial: int, n_bending: int, basis: Basis | None = None,
                    n_quad: int | None = None) -> ModalIntegrals:
    """Modal integrals for ``n_axial`` axial and ``n_bending`` bending shapes (each 0..60) of
    ``basis`` (default ``Basis()``: the free-free modes).

    Composite Gauss–Legendre quadrature with ``n_quad`` panels of 16 points (default: grows with
    the highest mode number, converged to ~1e-14 relative; panel edges also at the basis' load
    stations, where the curvature of the load-adapted shapes jumps).  Results are cached per
    (beam, n_axial, n_bending, basis, n_quad); the returned object and its arrays are immutable.
    A load-adapted basis is checked here: every shape must satisfy the centroid constraints
    ∫γφ dV = ∫γ x φ dV = 0 the free-free derivation assumes (RuntimeError if not).
    """
    beam = _check_beam(beam)
    na = _check_count("n_axial", n_axial)
    nb = _check_count("n_bending", n_bending)
    if isinstance(basis, numbers.Integral) and not isinstance(basis, bool) and n_quad is None:
        raise OptionError(f"modal_integrals(beam, n_axial, n_bending, basis, n_quad): got an integer "
                          f"basis = {basis!r}; pass the number of panels as n_quad=...")
    basis = _check_basis(basis)
    _check_stations(beam, basis, nb)
    if n_quad is not None:
        n_quad = _check_count("n_quad", n_quad, maximum=None)
        if n_quad < 1:
            raise OptionError(f"n_quad = {n_quad} is not allowed: it must be an integer >= 1 "
                              "(number of quadrature panels) or None")
    I = _modal_integrals(beam.undamped(), na, nb, n_quad, basis)
    if beam.is_damped:
        Dpsi, Dphi = damping_matrices(beam, I)
        I = dataclasses.replace(I, Dpsi=Dpsi, Dphi=Dphi)
    return I


#: tolerance of the centroid constraints of load-adapted shapes, relative to sqrt(M_b) (resp. × L)
_CENTROID_TOL = 1e-9


@functools.lru_cache(maxsize=128)
def _modal_integrals(beam: Beam, na: int, nb: int, n_quad: int | None,
                     basis: Basis = _DEFAULT_BASIS) -> ModalIntegrals:
    L = beam.length
    gam = beam.density
    F = beam.area
    lo, hi = basis.domain(beam)
    panels = n_quad if n_quad is not None else _default_panels(beam, na, nb)
    edges, nodes2, weights2 = _gauss_rule_breaks(lo, hi, panels, basis.station_positions)
    x, w = nodes2.ravel(), weights2.ravel()

    psi = basis_axial_modes(beam, na, x, basis=basis)
    dpsi = basis_axial_modes(beam, na, x, deriv=1, basis=basis)
    phi = basis_bending_modes(beam, nb, x, basis=basis)
    dphi = basis_bending_modes(beam, nb, x, deriv=1, basis=basis)
    ddphi = basis_bending_modes(beam, nb, x, deriv=2, basis=basis)

    J0 = float(np.sum(w * gam * F * x**2))
    Sxpsi = (gam * F * w * x) @ psi
    Sxphi = (gam * F * w * x) @ phi
    Spsi = (gam * F * w) @ psi
    Sphi = (gam * F * w) @ phi
    S0 = 0.0 if basis.family == "free-free" else float(np.sum(w * gam * F * x))
    Mpsipsi = _gram(psi, gam * F * w)
    Mphiphi = _gram(phi, gam * F * w)
    Rphiphi = _gram(dphi, gam * beam.inertia * w)
    Mpsiphi = _gram(psi, gam * F * w, phi)
    Kpsi = _gram(dpsi, beam.EA * w)
    Kphi = _gram(ddphi, beam.EI * w)

    if basis.stations:
        tol = _CENTROID_TOL * math.sqrt(beam.mass)
        bad = max(float(np.abs(Sphi).max(initial=0.0)), float(np.abs(Sxphi).max(initial=0.0)) / L)
        if not bad <= tol:
            raise RuntimeError(
                f"load-adapted basis {basis.describe()}: a shape violates the centroid constraint "
                f"(max |∫γφ dV|, |∫γxφ dV|/L = {bad:.3g} kg^0.5 > {tol:.3g}); the free-free "
                "derivation needs ∫γφ dV = 0 for every shape -- this is a bug, please report it")

    # G = Σ_q (γ F x_q w_q) C(x_q),  Cmean = Σ_q (γ F w_q) C(x_q),
    # with C(x_q) = ∫_{lo}^{x_q} φ'ᵀφ' dξ by the nested Gauss rule (definition, not T̂).
    y_sub, weights_for = _nested_rule(edges, nodes2, weights2)
    dphi_sub = basis_bending_modes(beam, nb, y_sub.ravel(), deriv=1, basis=basis)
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
        S0=S0, Spsi=_readonly(Spsi), Sphi=_readonly(Sphi), basis=basis,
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
    C: np.ndarray  #: (np, nb, nb) C(x_j) = ∫_{lo}^{x_j} φ'ᵀφ' dξ (lo: left end or root)
    basis: Basis = _DEFAULT_BASIS  #: the basis the values were made with
    #: (nb, nb) C̄ = (1/M_b)∫γ C dV = ModalIntegrals.Cmean / M_b, the mass-weighted mean of C: the
    #: mean of the foreshortening w̄_c = −½ ηᵀ C̄ η of the free beam's effect `relief` (issue 22)
    Cbar: np.ndarray | None = None


def _C_at(beam: Beam, nb: int, xs: np.ndarray, basis: Basis = _DEFAULT_BASIS) -> np.ndarray:
    L = beam.length
    lo = basis.domain(beam)[0]
    out = np.zeros((xs.size, nb, nb))
    if nb == 0:
        return out
    full = _default_panels(beam, 0, nb)
    for j, xj in enumerate(xs):
        frac = (xj - lo) / L
        if frac <= 0.0:
            continue  # C(lo) = 0 exactly
        panels = max(1, math.ceil(full * frac))
        _, nodes, weights = _gauss_rule_breaks(lo, float(xj), panels, basis.station_positions)
        d = basis_bending_modes(beam, nb, nodes.ravel(), deriv=1, basis=basis)
        out[j] = _gram(d, weights.ravel())
    return out


def point_eval(beam: Beam, xs, n_axial: int, n_bending: int, basis: Basis | None = None
               ) -> PointEval:
    """ψ, φ, φ' and C at the material points ``xs`` (m; in [−L/2, L/2] for the free-free basis,
    in [r, r + L] for the clamped-free one)."""
    beam = _check_beam(beam)
    na = _check_count("n_axial", n_axial)
    nb = _check_count("n_bending", n_bending)
    basis = _check_basis(basis)
    _check_stations(beam, basis, nb)
    domain = basis.domain(beam) if basis.family == "clamped-free" else None
    x = _check_x(beam, xs, what="xs", domain=domain)
    return PointEval(
        x=_readonly(x),
        psi=_readonly(basis_axial_modes(beam, na, x, basis=basis)),
        phi=_readonly(basis_bending_modes(beam, nb, x, basis=basis)),
        dphi=_readonly(basis_bending_modes(beam, nb, x, deriv=1, basis=basis)),
        C=_readonly(_C_at(beam, nb, x, basis)),
        basis=basis,
        Cbar=_readonly(np.asarray(_modal_integrals(beam, 0, nb, None, basis).Cmean) / beam.mass),
    )
