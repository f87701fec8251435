"""The model description: a free-free Euler-Bernoulli beam in a floating frame at its centroid.

This module only *describes* the system (paper §1, SPEC §1): generalized coordinates, the
kinematics of a material point, the deformation field with foreshortening, the strain. The method
that turns the description into equations of motion (virtual work) lives in
:mod:`derive.virtual_work`; the mapping of field integrals onto modal integrals in
:mod:`derive.modal`.

Everything here is evaluated at one fixed material point (x, y) of the beam, so that the fields
w1(x, t), w2(x, t), w2'(x, t) = ∂w2/∂x and w_c(x, t) are functions of time only; x and y are
plain symbols. Integration over the beam happens later, term by term, in :mod:`derive.modal`.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

t = sp.Symbol("t", real=True)
x, y = sp.symbols("x y", real=True)

#: Rigid-body coordinates of the floating frame (instantaneous centroid r0 and angle θ).
RIGID = ("x_b", "y_b", "theta")
#: Deformation fields at the material point. w_c = -1/2 ∫_0^x (∂w2/∂ξ)² dξ (foreshortening);
#: wm = (1/M_b) ∫γ w_c dV, the mean of the foreshortening over the beam (a function of time only,
#: the same at every material point; effect `relief`, issue 22).
FIELDS = ("w1", "w2", "w2p", "wc", "wm")
#: Bookkeeping order of each field in the deformation amplitude ε (w_c is quadratic in w2').
FIELD_ORDER = {"w1": 1, "w2": 1, "w2p": 1, "wc": 2, "wm": 2}


def _name(base: str, k: int) -> str:
    return base + "_" + "t" * k if k else base


@dataclass(frozen=True)
class Jet:
    """Plain symbols for a time function and its first two derivatives (f, f_t, f_tt)."""

    base: str
    symbols: tuple

    @classmethod
    def of(cls, base: str) -> "Jet":
        return cls(base, tuple(sp.Symbol(_name(base, k), real=True) for k in range(3)))

    def __getitem__(self, k: int) -> sp.Symbol:
        return self.symbols[k]


class FloatingBeam:
    """Kinematics of the beam (SPEC §1).

    r = r0 + A(θ) (ρ0 + u),  ρ0 = (x, 0),
    u1 = w1 − y ∂w2/∂x + w_c − w̄_c,  u2 = w2     (first-order deformation field, paper eq. 8)

    The term −½ y (∂w2/∂x)² of u2 in eq. (8) is dropped, as in the paper (slender beam).

    mean_free: the free beam (frame at the deformed centroid, issue 22) carries the mean-free
    foreshortening w_c − w̄_c, w̄_c = (1/M_b)∫γ w_c dV (field 'wm'), so that the centroid constraint
    ∫γ u1 dV = 0 holds for the whole u1, not for w1 alone. A beam clamped to a hub has its frame
    at the hub (mean_free=False): u1 = w1 − y ∂w2/∂x + w_c.
    """

    def __init__(self, mean_free: bool = True) -> None:
        self.mean_free = mean_free
        self.functions = {n: sp.Function(n, real=True)(t) for n in RIGID + FIELDS}
        self.jets = {n: Jet.of(n) for n in RIGID + FIELDS}
        #: virtual displacements δs of every coordinate and field
        self.variations = {n: sp.Symbol("delta_" + n, real=True) for n in RIGID + FIELDS}

    # -- kinematics -------------------------------------------------------------------------
    @staticmethod
    def rotation(theta) -> sp.Matrix:
        return sp.Matrix([[sp.cos(theta), -sp.sin(theta)], [sp.sin(theta), sp.cos(theta)]])

    def displacement(self) -> sp.Matrix:
        """u in the floating frame, as functions of time (eq. 8, first-order approximation)."""
        f = self.functions
        wc = f["wc"] - f["wm"] if self.mean_free else f["wc"]
        return sp.Matrix([f["w1"] - y * f["w2p"] + wc, f["w2"]])

    def position(self) -> sp.Matrix:
        """Inertial position of the material point (eq. 1)."""
        f = self.functions
        r0 = sp.Matrix([f["x_b"], f["y_b"]])
        rho0 = sp.Matrix([x, 0])
        return r0 + self.rotation(f["theta"]) * (rho0 + self.displacement())

    def to_symbols(self, expr):
        """Replace time functions and their derivatives by the plain jet symbols."""
        rep = {}
        for n, fn in self.functions.items():
            rep[sp.Derivative(fn, (t, 2))] = self.jets[n][2]
            rep[sp.Derivative(fn, t)] = self.jets[n][1]
        expr = expr.subs(rep)
        return expr.subs({fn: self.jets[n][0] for n, fn in self.functions.items()})

    def velocity(self) -> sp.Matrix:
        return self.to_symbols(self.position().diff(t))

    def acceleration(self) -> sp.Matrix:
        return self.to_symbols(self.position().diff(t, 2))

    def virtual_displacement(self) -> sp.Matrix:
        """δr = Σ_s ∂r/∂s δs over the rigid coordinates and the fields (eq. 10-11)."""
        r = self.to_symbols(self.position())
        return sp.Matrix(
            [sum(sp.diff(comp, self.jets[n][0]) * self.variations[n] for n in RIGID + FIELDS) for comp in r]
        )

    # -- strain (eq. 16-17) -------------------------------------------------------------------
    def strain_energy_density(self):
        """½ E ε_x² per unit volume, with ε_x = ∂u1/∂x + ½[(∂u1/∂x)² + (∂u2/∂x)²].

        Uses x-derivative symbols w1x = ∂w1/∂x, w2x = ∂w2/∂x, w2xx = ∂²w2/∂x²; the foreshortening
        term contributes ∂w_c/∂x = −½ w2x². Returns (density, E, symbols).
        """
        eps, E, syms = self.axial_strain()
        return sp.Rational(1, 2) * E * eps**2, E, syms

    def axial_strain(self):
        """ε_x = ∂u1/∂x + ½[(∂u1/∂x)² + (∂u2/∂x)²] in the x-derivative symbols (see
        strain_energy_density); also the strain whose rate the damping stress E β ε̇ follows."""
        E = sp.Symbol("E", positive=True)
        w1x, w2x, w2xx = sp.symbols("w1x w2x w2xx", real=True)
        u1x = w1x - y * w2xx - sp.Rational(1, 2) * w2x**2
        u2x = w2x
        return u1x + sp.Rational(1, 2) * (u1x**2 + u2x**2), E, (w1x, w2x, w2xx)


# -- the beam description: geometry, attachment, basis -------------------------------------------
@dataclass(frozen=True)
class Description:
    """One description of a beam for the derivation: where it sits, what it is attached to, and
    what its modal basis must satisfy.

    geometry:   the body coordinate x of a material point of the undeformed axis. Enters the
                derivation only through the moments of the mass (∫γ x^k dV) and through the
                lower limit of the foreshortening integral w_c(x) = −½ ∫_root^x w2'² dξ.
    attachment: 'free' — a free-free beam whose frame floats at its instantaneous centroid
                (SPEC §1): the centroid constraint makes ∫γ x dV = ∫γ ψ dV = ∫γ φ dV = 0; the
                foreshortening is kept mean-free, w_c − w̄_c (effect `relief`, issue 22), and
                without `relief` the mean w̄_c is neglected (the paper's model, equations (25)-(26));
                'clamped' — a beam whose root is clamped to a rigid hub; the frame is the hub's
                (r0 the hub centre, θ its angle): those moments are real terms (S0, Spsi, Sphi,
                Cmean) and the hub's own mass Mh and inertia Jh about its centre enter the rigid rows.
    basis:      what the runtime's shapes ψ, φ must satisfy for the derivation to hold (checked by
                the runtime, flexbeam.structure.modes.Basis): the attachment's constraints and nothing else —
                the mass and stiffness integrals are general symmetric matrices, so free-free modes,
                load-adapted (attachment) shapes added to them, or clamped-free modes all fit.
    Several appendages on one hub are one clamped description each, mounted at an angle α_k:
    the frame of appendage k is the hub frame turned by α_k, so its equations are this
    description's with θ + α_k in place of θ (assembled by the runtime, flexbeam.runtime.hub).
    """

    name: str
    geometry: str
    attachment: str
    basis: str
    #: module-name prefix of the generated models of this description ("eom_", "eom_hub_")
    prefix: str

    def __post_init__(self):
        if self.attachment not in ("free", "clamped"):
            raise ValueError(f"unknown attachment {self.attachment!r}: 'free' or 'clamped'")

    @property
    def clamped(self) -> bool:
        return self.attachment == "clamped"


FLOATING = Description(
    name="floating",
    geometry="x ∈ [−L/2, L/2] from the centroid of the undeformed beam; w_c from the left end x = −L/2",
    attachment="free",
    basis="∫γ ψ dV = ∫γ φ dV = 0 (centroid); free-free modes, optionally with load-adapted shapes",
    prefix="eom_",
)
HUB = Description(
    name="hub",
    geometry="x ∈ [r, r + L] from the hub centre, r the hub radius; w_c from the root x = r",
    attachment="clamped",
    basis="ψ(r) = φ(r) = φ'(r) = 0 (clamped root); clamped-free modes",
    prefix="eom_hub_",
)
DESCRIPTIONS = (FLOATING, HUB)
