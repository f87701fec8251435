"""The runtime: integrate a generated model on a scene.

State y = (ν, ν̇); the generated model gives M(ν) and f = Q − Kν, the scene's loads are projected
with the generated load projection, and ν̈ = M⁻¹(f + F_ext). Integration is done step by step
with SciPy's `OdeSolver` classes (the engines behind `solve_ivp`) so that the run can report
progress, check validity at every step, stop cleanly and keep the partial result.

Implicit methods (Radau, BDF) get the analytic Jacobian of the generated code:

    ∂ν̈/∂ν  = −M⁻¹ (∂R/∂ν − ∂F_ext/∂ν),   ∂ν̈/∂ν̇ = −M⁻¹ ∂R/∂ν̇,   R = Mν̈ + Kν − Q.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate

from .errors import OptionError, SolverError
from .model import EFFECTS, Model, ModelWarning, load_model
from .modes import Basis

METHODS = {
    "RK45": integrate.RK45,
    "DOP853": integrate.DOP853,
    "RK23": integrate.RK23,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "LSODA": integrate.LSODA,
}
IMPLICIT = {"Radau", "BDF", "LSODA"}
#: beyond this tip deflection (fraction of L) a run is declared diverged
DIVERGED_DEFLECTION = 1.0
#: small-deformation limit of the models (fraction of L): a warning, or a stop with stop_on_invalid
VALID_DEFLECTION = 0.05


#: the values of simulate(axial=...)
AXIAL_OPTIONS = ("dynamic", "quasistatic", "dynamic-equilibrium", "reduced", "auto")

#: axial='auto' reduces the axial dofs when ε = ω_slow / ω_axial,1 is at most this (the reduction's
#: relative error in the stretch and its rate is O(ε²), derive/axial.py; docs/axial.md)
REDUCED_EPS_MAX = 0.25
#: the reduced axial dofs drop the axial damping Dψ q̇ (relative size β ω): allowed up to this
REDUCED_DAMPING_MAX = 0.05
#: ... and when the highest bending mode kept is at most this times ω_a1 (its Coriolis forcing
#: 2θ̇ Mψφ η̇ of the axial dofs oscillates at its frequency: error (ω_b/ω_a1)² of its share)
REDUCED_BENDING_MAX = 0.5


_GL = np.polynomial.legendre.leggauss(32)


def _abs_integral(prof, t_end: float) -> float:
    """∫₀^t_end |prof(t)| dt: 32-point Gauss–Legendre on each smooth piece (between the profile's
    breakpoints, inside its support), so a run with loads pays ~1 ms for it, not a dense grid."""
    if prof.is_zero:
        return 0.0
    t0, t1 = prof.support
    lo, hi = max(0.0, float(t0)), min(t_end, float(t1))
    if not lo < hi:
        return 0.0
    cuts = sorted({lo, hi, *(float(b) for b in prof.breakpoints if lo < b < hi)})
    x, w = _GL
    total = 0.0
    for a, b in zip(cuts, cuts[1:]):
        h = 0.5 * (b - a)
        total += h * sum(wk * abs(prof(a + h * (xk + 1.0))) for xk, wk in zip(x, w))
    return float(total)


def spin_rate_bound(scene) -> float:
    """An upper bound of |θ̇| over the run [rad/s]: (|H₀| + ∫|τ| dt) / J_s with H₀ = J_s θ̇₀ and τ
    every moment the loads can exert about the centroid (point moments, generalized θ loads, and
    |x|·|f| of each point force: its arm along the undeformed beam). J_s = M L²/12 is the rigid
    inertia, a lower bound of J (the centrifugal stretch only raises it), so the bound holds for any
    spin-up or slew, not only for the initial rate (a spin-up from rest starts at θ̇ = 0)."""
    J = float(scene.beam.J_s)
    t_end = float(scene.t_end)
    h = abs(J * float(scene.initial.omega))
    for pm in scene.point_moments:
        h += _abs_integral(pm.moment, t_end)
    for g in scene.generalized:
        if g.dof == "theta":
            h += _abs_integral(g.profile, t_end)
    for pf in scene.point_forces:
        arm = abs(float(pf.x))
        if arm == 0.0:
            continue
        if pf.frame == "body":  # a follower: only its transverse component turns the beam
            h += arm * _abs_integral(pf.fy, t_end)
        else:
            h += arm * (_abs_integral(pf.fx, t_end) + _abs_integral(pf.fy, t_end))
    return h / J


def axial_reduction_check(model: Model, scene, controller=None) -> tuple[bool, str, float]:
    """(ok, why, ε): may the axial dofs of `model` be reduced on `scene` (axial='reduced')?

    The reduction keeps the stretch and its rate on the slow manifold of the axial block, dropping
    M_qq q̈: a singular perturbation with error O(ε²), ε = ω_slow / ω_a1, where ω_slow is the
    fastest slow time scale that drives the axial dofs: the highest spin rate the run can reach
    (spin_rate_bound: the initial rate plus what the loads' moments can add; the centrifugal
    stretch θ̇² Sxψ and the softening K_qq(θ̇) = Kψ − θ̇² Mψψ) and the loads' shortest smooth
    segment (2π / gap); the highest bending frequency kept (the Coriolis forcing 2θ̇ Mψφ η̇) must
    stay below REDUCED_BENDING_MAX ω_a1. It refuses
    what it cannot carry: an initial axial perturbation (a free axial vibration), loads with axial
    components that jump (a pulse: the axial modes ring), a closed loop (held commands jump)."""
    if model.n_axial == 0:
        return False, "no axial dofs", 0.0
    if scene.initial.axial:
        return False, "the scene perturbs the axial modes initially (a free axial vibration to integrate)", math.inf
    if controller or getattr(scene, "controllers", ()):
        return False, "closed loop: the held commands jump at every sample instant", math.inf
    wa = float(model.frequencies["axial"][0])
    t_end = float(scene.t_end)
    w = [spin_rate_bound(scene)]
    for pf in scene.point_forces:
        axial_part = [pf.fx] + ([pf.fy] if pf.frame != "body" else [])  # dead loads rotate into the axis
        for prof in axial_part:
            if prof.is_zero:
                continue
            bps = sorted(b for b in set(prof.breakpoints) if 0.0 <= b <= t_end)
            for b in bps:
                d = 1e-9 * max(1.0, abs(b))
                if abs(prof(b + d) - prof(b - d)) > 1e-9 * max(1.0, abs(prof(b + d)), abs(prof(b - d))):
                    return False, (f"a point force with axial components jumps at t = {b:g} s (the axial modes ring: "
                                   "integrate them)"), math.inf
            gaps = [b2 - b1 for b1, b2 in zip(bps, bps[1:]) if b2 > b1]
            if gaps:
                w.append(2 * math.pi / min(gaps))
    for g in scene.generalized:
        if g.dof.startswith("q"):
            return False, f"a generalized load acts on the axial dof {g.dof}", math.inf
    wb = float(model.frequencies["bending"][-1]) if model.n_bending else 0.0
    eps = max(w) / wa
    if wb > REDUCED_BENDING_MAX * wa:
        return False, (f"the highest bending mode kept ({wb:.4g} rad/s) is above {REDUCED_BENDING_MAX:g} x the first axial "
                       f"frequency {wa:.4g} rad/s: its Coriolis forcing of the axial dofs is not quasi-static"), max(eps, wb / wa)
    if eps > REDUCED_EPS_MAX:
        return False, (f"ε = ω_slow/ω_a1 = {max(w):.4g}/{wa:.4g} = {eps:.3g} > {REDUCED_EPS_MAX:g}: the spin or the loads "
                       "are not slow enough for the axial modes"), eps
    damp = ""
    I = getattr(model, "integrals", None)  # (the advisor passes a sketch of the model with axial_damping = β)
    beta = (float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(I.Kpsi, I.Dpsi))))) if I is not None and np.any(I.Dpsi)
            else float(getattr(model, "axial_damping", 0.0)))
    if beta > 0.0:  # the reduction drops the axial damping Dψ q̇: relative size β ω (derive/axial.py)
        delta = beta * max(max(w), wb)
        if delta > REDUCED_DAMPING_MAX:
            return False, (f"the axial damping (β = {beta:.3g} s) at the motion's {max(max(w), wb):.4g} rad/s is "
                           f"β ω = {delta:.3g} > {REDUCED_DAMPING_MAX:g} of the stretch: the reduction, which drops it, "
                           "would not hold"), max(eps, delta)
        damp = f"; the dropped axial damping β ω = {delta:.2g} relative"
    return True, (f"ε = ω_slow/ω_a1 = {max(w):.4g}/{wa:.4g} = {eps:.3g} <= {REDUCED_EPS_MAX:g} and the highest bending "
                  f"mode at {wb / wa:.2g} ω_a1 (<= {REDUCED_BENDING_MAX:g}): relative error of the stretch and its rate "
                  f"O(ε²) = {eps * eps:.2g}{damp}"), eps


#: on the compiled backend, explicit DOP853 is kept for integrated axial dofs up to this ratio of the
#: highest axial to the highest bending frequency (its stability-bound step count grows with the
#: ratio; the compiled explicit step is ~8x cheaper than SciPy's Radau step, bench/REPORT.md)
COMPILED_EXPLICIT_RATIO = 100.0


def default_method(model: Model, axial: str = "dynamic", scene=None, compiled: bool = False) -> tuple[str, str]:
    """(method, reason) for a run; `compiled`: the compiled (numba) DOP853 is available for it.

    Stiff means: fast modes present but not excited, so that an explicit method would be held to
    tiny steps by stability alone. The axial modes are fast (122 rad/s and up for the paper's beam);
    when they are integrated and start at rest relative to a non-spinning frame, the loads move them
    quasi-statically and the problem is stiff: on the NumPy backend, implicit Radau with the
    generated analytic Jacobian. When the scene starts spinning with unstretched axial dofs (or with
    an axial perturbation), the undamped axial vibration is excited and must be resolved for
    accuracy anyway: the explicit DOP853 is then the cheaper choice. On the compiled backend an
    explicit step costs so little (no Python per step, no Newton iteration, no LU) that DOP853 held
    to the stability bound of the axial modes is still 10-18x faster than Radau on the standard
    scenes at the same error (bench/REPORT.md); it is chosen unless the highest axial frequency
    exceeds COMPILED_EXPLICIT_RATIO times the highest bending frequency. Without axial dofs (or with
    quasi-static ones): DOP853.
    """
    if model.n_axial == 0:
        return "DOP853", "no axial dofs (non-stiff): explicit DOP853 (8th order)"
    if axial == "quasistatic":
        return "DOP853", "axial dofs quasi-static (no stiff modes left): explicit DOP853 (8th order)"
    if axial == "reduced":
        return "DOP853", "axial dofs reduced (stretch and its rate on the slow manifold, no stiff modes left): explicit DOP853 (8th order)"
    w = model.frequencies["axial"][-1]
    wb = model.frequencies["bending"][-1] if model.n_bending else model.frequencies["axial"][0] / 10
    excited = scene is not None and axial == "dynamic" and (scene.initial.omega != 0.0 or bool(scene.initial.axial))
    if excited:
        return "DOP853", (
            f"axial dofs present (highest axial frequency {w:.4g} rad/s vs bending {wb:.4g} rad/s) and excited by the "
            "initial state (spin with unstretched axial dofs): their undamped vibration must be resolved, so the "
            "explicit DOP853 is cheaper than an implicit method here (axial='dynamic-equilibrium' starts them at "
            "equilibrium; axial='quasistatic' removes them)"
        )
    if compiled and w <= COMPILED_EXPLICIT_RATIO * wb:
        return "DOP853", (
            f"axial dofs present (highest axial frequency {w:.4g} rad/s, {w / wb:.0f}x the highest bending frequency "
            f"{wb:.4g} rad/s, at most {COMPILED_EXPLICIT_RATIO:g}x): the compiled explicit DOP853, held to their "
            "stability bound, is cheaper than implicit Radau (method='Radau' to override)"
        )
    return "Radau", (
        f"axial dofs present and stiff (highest axial frequency {w:.4g} rad/s vs bending {wb:.4g} rad/s, not excited "
        "by the initial state" + (f", more than {COMPILED_EXPLICIT_RATIO:g}x the bending frequency" if compiled else "")
        + "): implicit Radau with the generated analytic Jacobian"
    )


@dataclass
class Result:
    """Trajectory and bookkeeping of one run (like SciPy's OdeResult)."""

    scene: object
    model: Model
    method: str
    method_reason: str
    rtol: float
    atol: float
    t: np.ndarray
    nu: np.ndarray
    nud: np.ndarray
    points: dict
    energy: np.ndarray
    angular_momentum: np.ndarray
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
    compile_time: float = 0.0
    output_foreshortening: bool = False
    advice: dict | None = None
    control: object = None  #: a flexbeam.control.ControlRecord for closed-loop runs
    #: how the axial dofs were treated: 'dynamic', 'dynamic-equilibrium', 'reduced', 'quasistatic'
    #: ('none' without axial dofs); axial='auto' resolves to 'reduced' or 'dynamic'
    axial: str = "dynamic"
    #: work done by the structural damping from t = 0 [J] (None for an undamped model): E(t) +
    #: dissipated(t) = E(0) + the loads' work. From the dissipated power ν̇ᵀDν̇ at the output samples
    #: by the cumulative Simpson rule (its error falls as (ω dt_out)⁴; docs/structure.md)
    dissipated: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def columns(self) -> dict:
        """Output columns: SPEC §6 first (t, xl, yl, xm, ym, xr, yr, xc, yc, theta), then extras."""
        cols = {"t": self.t}
        for name in ("l", "m", "r"):
            cols["x" + name] = self.points[name][:, 0]
            cols["y" + name] = self.points[name][:, 1]
        cols["xc"], cols["yc"], cols["theta"] = self.nu[:, 0], self.nu[:, 1], self.nu[:, 2]
        for name, xy in self.points.items():
            if name not in ("l", "m", "r"):
                cols["x" + name] = xy[:, 0]
                cols["y" + name] = xy[:, 1]
        cols["energy"] = self.energy
        if self.dissipated is not None:
            cols["dissipated"] = self.dissipated
        cols["angmom"] = self.angular_momentum
        cols["omega"] = self.nud[:, 2]
        for i, nm in enumerate(self.model.coordinate_names()[3:]):
            cols[nm] = self.nu[:, 3 + i]
        if self.control is not None:  # the held commands (zero-order hold, right-continuous)
            for nm, v in self.control.held(self.t).items():
                cols["u_" + nm] = v
        return cols

    def meta(self) -> dict:
        sc = self.scene
        return {
            **run_record(self),
            "scene": getattr(sc, "name", str(sc)),
            "params": dict(getattr(sc, "params", {})),
            "model": self.model.name,
            "effects": [e for e in EFFECTS if e in self.model.effects],
            "n_axial": self.model.n_axial,
            "n_bending": self.model.n_bending,
            "basis": self.model.basis.to_dict() | {"description": self.model.basis.describe()},
            **({"member": self.model.member.to_dict()} if self.model.member is not None else {}),
            **({"damping": {"beta": self.model.beam.damping, "modal": list(self.model.beam.modal_damping)}}
               if self.model.is_damped else {}),
            "axial": self.axial,
            "compile_time": self.compile_time,
            "output_foreshortening": self.output_foreshortening,
            **({"advice": self.advice} if self.advice is not None else {}),
            **({"controllers": list(self.control.controllers), "control_samples": int(len(self.control.t))}
               if self.control is not None else {}),
        }


def dissipated_work(model, t, nud) -> np.ndarray | None:
    """W_d(t) = ∫₀ᵗ ν̇ᵀ D ν̇ dτ [J] at the output times (None when the model is undamped): the
    generated dissipated power at each sample, integrated by the cumulative Simpson rule."""
    if not model.is_damped:
        return None
    t = np.asarray(t, float)
    if t.size == 0:
        return np.zeros(0)
    power = np.array([model.dissipation(v) for v in nud])
    if t.size < 3:
        return np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (power[1:] + power[:-1]))])
    from scipy.integrate import cumulative_simpson

    return cumulative_simpson(power, x=t, initial=0.0)


