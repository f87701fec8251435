"""A rigid hub with cantilevered appendages: the generated hub models, assembled (one model of the runtime).

Each appendage k is one beam clamped at its root x = r (the hub radius) to the hub, mounted at the
angle α_k. Its equations are the generated model of the clamped description (derive.beam.HUB,
``flexbeam_generated.eom_hub_<letters>``) in the appendage's own frame — the hub frame turned by
α_k — so they are evaluated with θ + α_k in place of the hub angle θ. The rows x_b, y_b (inertial
components of the hub centre) and θ (moments about the hub centre) of all appendages add up; the
hub's own mass and inertia enter once (they are passed with the first appendage). The
deformation rows are each appendage's own.

Coordinates: ν = (x_b, y_b, θ, q⁽¹⁾, η⁽¹⁾, q⁽²⁾, η⁽²⁾, …) — the hub centre [m], the hub angle [rad],
then each appendage's axial and bending modal coordinates (clamped-free modes, mass-normalised).

:class:`HubModel` has the interface the runtime integrates (flexbeam.runtime.simulate: ``rhs``,
``residual_jacobians``, the load projections at stations ``(appendage, x)``, energies, angular
momentum), so a hub scene runs through the same ``simulate`` and returns the same ``Result`` as a
free beam: loads at stations of the appendages, hub torques, controllers, progress, partial results.
Hub motion (flexbeam.scenes.hub.HubScene):
- ``prescribed``: the hub centre is fixed and θ(t), θ̇(t), θ̈(t) are given (rheonomic: the runtime
  solves the deformation rows M_dd z̈ = f_d − M_dθ θ̈; the torque the drive must supply is the θ row's
  residual, column ``torque``).
- ``free``: the hub and its appendages float; torques and loads drive them.
The runtime never imports SymPy.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

import flexbeam_generated as _gen

from flexbeam.errors import OptionError
from flexbeam.runtime.model import EFFECTS, Model, critical_spin_rate, resolve_effects
from flexbeam.structure.modes import Basis, modal_integrals, point_eval

__all__ = ["HubModel", "HubPoints", "load_hub_model", "hub_basis_stations", "HUB_METHODS"]

#: the methods a hub run takes (SciPy's solvers; the compiled DOP853 integrator is the free beam's)
HUB_METHODS = ("DOP853", "RK45", "Radau", "BDF", "LSODA")

from flexbeam.scenes.hub import (Appendage, ConstantRate, Hub, HubScene, KaneSpinUp,  # noqa: F401 (re-exported)
                                 free_beam_only, kane_beam, kane_scene, uniform_beam_only)

DESCRIPTION = "hub"


# --------------------------------------------------------------------------------------------
# model
# --------------------------------------------------------------------------------------------
class _Integrals:
    """The modal integrals of one appendage plus the hub's Mh, Jh (attributes read by the generated code)."""

    def __init__(self, I, Mh: float, Jh: float):
        for f in dataclasses.fields(I):
            setattr(self, f.name, getattr(I, f.name))
        self.Mh, self.Jh = float(Mh), float(Jh)


@dataclass(frozen=True)
class HubPoints:
    """Stations on the appendages: ``entries[j] = (k, PointEval of one point)`` (x from the hub centre in
    appendage k's frame: the root at r)."""

    entries: tuple
    stations: tuple  #: (k, x from the root) as given

    @property
    def n(self) -> int:
        return len(self.entries)


