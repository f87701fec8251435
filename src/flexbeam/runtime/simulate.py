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

from flexbeam.errors import OptionError, SolverError
from flexbeam.runtime.model import EFFECTS, Model, ModelWarning, load_model
from flexbeam.structure.modes import Basis

# the run's parts (re-exported: flexbeam.runtime.simulate is the runtime's entry point)
from flexbeam.runtime.options import (  # noqa: F401
    AXIAL_OPTIONS, BACKENDS, BASIS_NAMES, COMPILED, COMPILED_EXPLICIT_RATIO, DIVERGED_DEFLECTION, IMPLICIT, METHODS, REDUCED_BENDING_MAX, REDUCED_DAMPING_MAX, REDUCED_EPS_MAX, VALID_DEFLECTION, _GL, _NOTED, _abs_integral, _check_tolerance, _choose_backend, axial_reduction_check, basis_stations, default_method, scene_basis, spin_rate_bound,
)
from flexbeam.runtime.result import (  # noqa: F401
    Result, dissipated_work, run_record,
)
from flexbeam.runtime.rhs import (  # noqa: F401
    _CompiledRHS, _CRHS, _Loads, _QSRHS, _RHS, _ReducedRHS, initial_state,
)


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
    validity (keeps the partial result, status 'invalid'); backend: 'auto' ($FLEXBEAM_BACKEND, else
    the C backend where a C compiler exists and the run has a C form, else NumPy + SciPy), 'c',
    'numpy' or 'numba' (optional);
    output_foreshortening: for a model without the foreshortening effect (a free beam, a member or
    the appendages of a hub scene), compute the output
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
    a callable ``f(t, measurement) -> {actuator: command}`` (flexbeam.runtime.control.Measurement; actuators
    'torque', 'couple') called at t_k = k / ``sample_rate`` [Hz], its commands held until t_{k+1};
    a flexbeam.scenes.AttitudeController (or a list of them); False: open loop. The sample instants
    are edges of the integration (the integrator restarts there), so the zero-order hold is exact.
    basis: the assumed shapes when ``model`` is a name or an effect set: None or 'free-free' (the
    free-free modes), 'load-adapted' (one static-correction shape per point moment and per
    point-moment actuator of the scene, :func:`scene_basis`), or a flexbeam.structure.modes.Basis.
    """
    if isinstance(scene, str):
        from flexbeam.scenes import load_scene

        scene = load_scene(scene)
    from flexbeam.scenes.hub import HubScene

    hub = isinstance(scene, HubScene)
    if hub:  # a hub with appendages: the assembled hub model (flexbeam.runtime.hub), the same run
        from flexbeam.runtime.hub import prepare_hub_run

        mdl, axial, backend, method, reason = prepare_hub_run(scene, model, n_axial, n_bending, effects, basis,
                                                              axial, backend, method)
        model_warnings = []
    elif isinstance(model, Model):
        if n_axial is not None or n_bending is not None or effects is not None:
            raise OptionError("model is already built (a Model): pass n_axial, n_bending and effects to load_model instead")
        if basis is not None and scene_basis(scene, basis) != model.basis:
            raise OptionError("model is already built (a Model) with another basis: pass basis to load_model "
                              "instead (flexbeam.runtime.simulate.scene_basis(scene, 'load-adapted') gives the scene's)")
        mdl = model
        model_warnings = []
    else:
        bas = scene_basis(scene, basis)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ModelWarning)
            mdl = load_model(model, effects=effects, n_axial=n_axial, n_bending=4 if n_bending is None else n_bending, beam=scene.beam,
                             basis=bas, member=getattr(scene, "member", None))
        model_warnings = [str(w.message) for w in caught if issubclass(w.category, ModelWarning)]
    if not hub and mdl.beam != scene.beam:
        raise OptionError("the model was built for another beam than the scene's: build it with beam=scene.beam")
    if not hub and mdl.member != getattr(scene, "member", None):
        raise OptionError("the model was built for another structure than the scene's ([[section]], [[mass]]): "
                          "build it with member=scene.member")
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
    backend_used = backend if hub else None
    if hub:
        pass
    elif method is None:  # the default depends on the backend (chosen once: it compiles the loads)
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
        from flexbeam.runtime.control import ClosedLoop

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
    if hub:
        run.prescribed = scene.motion
        if backend_used == "c":
            from flexbeam.runtime.hub import c_kernel

            run.kernel = c_kernel(mdl)
    for w in model_warnings:
        run.warn(0.0, w)
    if loop is not None:
        run.attach(loop)
        if bad:
            run.status, run.message = "failed", bad
    if backend_used is None:
        backend_used = _choose_backend(backend, run_scene, mdl, axial)
    if hub:
        backend_used = "numpy" if backend_used == "numpy" else "c-kernels"
    compile_time = 0.0
    if backend_used == "c":  # build (or load from the cache) the model's library, outside the timing
        from flexbeam.runtime import cbackend
        from flexbeam.runtime import fast
        t_build = time.perf_counter()
        cbackend.library(mdl.module.__name__, notice=compile_notice is not False)
        compile_time = time.perf_counter() - t_build
        if loop is not None:
            loop.act.bind_compiled(fast.loads(run_scene, mdl))
    if backend_used == "numba":
        from flexbeam.runtime import fast
        from flexbeam.progress import CompileNotice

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
    else:  # SciPy's solvers: the numba or C right-hand side (Jacobians: numba's, or the NumPy model's), or NumPy's
        run.integrate_scipy(y0, jacobian, compiled=backend_used if backend_used in COMPILED else False)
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
    if hub:
        from flexbeam.runtime.hub import hub_outputs

        wc = bool(output_foreshortening and "foreshortening" not in mdl.effects)
        if wc:  # the tips and points with the first-order kinematics (w_c) of the same coordinates
            reason += "; output points with the foreshortening w_c (kinematics only)"
        out = hub_outputs(scene, mdl, loads, tt, nus, nuds, loop, geometry=mdl.with_foreshortening() if wc else None)
        return Result(
            scene=scene, model=mdl, method=method, method_reason=reason,
            dissipated=dissipated_work(mdl, tt, nuds), rtol=rtol, atol=atol, t=tt, nu=nus, nud=nuds, points=out["points"],
            energy=out["energy"], angular_momentum=out["angmom"], status=run.status, message=run.message,
            nfev=run.nfev, njev=run.njev, nlu=run.nlu, nsteps=run.nsteps, cpu_time=cpu, wall_time=wall,
            warnings=sorted(run.warnings), backend="c" if backend_used == "c-kernels" else "numpy",
            control=loop.record() if loop is not None else None, axial="dynamic" if mdl.n_axial else "none",
            tips=out["tips"], torque=out["torque"], output_foreshortening=wc)
    names = [nm for nm, _ in scene.points]
    P_out = mdl.points([x for _, x in scene.points])
    if backend_used == "numba":  # the outputs of all samples in one compiled call
        from flexbeam.runtime import fast
        xy_all, energy, H = fast.driver(mdl.module.__name__).samples(
            np.ascontiguousarray(Y), len(tt), n, fast.integral_tuple(mdl.integrals), P_out.x,
            np.ascontiguousarray(P_out.psi), np.ascontiguousarray(P_out.phi), np.ascontiguousarray(P_out.C))
        points = {nm: np.ascontiguousarray(xy_all[:, j]) for j, nm in enumerate(names)}
    elif backend_used == "c":  # the same in C (the generated output kernels, csrc/dop853.c fb_samples)
        from flexbeam.runtime import cbackend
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


#: the compiled backends: "c" (generated C kernels + csrc/dop853.c, flexbeam.runtime.cbackend) and "numba"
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
        self.prescribed = None  # a hub's prescribed motion t -> (θ, θ̇, θ̈) (flexbeam.scenes.hub)
        self.kernel = None  # a hub's appendage kernel (the C one), None: the generated NumPy code
        if getattr(mdl, "description", "free") == "hub":
            self.tip, self.L = None, max(a.beam.length for a in mdl.appendages)
            self.tip_rows = mdl.tip_matrix()  # the tip deflections from ν
        else:
            L = mdl.beam.length
            self.tip = mdl.points([-0.5 * L, 0.0, 0.5 * L])
            self.L = L
            self.tip_rows = None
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
        defl = np.abs(self.tip.phi @ y[self.ie:self.nr]) if self.tip_rows is None else np.abs(self.tip_rows @ y[:self.nr])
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
        if backend == "c" and self.reduced and self.loop is None:  # every sample in one C call
            from flexbeam.runtime import cbackend
            from flexbeam.runtime import fast
            k = self.k
            Y[:k] = cbackend.library(mdl.module.__name__).reduced_full_many(
                mdl, fast.loads(self.scene, mdl), self.ts[:k], self.Y[:k])
            if self.layer is not None and k:
                _add_initial_layer(mdl, self.layer, self.ts[:k], Y[:k])
            self.Y = Y
            return
        if backend == "c" and self.reduced:  # a closed loop: the held command of each sample first
            from flexbeam.runtime import cbackend
            from flexbeam.runtime import fast
            cond = cbackend.library(mdl.module.__name__).reduced_full_fn(mdl, fast.loads(self.scene, mdl))
        elif backend == "numba":
            from flexbeam.runtime import fast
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
        if compiled == "c":
            rhs = _CRHS(self.scene, mdl, self.loads, self.qs, self.reduced)
        elif compiled:
            rhs = _CompiledRHS(self.scene, mdl, self.qs, self.reduced)
        elif self.reduced:
            rhs = _ReducedRHS(mdl, self.loads, self.qs)
        else:
            rhs = _QSRHS(mdl, self.loads, self.qs) if self.qs else _RHS(mdl, self.loads, self.prescribed, self.kernel)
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
        """The C backend's DOP853 (csrc/dop853.c, flexbeam.runtime.cbackend): one call per segment."""
        import ctypes

        from flexbeam.runtime import cbackend

        from flexbeam.runtime import fast
        mdl, n = self.mdl, self.mdl.n
        lib = cbackend.library(mdl.module.__name__)
        LD = fast.loads(self.scene, mdl)
        Mst, k1 = lib.model(mdl)
        Lst, k2 = lib.loads(LD, mdl)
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
        from flexbeam.runtime import fast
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