def run_record(res) -> dict:
    """The bookkeeping every run's meta file starts with (flexbeam.simulate.Result,
    flexbeam.hub.HubResult): status and message, method and its reason, backend, tolerances,
    counters, CPU and wall time, the time reached, the warnings."""
    return {
        "status": res.status, "message": res.message,
        "method": res.method, "method_reason": res.method_reason, "backend": res.backend,
        "rtol": res.rtol, "atol": res.atol, "nfev": res.nfev, "njev": res.njev, "nlu": res.nlu,
        "nsteps": res.nsteps, "cpu_time": res.cpu_time, "wall_time": res.wall_time,
        "t_reached": float(res.t[-1]) if len(res.t) else 0.0,
        "warnings": [{"t": t, "message": m} for t, m in res.warnings],
    }


class _Loads:
    """The scene's loads, prepared once: point sets, profiles, generalized-load indices."""

    def __init__(self, scene, model: Model):
        pf = list(scene.point_forces)
        self.model = model
        self.n = model.n
        self.P = model.points([p.x for p in pf]) if pf else None
        self.body = [i for i, p in enumerate(pf) if p.frame == "body"]
        self.inertial = [i for i, p in enumerate(pf) if p.frame != "body"]
        self.forces = pf
        self.np = len(pf)
        self.gen = [(model.dof_index(g.dof), g.profile) for g in scene.generalized]
        pm = list(getattr(scene, "point_moments", ()))
        self.moments = [p.moment for p in pm]
        self.Pm = model.points([p.x for p in pm]) if pm else None
        self.act = None  # held controller commands (flexbeam.control.Actuation), closed loop only

    def evaluate(self, t):
        """(fb, fi, generalized vector) at time t."""
        fb = np.zeros((self.np, 2))
        fi = np.zeros((self.np, 2))
        for i, p in enumerate(self.forces):
            v = (p.fx(t), p.fy(t))
            if p.frame == "body":
                fb[i] = v
            else:
                fi[i] = v
        g = np.zeros(self.n)
        for k, prof in self.gen:
            g[k] += prof(t)
        if self.moments:  # point moments: state-independent generalized forces (generated projection)
            g += self.model.load_projection_moment(np.zeros(self.n), self.Pm, [m(t) for m in self.moments])
        return fb, fi, g

    def __call__(self, t, nu):
        if self.np == 0 and not self.gen and not self.moments and self.act is None:
            return None
        fb, fi, g = self.evaluate(t)
        if self.np:
            g = g + self.model.load_projection(nu, self.P, fb, fi)
        if self.act is not None:
            g = g + self.act.generalized(nu)
        return g

    def jacobian(self, t, nu):
        JA = self.act.jacobian(nu) if self.act is not None else None
        if self.np == 0:
            return JA
        fb, fi, _ = self.evaluate(t)
        J = self.model.load_jacobian(nu, self.P, fb, fi)
        return J if JA is None else J + JA


