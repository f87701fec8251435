"""Exudyn ANCF reference for a cantilever on a hub with a prescribed angle (Kane's spin-up).

The independent, geometrically exact reference of issue 13's hub configuration: a planar
cantilever of length L clamped at its root to a rigid hub of radius r whose angle θ(t) is
*prescribed* (rheonomic), built from the same Exudyn pieces as the free-free crosscheck
(:mod:`flexbeam.references.ancf`): a chain of ``ObjectANCFCable2D`` elements on ``NodePoint2DSlope1``
nodes (axial strain ε = |r'| − 1 with stiffness EA, curvature K = r' × r''/|r'|² with stiffness
EI, no damping, no rotary inertia of the section), Exudyn's own energy outputs, the fixed-step
solver settings of :func:`flexbeam.references.ancf._rk4_settings`.

Reference configuration: the root node at (r, 0), the beam along the inertial x axis at θ = 0.

The clamp
---------
At every time the root node's position is r(cos θ, sin θ) and the *direction* of its slope
vector r'(0) is (cos θ, sin θ): three algebraic equations on the root node's four coordinates
(x, y, x', y'), one ``ObjectConnectorCoordinateVector`` (``CoordinateVectorConstraint``) with a
Python constraint user function and its exact Jacobian,

    c = [x − r cos θ,  y − r sin θ,  −sin θ · x' + cos θ · y'] = 0,

so the magnitude |r'(0)| = 1 + ε(0) -- the axial strain at the root -- stays free.  (Prescribing
the whole slope vector, e.g. with four ``CoordinateConstraint`` s with offset user functions,
would also force ε(0) = 0, a spurious axial constraint: measured on a bar spinning at 10 rad/s,
the tip stretch is then 3.9 % / 2.1 % too small on 4 / 8 elements, against 1e-4 with the
direction-only clamp.)

Why an implicit solver, not the crosscheck's RK4
------------------------------------------------
(i) Exudyn's explicit solvers *eliminate* ground ``CoordinateConstraint`` s and ignore their
offset user functions (checked with 1.13.6: the constrained coordinate stays at 0), and do not
take the user-function constraint above at all -- a prescribed motion needs an implicit
(index-3) solver.  (ii) Kane's beam is stiff: EA/ρA = 2.3e7 m²/s², the highest frequency of the
free 16-element chain is 7.4e4 rad/s (Exudyn's eigenvalues), an RK4 step below 3.8e-5 s, while
the implicit step is set by accuracy alone (1e-3 s: 6.7e-6 m from 5e-4 s at Ω_s = 6).  The run
therefore uses Exudyn's ``GeneralizedAlpha`` (index 3; spectral radius
:data:`SPECTRAL_RADIUS`: numerical damping only of the frequencies with ω h ≫ 1, the axial and
high bending modes), with a fixed step (default :data:`DEFAULT_STEP`), modified Newton on the
sparse Jacobian, absolute residual tolerance :data:`NEWTON_ABS_TOL` N (Exudyn's default 1e-10 is
below the round-off of EA·ε with EA = 2.8e7 N: the Newton iteration then fails and Exudyn keeps
halving the step).

Outputs (at ``dt_out``): ``tip_u``, ``tip_v`` -- the tip position rotated by −θ minus (r + L, 0),
axial and transverse in the hub frame [m]; θ, θ̇ of the profile; Exudyn's kinetic and strain
energy of the cables.  Sign: a spin-up in +θ lags the tip behind the hub, tip_v < 0.

Kane's benchmark (Kane, Ryan & Banerjee 1987): :func:`kane_beam`, :func:`kane_profile`,
:func:`kane_reference` and ``python -m flexbeam.references.ancf_hub --out docs/data/kane_ancf.json`` (the
reference curves for Ω_s = 4, 6, 10 rad/s and the convergence in elements and time step).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Callable, Sequence

import numpy as np

from flexbeam.references.ancf import _add_cable, _exudyn, _rk4_settings, exudyn_energies, \
    exudyn_version
from flexbeam.errors import FlexbeamError, OptionError, ParameterError, SolverError
from flexbeam.structure.modes import Beam

__all__ = [
    "HubProfile",
    "kane_profile",
    "constant_rate",
    "at_rest",
    "kane_beam",
    "HubResult",
    "simulate_hub",
    "kane_reference",
    "write_reference",
    "main",
    "DEFAULT_ELEMENTS",
    "DEFAULT_STEP",
]

#: Default number of ANCF elements of the hub reference (see the convergence table).
DEFAULT_ELEMENTS = 16
#: Default fixed step of the generalized-α run [s].
DEFAULT_STEP = 1e-3
#: Spectral radius at infinity of the generalized-α method.
SPECTRAL_RADIUS = 0.9
#: Newton residual tolerances (absolute [N], relative).
NEWTON_ABS_TOL = 1e-6
NEWTON_REL_TOL = 1e-8
#: A run is declared diverged when the tip leaves the hub-frame axis by more than this × L.
DIVERGED_DEFLECTION = 1.0
#: Kane's spin-up: omega_s values of the reference [rad/s], T_s [s], t_end [s].
KANE_OMEGAS = (4.0, 6.0, 10.0)
KANE_TS = 15.0
KANE_T_END = 20.0


# ============================================================================================
# prescribed hub motion
# ============================================================================================
@dataclass(frozen=True)
class HubProfile:
    """A prescribed hub angle: ``profile(t) -> (θ, θ̇, θ̈)`` [rad, rad/s, rad/s²].

    ``omega0`` is θ̇(0) (a run from a state already spinning starts from the rotating,
    centrifugally prestressed beam, see :func:`simulate_hub`); ``name`` labels the output.
    """

    func: Callable[[float], tuple[float, float, float]]
    name: str
    omega0: float = 0.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        return self.func(float(t))


def _positive(name: str, value, unit: str, allow_zero: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    if not ok or not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} = {value!r} {unit} is not allowed: it must be a finite "
                             f"number {bound}")
    return v


def _finite(name: str, value, unit: str) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)):
        raise ParameterError(f"{name} = {value!r} {unit} is not allowed: it must be a finite "
                             "number")
    return float(value)


def kane_profile(omega_s: float = 6.0, t_s: float = KANE_TS) -> HubProfile:
    """Kane's spin-up law: θ = (Ω_s/T_s)(t²/2 + (T_s/2π)²(cos(2πt/T_s) − 1)) for t < T_s,
    then Ω_s (t − T_s/2); θ̇ rises smoothly from 0 to Ω_s, θ̈ = (Ω_s/T_s)(1 − cos 2πt/T_s).
    A negative Ω_s spins the hub up in −θ."""
    om = _finite("omega_s", omega_s, "rad/s")
    ts = _positive("t_s", t_s, "s")
    a = 2.0 * math.pi / ts

    def f(t: float) -> tuple[float, float, float]:
        if t < ts:
            return (om / ts * (0.5 * t * t + (math.cos(a * t) - 1.0) / a**2),
                    om / ts * (t - math.sin(a * t) / a),
                    om / ts * (1.0 - math.cos(a * t)))
        return om * (t - 0.5 * ts), om, 0.0

    return HubProfile(f, f"kane(omega_s={om:g}, t_s={ts:g})")


def constant_rate(omega: float) -> HubProfile:
    """θ = Ω t (the run starts from the beam already spinning, in its stretched state)."""
    om = _finite("omega", omega, "rad/s")
    return HubProfile(lambda t: (om * t, om, 0.0), f"constant(omega={om:g})", omega0=om)


def at_rest() -> HubProfile:
    """θ ≡ 0."""
    return HubProfile(lambda t: (0.0, 0.0, 0.0), "rest")


def kane_beam() -> Beam:
    """Kane's beam: L = 10 m, ρA = 1.2 kg/m, EA = 2.8e7 N, EI = 1.4e4 N m²."""
    return Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)