class HubModel:
    """The assembled equations M(ν) ν̈ = f(ν, ν̇) + F of a hub with appendages for one effect set."""

    description = "hub"
    member = None  #: the appendages are the members (their lumped bodies: member_modes)
    beam = None  #: no single beam (each appendage has its own: appendages[k].beam)

    def __init__(self, effects, name: str, hub: Hub, appendages, n_axial: int, n_bending: int, stations=None):
        self.effects = frozenset(effects)
        self.name = name
        self.hub = hub
        self.appendages = tuple(appendages)
        self.n_axial, self.n_bending = n_axial, n_bending
        #: per appendage: the point-moment stations x [m] from its root whose static-correction shapes
        #: replace its last bending modes (the load-adapted basis; () = the plain modes)
        self.stations = _check_stations(stations, self.appendages)
        try:
            modname = _gen.CONFIGURATIONS[DESCRIPTION][self.effects]
        except (AttributeError, KeyError):
            raise OptionError("the generated hub models are missing: run `make derive`") from None
        self.module = importlib.import_module("flexbeam_generated." + modname)
        self.basis = Basis(family="clamped-free", root=hub.radius)
        self.integrals = []
        self.member_modes = []  #: per appendage: its flexbeam.structure.MemberModes (lumped bodies) or None
        for k, a in enumerate(self.appendages):
            if not a.is_uniform or self.stations[k]:
                # the clamped member's FE modes: sections, bodies (derive: Jphi, Jphiphi), and the
                # static-correction shapes of its moment stations (structure.integrals._load_adapted)
                from flexbeam.structure import member_modes

                mm = member_modes(a.member(hub.radius), n_axial, n_bending, moment_stations=self.stations[k])
                I = mm.integrals
            else:
                mm, I = None, modal_integrals(a.beam, n_axial, n_bending, basis=self.basis)
            self.member_modes.append(mm)
            self.integrals.append(_Integrals(I, hub.mass if k == 0 else 0.0, hub.inertia if k == 0 else 0.0))
        nk = n_axial + n_bending
        self.n = 3 + nk * len(self.appendages)
        #: indices of appendage k's local coordinates (x_b, y_b, θ, q, η) in ν
        self.index = [np.r_[0:3, 3 + k * nk: 3 + (k + 1) * nk] for k in range(len(self.appendages))]
        self.tips = [mm.point_eval([hub.radius + a.beam.length]) if mm is not None else
                     point_eval(a.beam, (hub.radius + a.beam.length,), n_axial, n_bending, basis=self.basis)
                     for a, mm in zip(self.appendages, self.member_modes)]

    @property
    def basis_name(self) -> str:
        """'load-adapted' when an appendage carries static-correction shapes, else 'clamped-free'."""
        return "load-adapted" if any(self.stations) else "clamped-free"

    def describe_basis(self) -> str:
        if not any(self.stations):
            return self.basis.describe()
        where = "; ".join(f"{a.label or k + 1}: x = {', '.join(f'{x:g}' for x in st)} m"
                          for k, (a, st) in enumerate(zip(self.appendages, self.stations)) if st)
        return f"clamped-free modes, load-adapted at the point-moment stations ({where})"

    def with_foreshortening(self) -> "HubModel":
        """The same coordinates with the first-order kinematics: the model of the effects plus
        'foreshortening' (for output_foreshortening: its point positions include w_c)."""
        return HubModel(self.effects | {"foreshortening"}, self.name + "+w_c", self.hub, self.appendages,
                        self.n_axial, self.n_bending, self.stations)

    def coordinate_names(self) -> list[str]:
        names = ["x_b", "y_b", "theta"]
        many = len(self.appendages) > 1
        for k in range(len(self.appendages)):
            sfx = f"_{k + 1}" if many else ""
            names += [f"q{i + 1}{sfx}" for i in range(self.n_axial)] + [f"eta{i + 1}{sfx}" for i in range(self.n_bending)]
        return names

    def _local(self, k, v, angle):
        vk = np.asarray(v, float)[self.index[k]].copy()
        if angle:
            vk[2] += self.appendages[k].angle
        return vk

    def rhs(self, nu, nud, kernel=None):
        """(M, f) of M ν̈ = f (no external loads), assembled over the appendages; kernel(k, nu_k, nud_k):
        the appendage kernel (default: the generated NumPy one; flexbeam.runtime.cbackend.hub_rhs: the C one)."""
        M = np.zeros((self.n, self.n))
        f = np.zeros(self.n)
        for k, I in enumerate(self.integrals):
            if kernel is None:
                Mk, fk = self.module.rhs(self._local(k, nu, True), self._local(k, nud, False), I)
            else:
                Mk, fk = kernel(k, self._local(k, nu, True), self._local(k, nud, False))
            ix = self.index[k]
            M[np.ix_(ix, ix)] += Mk
            f[ix] += fk
        return M, f

    # -- the interface the runtime integrates (as flexbeam.runtime.model.Model) ---------------------
    def _assemble(self, fn, *vecs, angle=(True,), square=True):
        out = np.zeros((self.n, self.n)) if square else np.zeros(self.n)
        for k, I in enumerate(self.integrals):
            loc = [self._local(k, v, a) for v, a in zip(vecs, angle + (False,) * (len(vecs) - len(angle)))]
            ix = self.index[k]
            if square:
                out[np.ix_(ix, ix)] += fn(*loc, I)
            else:
                out[ix] += fn(*loc, I)
        return out

    def mass_matrix(self, nu):
        return self._assemble(self.module.mass_matrix, nu)

    def stiffness(self, nud):
        return self._assemble(self.module.stiffness, nud, angle=(False,))

    def residual_jacobians(self, nu, nud, nudd):
        """(∂R/∂ν, ∂R/∂ν̇) of R = M ν̈ + K ν − Q, assembled (the angle enters each appendage as θ + α_k)."""
        Jp, Jv = np.zeros((self.n, self.n)), np.zeros((self.n, self.n))
        for k, I in enumerate(self.integrals):
            a, b = self.module.residual_jacobians(self._local(k, nu, True), self._local(k, nud, False),
                                                  self._local(k, nudd, False), I)
            ix = np.ix_(self.index[k], self.index[k])
            Jp[ix] += a
            Jv[ix] += b
        return Jp, Jv

    def kinetic_energy(self, nu, nud) -> float:
        return float(sum(self.module.kinetic_energy(self._local(k, nu, True), self._local(k, nud, False), I)
                         for k, I in enumerate(self.integrals)))

    def potential_energy(self, nu) -> float:
        return float(sum(self.module.potential_energy(self._local(k, nu, True), I) for k, I in enumerate(self.integrals)))

    def energy(self, nu, nud) -> float:
        return self.kinetic_energy(nu, nud) + self.potential_energy(nu)

    @property
    def is_damped(self) -> bool:
        return any(np.any(I.Dphi) or np.any(I.Dpsi) for I in self.integrals)

    def dissipation(self, nud) -> float:
        """Power dissipated by the appendages' structural damping ν̇ᵀ D ν̇ [W] (generated)."""
        return float(sum(self.module.dissipation(self._local(k, nud, False), I) for k, I in enumerate(self.integrals)))

    @property
    def is_lagrangian(self) -> bool:
        return len({"inertial", "centrifugal", "coriolis"} & self.effects) in (0, 3)

    def angular_momentum(self, nu, nud) -> float:
        """About the inertial origin [kg m²/s]: row θ of M times ν̇ (about the moving hub centre) plus
        r_b × p (p: the linear momentum, rows x_b, y_b); conserved without external loads."""
        nud = np.asarray(nud, float)
        M = self.mass_matrix(nu)
        p = M[:2] @ nud
        return float(M[2] @ nud + nu[0] * p[1] - nu[1] * p[0])

    def dof_index(self, dof: str) -> int:
        names = self.coordinate_names()
        nm = {"x": "x_b", "y": "y_b"}.get(dof, dof)
        if nm not in names:
            raise OptionError(f"generalized load on {dof!r}: the hub model has the coordinates {', '.join(names)}")
        return names.index(nm)

    @property
    def bending_index(self) -> np.ndarray:
        """Indices in ν of every appendage's bending coordinates (in order)."""
        na, nb = self.n_axial, self.n_bending
        return np.concatenate([self.index[k][3 + na:3 + na + nb] for k in range(len(self.appendages))])

    def points(self, stations) -> HubPoints:
        """Mode values at stations ``(k, x)``: appendage k, x [m] from its root (0 <= x <= L_k)."""
        entries = []
        for st in stations:
            try:
                k, x = st
                k = int(k)
                x = float(x)
            except (TypeError, ValueError):
                raise OptionError(f"a station on a hub model is (appendage index, x from its root), got {st!r}") from None
            if not 0 <= k < len(self.appendages):
                raise OptionError(f"station {st!r}: the hub has appendages 0 to {len(self.appendages) - 1}")
            r = self.hub.radius
            mm = self.member_modes[k]
            P = mm.point_eval([r + x]) if mm is not None else point_eval(
                self.appendages[k].beam, (r + x,), self.n_axial, self.n_bending, basis=self.basis)
            entries.append((k, P))
        return HubPoints(tuple(entries), tuple(tuple(s) for s in stations))

    def point_positions(self, nu, HP: HubPoints) -> np.ndarray:
        """Inertial positions (n, 2) [m] of the stations."""
        out = np.zeros((HP.n, 2))
        for j, (k, P) in enumerate(HP.entries):
            out[j] = self.module.point_positions(self._local(k, nu, True), P)[0]
        return out

    def load_projection(self, nu, HP: HubPoints, fb, fi):
        """Generalized forces of point forces at the stations (fb: components in each appendage's mount frame)."""
        g = np.zeros(self.n)
        fb, fi = np.asarray(fb, float), np.asarray(fi, float)
        for j, (k, P) in enumerate(HP.entries):
            g[self.index[k]] += self.module.load_projection(self._local(k, nu, True), P, fb[j:j + 1], fi[j:j + 1])
        return g

    def load_jacobian(self, nu, HP: HubPoints, fb, fi):
        J = np.zeros((self.n, self.n))
        fb, fi = np.asarray(fb, float), np.asarray(fi, float)
        for j, (k, P) in enumerate(HP.entries):
            ix = self.index[k]
            J[np.ix_(ix, ix)] += self.module.load_jacobian(self._local(k, nu, True), P, fb[j:j + 1], fi[j:j + 1])
        return J

    def load_projection_moment(self, nu, HP: HubPoints, m):
        g = np.zeros(self.n)
        m = np.asarray(m, float)
        for j, (k, P) in enumerate(HP.entries):
            g[self.index[k]] += self.module.load_projection_moment(self._local(k, nu, True), P, m[j:j + 1])
        return g

    def tip_matrix(self) -> np.ndarray:
        """(n_appendages, n): the tip deflection of each appendage from ν (its bending rows)."""
        T = np.zeros((len(self.appendages), self.n))
        na, nb = self.n_axial, self.n_bending
        for k, P in enumerate(self.tips):
            T[k, self.index[k][3 + na:3 + na + nb]] = P.phi[0]
        return T

    effective_stiffness = Model.effective_stiffness  #: K(θ̇) of the deformation dofs (the same rows as a beam's)

    @cached_property
    def critical_spin_rate(self) -> float:
        """Spin rate θ̇ at which K(θ̇) of the deformation dofs stops being positive definite (inf if never)."""
        return critical_spin_rate(self)

    def tip(self, k, nu):
        """Tip of appendage k in its mount frame: (axial, transverse) displacement [m] from (r + L, 0)."""
        nuk = self._local(k, nu, True)
        r = self.module.point_positions(nuk, self.tips[k])[0]
        c, s = math.cos(nuk[2]), math.sin(nuk[2])
        dx, dy = r[0] - nuk[0], r[1] - nuk[1]
        u = c * dx + s * dy - (self.hub.radius + self.appendages[k].beam.length)
        v = -s * dx + c * dy
        return u, v

    def frequencies(self, spin_rate: float = 0.0, prescribed: bool = True) -> np.ndarray:
        """Natural frequencies [rad/s] of the deformation about the steady spin (prescribed hub):
        eigenvalues of M_dd⁻¹ K_dd(θ̇) with K from the generated stiffness (or of the whole system
        with a free hub at rest, spin_rate = 0, prescribed = False)."""
        n = self.n
        nud = np.zeros(n)
        nud[2] = spin_rate
        nu = np.zeros(n)
        M, _ = self.rhs(nu, nud)
        K = np.zeros((n, n))
        for k, I in enumerate(self.integrals):
            ix = self.index[k]
            K[np.ix_(ix, ix)] += self.module.stiffness(self._local(k, nud, False), I)
        d = slice(3, n) if prescribed else slice(0, n)
        lam = np.linalg.eigvals(np.linalg.solve(M[d, d], K[d, d])).real
        lam = np.sort(lam)
        return np.sqrt(np.clip(lam, 0.0, None))

    def __repr__(self) -> str:
        eff = ",".join(e for e in EFFECTS if e in self.effects) or "none"
        return (f"HubModel({self.name!r}, effects={eff}, appendages={len(self.appendages)}, "
                f"n_axial={self.n_axial}, n_bending={self.n_bending}, hub r={self.hub.radius:g} m"
                + (f", stations={self.stations}" if any(self.stations) else "") + ")")