def initial_state(scene, model: Model) -> np.ndarray:
    """y0 = (ν0, ν̇0) from the scene's initial conditions (modal amplitudes from end values)."""
    ic = scene.initial
    n = model.n
    nu = np.zeros(n)
    nud = np.zeros(n)
    nu[:3] = ic.x, ic.y, ic.theta
    nud[:3] = ic.vx, ic.vy, ic.omega
    tip = model.points([0.5 * model.beam.length])
    for mode, d in ic.bending:
        if mode > model.n_bending:
            raise OptionError(
                f"the scene perturbs bending mode {mode} but the model has n_bending={model.n_bending}: "
                f"use n_bending >= {mode}"
            )
        nu[3 + model.n_axial + mode - 1] = d / tip.phi[0, mode - 1]
    for mode, d in ic.axial:
        if mode > model.n_axial:
            raise OptionError(
                f"the scene perturbs axial mode {mode} but the model has n_axial={model.n_axial}"
                + (" (its effects have no axial dofs: add 'axial' or remove the perturbation)" if "axial" not in model.effects else f": use n_axial >= {mode}")
            )
        nu[3 + mode - 1] = d / tip.psi[0, mode - 1]
    return np.concatenate([nu, nud])


class _RHS:
    """f(t, y) and its Jacobian, with counters."""

    def __init__(self, model: Model, loads: _Loads):
        self.model, self.loads = model, loads
        self.n = model.n
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def _accelerations(self, t, y):
        """(nu, nud, M, nudd, t_loads): the loads use the left limit at the end of a segment."""
        n = self.n
        nu, nud = y[:n], y[n:]
        M, f = self.model.rhs(nu, nud)
        tl = min(t, self.t_hi)
        F = self.loads(tl, nu)
        if F is not None:
            f = f + F
        return nu, nud, M, np.linalg.solve(M, f), tl

    def __call__(self, t, y):
        self.nfev += 1
        _, nud, _, nudd, _ = self._accelerations(t, y)
        return np.concatenate([nud, nudd])

    def jac(self, t, y):
        self.njev += 1
        n = self.n
        nu, nud, M, nudd, tl = self._accelerations(t, y)
        Jp, Jv = self.model.residual_jacobians(nu, nud, nudd)
        JL = self.loads.jacobian(tl, nu)
        if JL is not None:
            Jp = Jp - JL
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        J[n:, :n] = -np.linalg.solve(M, Jp)
        J[n:, n:] = -np.linalg.solve(M, Jv)
        return J


class _QSRHS:
    """Right-hand side with statically condensed (quasi-static) axial dofs, NumPy path.

    The q rows with q̈ = q̇ = 0 give K44(θ̇) q = Q_q + F_q − M_qr ν̈_r; q enters M and f of the
    other rows weakly, so a fixed-point iteration (3 passes) resolves the coupling.
    """

    def __init__(self, model: Model, loads: _Loads, na: int):
        self.model, self.loads, self.na = model, loads, na
        n = model.n
        self.n, self.nr = n, n - na
        self.r = np.array([i for i in range(n) if not 3 <= i < 3 + na])
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def condense(self, t, yr):
        n, na, nr, r = self.n, self.na, self.nr, self.r
        nu = np.zeros(n)
        nud = np.zeros(n)
        nu[r], nud[r] = yr[:nr], yr[nr:]
        K44 = self.model.stiffness(nud)[3:3 + na, 3:3 + na]
        tl = min(t, self.t_hi)
        for _ in range(3):
            M, f = self.model.rhs(nu, nud)
            F = self.loads(tl, nu)
            if F is not None:
                f = f + F
            nudd_r = np.linalg.solve(M[np.ix_(r, r)], f[r])
            rhs_q = f[3:3 + na] + K44 @ nu[3:3 + na] - M[3:3 + na][:, r] @ nudd_r
            nu[3:3 + na] = np.linalg.solve(K44, rhs_q)
        return nu, nud, nudd_r

    def condense_full(self, t, yr):
        nu, nud, _ = self.condense(t, yr)
        return nu, nud

    def __call__(self, t, y):
        self.nfev += 1
        _, _, nudd_r = self.condense(t, y)
        return np.concatenate([y[self.nr:], nudd_r])


class _ReducedRHS:
    """Right-hand side with reduced axial dofs (axial='reduced'), NumPy path: the generated
    `stretch` and `reduced_system` (derive/axial.py), the same steps as the compiled driver."""

    LOAD_RATE_DT = 1e-5

    def __init__(self, model: Model, loads: _Loads, na: int):
        self.model, self.loads, self.na = model, loads, na
        n = model.n
        self.n, self.nr = n, n - na
        self.r = np.array([i for i in range(n) if not 3 <= i < 3 + na])
        self.iq = slice(3, 3 + na)
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def solve(self, t, yr):
        """(nu, nud, nudd) of the full model on the slow manifold (q̈ dropped; the stretch at ν̈_r = 0
        in its M_qr ν̈_r term, as the compiled driver: derive/axial.py, reduced_solve)."""
        n, nr, r, iq, mod, I = self.n, self.nr, self.r, self.iq, self.model.module, self.model.integrals
        nu, nud, nudd = np.zeros(n), np.zeros(n), np.zeros(n)
        nu[r], nud[r] = yr[:nr], yr[nr:]
        tl = min(t, self.t_hi)
        A, b = mod.stretch(nu, nud, nudd, I)
        F = self.loads(tl, nu)
        if F is not None:
            b = b + F
        nu[iq] = np.linalg.solve(A[iq, iq], b[iq])
        S, g = mod.reduced_system(nu, nud, I)
        F = self.loads(tl, nu)
        if F is not None:
            dt = self.LOAD_RATE_DT * max(1.0, abs(tl))
            t2 = tl + dt if tl + dt <= self.t_hi else tl - dt
            F2 = self.loads(t2, nu + (t2 - tl) * nud)
            g = g + F
            g[iq] += (F2[iq] - F[iq]) / (t2 - tl) - F[iq]
        z = np.linalg.solve(S, g)
        nud[iq] = z[iq]
        nudd[r] = z[r]
        return nu, nud, nudd

    def full(self, t, yr):
        nu, nud, _ = self.solve(t, yr)
        return nu, nud

    def project(self, t, y_full, yr):
        """The reduced initial state at the angular momentum of the full initial state y_full.

        A scene that starts spinning with unstretched axial dofs has H0 = J(q = 0) θ̇0; integrated,
        the axial dofs breathe about the stretch q_s and the slow rotation keeps H0, so it turns at
        H0 / J(q_s), not θ̇0 (the initial layer of the singular perturbation). The reduced state
        starts on the slow manifold with the θ̇ that has that angular momentum (Newton on θ̇).
        Returns (yr, θ̇0 of the reduced start)."""
        n, nr = self.n, self.nr
        mod, I = self.model.module, self.model.integrals
        H0 = float(mod.mass_matrix(y_full[:n], I)[2] @ y_full[n:])
        yr = np.array(yr, float)
        for _ in range(30):
            nu, nud, _ = self.solve(t, yr)
            M = mod.mass_matrix(nu, I)
            dH = H0 - float(M[2] @ nud)
            yr[nr + 2] += dH / M[2, 2]
            if abs(dH) <= 1e-15 * max(abs(H0), 1e-300):
                break
        return yr, float(yr[nr + 2])

    def __call__(self, t, y):
        self.nfev += 1
        _, _, nudd = self.solve(t, y)
        return np.concatenate([y[self.nr:], nudd[self.r]])


