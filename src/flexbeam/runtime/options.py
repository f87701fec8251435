"""The run's choices made before integrating: methods and backends, tolerances, the basis of a scene,
the bound of the reduced axial dofs (flexbeam.runtime.simulate uses them)."""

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
    """The :class:`flexbeam.structure.modes.Basis` a run of ``scene`` asks for.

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
                              "'free-free' or give flexbeam.structure.modes.Basis(stations=...) explicitly")
        return Basis.load_adapted(xs)
    raise OptionError(f"unknown basis {basis!r}: choose one of {', '.join(repr(b) for b in BASIS_NAMES)} "
                      "or pass a flexbeam.structure.modes.Basis")


COMPILED = ("c", "numba")
BACKENDS = ("auto", "c", "numpy", "numba")
_NOTED = set()  # one-line notices already printed in this process (no compiler)


def _choose_backend(backend, scene, mdl, axial="dynamic"):
    """The backend of a run: 'auto' ($FLEXBEAM_BACKEND, else 'c' where a C compiler exists and the
    run has a C form, else NumPy), 'c', 'numpy' or 'numba' (optional: numba installed)."""
    from flexbeam.runtime import fast
    if backend == "auto":
        backend = os.environ.get("FLEXBEAM_BACKEND", "auto") or "auto"
    if backend not in BACKENDS:
        raise OptionError(f"backend = {backend!r}: choose 'auto', 'c', 'numpy' or 'numba'")
    if backend == "numpy":
        return "numpy"
    if backend in ("auto", "c"):
        from flexbeam.runtime import cbackend
        reason = None
        if axial == "quasistatic":
            reason = "axial='quasistatic' (static condensation) has no C form"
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