def _check_stations(stations, appendages) -> tuple:
    if stations is None:
        return tuple(() for _ in appendages)
    try:
        st = tuple(tuple(sorted({float(x) for x in s})) for s in stations)
    except (TypeError, ValueError):
        raise OptionError(f"stations = {stations!r}: give one sequence of x [m] from the root per appendage") from None
    if len(st) != len(appendages):
        raise OptionError(f"stations = {stations!r}: give one sequence per appendage ({len(appendages)})")
    for k, (s, a) in enumerate(zip(st, appendages)):
        L = a.beam.length
        bad = [x for x in s if not 1e-9 * L < x <= L * (1 + 1e-9)]
        if bad:
            raise OptionError(f"station x = {bad[0]!r} m on appendage {a.label or k + 1!r}: a load-adapted station lies "
                              f"in (0, L = {L:g}] m from the root (a moment at the clamped root has no shape: "
                              "it acts on the hub alone)")
    return st


def hub_basis_stations(scene) -> tuple:
    """Per appendage of a HubScene: the x [m] from its root of its point-moment loads and point-moment
    actuators, sorted and unique; a moment at the clamped root (x = 0) is left out: the root does
    not turn relative to the hub, the moment acts on the hub alone and needs no shape."""
    st = [set() for _ in scene.appendages]
    for pm in scene.point_moments:
        st[pm.member].add(float(pm.x))
    labels = [a.label for a in scene.appendages]
    for ct in scene.controllers:
        if getattr(ct, "actuator", None) == "point_moment" and ct.actuator_x is not None:
            k = 0 if ct.actuator_appendage is None else labels.index(ct.actuator_appendage)
            st[k].add(float(ct.actuator_x))
    return tuple(tuple(sorted(x for x in s if x > 1e-9 * a.beam.length)) for s, a in zip(st, scene.appendages))