class _CompiledRHS:
    """f(t, y) and its analytic Jacobian from the numba-compiled kernels (for SciPy's solvers)."""

    def __init__(self, scene, model: Model, qs: int = 0, reduced: bool = False):
        from . import fast

        self.drv = fast.driver(model.module.__name__)
        self.reduced = reduced
        self.n = model.n
        self.I = fast.integral_tuple(model.integrals)
        self.LD = fast.loads(scene, model)
        self.qs = qs
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def __call__(self, t, y):
        self.nfev += 1
        f = self.drv.deriv_reduced if self.reduced else self.drv.deriv
        return f(t, y, self.n, self.qs, self.I, self.LD, min(self.t_hi, 1e300))

    def jac(self, t, y):
        self.njev += 1
        return self.drv.jacobian(t, y, self.n, self.I, self.LD, min(self.t_hi, 1e300))


def _check_tolerance(name, v):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise OptionError(f"{name} = {v!r} is not allowed: it must be a finite number > 0")
    return float(v)


#: names accepted by ``simulate(..., basis=...)`` and ``flexbeam simulate --basis``
BASIS_NAMES = ("free-free", "load-adapted")


def basis_stations(scene) -> tuple:
    """The point-moment stations x [m] of a scene: its point_moment loads and the stations of its
    point-moment controller actuators (sorted, unique)."""
    xs = {float(pm.x) for pm in getattr(scene, "point_moments", ())}
    for ct in getattr(scene, "controllers", ()):
        if getattr(ct, "actuator", None) == "point_moment" and ct.actuator_x is not None:
            xs.add(float(ct.actuator_x))
    return tuple(sorted(xs))


def scene_basis(scene, basis=None) -> Basis:
    """The :class:`flexbeam.modes.Basis` a run of ``scene`` asks for.

    None or 'free-free': the free-free modes; 'load-adapted': the free-free basis with one
    static-correction shape per station of :func:`basis_stations` (issue 11 §1; docs/control.md);
    a Basis is returned as it is.
    """
    if basis is None or isinstance(basis, Basis):
        return basis if basis is not None else Basis()
    if basis == "free-free":
        return Basis()
    if basis == "load-adapted":
        xs = basis_stations(scene)
        if not xs:
            raise OptionError("basis 'load-adapted' adds a shape per point moment, but the scene has no "
                              "point_moment load and no point_moment actuator: use the default basis "
                              "'free-free' or give flexbeam.modes.Basis(stations=...) explicitly")
        return Basis.load_adapted(xs)
    raise OptionError(f"unknown basis {basis!r}: choose one of {', '.join(repr(b) for b in BASIS_NAMES)} "
                      "or pass a flexbeam.modes.Basis")