# ============================================================================================
# the run
# ============================================================================================
@dataclass
class HubResult:
    """Samples of one hub run."""

    beam: Beam
    profile: HubProfile
    radius: float
    elements: int
    step: float
    t: np.ndarray
    tip_u: np.ndarray
    tip_v: np.ndarray
    theta: np.ndarray
    theta_d: np.ndarray
    kinetic: np.ndarray
    strain: np.ndarray
    status: str = "success"
    message: str = ""
    nsteps: int = 0
    cpu_time: float = 0.0
    wall_time: float = 0.0
    newton_iterations: int = 0
    exudyn_version: str = ""
    Q: np.ndarray | None = field(default=None, repr=False)  #: nodal (x, y, x', y') at samples

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def columns(self) -> dict:
        return {"t": self.t, "tip_u": self.tip_u, "tip_v": self.tip_v, "theta": self.theta,
                "theta_d": self.theta_d, "kinetic": self.kinetic, "strain": self.strain}


def _check_elements(elements) -> int:
    if isinstance(elements, bool) or not isinstance(elements, (int, np.integer)) \
            or not 1 <= int(elements) <= 512:
        raise OptionError(f"elements = {elements!r} is not allowed: it must be an integer from "
                          "1 to 512")
    return int(elements)


def _check_step(step, dt_out) -> tuple[float, int]:
    step = _positive("step", step, "s")
    dt_out = _positive("dt_out", dt_out, "s")
    m = int(round(dt_out / step))
    if m < 1 or abs(dt_out / step - m) > 1e-6 * (dt_out / step):
        raise OptionError(f"step = {step:g} s is not allowed: the output step dt_out = "
                          f"{dt_out:g} s must be a whole number of steps (e.g. step = "
                          f"{dt_out / max(1, math.ceil(dt_out / step)):.6g} s)")
    return dt_out / m, m