def hub_stations_for(scene, basis) -> tuple | None:
    """The stations of ``basis`` on a hub scene: None or 'clamped-free' (the plain modes), 'load-adapted'
    (:func:`hub_basis_stations`), or per-appendage stations given explicitly."""
    if basis is None or basis in ("clamped-free", "free-free"):
        return None
    if basis == "load-adapted":
        st = hub_basis_stations(scene)
        if not any(st):
            raise OptionError("basis 'load-adapted' adds a shape per point moment, but the hub scene has no point_moment "
                              "load and no point_moment actuator away from an appendage's root: use the default basis")
        return st
    if isinstance(basis, str):
        raise OptionError(f"unknown basis {basis!r} for a hub scene: choose 'clamped-free' (the default) or "
                          "'load-adapted'")
    return _check_stations(basis, scene.appendages)


def load_hub_model(scene_or_hub, model="F", *, effects=None, n_axial=None, n_bending=None, appendages=None,
                   basis=None) -> HubModel:
    """A :class:`HubModel` for a :class:`HubScene` (or a :class:`Hub` with ``appendages``).

    ``basis``: None or 'clamped-free' (each appendage's clamped-free modes), 'load-adapted' (a HubScene:
    one static-correction shape per point-moment station of an appendage, :func:`hub_basis_stations`),
    or explicit stations: one sequence of x [m] from the root per appendage."""
    if isinstance(scene_or_hub, HubScene):
        hub, apps = scene_or_hub.hub, scene_or_hub.appendages
        stations = hub_stations_for(scene_or_hub, basis)
    else:
        hub, apps = scene_or_hub, appendages
        if basis == "load-adapted":
            raise OptionError("basis 'load-adapted' reads the stations from a hub scene: pass the HubScene, or the "
                              "stations per appendage explicitly")
        stations = None if basis in (None, "clamped-free") else _check_stations(basis, tuple(apps))
    eff, name = resolve_effects(model, effects)
    from flexbeam.structure.modes import _check_count

    if "axial" in eff:
        n_axial = 2 if n_axial is None else _check_count("n_axial", n_axial)
    else:
        if n_axial not in (None, 0):
            raise OptionError(f"n_axial = {n_axial!r} but model {name} has no axial dofs (effect 'axial' is off): "
                              "omit n_axial or set it to 0")
        n_axial = 0
    n_bending = 4 if n_bending is None else _check_count("n_bending", n_bending)
    if n_bending < 1:
        raise OptionError("a hub model needs n_bending >= 1")
    return HubModel(eff, name, hub, apps, n_axial, n_bending, stations)