def simulate(
    scene,
    model="F",
    *,
    n_axial=None,
    n_bending=None,
    effects=None,
    method=None,
    rtol=None,
    atol=None,
    max_step=None,
    jacobian="analytic",
    progress=None,
    stop_on_invalid=False,
    t_end=None,
    backend="auto",
    axial="auto",
    compile_notice=True,
    output_foreshortening=False,
    controller=None,
    sample_rate=None,
    basis=None,
) -> Result:
    """Integrate `model` on `scene` and return a :class:`Result` (never raises on divergence).

    scene: a flexbeam.scenes.Scene (or a built-in scene name);
    model: a preset name, an effect collection, or a Model from load_model (then n_axial,
    n_bending and effects must be omitted); method: one of METHODS (default per model, see
    default_method); rtol (default 1e-8), atol (default = rtol, absolute in SI units);
    progress: callable(t, t_end); stop_on_invalid: stop when the model leaves its range of
    validity (keeps the partial result, status 'invalid'); backend: 'auto' (compiled numba
    DOP853 when available and the method is DOP853, else NumPy + SciPy), 'numpy' or 'numba';
    output_foreshortening: for a model without the foreshortening effect, compute the output
    points with the kinematic shortening w_c = −½ηᵀC(x)η of the bending (the points of the
    first-order kinematics, the dynamics unchanged); what the advisor asks for when foreshortening
    matters to the point positions only;
    axial: 'auto' (default: 'reduced' where axial_reduction_check says its error bound holds, else
    'dynamic'; the choice in Result.axial, the reason in method_reason); 'dynamic' (the axial dofs
    integrated: the reference, and what a spin near an axial frequency or fast axial loads need);
    'reduced' (the stretch and its rate on the slow manifold, derive/axial.py: the Coriolis and
    angular-momentum terms of q̇ kept, error O(ε²), ε = ω_slow/ω_a1; the start projected at the
    scene's angular momentum and its free axial vibration added to the output in closed form;
    docs/axial.md); 'quasistatic' (statically condensed: no axial inertia and q̇ = 0);
    'dynamic-equilibrium' (integrated from the quasi-static stretch); compile_notice: say on stderr
    when the numba backend compiles the model (only when that takes over 1 s, i.e. on its first
    use on this machine; flexbeam.progress.CompileNotice).
    controller: closed loop (docs/control.md). None: the scene's ``[[controller]]`` tables (if any);
    a callable ``f(t, measurement) -> {actuator: command}`` (flexbeam.control.Measurement; actuators
    'torque', 'couple') called at t_k = k / ``sample_rate`` [Hz], its commands held until t_{k+1};
    a flexbeam.scenes.AttitudeController (or a list of them); False: open loop. The sample instants
    are edges of the integration (the integrator restarts there), so the zero-order hold is exact.
    basis: the assumed shapes when ``model`` is a name or an effect set: None or 'free-free' (the
    free-free modes), 'load-adapted' (one static-correction shape per point moment and per
    point-moment actuator of the scene, :func:`scene_basis`), or a flexbeam.modes.Basis.
    """
    if isinstance(scene, str):
        from .scenes import load_scene

        scene = load_scene(scene)
    from .hub import HubScene

    if isinstance(scene, HubScene):  # a hub with appendages (issue 13): its own NumPy runtime
        from .hub import simulate_hub

        if controller is not None or basis not in (None, "clamped-free"):
            raise OptionError("hub scenes take no controller and no basis option yet (the appendages use "
                              "clamped-free modes)")
        return simulate_hub(scene, model, n_axial=n_axial, n_bending=n_bending, effects=effects, method=method,
                            rtol=rtol, atol=atol, progress=progress, backend=backend, axial=axial,
                            stop_on_invalid=stop_on_invalid, output_foreshortening=output_foreshortening)
    if isinstance(model, Model):
        if n_axial is not None or n_bending is not None or effects is not None:
            raise OptionError("model is already built (a Model): pass n_axial, n_bending and effects to load_model instead")
        if basis is not None and scene_basis(scene, basis) != model.basis:
            raise OptionError("model is already built (a Model) with another basis: pass basis to load_model "
                              "instead (flexbeam.simulate.scene_basis(scene, 'load-adapted') gives the scene's)")
        mdl = model
    else:
        bas = scene_basis(scene, basis)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ModelWarning)
            mdl = load_model(model, effects=effects, n_axial=n_axial, n_bending=4 if n_bending is None else n_bending, beam=scene.beam,
                             basis=bas, member=getattr(scene, "member", None))
        model_warnings = [str(w.message) for w in caught if issubclass(w.category, ModelWarning)]
    if mdl.beam != scene.beam:
        raise OptionError("the model was built for another beam than the scene's: build it with beam=scene.beam")
    if mdl.member != getattr(scene, "member", None):
        raise OptionError("the model was built for another structure than the scene's ([[section]], [[mass]]): "
                          "build it with member=scene.member")
    model_warnings = [] if isinstance(model, Model) else model_warnings
    if axial not in AXIAL_OPTIONS:
        raise OptionError(
            f"axial = {axial!r}: choose 'dynamic' (axial dofs integrated from the scene's initial state), "
            "'dynamic-equilibrium' (integrated, starting from the quasi-static axial equilibrium), "
            "'reduced' (stretch and its rate on the slow manifold, docs/axial.md), "
            "'quasistatic' (statically condensed, q̇ = 0) or 'auto' (the default: reduced where its error bound holds)"
        )
    axial_note = ""
    if axial == "auto":  # reduced where its error bound holds, else integrated
        if mdl.n_axial == 0:
            axial = "dynamic"
        else:
            ok, why, _ = axial_reduction_check(mdl, scene, controller)
            axial = "reduced" if ok else "dynamic"
            axial_note = f"; axial='auto': {'reduced' if ok else 'integrated'} axial dofs, {why}"
    backend_used = None
    if method is None:  # the default depends on the backend (chosen once: it compiles the loads)
        backend_used = _choose_backend(backend, scene, mdl, axial)
        method, reason = default_method(mdl, axial, scene, compiled=backend_used in COMPILED)
    else:
        if method not in METHODS:
            raise OptionError(f"unknown method {method!r}: choose one of {', '.join(METHODS)}")
        reason = "chosen by the user"
    rtol = _check_tolerance("rtol", rtol) or 1e-8
    atol = _check_tolerance("atol", atol) or rtol
    max_step = _check_tolerance("max_step", max_step) or math.inf
    if jacobian not in ("analytic", "fd"):
        raise OptionError(f"jacobian = {jacobian!r}: choose 'analytic' (generated) or 'fd' (finite differences)")
    t_final = float(scene.t_end if t_end is None else t_end)

    loads = _Loads(scene, mdl)
    y0 = initial_state(scene, mdl)
    ts = np.asarray(scene.output_times(), float)
    ts = ts[ts <= t_final * (1 + 1e-12)]
    qs = mdl.n_axial if axial in ("quasistatic", "reduced") else 0
    if axial != "dynamic" and mdl.n_axial == 0:
        raise OptionError(f"axial={axial!r} needs axial dofs, but model {mdl.name} has n_axial = 0")
    if axial != "dynamic" and scene.initial.axial:
        raise OptionError("the scene gives an initial axial perturbation, which quasi-static axial dofs cannot carry: "
                          "use axial='dynamic' or remove initial.axial")
    if qs and axial == "reduced":
        reason += ("; axial dofs reduced (derive/axial.py: q from K44(θ̇) q = Q_q + F_q − M_qr ν̈_r, q̇ from its "
                   "derivative along the motion; error O((ω/ω_axial)²))")
    elif qs:
        reason += "; axial dofs quasi-static (statically condensed: q from K44(θ̇) q = Q_q + F_q − M_qr ν̈_r)"
    reason += axial_note
    if axial == "dynamic-equilibrium":
        # start the axial dofs at their quasi-static equilibrium (no artificial 'breathing')
        na = mdl.n_axial
        keep = [i for i in range(mdl.n) if not 3 <= i < 3 + na]
        yr = np.concatenate([y0[:mdl.n][keep], y0[mdl.n:][keep]])
        nu_eq, _, _ = _QSRHS(mdl, loads, na).condense(0.0, yr)
        y0 = y0.copy()
        y0[3:3 + na] = nu_eq[3:3 + na]
    loop = None
    run_scene = scene
    if controller is not None or scene.controllers:
        from .control import ClosedLoop

        nr = mdl.n - qs
        loop = ClosedLoop.build(scene, mdl, controller, sample_rate, t_final, (nr, 3 + mdl.n_axial - qs))
    elif sample_rate is not None:
        raise OptionError("sample_rate applies to controller=f only (this run has no controller)")
    if loop is not None:
        keep = [i for i in range(mdl.n) if not 3 <= i < 3 + qs]
        bad = loop.start(np.concatenate([y0[:mdl.n][keep], y0[mdl.n:][keep]]))
        loads.act = loop.act
        run_scene = loop.act.augmented_scene(scene)
        reason += (f"; closed loop: {len(loop.digitals)} controller(s), integrated between {len(loop.instants) + 1} "
                   "sample instants with the held commands (zero-order hold) as constant loads")
    run = _Run(run_scene, mdl, loads, ts, t_final, method, rtol, atol, max_step, progress, stop_on_invalid, qs)
    run.reduced = axial == "reduced"
    for w in model_warnings:
        run.warn(0.0, w)
    if loop is not None:
        run.attach(loop)
        if bad:
            run.status, run.message = "failed", bad
    if backend_used is None:
        backend_used = _choose_backend(backend, run_scene, mdl, axial)
    compile_time = 0.0
    if backend_used == "c":  # build (or load from the cache) the model's library, outside the timing
        from . import cbackend, fast

        t_build = time.perf_counter()
        cbackend.library(mdl.module.__name__, notice=compile_notice is not False)
        compile_time = time.perf_counter() - t_build
        if loop is not None:
            loop.act.bind_compiled(fast.loads(run_scene, mdl))
    if backend_used == "numba":
        from . import fast

        from .progress import CompileNotice

        # compile (or load from the disk cache) with this run's argument types, outside the timing
        what = f"model {mdl.name} (n_axial={mdl.n_axial}, n_bending={mdl.n_bending})"
        with CompileNotice(what, enabled=None if compile_notice else False, cache=str(fast.cache_dir())):
            compile_time = fast.warm_up(mdl, run_scene, -qs if axial == "reduced" else qs, method == "DOP853")
        if loop is not None:
            loop.act.bind_compiled(fast.loads(run_scene, mdl))
    cpu0, wall0 = time.process_time(), time.perf_counter()
    if qs:
        y_full0, y0 = y0, run.reduce(y0)
        if run.reduced:
            red0 = _ReducedRHS(mdl, loads, qs)
            if y_full0[mdl.n + 2] != 0.0:
                y0, w0 = red0.project(0.0, y_full0, y0)
                run.method_note = (f"; initial spin on the slow manifold at the scene's angular momentum: "
                                   f"θ̇0 = {w0:.6g} rad/s (scene {y_full0[mdl.n + 2]:.6g} rad/s with unstretched axial dofs)")
            nu_s0, nud_s0 = red0.full(0.0, y0)
            iq = slice(3, 3 + qs)
            dq0, dqd0 = y_full0[:mdl.n][iq] - nu_s0[iq], y_full0[mdl.n:][iq] - nud_s0[iq]
            if np.any(dq0 != 0.0) or np.any(dqd0 != 0.0):
                run.layer = (nu_s0, nud_s0, dq0, dqd0)
                run.method_note += ("; the free axial vibration about the slow manifold left by the start (the initial "
                                    "layer) added to the output in closed form (WKB, docs/axial.md)")
    if run.status != "success":
        run.first_samples(y0)
    elif backend_used == "numba" and method == "DOP853":
        run.integrate_numba(y0)
    elif backend_used == "c" and method == "DOP853":
        run.integrate_c(y0)
    else:  # SciPy's solvers: the numba right-hand side and Jacobian, or the NumPy ones (also for "c")
        run.integrate_scipy(y0, jacobian, compiled=backend_used == "numba")
    run.check_stiffness()
    run.expand(backend=backend_used)
    reason += run.method_note
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if progress is not None:
        progress(t_final if run.status == "success" else run.t_reached, t_final)
    k = run.k
    tt, Y = ts[:k], run.Y[:k]
    n = mdl.n
    nus, nuds = Y[:, :n], Y[:, n:]
    names = [nm for nm, _ in scene.points]
    P_out = mdl.points([x for _, x in scene.points])
    if backend_used == "numba":  # the outputs of all samples in one compiled call
        from . import fast

        xy_all, energy, H = fast.driver(mdl.module.__name__).samples(
            np.ascontiguousarray(Y), len(tt), n, fast.integral_tuple(mdl.integrals), P_out.x,
            np.ascontiguousarray(P_out.psi), np.ascontiguousarray(P_out.phi), np.ascontiguousarray(P_out.C))
        points = {nm: np.ascontiguousarray(xy_all[:, j]) for j, nm in enumerate(names)}
    elif backend_used == "c":  # the same in C (the generated output kernels, csrc/dop853.c fb_samples)
        from . import cbackend

        xy_all, energy, H = cbackend.library(mdl.module.__name__).samples(mdl, Y, len(tt), P_out)
        points = {nm: np.ascontiguousarray(xy_all[:, j]) for j, nm in enumerate(names)}
    else:
        points = {nm: np.empty((len(tt), 2)) for nm in names}
        energy = np.empty(len(tt))
        H = np.empty(len(tt))
        for i in range(len(tt)):
            xy = mdl.point_positions(nus[i], P_out)
            for j, nm in enumerate(names):
                points[nm][i] = xy[j]
            energy[i] = mdl.energy(nus[i], nuds[i])
            H[i] = mdl.angular_momentum(nus[i], nuds[i])
    if output_foreshortening and "foreshortening" not in mdl.effects:
        points = _foreshortened_points(mdl, nus, scene)
        reason += "; output points with the foreshortening w_c (kinematics only)"
    return Result(
        scene=scene, model=mdl, method=method, method_reason=reason, dissipated=dissipated_work(mdl, tt, nuds),
        rtol=rtol, atol=atol, t=tt, nu=nus, nud=nuds, points=points, energy=energy, angular_momentum=H,
        status=run.status, message=run.message, nfev=run.nfev, njev=run.njev, nlu=run.nlu, nsteps=run.nsteps,
        cpu_time=cpu, wall_time=wall, warnings=sorted(run.warnings), backend=backend_used, compile_time=compile_time,
        output_foreshortening=bool(output_foreshortening and "foreshortening" not in mdl.effects),
        control=loop.record() if loop is not None else None,
        axial=axial if mdl.n_axial else "none",
    )


