"""Models: a generated equation module bound to a beam and a number of modes.

A *model* is a set of physical effects (SPEC §4); the paper's four fidelities are named presets:

=====  ==========================================================  =================================
name   effects                                                     what it is
=====  ==========================================================  =================================
Un     axial, rotary                                               uncoupled: rigid body + free-free vibration
Z      axial, inertial, centrifugal, coriolis, rotary              zero-order (no foreshortening)
Sz     inertial, centrifugal, coriolis, rotary                     simplified zero-order (Z with w1 = 0)
F      all six                                                     first-order (dynamic stiffening)
=====  ==========================================================  =================================

Any other subset is allowed: the generated package has one module per subset, and a model only
ever calls the module of its own subset, so the code of an effect it leaves out is never run.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib
import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

import flexbeam_generated as _gen

from flexbeam.errors import OptionError
from flexbeam.structure.modes import MAX_MODES, Basis, Beam, ModalIntegrals, PointEval, basis_frequencies, modal_integrals, point_eval

EFFECTS: tuple[str, ...] = tuple(_gen.EFFECTS)
PRESETS: dict[str, frozenset] = dict(_gen.PRESETS)
EFFECT_HELP = {
    "axial": "axial deformation dofs q (stiff: 122 rad/s and up for the paper's beam)",
    "inertial": "deformation-dependent inertia m33, m34, m35 and the deformed moment arm of loads",
    "centrifugal": "theta_dot^2 softening terms in K44, K55 and Qq",
    "coriolis": "2 theta_dot terms in Q_theta, Qq, Q_eta",
    "foreshortening": "w_c: the G and C terms (dynamic stiffening)",
    "rotary": "rotary inertia of the section, R_phiphi",
    "relief": "the mean of w_c (inertial relief): frame at the deformed centroid, loads see C(x_j) - Cbar "
              "(needs foreshortening)",
}


def parse_effects(text: str) -> frozenset[str]:
    """``"axial, centrifugal"`` -> frozenset; ``"none"`` or ``""`` -> the empty set."""
    items = [s.strip().lower() for s in text.replace(";", ",").split(",")]
    items = [s for s in items if s]
    if items == ["none"]:
        return frozenset()
    bad = [s for s in items if s not in EFFECTS]
    if bad:
        close = difflib.get_close_matches(bad[0], EFFECTS, n=1, cutoff=0.6)
        raise OptionError(
            f"--effects: unknown effect {bad[0]!r} (in {text!r}); the effects are "
            f"{', '.join(EFFECTS)} (comma-separated, or 'none')"
            + (f"; did you mean {close[0]!r}?" if close else ""))
    return frozenset(items)


class ModelWarning(UserWarning):
    """An option or an effect combination that does not do what one might expect."""


def resolve_effects(model=None, effects=None) -> tuple[frozenset, str]:
    """(effect set, display name) from a preset name and/or an explicit effect collection."""
    if effects is not None:
        if isinstance(effects, str):
            effects = [e.strip() for e in effects.split(",") if e.strip()]
        eff = frozenset(effects)
        unknown = sorted(eff - set(EFFECTS))
        if unknown:
            raise OptionError(
                f"unknown effect(s) {', '.join(map(repr, unknown))}: the effects are {', '.join(EFFECTS)}"
            )
        if "relief" in eff and "foreshortening" not in eff:
            raise OptionError("effect 'relief' is the mean of the foreshortening w_c: it needs 'foreshortening' too")
        names = [k for k, v in PRESETS.items() if v == eff]
        return eff, names[0] if names else "{" + ",".join(e for e in EFFECTS if e in eff) + "}"
    if model is None:
        model = "F"
    if isinstance(model, str):
        if model not in PRESETS:
            raise OptionError(
                f"unknown model {model!r}: choose a preset ({', '.join(PRESETS)}) or give an explicit set of effects "
                f"from {', '.join(EFFECTS)}"
            )
        return PRESETS[model], model
    return resolve_effects(effects=model)


def _check_count(name, value, lo=0):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= MAX_MODES:
        raise OptionError(f"{name} = {value!r} is not allowed: it must be an integer from {lo} to {MAX_MODES}")
    return int(value)


@dataclass(frozen=True, eq=False)
class Model:
    """A generated model with its modal integrals: evaluates M, f, Jacobians, loads, points."""

    effects: frozenset
    name: str
    beam: Beam
    n_axial: int
    n_bending: int
    integrals: ModalIntegrals
    module: object = field(repr=False)
    basis: Basis = Basis()  #: the assumed shapes (flexbeam.structure.modes.Basis; default: free-free modes)
    #: a non-uniform member (flexbeam.structure.Member: sections, lumped bodies) whose finite-element
    #: modes replace the uniform beam's (``beam`` is then its uniform equivalent, for estimates); None
    member: object = None
    member_modes: object = field(default=None, repr=False)  #: its flexbeam.structure.MemberModes

    def frame_x(self, xs) -> np.ndarray:
        """Frame coordinates of beam stations ``xs`` (measured from the mid-span, as in scene files):
        the same for a uniform beam; for a member shifted by its centroid (lumped bodies included)."""
        xs = np.atleast_1d(np.asarray(xs, dtype=float))
        if self.member is None:
            return xs
        return xs + 0.5 * self.member.length - self.member.centroid

    @property
    def n(self) -> int:
        """Number of generalized coordinates 3 + n_axial + n_bending."""
        return 3 + self.n_axial + self.n_bending

    @property
    def is_lagrangian(self) -> bool:
        """True when the selected terms derive from one energy (conservation laws hold).

        The deformation-dependent inertia, its centrifugal and its Coriolis terms come from the
        same terms of the kinetic energy: keep all three or none.
        """
        dyn = {"inertial", "centrifugal", "coriolis"} & self.effects
        return len(dyn) in (0, 3)

    def coordinate_names(self) -> list[str]:
        return ["x_b", "y_b", "theta"] + [f"q{i + 1}" for i in range(self.n_axial)] + [f"eta{i + 1}" for i in range(self.n_bending)]

    def dof_index(self, dof: str) -> int:
        """Index in ν of a generalized-load coordinate ('x', 'y', 'theta', 'q<k>', 'eta<k>')."""
        names = self.coordinate_names()
        nm = {"x": "x_b", "y": "y_b"}.get(dof, dof)
        if nm not in names:
            raise OptionError(
                f"generalized load on {dof!r} but model {self.name} with n_axial={self.n_axial}, "
                f"n_bending={self.n_bending} has the coordinates {', '.join(names)}"
            )
        return names.index(nm)

    # -- the generated functions, bound to the integrals -------------------------------------
    def mass_matrix(self, nu):
        return self.module.mass_matrix(np.asarray(nu, float), self.integrals)

    def stiffness(self, nud):
        return self.module.stiffness(np.asarray(nud, float), self.integrals)

    def forces(self, nu, nud):
        return self.module.forces(np.asarray(nu, float), np.asarray(nud, float), self.integrals)

    def rhs(self, nu, nud):
        """(M, f) of M ν̈ = f + F_ext with f = Q − Kν."""
        return self.module.rhs(nu, nud, self.integrals)

    def residual_jacobians(self, nu, nud, nudd):
        return self.module.residual_jacobians(nu, nud, nudd, self.integrals)

    def kinetic_energy(self, nu, nud):
        return float(self.module.kinetic_energy(np.asarray(nu, float), np.asarray(nud, float), self.integrals))

    def potential_energy(self, nu):
        return float(self.module.potential_energy(np.asarray(nu, float), self.integrals))

    @property
    def is_damped(self) -> bool:
        """True when the structure has damping (D = βK + modal ratios is not zero)."""
        return bool(np.any(self.integrals.Dphi) or np.any(self.integrals.Dpsi))

    def dissipation(self, nud):
        """Power dissipated by the structural damping ν̇ᵀ D ν̇ [W] (generated)."""
        return float(self.module.dissipation(np.asarray(nud, float), self.integrals))

    def damping_ratios(self) -> dict:
        """Damping ratio of each of the model's shapes, D_kk / (2 ω_k) (the modal ratio of mode k for
        the free-free or clamped modes; zeros when undamped)."""
        from flexbeam.structure.integrals import ModalDamping

        return ModalDamping(self.integrals.Dpsi, self.integrals.Dphi).zeta(self.frequencies)

    def energy(self, nu, nud):
        """Total mechanical energy T + U [J]."""
        return self.kinetic_energy(nu, nud) + self.potential_energy(nu)

    def angular_momentum(self, nu, nud):
        """Angular momentum about the centroid: row θ of M times ν̇ [kg m²/s]."""
        nud = np.asarray(nud, float)
        return float(self.mass_matrix(nu)[2] @ nud)

    def linear_momentum(self, nud):
        return self.integrals.Mb * np.asarray(nud, float)[:2]

    def points(self, xs) -> PointEval:
        """Mode values at beam stations ``xs`` [m] (from the mid-span; PointEval.x is the frame coordinate)."""
        if self.member is not None:
            P = self.member_modes.point_eval(self.frame_x(xs))
            return dataclasses.replace(P, Cbar=np.asarray(self.integrals.Cmean) / self.integrals.Mb)
        return point_eval(self.beam, tuple(float(v) for v in np.atleast_1d(xs)), self.n_axial, self.n_bending,
                          basis=self.basis)

    def point_positions(self, nu, P: PointEval):
        return self.module.point_positions(np.asarray(nu, float), P)

    def load_projection_moment(self, nu, P: PointEval, m):
        """Generalized forces of point moments m (n_points,) [N m] at the points of P (generated)."""
        return self.module.load_projection_moment(np.asarray(nu, float), P, np.asarray(m, float))

    def load_projection(self, nu, P: PointEval, fb, fi):
        return self.module.load_projection(np.asarray(nu, float), P, np.asarray(fb, float), np.asarray(fi, float))

    def load_jacobian(self, nu, P: PointEval, fb, fi):
        return self.module.load_jacobian(np.asarray(nu, float), P, np.asarray(fb, float), np.asarray(fi, float))

    # -- diagnostics ------------------------------------------------------------------------------
    @cached_property
    def frequencies(self) -> dict:
        """Non-rotating natural frequencies [rad/s] of the shapes in the model (free-free modes; for a
        load-adapted basis the Rayleigh–Ritz frequencies of its shapes)."""
        if self.member_modes is not None:
            fr = self.member_modes.frequencies
        else:
            fr = basis_frequencies(self.beam, self.n_axial, self.n_bending, self.basis)
        return {"bending": fr["bending"], "axial": fr["axial"]}

    def effective_stiffness(self, theta_dot: float) -> np.ndarray:
        """K(θ̇) restricted to the deformation dofs, for validity checks."""
        nud = np.zeros(self.n)
        nud[2] = theta_dot
        return self.stiffness(nud)[3:, 3:]

    @cached_property
    def critical_spin_rate(self) -> float:
        """Spin rate θ̇ at which the effective stiffness K(θ̇) of the deformation dofs stops being
        positive definite (inf if never): :func:`critical_spin_rate`."""
        return critical_spin_rate(self)

    def __repr__(self) -> str:
        """One line (the modal arrays are in :meth:`describe` and :attr:`integrals`)."""
        eff = ",".join(e for e in EFFECTS if e in self.effects) or "none"
        return (f"Model({self.name!r}, effects={eff}, n_axial={self.n_axial}, n_bending={self.n_bending}, "
                f"beam L={self.beam.length:g} m M={self.beam.mass:g} kg)")

    def describe(self) -> str:
        """A multi-line summary: effects, modes and their frequencies, critical spin rate, beam, code."""
        eff = ", ".join(e for e in EFFECTS if e in self.effects) or "none"
        b, fr = self.beam, self.frequencies
        lines = [
            f"model {self.name}: effects {eff}" + ("" if self.is_lagrangian else " (not from one energy: not conservative)"),
            f"  coordinates ({self.n}): {', '.join(self.coordinate_names())}",
            f"  beam: L = {b.length:g} m, M_b = {b.mass:g} kg, F = {b.area:g} m^2, I = {b.inertia:g} m^4, "
            f"E = {b.youngs_modulus:g} Pa",
        ]
        if self.member is not None:
            mb = self.member
            lines[2] = (f"  member: L = {mb.length:g} m, mass = {mb.mass:g} kg (bodies included), {len(mb.sections)} "
                        f"section piece(s), {len(mb.bodies)} lumped bod{'y' if len(mb.bodies) == 1 else 'ies'}, centroid "
                        f"{mb.centroid - 0.5 * mb.length:+g} m from the mid-span; finite-element modes "
                        f"({self.member_modes.mesh.n_elements} elements)")
        if self.n_bending:
            lines.append("  bending frequencies [rad/s]: " + ", ".join(f"{w:.6g}" for w in fr["bending"]))
        if self.n_axial:
            lines.append("  axial frequencies [rad/s]: " + ", ".join(f"{w:.6g}" for w in fr["axial"]))
        if self.is_damped:
            z = self.damping_ratios()
            lines.append(f"  damping: beta = {b.damping:g} s" + (f", modal ratios {list(b.modal_damping)}" if b.modal_damping else "")
                         + "; bending ratios " + ", ".join(f"{v:.4g}" for v in z["bending"]))
        if self.n > 3:
            lines.append(f"  critical spin rate (K(theta_dot) loses definiteness): {self.critical_spin_rate:.6g} rad/s")
        if not self.basis.is_default:
            lines.append(f"  basis: {self.basis.describe()}")
        lines.append(f"  generated code: {self.module.__name__}")
        return "\n".join(lines)


def critical_spin_rate(model) -> float:
    """The θ̇ at which ``model.effective_stiffness(θ̇)`` stops being positive definite (inf if never).
    K(θ̇) = K0 + θ̇² K2 by the structure of the derived terms (checked here numerically on the generated
    code), so the critical θ̇² is 1/max eig(−K0⁻¹K2). Any model of the runtime (free beam, hub)."""
    if model.n == 3:
        return math.inf
    K0 = model.effective_stiffness(0.0)
    K2 = model.effective_stiffness(1.0) - K0
    if not np.allclose(model.effective_stiffness(2.0), K0 + 4.0 * K2, rtol=1e-10, atol=1e-12 * np.abs(K0).max()):
        raise RuntimeError("generated stiffness is not affine in theta_dot^2")
    mu = np.linalg.eigvals(np.linalg.solve(K0, -K2)).real
    top = float(mu.max())
    return math.sqrt(1.0 / top) if top > 0 else math.inf


def load_model(model="F", *, effects=None, n_axial=None, n_bending=4, beam: Beam | None = None,
               basis: Basis | None = None, member=None) -> Model:
    """Build a model.

    model: a preset name ('Un', 'Z', 'Sz', 'F') or a collection of effect names;
    effects: an explicit effect collection (takes precedence over `model`);
    n_axial: axial modes (default 2 when the 'axial' effect is on, else must be 0 or None);
    n_bending: bending modes (default 4); beam: flexbeam.structure.modes.Beam (the paper's by default);
    basis: flexbeam.structure.modes.Basis (default: the free-free modes; ``Basis.load_adapted([x, ...])``
    replaces the last bending modes by static-correction shapes for point moments at x, see
    docs/control.md).  The generated models are derived for the free-free frame at the centroid:
    a clamped-free basis is refused here.
    """
    eff, name = resolve_effects(model, effects)
    if effects is not None and model not in (None, "F") and isinstance(model, str):
        warnings.warn(f"both model={model!r} and effects were given: using the effects {name}", ModelWarning, stacklevel=2)
    beam = beam if beam is not None else Beam.paper()
    if not isinstance(beam, Beam):
        raise OptionError(f"beam must be a flexbeam.structure.modes.Beam, got {type(beam).__name__}")
    if "axial" in eff:
        n_axial = 2 if n_axial is None else _check_count("n_axial", n_axial)
    else:
        if n_axial not in (None, 0):
            raise OptionError(
                f"n_axial = {n_axial!r} but model {name} has no axial dofs (effect 'axial' is off): "
                "omit n_axial, set it to 0, or add the 'axial' effect"
            )
        n_axial = 0
    n_bending = _check_count("n_bending", n_bending)
    if basis is not None and not isinstance(basis, Basis):
        raise OptionError(f"basis must be a flexbeam.structure.modes.Basis or None, got {basis!r} "
                          "(flexbeam.simulate also accepts 'load-adapted')")
    basis = basis if basis is not None else Basis()
    if basis.family != "free-free":
        raise OptionError(f"basis {basis.describe()}: the generated models are derived for a free-free "
                          "beam with the frame at the centroid; the clamped (hub) configuration is not "
                          "available through load_model yet (issue 13)")
    mm = None
    if member is not None:
        from flexbeam.structure import Member

        if not isinstance(member, Member) or member.attachment != "free-free":
            raise OptionError(f"member must be a free-free flexbeam.structure.Member, got {member!r} "
                              "(a clamped member is an appendage of a hub scene)")
        from flexbeam.structure import member_modes

        half = 0.5 * member.length
        bad = [x for x in basis.station_positions if abs(x) > half * (1 + 1e-12)]
        if bad:
            raise OptionError(f"basis station x = {bad[0]:g} m is off the member: stations lie in [-L/2, L/2] = "
                              f"[{-half:g}, {half:g}] m (from the mid-span)")
        # the member's finite-element modes (the bodies' rotary inertia: Jphi, Jphiphi); a load-adapted
        # basis replaces the last ones by static-correction shapes of its moment stations
        mm = member_modes(member, n_axial, n_bending, moment_stations=[x + half for x in basis.station_positions])
        integrals = mm.integrals
    else:
        integrals = modal_integrals(beam, n_axial, n_bending, basis=basis)
    module = importlib.import_module("flexbeam_generated." + _gen.MODULES[eff])
    m = Model(eff, name, beam, n_axial, n_bending, integrals, module, basis, member, mm)
    if not m.is_lagrangian:
        warnings.warn(
            f"effect set {name} keeps only part of inertial/centrifugal/coriolis: these come from the same "
            "kinetic-energy terms, so this model does not conserve energy or angular momentum",
            ModelWarning,
            stacklevel=2,
        )
    return m
