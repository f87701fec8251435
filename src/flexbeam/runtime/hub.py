"""A rigid hub with cantilevered appendages (issue 13): the generated hub models, assembled.

Each appendage k is one beam clamped at its root x = r (the hub radius) to the hub, mounted at the
angle α_k. Its equations are the generated model of the clamped description (derive.beam.HUB,
``flexbeam_generated.eom_hub_<letters>``) in the appendage's own frame — the hub frame turned by
α_k — so they are evaluated with θ + α_k in place of the hub angle θ. The rows x_b, y_b (inertial
components of the hub centre) and θ (moments about the hub centre) of all appendages add up; the
hub's own mass and inertia enter once (they are passed with the first appendage). The
deformation rows are each appendage's own.

Coordinates: ν = (x_b, y_b, θ, q⁽¹⁾, η⁽¹⁾, q⁽²⁾, η⁽²⁾, …) — the hub centre [m], the hub angle [rad],
then each appendage's axial and bending modal coordinates (clamped-free modes, mass-normalised).

Hub motion:
- ``prescribed``: the hub centre is fixed and θ(t), θ̇(t), θ̈(t) are given (rheonomic: θ is not an
  unknown). Only the deformation rows are integrated, M_dd z̈ = f_d − M_dθ θ̈; the torque the drive
  must supply is the θ row's residual (column ``torque``).
- ``free``: the hub and its appendages float; a torque profile on the hub drives them.

The runtime uses NumPy and SciPy's solve_ivp (the compiled backend's DOP853 driver is generated for
the free beam only). It never imports SymPy.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import numbers
import time
from dataclasses import dataclass, field

import numpy as np

import flexbeam_generated as _gen

from flexbeam.errors import OptionError, ParameterError, SolverError
from flexbeam.runtime.model import EFFECTS, resolve_effects
from flexbeam.structure.modes import Basis, Beam, modal_integrals, point_eval

__all__ = ["HubModel", "HubResult", "load_hub_model", "simulate_hub", "HUB_METHODS"]

from flexbeam.scenes.hub import (Appendage, ConstantRate, Hub, HubScene, KaneSpinUp,  # noqa: F401 (re-exported)
                                 _real, free_beam_only, kane_beam, kane_scene, uniform_beam_only)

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


class HubModel:
    """The assembled equations M(ν) ν̈ = f(ν, ν̇) + F of a hub with appendages for one effect set."""

    def __init__(self, effects, name: str, hub: Hub, appendages, n_axial: int, n_bending: int):
        self.effects = frozenset(effects)
        self.name = name
        self.hub = hub
        self.appendages = tuple(appendages)
        self.n_axial, self.n_bending = n_axial, n_bending
        try:
            modname = _gen.CONFIGURATIONS[DESCRIPTION][self.effects]
        except (AttributeError, KeyError):
            raise OptionError("the generated hub models are missing: run `make derive`") from None
        self.module = importlib.import_module("flexbeam_generated." + modname)
        self.basis = Basis(family="clamped-free", root=hub.radius)
        self.integrals = []
        self.member_modes = []  #: per appendage: its flexbeam.structure.MemberModes (lumped bodies) or None
        for k, a in enumerate(self.appendages):
            if a.bodies:  # the clamped member's FE modes, with the bodies (derive: Jphi, Jphiphi)
                from flexbeam.structure import member_modes

                mm = member_modes(a.member(hub.radius), n_axial, n_bending)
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

    def energy(self, nu, nud) -> float:
        T = U = 0.0
        for k, I in enumerate(self.integrals):
            nuk, nudk = self._local(k, nu, True), self._local(k, nud, False)
            T += float(self.module.kinetic_energy(nuk, nudk, I))
            U += float(self.module.potential_energy(nuk, I))
        return T + U

    def angular_momentum(self, nu, nud) -> float:
        """About the hub centre: row θ of M times ν̇ [kg m²/s] (the hub centre at rest)."""
        M, _ = self.rhs(nu, nud)
        return float(M[2] @ np.asarray(nud, float))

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
                f"n_axial={self.n_axial}, n_bending={self.n_bending}, hub r={self.hub.radius:g} m)")


def load_hub_model(scene_or_hub, model="F", *, effects=None, n_axial=None, n_bending=None, appendages=None) -> HubModel:
    """A :class:`HubModel` for a :class:`HubScene` (or a :class:`Hub` with ``appendages``)."""
    if isinstance(scene_or_hub, HubScene):
        hub, apps = scene_or_hub.hub, scene_or_hub.appendages
    else:
        hub, apps = scene_or_hub, appendages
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
    return HubModel(eff, name, hub, apps, n_axial, n_bending)


# --------------------------------------------------------------------------------------------
# simulation
# --------------------------------------------------------------------------------------------
@dataclass
class HubResult:
    """Trajectory of a hub run (the same bookkeeping as flexbeam.runtime.simulate.Result)."""

    scene: HubScene
    model: HubModel
    method: str
    rtol: float
    atol: float
    t: np.ndarray
    nu: np.ndarray
    nud: np.ndarray
    tips: np.ndarray  #: (n_t, n_appendages, 2) tip (u, v) in each appendage's mount frame [m]
    torque: np.ndarray  #: the hub torque (prescribed: what the drive supplies; free: the applied one) [N m]
    energy: np.ndarray
    status: str = "success"
    message: str = ""
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    nsteps: int = 0
    cpu_time: float = 0.0
    wall_time: float = 0.0
    warnings: list = field(default_factory=list)
    backend: str = "numpy"
    method_reason: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def columns(self) -> dict:
        """t, theta, theta_dot, tip_u, tip_v (first appendage; tip_u_k, tip_v_k for the others), torque,
        energy, then the modal coordinates."""
        cols = {"t": self.t, "theta": self.nu[:, 2], "theta_dot": self.nud[:, 2]}
        for k in range(self.tips.shape[1]):
            sfx = "" if k == 0 else f"_{k + 1}"
            cols["tip_u" + sfx] = self.tips[:, k, 0]
            cols["tip_v" + sfx] = self.tips[:, k, 1]
        cols["torque"] = self.torque
        cols["energy"] = self.energy
        if not self.scene.prescribed:
            cols["xc"], cols["yc"] = self.nu[:, 0], self.nu[:, 1]
        for i, nm in enumerate(self.model.coordinate_names()[3:]):
            cols[nm] = self.nu[:, 3 + i]
        return cols

    def meta(self) -> dict:
        from flexbeam.runtime.result import run_record

        sc, m = self.scene, self.model
        return {
            **run_record(self), "scene": sc.name, "params": dict(sc.params),
            "configuration": "hub", "model": m.name,
            "effects": [e for e in EFFECTS if e in m.effects], "n_axial": m.n_axial, "n_bending": m.n_bending,
            "appendages": len(m.appendages), "hub": dataclasses.asdict(sc.hub),
            "motion": sc.motion.describe() if hasattr(sc.motion, "describe") else ("free" if sc.motion is None else "prescribed"),
            "basis": m.basis.describe(), "axial": "dynamic" if m.n_axial else "none",
            "output_foreshortening": False,
        }


HUB_METHODS = ("DOP853", "RK45", "Radau", "BDF", "LSODA")


def simulate_hub(scene: HubScene, model="F", *, n_axial=None, n_bending=None, effects=None, method=None,
                 rtol=None, atol=None, progress=None, max_deflection: float | None = None, **ignored) -> HubResult:
    """Integrate a hub scene; never raises on divergence (status 'diverged', partial result kept).

    max_deflection: stop when a tip deflection |v| exceeds it [m] (default: the appendage length,
    beyond which the small-deformation models mean nothing)."""
    from scipy.integrate import solve_ivp

    backend = ignored.pop("backend", None) or "numpy"
    if backend not in ("auto", "numpy", "c"):
        raise OptionError(f"backend {backend!r} is not available for hub scenes: choose 'numpy' or 'c' (the C "
                          "kernels of the appendages with SciPy's solvers)")
    unsupported = {k: v for k, v in ignored.items() if v not in (None, False, "auto", "dynamic", "numpy", True)}
    if unsupported:
        raise OptionError(f"option(s) {', '.join(sorted(unsupported))} are not available for hub scenes yet "
                          "(the hub runtime is NumPy + SciPy only, dynamic axial dofs)")
    if not isinstance(scene, HubScene):
        raise OptionError(f"simulate_hub needs a flexbeam.scenes.hub.HubScene, got {type(scene).__name__}")
    m = model if isinstance(model, HubModel) else load_hub_model(scene, model, effects=effects, n_axial=n_axial,
                                                                  n_bending=n_bending)
    if method is None and m.n_axial:
        method, reason = "Radau", ("default with axial dofs: the clamped-free axial modes make the system stiff "
                                   "(Radau against DOP853 on kane: docs/hub.md)")
    elif method is None:
        method, reason = "DOP853", "default without axial dofs (explicit, non-stiff)"
    else:
        reason = "chosen by the user"
    if method not in HUB_METHODS:
        raise OptionError(f"method {method!r} is unknown: choose one of {', '.join(HUB_METHODS)}")
    rtol = 1e-8 if rtol is None else _real("rtol", rtol, gt=0.0)
    atol = rtol if atol is None else _real("atol", atol, gt=0.0)
    limit = max_deflection if max_deflection is not None else max(a.beam.length for a in m.appendages)
    n, d = m.n, slice(3, m.n)
    nd = n - 3
    kernel = None
    if backend == "c":  # asked for explicitly ('auto' stays on NumPy for hub scenes)
        from flexbeam.runtime import cbackend
        try:
            lib = cbackend.library(m.module.__name__)
        except cbackend.fast.NotCompilable as exc:
            raise OptionError(f"backend 'c' is not available for this hub run: {exc}") from None
        kernel = cbackend.hub_rhs(lib, m.integrals, m.n_axial, m.n_bending)
    counters = {"nfev": 0}
    prescribed = scene.prescribed

    def full_state(t, y):
        nu, nud = np.zeros(n), np.zeros(n)
        if prescribed:
            th, thd, thdd = scene.motion(t)
            nu[2], nud[2] = th, thd
            nu[d], nud[d] = y[:nd], y[nd:]
            return nu, nud, thdd
        nu[:], nud[:] = y[:n], y[n:]
        return nu, nud, None

    def applied_torque(t):
        return float(scene.torque(t)) if scene.torque is not None else 0.0

    def deriv(t, y):
        counters["nfev"] += 1
        if progress is not None and counters["nfev"] % 500 == 0:
            progress(t, scene.t_end)
        nu, nud, thdd = full_state(t, y)
        M, f = m.rhs(nu, nud, kernel)
        if prescribed:
            acc = np.linalg.solve(M[d, d], f[d] - M[d, 2] * thdd)
            return np.concatenate([y[nd:], acc])
        f[2] += applied_torque(t)
        acc = np.linalg.solve(M, f)
        return np.concatenate([y[n:], acc])

    def diverged(t, y):
        nu, _, _ = full_state(t, y)
        return limit - max(abs(m.tip(k, nu)[1]) for k in range(len(m.appendages)))

    diverged.terminal = True
    t_out = scene.output_times()
    y0 = np.zeros(2 * (nd if prescribed else n))
    if scene.motion is not None:
        breaks = tuple(getattr(scene.motion, "edges", lambda: ())())
    else:
        breaks = tuple(scene.torque.breakpoints) if scene.torque is not None else ()
    edges = [0.0] + sorted({float(e) for e in breaks if 0.0 < e < scene.t_end}) + [scene.t_end]
    c0, w0 = time.process_time(), time.perf_counter()
    ts, ys, status, message = [], [], "success", ""
    nsteps = njev = nlu = 0
    y = y0
    try:
        for a, b in zip(edges[:-1], edges[1:]):
            sel = t_out[(t_out >= a) & (t_out <= b)]
            if ts and len(sel) and sel[0] <= ts[-1][-1]:
                sel = sel[1:]
            sol = solve_ivp(deriv, (a, b), y, method=method, rtol=rtol, atol=atol, events=diverged,
                            dense_output=True)
            nsteps += max(len(sol.t) - 1, 0)
            njev += getattr(sol, "njev", 0) or 0
            nlu += getattr(sol, "nlu", 0) or 0
            sel = sel[sel <= sol.t[-1]]
            if len(sel):
                ts.append(sel)
                ys.append(sol.sol(sel).T)
            if sol.status == 1:
                status, message = "diverged", (f"tip deflection exceeded {limit:g} m at t = {sol.t[-1]:.6g} s: "
                                               f"model {m.name} diverges (the zero-order models do above the first "
                                               "bending frequency)")
                break
            if sol.status != 0:
                status, message = "failed", f"integrator: {sol.message}"
                break
            y = sol.y[:, -1]
            if progress is not None:
                progress(b, scene.t_end)
    except np.linalg.LinAlgError as exc:
        status, message = "failed", f"singular mass matrix ({exc}): check the hub and appendage data"
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    T = np.concatenate(ts) if ts else np.zeros(0)
    Y = np.concatenate(ys) if ys else np.zeros((0, len(y0)))
    NU, NUD, TIPS, TQ, EN = (np.zeros((len(T), n)), np.zeros((len(T), n)), np.zeros((len(T), len(m.appendages), 2)),
                             np.zeros(len(T)), np.zeros(len(T)))
    for i, (t, yy) in enumerate(zip(T, Y)):
        nu, nud, thdd = full_state(t, yy)
        NU[i], NUD[i] = nu, nud
        for k in range(len(m.appendages)):
            TIPS[i, k] = m.tip(k, nu)
        if prescribed:  # the drive torque: residual of the θ row, M[θ]·ν̈ − f_θ
            M, f = m.rhs(nu, nud)
            acc = np.zeros(n)
            acc[2] = thdd
            acc[d] = np.linalg.solve(M[d, d], f[d] - M[d, 2] * thdd)
            TQ[i] = M[2] @ acc - f[2]
        else:
            TQ[i] = applied_torque(t)
        EN[i] = m.energy(nu, nud)
    return HubResult(scene, m, method, rtol, atol, T, NU, NUD, TIPS, TQ, EN, status, message,
                     counters["nfev"], njev, nlu, nsteps, cpu, wall, [], "c" if kernel is not None else "numpy", reason)