def _add_initial_layer(mdl, layer, ts, Y):
    """Add the free axial vibration about the slow manifold (the initial layer of the singular
    perturbation) to the reduced samples Y (full (ν, ν̇)), in closed form.

    About the slow manifold the deviation δq obeys M_qq δq̈ + K_f δq = 0 with
    K_f = K_qq(θ̇) + 4θ̇² s sᵀ / J, s = ½ ∂J/∂q (the rotation answers a stretch at constant angular
    momentum, θ̇ = H/J, and its centrifugal load feeds back). Its modes vary slowly with θ̇ and q_s:
    WKB amplitudes √(ω_k(0)/ω_k(t)) and phases ∫ω_k dt. The layer moves the points by ψ(x)δq; its
    feedback on the slow motion averages out (the slow start already has the scene's angular
    momentum, _ReducedRHS.project), except in θ̇, which follows the breathing at constant angular
    momentum, θ̇ = H/J (the phase it adds is O(θ̇ δJ/(J ω_a)), left out). Vectorised over the samples (J, s linearised in q about t = 0:
    J is quadratic in q, its change along the run is O(q) ≪ J)."""
    n, na = mdl.n, mdl.n_axial
    nu0, nud0, dq0, dqd0 = layer
    iq = slice(3, 3 + na)
    z = np.zeros(n)
    K0 = mdl.stiffness(z)[iq, iq]
    e = z.copy()
    e[2] = 1.0
    K2 = mdl.stiffness(e)[iq, iq] - K0
    I = mdl.integrals
    args = (I.Mb, I.J0, I.Sxpsi, I.Sxphi, I.Mpsipsi, I.Mpsiphi, I.Mphiphi, I.Rphiphi, I.G, I.Kpsi, I.Kphi, I.Dpsi, I.Dphi, I.Jphi, I.Jphiphi)

    def Jof(x):
        return mdl.module._mass_matrix(x, *args)[2, 2]

    J0 = Jof(nu0)
    s0, H = np.zeros(na), np.zeros((na, na))
    for i in range(na):  # s = ½ ∂J/∂q and ½ ∂²J/∂q² (J is quadratic in q: exact differences)
        for j in range(i, na):
            d = np.zeros(n)
            d[3 + i] += 0.5
            d[3 + j] += 0.5
            H[i, j] = H[j, i] = Jof(nu0 + d) + Jof(nu0 - d) - 2.0 * J0
        d = np.zeros(n)
        d[3 + i] = 1.0
        s0[i] = 0.25 * (Jof(nu0 + d) - Jof(nu0 - d))
    H *= 0.5  # ½ ∂²J/∂q²
    tt = np.concatenate([[0.0], np.asarray(ts, float)])
    q = np.vstack([nu0[iq], Y[:, iq]])
    thd = np.concatenate([[nud0[2]], Y[:, n + 2]])
    dq = q - nu0[iq]
    s = s0 + dq @ H
    J = J0 + 2.0 * dq @ s0 + np.einsum("ki,ij,kj->k", dq, H, dq)
    th2 = thd * thd
    Kf = K0[None] + th2[:, None, None] * K2[None] + (4.0 * th2 / J)[:, None, None] * s[:, :, None] * s[:, None, :]
    Lc = np.linalg.cholesky(mdl.integrals.Mpsipsi)
    Li = np.linalg.inv(Lc)
    w2, U = np.linalg.eigh(Li[None] @ Kf @ Li.T[None])
    V = Li.T[None] @ U  # mass-normalised modes, (k, na, na)
    if len(tt) > 1:  # continuous eigenvectors: cumulative sign of consecutive overlaps
        sgn = np.sign(np.einsum("kij,il,klj->kj", V[1:], I.Mpsipsi, V[:-1]))
        V[1:] *= np.cumprod(np.where(sgn == 0, 1.0, sgn), axis=0)[:, None, :]
    w = np.sqrt(np.maximum(w2, 0.0))
    phase = np.concatenate([np.zeros((1, na)), np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(tt)[:, None], axis=0)])
    Mq = mdl.integrals.Mpsipsi
    a = V[0].T @ Mq @ dq0
    b = (V[0].T @ Mq @ dqd0) / np.where(w[0] > 0, w[0], 1.0)
    amp = np.sqrt(w[0][None] / np.where(w > 0, w, 1.0))
    c, sn = np.cos(phase), np.sin(phase)
    lq = np.einsum("kij,kj->ki", V, amp * (a * c + b * sn))[1:]
    Y[:, iq] += lq
    Y[:, n + 3:n + 3 + na] += np.einsum("kij,kj->ki", V, amp * w * (b * c - a * sn))[1:]
    # the rotation answers the breathing at constant angular momentum: θ̇ J(q_s + δq) = θ̇_s J(q_s)
    # (without it the output's energy and H oscillate to first order in δq: ½θ̇²δJ is not balanced)
    dJ = 2.0 * np.einsum("ki,ki->k", lq, s[1:]) + np.einsum("ki,ij,kj->k", lq, H, lq)
    Y[:, n + 2] *= J[1:] / (J[1:] + dJ)


def _foreshortened_points(mdl, nus, scene):
    """Output points of the samples with the first-order kinematics (w_c) of the same coordinates."""
    fmdl = load_model(effects=mdl.effects | {"foreshortening"}, n_axial=mdl.n_axial or None,
                      n_bending=mdl.n_bending, beam=mdl.beam, basis=mdl.basis, member=mdl.member)
    names = [nm for nm, _ in scene.points]
    P = fmdl.points([x for _, x in scene.points])
    points = {nm: np.empty((len(nus), 2)) for nm in names}
    for i in range(len(nus)):
        xy = fmdl.point_positions(nus[i], P)
        for j, nm in enumerate(names):
            points[nm][i] = xy[j]
    return points


#: the compiled backends: "c" (generated C kernels + csrc/dop853.c, flexbeam.cbackend) and "numba"
COMPILED = ("c", "numba")
BACKENDS = ("auto", "c", "numpy", "numba")
_NOTED = set()  # one-line notices already printed in this process (no compiler)