def _prestressed(beam: Beam, radius: float, omega: float, x: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(u, u') of the linear static stretch of a bar spinning at omega about the hub axis:
    EA u'' + ρA Ω² (r + x) = 0, u(0) = 0, u'(L) = 0 (x from the root)."""
    L, c = beam.length, beam.density * omega**2 / beam.youngs_modulus
    up = c * (radius * (L - x) + 0.5 * (L**2 - x**2))
    u = c * (radius * (L * x - 0.5 * x**2) + 0.5 * L**2 * x - x**3 / 6.0)
    return u, up


def _newton_iterations(mbs) -> int:
    """Newton iterations of the last SolveDynamic (0 when Exudyn does not expose them)."""
    try:
        return int(mbs.sys["dynamicSolver"].it.newtonStepsCount)
    except Exception:  # noqa: BLE001 - statistics are optional
        return 0


def solve_outcome(st: dict, ok: bool, status: str, message: str, step: float, what: str) -> tuple[str, str]:
    """(status, message) after a guarded SolveDynamic: an exception kept by a user function is raised again
    (KeyboardInterrupt as itself, anything else as a SolverError naming ``what`` and the time), a stop asked
    by the post-step check (st['status']) is reported, and a failed solve becomes 'failed'."""
    exc = st["exc"]
    if isinstance(exc, KeyboardInterrupt):
        raise exc
    if exc is not None:
        raise SolverError(f"{what} failed at t = {st['k'] * step:.6g} s: {type(exc).__name__}: {exc}") from exc
    if st["status"] != "success":
        return st["status"], st["message"]
    if not ok and status == "success":
        return "failed", f"Exudyn SolveDynamic failed at t = {st['k'] * step:.6g} s"
    return status, message


def simulate_hub(profile: HubProfile, beam: Beam | None = None, *, radius: float = 0.0,
                 elements: int = DEFAULT_ELEMENTS, step: float = DEFAULT_STEP,
                 t_end: float = KANE_T_END, dt_out: float = 0.05,
                 spectral_radius: float = SPECTRAL_RADIUS,
                 progress: Callable[[float, float], None] | None = None) -> HubResult:
    """Run the cantilever on a hub with the prescribed angle ``profile`` (see the module
    docstring); returns a :class:`HubResult` sampled every ``dt_out`` from 0 to ``t_end``.

    The beam starts undeformed and at rest when ``profile.omega0 == 0``; otherwise in the
    rotating state of rate omega0: the static centrifugal stretch (:func:`_prestressed`) and the
    rigid velocity field ω E r.  θ(0) must be 0 (the reference configuration).
    """
    if not isinstance(profile, HubProfile):
        raise OptionError(f"profile must be a flexbeam.references.ancf_hub.HubProfile (kane_profile, "
                          f"constant_rate, at_rest), got {type(profile).__name__}")
    beam = kane_beam() if beam is None else beam
    if not isinstance(beam, Beam):
        raise ParameterError(f"beam must be a flexbeam.structure.modes.Beam, got {type(beam).__name__}")
    radius = _positive("radius", radius, "m", allow_zero=True)
    N = _check_elements(elements)
    step, m_out = _check_step(step, dt_out)
    t_end = _positive("t_end", t_end, "s")
    sr = float(spectral_radius)
    if not 0.0 <= sr < 1.0:
        raise OptionError(f"spectral_radius = {spectral_radius!r} is not allowed: it must be in "
                          "[0, 1) (the index-3 generalized-alpha method needs numerical damping)")
    th0, thd0, _ = profile(0.0)
    if abs(th0) > 1e-12 or abs(thd0 - profile.omega0) > 1e-9 * max(1.0, abs(thd0)):
        raise OptionError(f"profile {profile.name!r}: theta(0) = {th0:g} must be 0 and "
                          f"theta'(0) = {thd0:g} must equal its omega0 = {profile.omega0:g}")
    exu, ii = _exudyn()
    wall0, cpu0 = time.perf_counter(), time.process_time()

    L, h = beam.length, beam.length / N
    # the element data _add_cable reads (N, h, ρA, beam); AncfMesh would also centre the
    # coordinates on the beam's midpoint, which the cantilever does not use
    mesh = SimpleNamespace(N=N, h=h, rho=beam.mass / L, beam=beam)
    x = h * np.arange(N + 1)
    x[-1] = L
    ref = np.zeros((N + 1, 4))
    ref[:, 0], ref[:, 2] = radius + x, 1.0
    q0, v0, a0 = np.zeros_like(ref), np.zeros_like(ref), np.zeros_like(ref)
    om0 = float(profile.omega0)
    if om0 != 0.0:
        u, up = _prestressed(beam, radius, om0, x)
        q0[:, 0], q0[:, 2] = u, up
        v0[:, 1] = om0 * (radius + x + u)  # ω E r: (−ω y, ω x), y = 0
        v0[:, 3] = om0 * (1.0 + up)  # ω E r'
        # the centripetal acceleration of the steady state (θ̈(0) is taken as 0 here):
        # Exudyn's initial accelerations ignore the time dependence of user-function
        # constraints, so they are given instead of computed
        a0[:, 0] = -om0**2 * (radius + x + u)
        a0[:, 2] = -om0**2 * (1.0 + up)

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes, cables = _add_cable(mbs, ii, mesh, ref, q0, v0)
    ground = mbs.AddNode(ii.NodePointGround())
    m_ground = mbs.AddMarker(ii.MarkerNodeCoordinates(nodeNumber=ground))
    m_root = mbs.AddMarker(ii.MarkerNodeCoordinates(nodeNumber=nodes[0]))
    st = {"k": 0, "status": "success", "message": "", "exc": None}

    def clamp(mbs_, t, item, q, q_t, velocity_level):
        # q: the root node's coordinates INCLUDING the reference values (MarkerNodeCoordinates)
        th, thd, _ = profile(t)
        c, s = math.cos(th), math.sin(th)
        if velocity_level:
            return [q_t[0] + radius * s * thd, q_t[1] - radius * c * thd,
                    -s * q_t[2] + c * q_t[3] - thd * (c * q[2] + s * q[3])]
        return [q[0] - radius * c, q[1] - radius * s, -s * q[2] + c * q[3]]

    def clamp_jacobian(mbs_, t, item, q, q_t, velocity_level):
        th = profile(t)[0]
        c, s = math.cos(th), math.sin(th)
        return np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, -s, c]])

    def guarded(fn):
        # an exception in a user function is kept and re-raised after SolveDynamic (Exudyn
        # would report a generic failure)
        def wrapper(*args):
            try:
                return fn(*args)
            except BaseException as exc:  # noqa: BLE001 - re-raised below
                st["exc"] = exc
                raise
        return wrapper

    mbs.AddObject(ii.ObjectConnectorCoordinateVector(
        markerNumbers=[m_ground, m_root], scalingMarker0=np.zeros((3, 1)),
        constraintUserFunction=guarded(clamp), jacobianUserFunction=guarded(clamp_jacobian)))

    n_samples = int(math.floor(t_end / dt_out + 1e-9)) + 1
    n_steps = (n_samples - 1) * m_out
    n_coord = 4 * (N + 1)
    samples_q = np.full((n_samples, n_coord), np.nan)
    samples_v = np.full((n_samples, n_coord), np.nan)
    samples_q[0], samples_v[0] = q0.reshape(-1), v0.reshape(-1)
    sd = mbs.systemData
    last_prog = [time.monotonic()]
    t_final = (n_samples - 1) * dt_out
    tip = 4 * N

    def post_step(mbs_, t):
        try:
            k = int(round(t / step))
            if k <= st["k"]:
                return True
            st["k"] = k
            if k % m_out:
                return True
            q = np.asarray(sd.GetODE2Coordinates())
            j = k // m_out
            samples_q[j] = q
            samples_v[j] = sd.GetODE2Coordinates_t()
            if not np.all(np.isfinite(q)):
                st["status"], st["message"] = "diverged", f"non-finite state at t = {t:.6g} s"
                return False
            th = profile(t)[0]
            xt, yt = q[tip] + ref[N, 0], q[tip + 1] + ref[N, 1]
            v = -math.sin(th) * xt + math.cos(th) * yt
            if abs(v) > DIVERGED_DEFLECTION * L:
                st["status"] = "diverged"
                st["message"] = f"the tip deflection reached {v:.3g} m at t = {t:.4g} s"
                return False
            if progress is not None and time.monotonic() - last_prog[0] > 0.2:
                progress(float(t), t_final)
                last_prog[0] = time.monotonic()
            return True
        except BaseException as exc:  # noqa: BLE001 - re-raised below
            st["exc"] = exc
            return False

    mbs.SetPostStepUserFunction(post_step)
    mbs.Assemble()
    ltg = [list(sd.GetNodeLTGODE2(nd)) for nd in nodes]
    if ltg != [list(range(4 * i, 4 * i + 4)) for i in range(N + 1)]:  # pragma: no cover
        raise SolverError("unexpected Exudyn coordinate layout of the ANCF nodes")

    ss = _rk4_settings(exu, n_steps, step)  # fixed step, no files, sparse solver
    ti = ss.timeIntegration
    ti.adaptiveStep = False
    ti.generalizedAlpha.spectralRadius = sr
    if om0 != 0.0:
        ti.generalizedAlpha.computeInitialAccelerations = False
        ti.generalizedAlpha.resetAccelerations = False
        sd.SetODE2Coordinates_tt(list(a0.reshape(-1)), configuration=exu.ConfigurationType.Initial)
    else:  # at rest with θ̈(0) = 0 (Kane's law): Exudyn's initial accelerations are exact
        ti.generalizedAlpha.computeInitialAccelerations = True
    ti.newton.useModifiedNewton = True
    ti.newton.absoluteTolerance = NEWTON_ABS_TOL
    ti.newton.relativeTolerance = NEWTON_REL_TOL
    status, message = "success", f"reached t = {t_final:g} s"
    if n_steps > 0:
        # Exudyn warns on stdout that the Python user functions allocate memory at every step
        # (true, and harmless here; suppressWarnings does not cover it) and prints its own
        # failure banner: its console output is switched off during the solve (a global
        # switch, set back afterwards); the failures are reported in status/message
        to_console = exu.config.printToConsole
        exu.config.printToConsole = False
        try:
            ok = exu.SolveDynamic(mbs, ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        except Exception as exc:  # noqa: BLE001 - Exudyn's errors
            ok, status, message = False, "failed", f"Exudyn failed: {exc}"
        finally:
            exu.config.printToConsole = to_console
        status, message = solve_outcome(st, ok, status, message, step, "the hub run")
    newton = _newton_iterations(mbs)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if progress is not None:
        progress(t_final if status == "success" else st["k"] * step, t_final)

    n_done = min(st["k"] // m_out + 1, n_samples)
    keep = np.all(np.isfinite(samples_q[:n_done]), axis=1)
    n_ok = int(np.argmin(keep)) if not keep.all() else n_done
    ts = dt_out * np.arange(n_ok)
    Qs = samples_q[:n_ok] + ref.reshape(-1)
    prof = np.array([profile(t) for t in ts]).reshape(-1, 3)
    c, s = np.cos(prof[:, 0]), np.sin(prof[:, 0])
    xt, yt = Qs[:, tip], Qs[:, tip + 1]
    tip_u = c * xt + s * yt - (radius + L)
    tip_v = -s * xt + c * yt
    kin, pot = np.empty(n_ok), np.empty(n_ok)
    for i in range(n_ok):
        kin[i], pot[i] = exudyn_energies(mbs, cables, samples_q[i], samples_v[i])
    return HubResult(beam=beam, profile=profile, radius=radius, elements=N, step=step, t=ts,
                     tip_u=tip_u, tip_v=tip_v, theta=prof[:, 0], theta_d=prof[:, 1],
                     kinetic=kin, strain=pot, status=status, message=message,
                     nsteps=int(st["k"]), cpu_time=cpu, wall_time=wall,
                     newton_iterations=newton, exudyn_version=exudyn_version() or "",
                     Q=Qs)


# ============================================================================================
# Kane's benchmark: reference curves and convergence
# ============================================================================================
def _summary(r: HubResult, t_s: float) -> dict:
    i = int(np.argmin(r.tip_v)) if len(r.t) else 0
    after = r.t >= t_s - 1e-9
    return {
        "status": r.status,
        "message": r.message,
        "tip_v_min": float(r.tip_v[i]),
        "t_at_min": float(r.t[i]),
        "tip_v_end": float(r.tip_v[-1]),
        "tip_v_max_abs_after_t_s": float(np.max(np.abs(r.tip_v[after]))) if after.any()
        else math.nan,
        "tip_u_min": float(np.min(r.tip_u)),
        "tip_u_end": float(r.tip_u[-1]),
        "cpu_time": round(r.cpu_time, 3),
        "nsteps": r.nsteps,
    }


def _difference(a: HubResult, b: HubResult) -> dict:
    """max |Δ tip_v|, max |Δ tip_u| over the common samples of two runs."""
    n = min(len(a.t), len(b.t))
    return {"max_dtip_v": float(np.max(np.abs(a.tip_v[:n] - b.tip_v[:n]))),
            "max_dtip_u": float(np.max(np.abs(a.tip_u[:n] - b.tip_u[:n]))),
            "dtip_v_min": float(np.min(a.tip_v[:n]) - np.min(b.tip_v[:n]))}


def _round(a: np.ndarray, digits: int = 7) -> list:
    return [float(v) for v in np.round(np.asarray(a, float), digits)]


def kane_reference(omegas: Sequence[float] = KANE_OMEGAS, *, t_s: float = KANE_TS,
                   t_end: float = KANE_T_END, dt_out: float = 0.05,
                   elements: int = DEFAULT_ELEMENTS, step: float = DEFAULT_STEP,
                   convergence: bool = True, conv_omega: float = 6.0,
                   conv_elements: Sequence[int] = (8, 16, 32),
                   conv_steps: Sequence[float] = (2e-3, 1e-3, 5e-4),
                   log: Callable[[str], None] | None = None) -> dict:
    """The reference data of docs/data/kane_ancf.json (see :func:`main`): the tip curves of
    Kane's spin-up for each Ω_s in ``omegas`` on ``elements`` elements with ``step``, and (if
    ``convergence``) the convergence at Ω_s = ``conv_omega`` in elements (at ``step``) and in
    the time step (at ``elements``), each against its finest run."""
    beam = kane_beam()
    omegas = [_finite("omega_s", o, "rad/s") for o in omegas]
    if not omegas:
        raise OptionError("omegas is empty: give at least one omega_s [rad/s]")
    say = log or (lambda msg: None)
    runs: dict[tuple, HubResult] = {}

    def run(om: float, n: int, h: float) -> HubResult:
        key = (om, n, h)
        if key not in runs:
            r = simulate_hub(kane_profile(om, t_s), beam, elements=n, step=h, t_end=t_end,
                             dt_out=dt_out)
            say(f"ancf_hub: omega_s = {om:g} rad/s, {n} elements, step {h:g} s: {r.status}, "
                f"min tip_v = {np.min(r.tip_v):.5f} m ({r.cpu_time:.1f} s CPU)")
            runs[key] = r
        return runs[key]

    curves = []
    for om in omegas:
        r = run(om, elements, step)
        curves.append({"omega_s": om, **_summary(r, t_s), "t": _round(r.t, 9),
                       "tip_u": _round(r.tip_u, 9), "tip_v": _round(r.tip_v, 9),
                       "theta": _round(r.theta, 9), "theta_d": _round(r.theta_d, 9)})
    conv = None
    if convergence:
        om = float(conv_omega)
        ne = sorted(int(n) for n in conv_elements)
        hs = sorted((float(h) for h in conv_steps), reverse=True)
        fine_n = run(om, ne[-1], step)
        fine_h = run(om, elements, hs[-1])
        conv = {
            "omega_s": om,
            "elements": [{"elements": n, "step": step, **_summary(run(om, n, step), t_s),
                          "vs_finest": _difference(run(om, n, step), fine_n)} for n in ne],
            "step": [{"elements": elements, "step": h, **_summary(run(om, elements, h), t_s),
                      "vs_finest": _difference(run(om, elements, h), fine_h)} for h in hs],
            "note": "vs_finest: the run against the finest of its column (elements at the "
                    "reference step; steps at the reference mesh), over all samples",
        }
    return {
        "generated_by": "python -m flexbeam.references.ancf_hub",
        "engine": f"Exudyn {exudyn_version()}",
        "element": "ObjectANCFCable2D (eps = |r'|-1, K = r' x r''/|r'|^2, no damping, no "
                   "rotary inertia)",
        "clamp": "root position r(cos th, sin th) and root slope direction (cos th, sin th): "
                 "CoordinateVectorConstraint with a user function (index 3)",
        "solver": f"GeneralizedAlpha (index 3), spectral radius {SPECTRAL_RADIUS}, fixed step, "
                  f"modified Newton, abs. tol. {NEWTON_ABS_TOL} N",
        "beam": {"length": beam.length, "rhoA": beam.mass / beam.length, "EA": beam.EA,
                 "EI": beam.EI, "E": beam.youngs_modulus, "A": beam.area, "I": beam.inertia,
                 "rho": beam.density},
        "hub_radius": 0.0,
        "t_s": float(t_s),
        "t_end": float(t_end),
        "dt_out": float(dt_out),
        "elements": int(elements),
        "step": float(step),
        "columns": {"tip_u": "tip displacement along the hub x axis (axial) [m]",
                    "tip_v": "tip displacement across it (transverse) [m]; a spin-up in +theta "
                             "gives tip_v < 0",
                    "theta": "prescribed hub angle [rad]", "theta_d": "its rate [rad/s]"},
        "curves": curves,
        "convergence": conv,
        "literature": "sanity check only: Kane, Ryan & Banerjee (1987) show for the spin-up a "
                      "bounded tip deflection that returns near zero after T_s with the "
                      "first-order model, while the conventional (zero-order) one diverges",
    }


def write_reference(path, data: dict) -> None:
    """Write ``data`` as JSON to ``path`` atomically (temporary file + os.replace)."""
    from pathlib import Path

    from flexbeam.io import atomic_write_bytes

    path = Path(path)
    if str(path.parent) and not path.parent.is_dir():
        raise OptionError(f"--out {str(path)!r}: the directory {str(path.parent)!r} does not "
                          "exist; create it or choose another path")
    atomic_write_bytes(path, (json.dumps(data, indent=1) + "\n").encode())


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m flexbeam.references.ancf_hub --out docs/data/kane_ancf.json``."""
    ap = argparse.ArgumentParser(
        prog="python -m flexbeam.references.ancf_hub",
        description="Exudyn ANCF reference of Kane's spin-up benchmark: tip curves for each "
                    "omega_s and the convergence in elements and time step, as JSON.")
    ap.add_argument("--out", required=True, help="the JSON file to write")
    ap.add_argument("--omega-s", type=float, nargs="+", default=list(KANE_OMEGAS),
                    help="final hub rates [rad/s] (default 4 6 10)")
    ap.add_argument("--t-s", type=float, default=KANE_TS, help="spin-up time T_s [s]")
    ap.add_argument("--t-end", type=float, default=KANE_T_END, help="end time [s]")
    ap.add_argument("--dt-out", type=float, default=0.05, help="output step [s]")
    ap.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS)
    ap.add_argument("--step", type=float, default=DEFAULT_STEP, help="time step [s]")
    ap.add_argument("--no-convergence", action="store_true",
                    help="skip the convergence runs (elements 8/16/32, steps 2e-3/1e-3/5e-4)")
    args = ap.parse_args(argv)
    try:
        _exudyn()
        t0 = time.perf_counter()
        n_runs = len(args.omega_s) + (0 if args.no_convergence else 4)
        print(f"ancf_hub: Kane's spin-up on Exudyn ANCF, up to {n_runs} runs of "
              f"{args.t_end:g} s (a few seconds of CPU each)", file=sys.stderr, flush=True)
        data = kane_reference(args.omega_s, t_s=args.t_s, t_end=args.t_end,
                              dt_out=args.dt_out, elements=args.elements, step=args.step,
                              convergence=not args.no_convergence,
                              log=lambda msg: print(msg, file=sys.stderr, flush=True))
        write_reference(args.out, data)
    except FlexbeamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"ancf_hub: wrote {args.out} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