# --------------------------------------------------------------------------------------------
# what flexbeam.runtime.simulate asks of a hub run
# --------------------------------------------------------------------------------------------
def prepare_hub_run(scene, model, n_axial, n_bending, effects, basis, axial, backend, method):
    """(model, axial, backend, method, reason) of a hub scene's run, with the options checked."""
    if isinstance(model, HubModel):
        if n_axial is not None or n_bending is not None or effects is not None:
            raise OptionError("model is already built (a HubModel): pass n_axial, n_bending and effects to "
                              "load_hub_model instead")
        if model.hub != scene.hub or model.appendages != scene.appendages:
            raise OptionError("the hub model was built for another hub or other appendages than the scene's: "
                              "build it with load_hub_model(scene, ...)")
        if basis is not None and _check_stations(hub_stations_for(scene, basis), scene.appendages) != model.stations:
            raise OptionError("model is already built (a HubModel) with another basis: pass basis to load_hub_model "
                              "instead")
        mdl = model
    else:
        mdl = load_hub_model(scene, model, effects=effects, n_axial=n_axial, n_bending=n_bending, basis=basis)
    if axial not in ("auto", "dynamic"):
        raise OptionError(f"axial = {axial!r} is not available on hub scenes yet: the reduced and quasi-static axial "
                          "dofs need the generated stretch and reduced system of the clamped description, which "
                          "`make derive` does not write for hubs yet (docs/ARCHITECTURE.md); use axial='dynamic'")
    if backend not in ("auto", "numpy", "c"):
        raise OptionError(f"backend {backend!r} is not available for hub scenes: choose 'numpy' or 'c' (the C kernels "
                          "of the appendages with SciPy's solvers)")
    if backend == "auto":  # $FLEXBEAM_BACKEND, else the appendages' C kernels where a compiler exists
        import os

        env = os.environ.get("FLEXBEAM_BACKEND", "auto") or "auto"
        backend = env if env in ("numpy", "c") else "auto"
    if backend == "auto":
        from flexbeam.runtime import cbackend

        try:
            cbackend.kernel_source(mdl.module.__name__)
            backend = "c" if cbackend.find_compiler() is not None else "numpy"
        except cbackend.fast.NotCompilable:
            backend = "numpy"
    if method is None and mdl.n_axial:
        method, reason = "Radau", ("default with axial dofs: the clamped-free axial modes make the system stiff "
                                   "(Radau against DOP853 on kane: docs/hub.md)")
    elif method is None:
        method, reason = "DOP853", "default without axial dofs (explicit, non-stiff)"
    else:
        reason = "chosen by the user"
    if method not in HUB_METHODS:
        raise OptionError(f"method {method!r} is not available for hub scenes: choose one of {', '.join(HUB_METHODS)}")
    if backend == "c":
        reason += "; the appendages' C kernels with SciPy's solver"
    return mdl, "dynamic", backend, method, reason