def _choose_backend(backend, scene, mdl, axial="dynamic"):
    """The backend of a run: 'auto' ($FLEXBEAM_BACKEND, else 'c' where a C compiler exists and the
    run has a C form, else NumPy), 'c', 'numpy' or 'numba' (optional: numba installed)."""
    from . import fast

    if backend == "auto":
        backend = os.environ.get("FLEXBEAM_BACKEND", "auto") or "auto"
    if backend not in BACKENDS:
        raise OptionError(f"backend = {backend!r}: choose 'auto', 'c', 'numpy' or 'numba'")
    if backend == "numpy":
        return "numpy"
    if backend in ("auto", "c"):
        from . import cbackend

        reason = None
        if axial == "quasistatic":
            reason = "axial='quasistatic' (static condensation) has no C form"
        elif "relief" in mdl.effects:
            reason = "the effect 'relief' has no C kernels yet (its point kernels take C̄): NumPy backend"
        elif cbackend.find_compiler() is None:
            reason = cbackend.NO_COMPILER
            if backend == "auto" and reason not in _NOTED:
                _NOTED.add(reason)
                print(f"flexbeam: {reason}", file=sys.stderr, flush=True)
        else:
            try:
                cbackend.kernel_source(mdl.module.__name__)
                fast.loads(scene, mdl)
            except fast.NotCompilable as exc:
                reason = str(exc)
        if reason is None:
            return "c"
        if backend == "c":
            raise OptionError(f"backend 'c' is not available for this run: {reason}")
        return "numpy"
    reason = None
    if not fast.HAVE_NUMBA:
        reason = "numba is not installed (pip install 'flexbeam[fast]')"
    elif "relief" in mdl.effects:
        reason = "the effect 'relief' has no compiled driver (NumPy backend only)"
    else:
        try:
            fast.loads(scene, mdl)
        except fast.NotCompilable as exc:
            reason = str(exc)
    if reason is None:
        return "numba"
    if backend == "numba":
        raise OptionError(f"backend 'numba' is not available for this run: {reason}")
    return "numpy"


