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
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate

from .errors import OptionError, SolverError
from .model import Model, ModelWarning, load_model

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


@dataclass(frozen=True)
class Options:
    """Numerical options of a run (all optional; defaults chosen per model)."""

    method: str | None = None
    rtol: float | None = None
    atol: float | None = None
    max_step: float | None = None
    jacobian: str = "analytic"  # or "fd" (finite differences, for comparison)
    stop_on_invalid: bool = False
    check_validity: bool = True


def default_method(model: Model) -> tuple[str, str]:
    """(method, reason): implicit with the analytic Jacobian where stiff axial dofs are present."""
    if model.n_axial > 0:
        w = model.frequencies["axial"][-1]
        return "Radau", f"axial dofs present (stiff: highest axial frequency {w:.3g} rad/s): implicit Radau with the generated Jacobian"
    return "DOP853", "no axial dofs (non-stiff): explicit DOP853 (8th order)"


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
        cols["angmom"] = self.angular_momentum
        cols["omega"] = self.nud[:, 2]
        for i, nm in enumerate(self.model.coordinate_names()[3:]):
            cols[nm] = self.nu[:, 3 + i]
        return cols

    def meta(self) -> dict:
        sc = self.scene
        return {
            "status": self.status,
            "message": self.message,
            "scene": getattr(sc, "name", str(sc)),
            "params": dict(getattr(sc, "params", {})),
            "model": self.model.name,
            "effects": [e for e in ("axial", "inertial", "centrifugal", "coriolis", "foreshortening", "rotary") if e in self.model.effects],
            "n_axial": self.model.n_axial,
            "n_bending": self.model.n_bending,
            "method": self.method,
            "method_reason": self.method_reason,
            "rtol": self.rtol,
            "atol": self.atol,
            "nfev": self.nfev,
            "njev": self.njev,
            "nlu": self.nlu,
            "nsteps": self.nsteps,
            "cpu_time": self.cpu_time,
            "wall_time": self.wall_time,
            "t_reached": float(self.t[-1]) if len(self.t) else 0.0,
            "warnings": [{"t": t, "message": m} for t, m in self.warnings],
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
        self.gen = []
        names = model.coordinate_names()
        dof_alias = {"x": "x_b", "y": "y_b", "theta": "theta"}
        for g in scene.generalized:
            nm = dof_alias.get(g.dof, g.dof)
            if nm not in names:
                raise OptionError(
                    f"generalized load on {g.dof!r} but model {model.name} with n_axial={model.n_axial}, "
                    f"n_bending={model.n_bending} has the coordinates {', '.join(names)}"
                )
            self.gen.append((names.index(nm), g.profile))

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
        return fb, fi, g

    def __call__(self, t, nu):
        if self.np == 0 and not self.gen:
            return None
        fb, fi, g = self.evaluate(t)
        if self.np:
            g = g + self.model.load_projection(nu, self.P, fb, fi)
        return g

    def jacobian(self, t, nu):
        if self.np == 0:
            return None
        fb, fi, _ = self.evaluate(t)
        return self.model.load_jacobian(nu, self.P, fb, fi)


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

    def __init__(self, model: Model, loads: _Loads, progress=None, t_end=1.0):
        self.model, self.loads = model, loads
        self.n = model.n
        self.nfev = 0
        self.njev = 0
        self.progress = progress
        self.t_end = t_end
        self._last = time.monotonic()

    def __call__(self, t, y):
        self.nfev += 1
        n = self.n
        nu, nud = y[:n], y[n:]
        M, f = self.model.rhs(nu, nud)
        F = self.loads(t, nu)
        if F is not None:
            f = f + F
        nudd = np.linalg.solve(M, f)
        return np.concatenate([nud, nudd])

    def jac(self, t, y):
        self.njev += 1
        n = self.n
        nu, nud = y[:n], y[n:]
        M, f = self.model.rhs(nu, nud)
        F = self.loads(t, nu)
        if F is not None:
            f = f + F
        nudd = np.linalg.solve(M, f)
        Jp, Jv = self.model.residual_jacobians(nu, nud, nudd)
        JL = self.loads.jacobian(t, nu)
        if JL is not None:
            Jp = Jp - JL
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        J[n:, :n] = -np.linalg.solve(M, Jp)
        J[n:, n:] = -np.linalg.solve(M, Jv)
        return J


def _check_tolerance(name, v):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise OptionError(f"{name} = {v!r} is not allowed: it must be a finite number > 0")
    return float(v)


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
) -> Result:
    """Integrate `model` on `scene` and return a :class:`Result` (never raises on divergence).

    scene: a flexbeam.scenes.Scene (or a built-in scene name);
    model: a preset name, an effect collection, or a Model from load_model (then n_axial,
    n_bending and effects must be omitted); method: one of METHODS (default per model, see
    default_method); rtol (default 1e-8), atol (default = rtol, absolute in SI units);
    progress: callable(t, t_end); stop_on_invalid: stop when the model leaves its range of
    validity (keeps the partial result, status 'invalid').
    """
    if isinstance(scene, str):
        from .scenes import load_scene

        scene = load_scene(scene)
    if isinstance(model, Model):
        if n_axial is not None or n_bending is not None or effects is not None:
            raise OptionError("model is already built (a Model): pass n_axial, n_bending and effects to load_model instead")
        mdl = model
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ModelWarning)
            mdl = load_model(model, effects=effects, n_axial=n_axial, n_bending=4 if n_bending is None else n_bending, beam=scene.beam)
        model_warnings = [str(w.message) for w in caught if issubclass(w.category, ModelWarning)]
    if mdl.beam != scene.beam:
        raise OptionError("the model was built for another beam than the scene's: build it with beam=scene.beam")
    model_warnings = [] if isinstance(model, Model) else model_warnings
    if method is None:
        method, reason = default_method(mdl)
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
    rhs = _RHS(mdl, loads)
    out_pts_names = [nm for nm, _ in scene.points]
    P_out = mdl.points([x for _, x in scene.points])
    L = mdl.beam.length
    ts = np.asarray(scene.output_times(), float)
    ts = ts[ts <= t_final * (1 + 1e-12)]
    n = mdl.n
    Y = np.full((len(ts), 2 * n), np.nan)
    warns = [(0.0, w) for w in model_warnings]
    status, message = "success", f"reached t = {t_final:g} s"
    nlu = 0
    nsteps = 0
    cpu0, wall0 = time.process_time(), time.perf_counter()
    # segments between load breakpoints: the solver restarts at each kink of the loads
    bps = [b for b in scene.breakpoints() if 0 < b < t_final]
    edges = [0.0] + bps + [t_final]
    k = 0  # next sample index
    if ts.size and ts[0] <= 0.0:
        Y[0] = y0
        k = 1
    y = y0
    invalid_reported = set()
    tip = mdl.points([-0.5 * L, 0.0, 0.5 * L])
    Jac = None
    if method in IMPLICIT and jacobian == "analytic":
        Jac = rhs.jac
    last_progress = time.monotonic()
    try:
        for a, b in zip(edges[:-1], edges[1:]):
            if b <= a:
                continue
            kw = dict(rtol=rtol, atol=atol, max_step=max_step)
            if method in IMPLICIT:
                kw["jac"] = Jac
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                solver = METHODS[method](rhs, a, y, b, **kw)
            while solver.status == "running":
                t_old = solver.t
                msg = solver.step()
                nsteps += 1
                if solver.status == "failed":
                    raise SolverError(f"{method} failed at t = {solver.t:.6g} s: {msg}")
                yn = solver.y
                if not np.all(np.isfinite(yn)):
                    status, message = "diverged", f"non-finite state at t = {solver.t:.6g} s"
                    break
                # samples in (t_old, t]
                if k < len(ts) and ts[k] <= solver.t:
                    dense = solver.dense_output()
                    while k < len(ts) and ts[k] <= solver.t * (1 + 1e-14) + 1e-14:
                        Y[k] = dense(ts[k]) if ts[k] < solver.t else yn
                        k += 1
                # validity and divergence checks on the deflection of the ends and midpoint
                nu = yn[:n]
                defl = np.abs(tip.phi @ nu[3 + mdl.n_axial:])
                dmax = float(defl.max()) if defl.size else 0.0
                if dmax > DIVERGED_DEFLECTION * L:
                    status = "diverged"
                    message = (
                        f"the deflection reached {dmax:.3g} m ({dmax / L:.0%} of L) at t = {solver.t:.4g} s: "
                        f"model {mdl.name} diverges (outside its range of validity)"
                    )
                    break
                if dmax > VALID_DEFLECTION * L and "deflection" not in invalid_reported:
                    invalid_reported.add("deflection")
                    warns.append((float(solver.t), f"deflection {dmax:.3g} m exceeds {VALID_DEFLECTION:.0%} of L: beyond the small-deformation assumption"))
                    if stop_on_invalid:
                        status, message = "invalid", f"stopped at t = {solver.t:.4g} s: {warns[-1][1]}"
                        break
                if "stiffness" not in invalid_reported and mdl.n > 3:
                    thd = yn[n + 2]
                    w_min = float(np.linalg.eigvalsh(_sym(mdl.effective_stiffness(thd)))[0]) if mdl.n > 3 else 1.0
                    if w_min <= 0:
                        invalid_reported.add("stiffness")
                        warns.append((float(solver.t), f"effective stiffness K(theta_dot) not positive definite at theta_dot = {thd:.4g} rad/s (lowest eigenvalue {w_min:.3g}): the model softens to instability here"))
                        if stop_on_invalid:
                            status, message = "invalid", f"stopped at t = {solver.t:.4g} s: {warns[-1][1]}"
                            break
                if progress is not None and time.monotonic() - last_progress > 0.2:
                    progress(float(solver.t), t_final)
                    last_progress = time.monotonic()
            nlu += getattr(solver, "nlu", 0)
            if status != "success":
                break
            y = solver.y
    except SolverError as exc:
        status, message = "failed", str(exc)
    except np.linalg.LinAlgError as exc:
        status, message = "failed", f"singular mass matrix: {exc} (the model left its range of validity)"
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if progress is not None:
        progress(t_final if status == "success" else float(ts[max(k - 1, 0)]) if len(ts) else 0.0, t_final)
    ts, Y = ts[:k], Y[:k]
    nus, nuds = Y[:, :n], Y[:, n:]
    points = {nm: np.empty((len(ts), 2)) for nm in out_pts_names}
    energy = np.empty(len(ts))
    H = np.empty(len(ts))
    for i in range(len(ts)):
        xy = mdl.point_positions(nus[i], P_out)
        for j, nm in enumerate(out_pts_names):
            points[nm][i] = xy[j]
        energy[i] = mdl.energy(nus[i], nuds[i])
        H[i] = mdl.angular_momentum(nus[i], nuds[i])
    return Result(
        scene=scene, model=mdl, method=method, method_reason=reason, rtol=rtol, atol=atol,
        t=ts, nu=nus, nud=nuds, points=points, energy=energy, angular_momentum=H,
        status=status, message=message, nfev=rhs.nfev, njev=rhs.njev, nlu=nlu, nsteps=nsteps,
        cpu_time=cpu, wall_time=wall, warnings=warns,
    )


def _sym(A):
    return 0.5 * (A + A.T)