def c_kernel(mdl: HubModel):
    """The appendages' C kernel (flexbeam.runtime.cbackend.hub_rhs) for HubModel.rhs."""
    from flexbeam.runtime import cbackend

    try:
        lib = cbackend.library(mdl.module.__name__)
    except cbackend.fast.NotCompilable as exc:
        raise OptionError(f"backend 'c' is not available for this hub run: {exc}") from None
    return cbackend.hub_rhs(lib, mdl.integrals, mdl.n_axial, mdl.n_bending)


def hub_outputs(scene, mdl: HubModel, loads, t, nus, nuds, loop, geometry: HubModel | None = None) -> dict:
    """Per sample: the tips (n_t, n_appendages, 2) in each mount frame, the hub torque (prescribed: what the
    drive supplies, the θ row's residual; free: the applied torque, the controller's included), energy and
    angular momentum. ``geometry``: the model whose kinematics place the tips and points (default ``mdl``;
    :meth:`HubModel.with_foreshortening` for output_foreshortening)."""
    geo = mdl if geometry is None else geometry
    nt, na = len(t), len(mdl.appendages)
    tips, torque, energy, H = np.zeros((nt, na, 2)), np.zeros(nt), np.zeros(nt), np.zeros(nt)
    names = scene.point_names
    P = geo.points([(k, a.beam.length) for k, a in enumerate(mdl.appendages)])
    points = {nm: np.zeros((nt, 2)) for nm in names}
    for i in range(nt):
        nu, nud = nus[i], nuds[i]
        for k in range(na):
            tips[i, k] = geo.tip(k, nu)
        xy = geo.point_positions(nu, P)
        for k, nm in enumerate(names):
            points[nm][i] = xy[k]
        if loop is not None:
            loop.hold_at(float(t[i]))
        F = loads(float(t[i]), nu)
        if scene.prescribed:
            _, _, thdd = scene.motion(float(t[i]))
            M, f = mdl.rhs(nu, nud)
            if F is not None:
                f = f + F
            acc = np.zeros(mdl.n)
            acc[2] = thdd
            acc[3:] = np.linalg.solve(M[3:, 3:], f[3:] - M[3:, 2] * thdd)
            torque[i] = M[2] @ acc - f[2]
        else:
            tq = scene.torque(float(t[i])) if scene.torque is not None else 0.0
            tq += sum(g.profile(float(t[i])) for g in scene.generalized if g.dof == "theta")
            if loop is not None and "torque" in loop.act.names:
                tq += loop.act.u[loop.act.names.index("torque")]
            torque[i] = tq
        energy[i] = mdl.energy(nu, nud)
        H[i] = mdl.angular_momentum(nu, nud)
    if loop is not None:
        loop.restore()
    return {"tips": tips, "torque": torque, "energy": energy, "angmom": H, "points": points}