class _Run:
    """State of one integration: samples, counters, status, warnings (shared by both engines)."""

    def __init__(self, scene, mdl, loads, ts, t_final, method, rtol, atol, max_step, progress, stop_on_invalid, qs=0):
        self.scene, self.mdl, self.loads, self.ts, self.t_final = scene, mdl, loads, ts, t_final
        self.method, self.rtol, self.atol, self.max_step = method, rtol, atol, max_step
        self.progress, self.stop_on_invalid = progress, stop_on_invalid
        n = mdl.n
        self.qs = qs  # number of statically condensed (quasi-static) axial dofs, 0 = dynamic
        self.reduced = False  # axial='reduced': the qs dofs on the slow manifold (stretch and rate)
        self.method_note = ""
        self.layer = None  # reduced axial dofs: (ν_s(0), ν̇_s(0), δq0, δq̇0) of the initial layer
        self.nr = n - qs  # generalized coordinates in the integrated state
        self.ie = 3 + mdl.n_axial - qs  # index of eta in the integrated state
        self.Y = np.full((len(ts), 2 * self.nr), np.nan)
        self.k = 0
        self.status, self.message = "success", f"reached t = {t_final:g} s"
        self.nfev = self.njev = self.nlu = self.nsteps = 0
        self.warnings = []
        self.reported = set()
        self.t_reached = 0.0
        L = mdl.beam.length
        self.tip = mdl.points([-0.5 * L, 0.0, 0.5 * L])
        self.L = L
        bps = [b for b in scene.breakpoints() if 0 < b < t_final]
        self.edges = [0.0] + bps + [t_final]
        self.loop = None
        self._last_progress = time.monotonic()

    def attach(self, loop):
        """Closed loop: the sample instants become edges of the integration."""
        self.loop = loop
        merged = sorted(set(self.edges[1:-1]) | set(loop.instants))
        edges = [0.0]
        for e in merged:  # a breakpoint within round-off of a sample instant is the instant
            if e - edges[-1] <= 1e-12 * max(1.0, e) and e in loop.due:
                edges[-1] = e
            elif e - edges[-1] > 1e-12 * max(1.0, e):
                edges.append(e)
        self.edges = edges + [self.t_final]

    def sample(self, t, y):
        """At the start of a segment: the controllers due at t (False when the run must stop)."""
        if self.loop is None or t <= 0.0:
            return True
        bad = self.loop.at(t, y)
        if bad:
            self.status, self.message = "failed", bad
            return False
        return True

    def warn(self, t, msg):
        self.warnings.append((float(t), msg))

    def first_samples(self, y0):
        if len(self.ts) and self.ts[0] <= 0.0:
            self.Y[0] = y0
            self.k = 1

    def tick(self, t):
        if self.progress is not None and time.monotonic() - self._last_progress > 0.2:
            self.progress(float(t), self.t_final)
            self._last_progress = time.monotonic()

    def deflection_check(self, t, y):
        """False when the run must stop (diverged, or invalid with stop_on_invalid)."""
        defl = np.abs(self.tip.phi @ y[self.ie:self.nr])
        dmax = float(defl.max()) if defl.size else 0.0
        if dmax > DIVERGED_DEFLECTION * self.L:
            self.diverged(t, dmax)
            return False
        if dmax > VALID_DEFLECTION * self.L:
            return self.invalid_deflection(t, dmax)
        return True

    def diverged(self, t, dmax=None):
        self.status = "diverged"
        if dmax is None:
            self.message = f"non-finite state at t = {t:.6g} s"
        else:
            self.message = (
                f"the deflection reached {dmax:.3g} m ({dmax / self.L:.0%} of L) at t = {t:.4g} s: "
                f"model {self.mdl.name} diverges (outside its range of validity)"
            )

    def invalid_deflection(self, t, dmax=None):
        if "deflection" in self.reported:
            return True
        self.reported.add("deflection")
        size = f"{dmax:.3g} m " if dmax is not None else ""
        self.warn(t, f"deflection {size}exceeds {VALID_DEFLECTION:.0%} of L: beyond the small-deformation assumption")
        if self.stop_on_invalid:
            self.status, self.message = "invalid", f"stopped at t = {t:.4g} s: {self.warnings[-1][1]}"
            return False
        return True

    def check_stiffness(self):
        """Effective stiffness K(θ̇) of the deformation dofs along the samples (first loss of definiteness)."""
        mdl = self.mdl
        if mdl.n == 3 or self.k == 0:
            return
        w_crit = mdl.critical_spin_rate
        bad = np.nonzero(np.abs(self.Y[:self.k, self.nr + 2]) >= w_crit)[0]
        if bad.size:
            i = int(bad[0])
            thd = float(self.Y[i, self.nr + 2])
            t = float(self.ts[i])
            self.warn(t, f"effective stiffness K(theta_dot) not positive definite at theta_dot = {thd:.4g} rad/s "
                         f"(the model's critical spin rate is {w_crit:.6g} rad/s): the model softens to instability here")
            earlier = self.status == "success" or (self.status in ("invalid", "diverged") and t < self.t_reached)
            if self.stop_on_invalid and earlier:
                self.status, self.message = "invalid", f"stopped at t = {t:.4g} s: {self.warnings[-1][1]}"
                self.k = i + 1
                self.t_reached = t
                # the run ends here: warnings found later in the integration belong to no result
                self.warnings = [(tw, m) for tw, m in self.warnings if tw <= t]

    def reduce(self, y0):
        """Drop the quasi-static axial dofs from a full state (ν, ν̇)."""
        n, na = self.mdl.n, self.qs
        keep = [i for i in range(n) if not 3 <= i < 3 + na]
        return np.concatenate([y0[:n][keep], y0[n:][keep]])

    def expand(self, backend="numpy"):
        """Full samples (ν, ν̇) with the quasi-static q reconstructed (q̇ reported as 0; reduced: q and q̇)."""
        if not self.qs:
            return
        mdl, n = self.mdl, self.mdl.n
        Y = np.full((len(self.ts), 2 * n), np.nan)
        if backend == "c" and self.reduced:
            from . import cbackend, fast

            cond = cbackend.library(mdl.module.__name__).reduced_full_fn(mdl, fast.loads(self.scene, mdl))
        elif backend == "numba":
            from . import fast

            drv = fast.driver(mdl.module.__name__)
            I = fast.integral_tuple(mdl.integrals)
            LD = fast.loads(self.scene, mdl)
            if self.reduced:
                cond = lambda t, yr: drv.reduced_full(t, yr, n, self.qs, I, LD, 1e300)  # noqa: E731
            else:
                cond = lambda t, yr: drv.condense(t, yr, n, self.qs, I, LD, 1e300)[:2]  # noqa: E731
        elif self.reduced:
            cond = _ReducedRHS(mdl, self.loads, self.qs).full
        else:
            cond = _QSRHS(mdl, self.loads, self.qs).condense_full
        for i in range(self.k):
            if self.loop is not None:
                self.loop.hold_at(float(self.ts[i]))
            nu, nud = cond(float(self.ts[i]), np.ascontiguousarray(self.Y[i]))
            Y[i, :n], Y[i, n:] = nu, nud
        if self.loop is not None:
            self.loop.restore()
        if self.reduced and self.layer is not None and self.k:
            _add_initial_layer(mdl, self.layer, self.ts[:self.k], Y[:self.k])
        self.Y = Y

    # -- engine 1: SciPy's solvers step by step (any method; analytic Jacobian for implicit ones) -------
    def integrate_scipy(self, y0, jacobian, compiled=False):
        mdl = self.mdl
        if compiled:
            rhs = _CompiledRHS(self.scene, mdl, self.qs, self.reduced)
        elif self.reduced:
            rhs = _ReducedRHS(mdl, self.loads, self.qs)
        else:
            rhs = _QSRHS(mdl, self.loads, self.qs) if self.qs else _RHS(mdl, self.loads)
        self.first_samples(y0)
        ts, y = self.ts, y0
        try:
            for a, b in zip(self.edges[:-1], self.edges[1:]):
                if b <= a:
                    continue
                if not self.sample(a, y):
                    break
                rhs.t_hi = np.nextafter(b, -np.inf)
                kw = dict(rtol=self.rtol, atol=self.atol, max_step=self.max_step)
                if self.method in IMPLICIT:
                    kw["jac"] = rhs.jac if (jacobian == "analytic" and not self.qs) else None
                solver = METHODS[self.method](rhs, a, y, b, **kw)
                while solver.status == "running":
                    msg = solver.step()
                    self.nsteps += 1
                    if solver.status == "failed":
                        raise SolverError(f"{self.method} failed at t = {solver.t:.6g} s: {msg}")
                    yn = solver.y
                    self.t_reached = float(solver.t)
                    if not np.all(np.isfinite(yn)):
                        self.diverged(solver.t)
                        break
                    if self.k < len(ts) and ts[self.k] <= solver.t:
                        dense = solver.dense_output()
                        while self.k < len(ts) and ts[self.k] <= solver.t * (1 + 1e-14) + 1e-14:
                            self.Y[self.k] = dense(ts[self.k]) if ts[self.k] < solver.t else yn
                            self.k += 1
                    if not self.deflection_check(solver.t, yn):
                        break
                    self.tick(solver.t)
                self.nlu += getattr(solver, "nlu", 0)
                self.njev += getattr(solver, "njev", 0) if jacobian == "fd" else 0
                if self.status != "success":
                    break
                y = solver.y
        except SolverError as exc:
            self.status, self.message = "failed", str(exc)
        except np.linalg.LinAlgError as exc:
            self.status, self.message = "failed", f"singular mass matrix: {exc} (the model left its range of validity)"
        self.nfev += rhs.nfev
        self.njev += rhs.njev

    # -- engine 2: compiled DOP853 (numba), same tableau and step control ------------------------------
    def integrate_c(self, y0):
        """The C backend's DOP853 (csrc/dop853.c, flexbeam.cbackend): one call per segment."""
        import ctypes

        from . import cbackend, fast

        mdl, n = self.mdl, self.mdl.n
        lib = cbackend.library(mdl.module.__name__)
        LD = fast.loads(self.scene, mdl)
        Mst, k1 = lib.model(mdl)
        Lst, k2 = lib.loads(LD)
        Tst, k3 = lib.tableau()
        tipphi = np.ascontiguousarray(self.tip.phi, dtype=np.float64)
        self.first_samples(y0)
        ts = np.ascontiguousarray(self.ts, dtype=np.float64)
        if not (self.Y.flags.c_contiguous and self.Y.dtype == np.float64):
            self.Y = np.ascontiguousarray(self.Y, dtype=np.float64)
        L = self.L
        P = cbackend._P
        a = cbackend.RunArgs(
            rtol=self.rtol, atol=self.atol, max_step=self.max_step, defl_div=DIVERGED_DEFLECTION * L,
            defl_valid=VALID_DEFLECTION * L, reduced=int(self.reduced), qs=self.qs, m=2 * self.nr, ie=self.ie,
            ntip=tipphi.shape[0], nts=len(ts), stop_valid=int(bool(self.stop_on_invalid)), max_steps=10**9,
            tipphi=tipphi.ctypes.data_as(P), ts=ts.ctypes.data_as(P), Ys=self.Y.ctypes.data_as(P), t=0.0, h_abs=0.0,
            k=self.k)
        y = np.array(y0, dtype=np.float64)
        yp = y.ctypes.data_as(P)
        t = 0.0
        chunk = max(self.t_final / 20.0, 1e-9)  # return to Python for progress about 20 times
        codes = {3: "step size too small", 5: "too many steps", 7: "out of memory"}
        run = lib.lib.fb_run
        for seg_a, b in zip(self.edges[:-1], self.edges[1:]):
            if not self.sample(seg_a, y):
                break
            while t < b and self.status == "success":
                te = min(b, t + chunk)
                if b - te < 1e-9 * max(1.0, b):
                    te = b
                st = run(ctypes.byref(Mst), ctypes.byref(Lst), ctypes.byref(Tst), ctypes.byref(a), yp, ctypes.c_double(te))
                t = a.t
                self.k = a.k
                self.nfev += a.nfev
                self.nsteps += a.nsteps
                self.t_reached = float(t)
                if a.t_invalid >= 0:
                    self.invalid_deflection(a.t_invalid)
                if st == 1:
                    defl = np.abs(tipphi @ y[self.ie:self.nr])
                    self.diverged(t, float(defl.max()))
                elif st == 2:
                    self.diverged(t)
                elif st == 4:
                    self.invalid_deflection(t)
                elif st == 6:
                    self.status, self.message = "failed", ("singular mass matrix: at t = "
                                                           f"{t:.6g} s (the model left its range of validity)")
                elif st in codes:
                    self.status, self.message = "failed", f"DOP853 (C) failed at t = {t:.6g} s: {codes[st]}"
                self.tick(t)
            if self.status != "success":
                break

    def integrate_numba(self, y0):
        from . import fast

        mdl, n = self.mdl, self.mdl.n
        drv = fast.driver(mdl.module.__name__)
        coeffs = fast.coefficients()
        I = fast.integral_tuple(mdl.integrals)
        LD = fast.loads(self.scene, mdl)
        tipphi = np.ascontiguousarray(self.tip.phi)
        self.first_samples(y0)
        y, t, h = np.array(y0, float), 0.0, 0.0
        chunk = max(self.t_final / 20.0, 1e-9)  # return to Python for progress about 20 times
        L = self.L
        codes = {3: "step size too small", 5: "too many steps"}
        for a, b in zip(self.edges[:-1], self.edges[1:]):
            if not self.sample(a, y):
                break
            while t < b and self.status == "success":
                te = min(b, t + chunk)
                if b - te < 1e-9 * max(1.0, b):
                    te = b
                t, y, h, self.k, st, nf, ns, nrej, tinv = (drv.run_reduced if self.reduced else drv.run)(
                    y, t, te, h, self.ts, self.k, self.Y, self.rtol, self.atol, self.max_step, n, self.qs, I, LD, tipphi,
                    self.ie, DIVERGED_DEFLECTION * L, VALID_DEFLECTION * L, self.stop_on_invalid, 10**9, *coeffs)
                self.nfev += nf
                self.nsteps += ns
                self.t_reached = float(t)
                if tinv >= 0:
                    self.invalid_deflection(tinv)
                if st == 1:
                    defl = np.abs(tipphi @ y[self.ie:self.nr])
                    self.diverged(t, float(defl.max()))
                elif st == 2:
                    self.diverged(t)
                elif st == 4:
                    self.invalid_deflection(t)
                elif st in codes:
                    self.status, self.message = "failed", f"DOP853 (numba) failed at t = {t:.6g} s: {codes[st]}"
                self.tick(t)
            if self.status != "success":
                break


def _sym(A):
    return 0.5 * (A + A.T)
