"""Pick the cheapest configuration a scene needs, to a stated tolerance (``flexbeam advise``).

The question answered: which effects and how many modes must a run keep so that its **tracked
points** — the left end, the midpoint, the right end and the scene's own ``[[point]]``s — stay
within a tolerance of the reference answer, the first-order model F with all six effects and
converged modes (``REFERENCE_AXIAL`` axial, ``REFERENCE_BENDING`` bending)? The tolerance is
``max(tol_rel × peak deflection of the tracked points, tol_abs)``; the deflection of a point is its
displacement from where it would be on the rigid (undeformed) frame.

How the errors are predicted (each estimate is checked against full runs in
``flexbeam.tools.advisor_check`` and docs/advisor.md):

1. **A pilot run.** F without axial dofs (inertial, centrifugal, Coriolis, foreshortening, rotary)
   with ``PILOT_BENDING`` modes at a loose tolerance: it is cheap (no stiff axial modes) and close
   to the reference, and along it every omitted term can be evaluated.
2. **What each omitted effect does to the tracked points**, evaluated along the pilot as a
   displacement, through the channel by which it acts:

   - *rotation*: an effect that changes the polar inertia m33 or the moment of the loads changes
     θ̇ = H/m33 with H the angular momentum (dH/dt = F_θ in every energy-consistent model), so
     δθ(t) = ∫ (∫ΔF_θ dt − θ̇ Δm33)/m33 dt, seen at a point at distance |x| as |x| δθ;
   - *frequency*: an effect that changes the bending stiffness or mass at the current spin rate
     (centrifugal softening −θ̇²M, dynamic stiffening θ̇²G, rotary inertia R) shifts each mode's
     frequency by Δω_k(θ̇); the phase error accumulates as Φ_k = ∫|Δω_k| dt, and the modal
     coordinate of amplitude A_k is off by A_k min(2, Φ_k), plus the change of its quasi-static
     part; a model whose stiffness loses definiteness (Z, Sz above ω_1) grows exponentially;
   - *kinematics*: foreshortening moves the tracked points by w_c = −½ηᵀC(x)η even when its
     dynamics is negligible; this part can be evaluated in the output alone
     (``output_foreshortening``: the points of a model without foreshortening computed with w_c);
   - *axial stretch*: the quasi-static axial response q = K44(θ̇)⁻¹(F_q + θ̇²Sxψ + 2θ̇Mψφη̇ +
     Mψφηθ̈) along the pilot; leaving the axial dofs out moves the points by ψ(x)q (twice that
     when the axial modes are excited, as a spin started with unstretched axial dofs is) and
     changes m33 by 2Sxψq + qᵀq (rotation channel);
   - *reduced axial dofs* (``axial='reduced'``, docs/axial.md): the stretch and its rate on the slow
     manifold carry the quasi-static response above up to O(ε²), ε = ω_slow/ω_a1
     (:func:`flexbeam.runtime.simulate.axial_reduction_check`), but not the free axial vibration that an
     excited start leaves in the integrated dofs: error ψ(x)q once (excited) or ε² × the axial channel;
     cost: the evaluations of the model without axial dofs, REDUCED_EVAL_FACTOR times dearer each;
   - *modal truncation*: the static response of the modes left out, n_b < k ≤ REFERENCE_BENDING,
     to the loads and to the stiffening coupling θ̇²G of the kept modes, doubled for the dynamic
     amplification of a suddenly applied load.
   Loads whose time history matters — the point moments and the commanded loads of a closed loop —
   leave in each mode k left out the free vibration of Duhamel's integral, |Σ Δs_k e^{−iφ_k}| over the
   increments of its quasi-static response s_k (coherent within 1/PHASE_COHERENCE rad of phase, by
   magnitude beyond: a reversal leaves up to 3|s_k| more) instead of the doubling (the point forces keep
   the doubling, as validated in docs/advisor.md).
3. **The cheapest configuration** whose summed predicted error, times ``SAFETY``, is within the tolerance, by a
   cost model of the integration (evaluations ∝ t_end × the highest frequency kept; cost per
   evaluation ∝ the state size), reported as the predicted CPU time.

The inertial, centrifugal and Coriolis terms come from the same kinetic-energy terms: they are
kept or left out together (a model with part of them is not energy-consistent).

**Point moments** (a wheel or a moment actuator at a station x: ``flexbeam.scenes.PointMoment``) are in
the pilot run, and their virtual work M·δ(θ + ∂u₂/∂x) gives F_θ = M and F_η = φ'(x)ᵀM in every model —
state-independent: no arm, no axial part, no geometric stiffness. They enter the rotation channel
through the pilot's θ̇ (an omitted effect does not change their F_θ, so they add no ΔF_θ), and the
channels that use the load projections through F_η: the quasi-static response of the pilot's modes
(frequency channel) and the modal truncation, whose omitted modes respond as φ_k'(x)M/ω_k² (plus their
free vibration). The free-free modes converge slowly under a concentrated moment (the displacement of
the tracked points like 1/n²): such a scene is advised against F with ``PM_REFERENCE_BENDING`` bending
modes, the candidates go up to that count, and the predicted response of the modes beyond it up to
``PM_TAIL_BENDING`` (the reference's own truncation) is added to every candidate, so the prediction is a
bound against the converged answer. The advisor keeps the free-free modes: the load-adapted basis
(docs/control.md) converges the slope under the moment, which the advisor does not track, and on the
held-out cases (docs/advisor.md, column "load-adapted, same count") it was better for the tracked points in
some cases and worse in others, and these estimates are derived for the free-free modes only.

**Controllers** (``[[controller]]``, :class:`flexbeam.scenes.AttitudeController`): the pilot flies the
closed loop, with all the reference's bending modes (a loop can feed back any of them: spillover), and
the error channels treat the commands it held along the pilot as the scene's loads
(:func:`open_loop_equivalent`: a torque on θ, a couple as end forces, a point moment at its station),
with their history as above. *Limitation*: the channels estimate how a model error moves the points
under the pilot's loads; in the closed loop a model error also changes the loads (the controller reacts
to the error it sees), which can damp the error or amplify it — the estimates do not model that
feedback, and only the held-out validation (docs/advisor.md) shows whether the prediction still bounds
the measured error. A loop that amplifies a small perturbation of every mode more than ``LOOP_GROWTH``
times along a second pilot (:func:`_loop_gain`: a mode fed back unstably, spillover) is given the
reference configuration: a model error would grow exponentially with it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from flexbeam.errors import OptionError
from flexbeam.runtime.model import EFFECTS, PRESETS
from flexbeam.scenes.profiles import Profile
from flexbeam.structure.modes import axial_frequencies, bending_frequencies, first_bending_frequency, modal_integrals, point_eval

#: the reference the advice is measured against: F with these mode counts
REFERENCE_AXIAL = 4
REFERENCE_BENDING = 10
#: bending modes of the pilot run (at least the highest perturbed mode)
PILOT_BENDING = 4
PILOT_RTOL = 1e-6
#: under point moments free-free modes converge slowly (the displacement like 1/n², docs/control.md):
#: a scene with point moments is advised against F with PM_REFERENCE_BENDING bending modes (the
#: candidates go up to it), and the predicted response of the modes beyond it, up to PM_TAIL_BENDING,
#: is added to every candidate's error (the reference's own truncation), so the prediction bounds the
#: error against the converged answer (validated against F with PM_CHECK_BENDING modes)
PM_REFERENCE_BENDING = 20
PM_TAIL_BENDING = 40
PM_CHECK_BENDING = 30
#: a closed loop that amplifies a perturbation of its pilot's modes (LOOP_PERTURBATION × L at the right
#: end, each) more than LOOP_GROWTH times over the run is taken as unstable (spillover): the reference
#: is advised (a stable loop keeps it at its start; the unstable slews of docs/control.md grow it 10⁴ times)
LOOP_GROWTH = 10.0
LOOP_PERTURBATION = 1e-6
#: relative frequency error of a mode left out, for the phase of its free vibration (_free_vibration)
PHASE_COHERENCE = 0.01
#: largest bending / axial mode counts the advisor considers
MAX_BENDING = REFERENCE_BENDING
MAX_AXIAL = REFERENCE_AXIAL
#: default tolerances: fraction of the peak deflection of the tracked points, and metres
TOL_REL = 0.01
TOL_ABS = 0.01

COUPLING = ("inertial", "centrifugal", "coriolis")
#: a configuration is advised when SAFETY × its predicted error is within the tolerance: the estimates
#: are first order in each omitted term (summed over the channels); docs/advisor.md reports the
#: measured/predicted ratios of the validation cases
SAFETY = 1.25
#: the scale of every predicted error (1: the estimates as derived). Only the mutation tests change it
#: (tests/test_advisor_validation.py: the validation must fail with the predictions halved or inflated)
PREDICTION_SCALE = 1.0
#: the largest value of each error channel in the last advice (diagnostics, docs/advisor.md)
LAST_CHANNELS: dict = {}


@dataclass(frozen=True)
class Advice:
    """The advised configuration for a scene, its predicted error and cost, and why.

    ``effects``, ``n_axial``, ``n_bending``, ``method`` and ``output_foreshortening`` are what
    :func:`flexbeam.simulate` needs (see :meth:`simulate_kwargs`). Errors are in metres: the largest
    distance of a tracked point from the reference (F, all effects, REFERENCE_AXIAL /
    REFERENCE_BENDING modes) over the run.
    """

    scene: str
    effects: frozenset
    model_name: str
    n_axial: int
    n_bending: int
    output_foreshortening: bool
    method: str
    tol_rel: float
    tol_abs: float
    tolerance: float  #: m, the error allowed: max(tol_rel × peak_deflection, tol_abs)
    peak_deflection: float  #: m, peak deflection of the tracked points (pilot run)
    predicted_error: float  #: m, predicted error of the advised configuration
    predicted_cpu: float  #: s, predicted CPU time of the advised run's integration
    omitted: dict  #: effect (or effect group) -> predicted error when it is left out [m]
    kept: dict  #: effect (or group) kept -> predicted error had it been left out [m]
    truncation: dict  #: {"bending": m, "axial": m}: predicted error of the advised mode counts
    tracked_points: tuple
    reasons: tuple
    advice_cpu: float  #: s, CPU time the advice took (pilot run included)
    pilot: dict = field(default_factory=dict)
    candidates: int = 0  #: configurations compared
    axial: str = "dynamic"  #: 'reduced' when the axial dofs are reduced (simulate(axial='reduced'))

    def simulate_kwargs(self) -> dict:
        """Keyword arguments for :func:`flexbeam.simulate` that run the advised configuration."""
        kw = {"effects": self.effects, "n_axial": self.n_axial, "n_bending": self.n_bending,
              "method": self.method, "output_foreshortening": self.output_foreshortening}
        kw["axial"] = self.axial  # explicit: simulate's default 'auto' may decide otherwise
        return kw

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["effects"] = [e for e in EFFECTS if e in self.effects]
        d["tracked_points"] = list(self.tracked_points)
        d["reasons"] = list(self.reasons)
        return d

    def summary(self) -> str:
        """Human-readable advice (what ``flexbeam advise`` prints)."""
        eff = ", ".join(e for e in EFFECTS if e in self.effects) or "none (rigid body)"
        lines = [
            f"advice for scene {self.scene!r}: model {self.model_name} (effects: {eff}), "
            f"n_axial = {self.n_axial}{' (reduced)' if self.axial == 'reduced' else ''}, n_bending = {self.n_bending}, method {self.method}"
            + (", foreshortening in the output points" if self.output_foreshortening else ""),
            f"  tolerance {self.tolerance:.3g} m = max({self.tol_rel:g} x peak deflection {self.peak_deflection:.3g} m, "
            f"{self.tol_abs:g} m); tracked points: {', '.join(self.tracked_points)}",
            f"  predicted error {self.predicted_error:.3g} m; predicted CPU {self.predicted_cpu:.3g} s "
            f"(advice took {self.advice_cpu:.3g} s)",
            "  predicted error of each effect left out:",
        ]
        for k, v in self.omitted.items():
            lines.append(f"    {k:<40s} {v:.3g} m")
        if not self.omitted:
            lines.append("    (none left out)")
        lines.append("  predicted error had a kept effect been left out:")
        for k, v in self.kept.items():
            lines.append(f"    {k:<40s} {_fmt_err(v)}")
        lines.append("  why:")
        lines.extend(f"    - {r}" for r in self.reasons)
        return "\n".join(lines)


def _fmt_err(v: float) -> str:
    return "diverges (loses stiffness)" if not math.isfinite(v) else f"{v:.3g} m"


def _check_tol(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise OptionError(f"{name} = {v!r} is not allowed: it must be a finite number >= 0")
    return float(v)


# ------------------------------------------------------------------------------------------------
# a closed loop as the open-loop loads it commanded along the pilot
# ------------------------------------------------------------------------------------------------
class _Held(Profile):
    """A zero-order-hold profile: ``values[k]`` from ``times[k]`` on (0 before the first instant), the
    held command of a controller along the pilot run (the profile interface of flexbeam.scenes.profiles)."""

    kind = "held"

    def __init__(self, times, values):
        self.times = tuple(float(v) for v in times)
        self.values = tuple(float(v) for v in values)

    def __call__(self, t: float) -> float:
        import bisect

        i = bisect.bisect_right(self.times, t) - 1
        return self.values[i] if i >= 0 else 0.0

    @property
    def breakpoints(self):
        return self.times

    @property
    def support(self):
        return (self.times[0], math.inf) if any(self.values) else (0.0, 0.0)

    @property
    def is_zero(self) -> bool:
        return not any(self.values)

    def scaled(self, c):
        return _Held(self.times, [c * v for v in self.values])

    def describe(self) -> str:
        return f"held command at {len(self.times)} sample instants"

    def to_dict(self) -> dict:
        return {"kind": "held", "t": list(self.times), "value": list(self.values)}


def _loop_gain(scene, res, effects, npil, backend) -> float:
    """Largest distance of the tracked points between the pilot ``res`` and a pilot started with every
    bending mode perturbed by LOOP_PERTURBATION × L (end deflection), over its value at the start
    (inf when the perturbed pilot fails)."""
    from flexbeam.runtime.simulate import simulate

    d = LOOP_PERTURBATION * scene.beam.length
    bend = dict(scene.initial.bending)
    ini = dataclasses.replace(scene.initial, bending=tuple((k, bend.get(k, 0.0) + d) for k in range(1, npil + 1)))
    pert = simulate(dataclasses.replace(scene, initial=ini), effects=effects, n_bending=npil, rtol=PILOT_RTOL,
                    n_axial=res.model.n_axial if "axial" in effects else None,
                    atol=PILOT_RTOL, backend=backend, axial="dynamic")
    if pert.status != "success" or len(pert.t) != len(res.t):
        return math.inf
    D = np.max([np.hypot(*(pert.points[k] - res.points[k]).T) for k in res.points], axis=0)
    return float(np.max(D) / D[0]) if D[0] > 0 else math.inf


def open_loop_equivalent(scene, res):
    """The scene with its controllers replaced by the loads they commanded along the run ``res`` (its
    ``res.control``): the held command of each actuator as a zero-order-hold profile — a torque as a
    generalized load on θ, a couple as body-frame forces ∓u/L at the ends, a point moment at its
    station. The advisor's error channels see a closed loop through it (module docstring)."""
    from flexbeam.runtime.control import actuator_name
    from flexbeam.scenes import GeneralizedLoad, PointForce, PointMoment

    rec = res.control
    forces, gen, moments = list(scene.point_forces), list(scene.generalized), list(scene.point_moments)
    L = scene.beam.length
    done = set()
    for ct in scene.controllers:
        key = ("point_moment", float(ct.actuator_x)) if ct.actuator == "point_moment" else ct.actuator
        nm = actuator_name(key)
        if nm in done:  # the record holds the total command of an actuator
            continue
        done.add(nm)
        u = _Held(rec.t, rec.commands[nm])
        if ct.actuator == "torque":
            gen.append(GeneralizedLoad("theta", u, f"commanded torque ({ct.label})"))
        elif ct.actuator == "couple":
            forces += [PointForce(-0.5 * L, "body", fy=u.scaled(-1.0 / L), label="commanded couple (left)"),
                       PointForce(0.5 * L, "body", fy=u.scaled(1.0 / L), label="commanded couple (right)")]
        else:
            moments.append(PointMoment(float(ct.actuator_x), u, f"commanded point moment ({ct.label})"))
    return dataclasses.replace(scene, point_forces=tuple(forces), generalized=tuple(gen),
                               point_moments=tuple(moments), controllers=())


# ------------------------------------------------------------------------------------------------
# the pilot and the quantities along it
# ------------------------------------------------------------------------------------------------
class _Along:
    """Samples of the pilot run and of the scene's loads on them."""

    def __init__(self, scene, res, I, nb_ref, na_ref, commanded=()):
        beam = scene.beam
        self.beam = beam
        mdl = res.model
        self.np_ = mdl.n_bending
        t = res.t
        self.t = t
        nu, nud = res.nu, res.nud
        self.theta, self.thd = nu[:, 2], nud[:, 2]
        self.thdd = np.gradient(self.thd, t) if len(t) > 1 else np.zeros_like(t)
        ie = 3 + mdl.n_axial
        self.eta, self.etad = nu[:, ie:], nud[:, ie:]
        self.etadd = np.gradient(self.etad, t, axis=0) if len(t) > 1 else np.zeros_like(self.etad)
        # tracked points
        self.names = [n for n, _ in scene.points]
        self.xs = np.array([x for _, x in scene.points])
        self.Pt = point_eval(beam, tuple(self.xs), na_ref, nb_ref)
        # loads: body components at the stations, along the pilot's angle
        pf = list(scene.point_forces)
        self.xl = np.array([p.x for p in pf])
        self.Pl = point_eval(beam, tuple(self.xl), na_ref, nb_ref) if pf else None
        n = len(t)
        bx = np.zeros((n, len(pf)))
        by = np.zeros((n, len(pf)))
        c, s = np.cos(self.theta), np.sin(self.theta)
        for j, p in enumerate(pf):
            fx = np.array([p.fx(tt) for tt in t])
            fy = np.array([p.fy(tt) for tt in t])
            if p.frame == "body":
                bx[:, j], by[:, j] = fx, fy
            else:
                bx[:, j], by[:, j] = c * fx + s * fy, -s * fx + c * fy
        fbx = np.zeros(n)
        fby = np.zeros(n)
        for j, p in enumerate(pf):
            if p.frame == "body":
                fbx += bx[:, j]
                fby += by[:, j]
        self.body_sum = np.hypot(fbx, fby)  # |Σ body-frame forces|: they turn with the frame
        self.bx, self.by = bx, by
        # quasi-static response of the pilot's modes to the current loads (diagonal stiffness)
        npil = self.np_
        d = slice(0, npil)
        Qp = self.by @ np.asarray(self.Pl.phi)[:, :npil] if pf else np.zeros((n, npil))
        Kd = np.diag(I.Kphi)[None, d] + (self.thd**2)[:, None] * (
            np.diag(I.G) - np.diag(I.Mphiphi) - np.diag(I.Rphiphi))[None, d]
        # geometric stiffness of the loads' axial components through the foreshortening (the C-term
        # of F_η = φᵀb_y − C(x)η b_x): K_g(t) = Σ_j b_x,j C(x_j), nb_ref x nb_ref
        self.Kg = np.einsum("tj,jik->tik", bx, np.asarray(self.Pl.C)) if pf else np.zeros((n, nb_ref, nb_ref))
        # relief (issue 22): the mean of w_c takes −(Σ_j b_x,j) C̄ off that stiffness (the tension of a
        # free beam falls to 0 at the free end); K_g + Kg_relief is the geometric stiffness of FR
        self.Cbar = np.asarray(self.Pt.Cbar)
        self.Kg_relief = -bx.sum(axis=1)[:, None, None] * self.Cbar[None] if pf else np.zeros((n, nb_ref, nb_ref))
        self.Qp = Qp
        self._Kd = Kd + np.einsum("tii->ti", self.Kg[:, :npil, :npil])
        # generalized loads
        self.gen_theta = np.zeros(n)
        self.gen_eta = np.zeros((n, nb_ref))
        self.gen_q = np.zeros((n, na_ref))
        for g in scene.generalized:
            v = np.array([g.profile(tt) for tt in t])
            if g.dof == "theta":
                self.gen_theta += v
            elif g.dof.startswith("eta"):
                k = int(g.dof[3:]) - 1
                if k < nb_ref:
                    self.gen_eta[:, k] += v
            elif g.dof.startswith("q"):
                k = int(g.dof[1:]) - 1
                if k < na_ref:
                    self.gen_q[:, k] += v
        # point moments (a wheel or a moment actuator at x): virtual work M·δ(θ + ∂u₂/∂x), so
        # F_θ = M and F_η = φ'(x)ᵀM, state-independent in every model (no arm, no axial part, no
        # geometric stiffness): they enter the generalized loads on θ and η, and through these every
        # channel that uses the load projections (quasi-static response, modal truncation)
        pm = list(getattr(scene, "point_moments", ()))
        self.xm = np.array([p.x for p in pm])
        self.Pm = point_eval(beam, tuple(self.xm), na_ref, nb_ref) if pm else None
        self.mom = np.zeros((n, len(pm)))
        for j, p in enumerate(pm):
            self.mom[:, j] = [p.moment(tt) for tt in t]
        # the η-loads whose time history sets the free vibration of the modes left out (the point
        # moments' and, in a closed loop, the commanded loads): _free_vibration, not the doubling rule
        self.hist_eta = np.zeros((n, nb_ref))
        if pm:
            self.gen_theta += self.mom.sum(axis=1)
            self.hist_eta += self.mom @ np.asarray(self.Pm.dphi)
            self.gen_eta += self.hist_eta
        com = list(commanded)  # the point forces a controller commanded (already in by @ Pl.phi)
        if com:
            self.hist_eta += self.by[:, com] @ np.asarray(self.Pl.phi)[com]
        self.pm_tail = np.zeros((n, len(self.xs)))
        if pm:
            self.pm_tail = _moment_tail(beam, self, nb_ref)
        Qp = self.Qp + self.gen_eta[:, :npil]
        self.eta_qs = np.where(self._Kd > 0, Qp / np.where(self._Kd > 0, self._Kd, 1.0), 0.0)


def _moment_tail(beam, al, nb_ref):
    """(n, np): the response of the free-free modes nb_ref < k <= PM_TAIL_BENDING at the tracked
    points, in a scene with point moments: to the moments, φ_k'(x_m) M / K_k(θ̇) quasi-static plus the
    free vibration its history leaves (_free_vibration), and to the stiffening coupling θ̇²G with the
    pilot's modes (doubled, as in _static_truncation); their displacement and their share of w_c.
    The displacement under a concentrated moment converges like 1/n² (the slope there like 1/n,
    docs/control.md): this is the reference's own truncation, shared by every candidate."""
    nt = PM_TAIL_BENDING
    if nt <= nb_ref:
        return np.zeros((len(al.t), len(al.xs)))
    I2 = modal_integrals(beam, 0, nt)
    sl = slice(nb_ref, nt)
    npil = al.np_
    Kd = (np.diag(I2.Kphi)[None, sl] + (al.thd**2)[:, None]
          * (np.diag(I2.G) - np.diag(I2.Mphiphi) - np.diag(I2.Rphiphi))[None, sl])
    Kd = np.where(Kd > 0, Kd, np.inf)
    s = (al.mom @ np.asarray(point_eval(beam, tuple(al.xm), 0, nt).dphi)[:, sl]) / Kd
    A = _free_vibration(al.t, np.where(np.isfinite(Kd), Kd, 0.0), s)
    eta_s = s - 2.0 * (al.thd**2)[:, None] * (al.eta @ np.asarray(I2.G)[sl, :npil].T) / Kd
    Pt = point_eval(beam, tuple(al.xs), 0, nt)
    phi = np.asarray(Pt.phi)[:, sl]  # (np, m)
    v = np.einsum("ti,jik->tjk", al.eta, np.asarray(Pt.C)[:, :npil, sl])  # (n, np, m)
    return (np.abs(eta_s @ phi.T) + A @ np.abs(phi).T
            + np.abs(np.einsum("tjk,tk->tj", v, eta_s)) + np.einsum("tjk,tk->tj", np.abs(v), A))


def worst_of(group) -> float:
    """Largest predicted error of a channel (err, diverges): inf when it diverges."""
    e, d = group
    return math.inf if d else (float(np.max(e)) if np.size(e) else 0.0)


def _cumtrapz(y, t):
    out = np.zeros_like(y)
    if len(t) > 1:
        dt = np.diff(t)
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * (dt if y.ndim == 1 else dt[:, None]), axis=0)
    return out


def _rotation_error(al, I, dm33, dFth):
    """Point displacement (n, np) caused by a change dm33(t) of the polar inertia and dFth(t) of the
    moment of the loads: δθ̇ = (∫ΔF_θ − θ̇ Δm33)/m33, seen at the tracked points and through the
    body-frame loads that turn with the frame."""
    m33 = I.J0
    dthd = (_cumtrapz(dFth, al.t) - al.thd * dm33) / m33
    dth = np.abs(_cumtrapz(dthd, al.t))
    # centroid drift from body-frame loads turned by δθ (bounded by the double integral)
    dr0 = _cumtrapz(_cumtrapz(al.body_sum * dth, al.t), al.t) / I.Mb
    return dth[:, None] * np.abs(al.xs)[None, :] + dr0[:, None]


def _eigs(al, M, K0, K2, geometric=False, Kg=None):
    """(n, m): the squared bending frequencies of (M, K0 + θ̇² K2 [+ K_g(t)]) along the pilot, sorted.
    Without the loads' geometric stiffness K_g, K is affine in θ̇²: evaluated on a grid of θ̇² and
    interpolated; with it, at up to 240 times of the run and interpolated in time. ``Kg``: another
    geometric stiffness (n, nb_ref, nb_ref) than the pilot's ``al.Kg`` (relief)."""
    w2 = al.thd**2
    m = M.shape[0]
    Kg = al.Kg if Kg is None else Kg
    if geometric and np.any(Kg[:, :m, :m]):
        idx = np.unique(np.linspace(0, len(al.t) - 1, min(len(al.t), 240)).astype(int))
        Ks = K0[None] + w2[idx, None, None] * K2[None] + Kg[idx, :m, :m]
        lam = np.sort(np.linalg.eigvals(np.linalg.solve(M[None], Ks)).real, axis=1)
        return np.stack([np.interp(al.t, al.t[idx], lam[:, k]) for k in range(m)], axis=1)
    grid = np.linspace(0.0, float(w2.max()), 33) if w2.max() > 0 else np.zeros(1)
    Ks = K0[None] + grid[:, None, None] * K2[None]
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(M[None], Ks)).real, axis=1)
    if grid.size == 1:
        return np.repeat(lam, len(al.t), axis=0)
    return np.stack([np.interp(w2, grid, lam[:, k]) for k in range(m)], axis=1)


def _phase_error(al, LE, LR, phi_t):
    """((n, np) point displacement, diverges) from the frequency change LE vs LR (squared, (n, m))
    of the pilot's first m modes: the free oscillation of amplitude A_k accumulates the phase error
    Φ_k = ∫|Δω_k| dt, so η_k is off by A_k min(2, Φ_k); its quasi-static part by |Δω²/ω²|. A
    candidate whose effective stiffness becomes indefinite grows like exp(∫σ dt) instead."""
    m = LE.shape[1]
    wR = np.sqrt(np.maximum(LR, 1e-300))
    eta, etad, eqs = al.eta[:, :m], al.etad[:, :m], al.eta_qs[:, :m]
    phi = np.abs(phi_t[:, :m])
    # amplitude of the free oscillation about the quasi-static response to the current loads: only
    # the oscillating part accumulates a phase error
    A = np.sqrt((eta - eqs) ** 2 + (etad / wR) ** 2)
    if np.any(LE <= 0.0):
        sig = np.sqrt(np.maximum(-LE, 0.0))
        grow = np.exp(np.minimum(_cumtrapz(sig, al.t), 700.0)) - 1.0
        amp = np.maximum(A, 1e-5 * al.beam.length) * grow
        return amp @ phi.T, True
    Phi = _cumtrapz(np.abs(np.sqrt(LE) - wR), al.t)
    d = A * np.minimum(2.0, Phi) + np.abs(eqs) * np.abs(LE - LR) / LE
    return d @ phi.T, False


def _frequency_error(al, M_E, K0_E, K2_E, M_R, K0_R, K2_R, phi_t, geometric_E=True):
    """Point displacement (n, np) from the change of the bending frequencies at the current spin
    rate between a candidate (M_E, K0_E + θ̇² K2_E [+ K_g]) and the reference (with K_g); flag: the
    candidate's stiffness loses definiteness along the run (it diverges)."""
    return _phase_error(al, _eigs(al, M_E, K0_E, K2_E, geometric_E), _eigs(al, M_R, K0_R, K2_R, True), phi_t)


def _axial_quasistatic(al, I, Pl):
    """(q_load, q_spin): quasi-static axial response to the loads' axial components, and to the spin
    (centrifugal θ̇²Sxψ, Coriolis 2θ̇Mψφη̇, inertial Mψφηθ̈), (n, na) each."""
    wa2 = np.diag(I.Kpsi)  # mass-normalised cosine modes: Kψ and Mψψ diagonal
    # at or above an axial frequency there is no quasi-static answer: the huge response that the floor
    # gives keeps the axial dofs in every advice
    K44 = np.maximum(wa2[None, :] - al.thd[:, None] ** 2, 1e-12 * wa2[None, :])
    Fq = al.gen_q.copy()
    if Pl is not None:
        Fq += al.bx @ Pl.psi
    nb = al.np_
    Mpf = I.Mpsiphi[:, :nb]
    spin = (al.thd**2)[:, None] * I.Sxpsi[None, :] + 2.0 * al.thd[:, None] * (al.etad @ Mpf.T) \
        + al.thdd[:, None] * (al.eta @ Mpf.T)
    return Fq / K44, spin / K44


def _free_vibration(t, Kd, s):
    """(n, m) amplitude of the free vibration that the history of a quasi-static response s(t) (n, m)
    leaves in undamped modes of (diagonal) stiffness Kd(t) (n, m; mass-normalised). By Duhamel's
    integral η_k − s_k = −∫ cos(ω_k(t − τ)) ds_k(τ): the increments of s between samples, taken as
    steps, add as Δs e^{−iφ_k(τ)}, φ_k = ∫ω_k dt (exact for piecewise-constant loads: a step from 0
    leaves |s|, the doubling of a suddenly applied load; little for a slow load). The phase of a mode
    left out is known only to a relative frequency error PHASE_COHERENCE, so increments more than
    1/PHASE_COHERENCE rad of phase apart add by magnitude (a reversal +s → −s then leaves up to 3|s|
    more, whatever the spacing): coherent within blocks of that phase, magnitudes across them."""
    ds = np.diff(s, axis=0, prepend=np.zeros((1, s.shape[1])))  # the first sample: a step from 0
    ph = _cumtrapz(np.sqrt(np.maximum(Kd, 0.0)), t)
    z = ds * np.exp(-1j * ph)
    out = np.zeros(s.shape)
    for k in range(s.shape[1]):
        blk = np.floor(PHASE_COHERENCE * ph[:, k]).astype(np.int64)
        start = np.flatnonzero(np.r_[True, blk[1:] != blk[:-1]])  # first sample of each block
        cz = np.cumsum(z[:, k])
        base = np.r_[0.0, cz[start[1:] - 1]]  # the sum before each block
        idx = np.cumsum(np.r_[True, blk[1:] != blk[:-1]]) - 1  # block of each sample
        part = cz - base[idx]
        totals = np.abs(np.r_[cz[start[1:] - 1], cz[-1]] - base)  # each block's coherent sum
        done = np.r_[0.0, np.cumsum(totals)[:-1]]  # the blocks before
        out[:, k] = done[idx] + np.abs(part)
    return out


def _static_truncation(al, I, Pl, Pt, nb_ref, Kg=None):
    """(n, np, nb_ref + 1) array: for every n_b = 0..nb_ref, the predicted point error of leaving out
    the bending modes n_b < k <= nb_ref: their displacement φ_k η_k and their share of the
    foreshortening w_c = −½ηᵀC(x)η (the cross term with the kept modes: the slope converges more
    slowly than the displacement). η_k is the pilot's own for its modes and, beyond them, the static
    response to the loads and to the stiffening coupling θ̇²G with the pilot's modes, doubled for the
    dynamic amplification of a suddenly applied load. ``Kg``: the loads' geometric stiffness of the
    reference (n, nb_ref, nb_ref); default the pilot's (F's) ``al.Kg``; against FR, ``al.Kg + al.Kg_relief``
    (issue 22: its −P C̄ is dense, so it couples the kept modes to those left out, and under compression
    it softens them — the pushed beam, where F's own K_g vanishes)."""
    n = len(al.t)
    npil = al.np_
    Kg = al.Kg if Kg is None else Kg
    Q = al.gen_eta.copy()
    if Pl is not None:
        Q += al.by @ Pl.phi
    Q -= (al.thd**2)[:, None] * (al.eta @ I.G[:, :npil].T)
    Q -= np.einsum("tki,ti->tk", Kg[:, :, :npil], al.eta)  # the loads' C-term coupling
    Kd = np.diag(I.Kphi)[None, :] + (al.thd**2)[:, None] * (np.diag(I.G) - np.diag(I.Mphiphi) - np.diag(I.Rphiphi))[None, :]
    Kd = Kd + np.einsum("tii->ti", Kg)
    Kd = np.where(Kd > 0, Kd, np.inf)
    # the η-loads of al.hist_eta (point moments, commanded loads) by their history: quasi-static part
    # plus the free vibration their changes leave (_free_vibration); the others doubled, as validated
    s_hist = al.hist_eta / Kd
    A = (_free_vibration(al.t, np.where(np.isfinite(Kd), Kd, 0.0), s_hist) if np.any(al.hist_eta)
         else np.zeros_like(s_hist))
    eta_s = 2.0 * (Q - al.hist_eta) / Kd + s_hist  # (n, nb_ref), static response with the dynamic amplification
    eta_s[:, :npil] = al.eta  # the pilot's own modes: their actual motion
    A[:, :npil] = 0.0
    phi_t = np.asarray(Pt.phi)
    disp = eta_s[:, None, :] * phi_t[None, :, :]  # (n, np, nb_ref)
    v = np.einsum("ti,jik->tjk", al.eta, np.asarray(Pt.C)[:, :npil, :])  # Σ_i η_i C_ik(x_j)
    cross = v * eta_s[:, None, :]

    def tails(c):
        return np.abs(np.cumsum(c[:, :, ::-1], axis=2)[:, :, ::-1])

    def mag_tails(c):  # the free vibrations have unknown phases: their magnitudes add
        return np.cumsum(np.abs(c)[:, :, ::-1], axis=2)[:, :, ::-1]

    out = np.zeros((n, phi_t.shape[0], nb_ref + 1))
    out[:, :, :nb_ref] = tails(disp) + tails(cross) + mag_tails(A[:, None, :] * phi_t[None]) \
        + mag_tails(A[:, None, :] * v)
    # the magnitude of each left-out mode (the rotation channel below): quasi-static and free parts
    eta_s = eta_s + np.where(eta_s < 0, -A, A)
    # the point moments' static response of the modes beyond the reference's nb_ref (free-free modes
    # converge slowly under a concentrated moment): a share of the error of every mode count
    out += al.pm_tail[:, :, None]
    # the modes left out also change the moment of the loads (deformed arms) and m33: rotation channel
    if Pl is not None:
        u2l = eta_s[:, None, :] * np.asarray(Pl.phi)[None, :, :]  # (n, nl, nb_ref)
        wcl = -np.einsum("ti,jik->tjk", al.eta, np.asarray(Pl.C)[:, :npil, :]) * eta_s[:, None, :]
        dF = np.einsum("tjk,tj->tk", u2l, al.bx) - np.einsum("tjk,tj->tk", wcl, al.by)  # (n, nb_ref)
    else:
        dF = np.zeros_like(eta_s)
    dm = -(eta_s**2) * (np.diag(I.Mphiphi) + np.diag(I.Rphiphi) - np.diag(I.G))[None, :]
    dF_tail = np.cumsum(dF[:, ::-1], axis=1)[:, ::-1]
    dm_tail = np.cumsum(dm[:, ::-1], axis=1)[:, ::-1]
    for k in range(nb_ref):
        out[:, :, k] += _rotation_error(al, I, dm_tail[:, k], dF_tail[:, k])
    # ... and shift the frequencies of the kept modes (the stiffening θ̇²G couples them to the others)
    MR = np.asarray(I.Mphiphi) + np.asarray(I.Rphiphi)
    K0, K2 = np.asarray(I.Kphi), np.asarray(I.G) - MR
    LR = _eigs(al, MR, K0, K2, True, Kg)
    for k in range(1, nb_ref):
        m = min(k, npil)
        LE = _eigs(al, MR[:k, :k], K0[:k, :k], K2[:k, :k], True, Kg)[:, :m]
        out[:, :, k] += _phase_error(al, LE, LR[:, :m], phi_t)[0]
    return out


# ------------------------------------------------------------------------------------------------
# the cost model
# ------------------------------------------------------------------------------------------------
#: integration cost model (compiled DOP853 at rtol 1e-8): evaluations ≈ NFEV_PER_RAD × t_end × ω_max,
#: CPU per evaluation ≈ EVAL_US0 + EVAL_US2 n² µs (n generalized coordinates); calibrated on the
#: paper's transport scene, checked in docs/advisor.md (predicted vs measured CPU).
NFEV_PER_RAD = 9.5
EVAL_US0 = 0.5
EVAL_US2 = 0.011
NUMPY_EVAL_US = 40.0


#: CPU per evaluation of the reduced axial dofs over the model without axial dofs (measured: the
#: median ratio of the CPU times at the same evaluations, docs/data/axial_reduced.json)
REDUCED_EVAL_FACTOR = 3.0


def coupled_best(eff):
    return set(COUPLING) <= set(eff)


def _reduction_check(scene, beam, na, nb):
    """(ok, why, ε) of flexbeam.runtime.simulate.axial_reduction_check for F with na, nb modes."""
    from types import SimpleNamespace

    from flexbeam.runtime.simulate import axial_reduction_check

    na = max(na, 1)
    mdl = SimpleNamespace(n_axial=na, n_bending=nb, axial_damping=beam.damping, frequencies={
        "axial": [_top_frequency(beam, "axial", 1)], "bending": [_top_frequency(beam, "bending", nb)] if nb else []})
    ok, why, eps = axial_reduction_check(mdl, scene)
    return ok, why, (eps if math.isfinite(eps) else 1.0)


def predicted_cpu(scene, n_axial, n_bending, compiled=True, theta_dot_max=0.0):
    """Predicted CPU time [s] of a run's integration with these mode counts (the cost model)."""
    beam = scene.beam
    w = [1.0]
    if n_bending:
        w.append(_top_frequency(beam, "bending", n_bending))
    if n_axial:
        w.append(_top_frequency(beam, "axial", n_axial))
    w.append(abs(theta_dot_max))
    nfev = NFEV_PER_RAD * scene.t_end * max(w) + 2000.0
    n = 3 + n_axial + n_bending
    per = (EVAL_US0 + EVAL_US2 * n * n) if compiled else NUMPY_EVAL_US
    return nfev * per * 1e-6


@functools.lru_cache(maxsize=256)
def _top_frequency(beam, kind, n):
    f = bending_frequencies if kind == "bending" else axial_frequencies
    return float(f(beam, n)[-1])


# ------------------------------------------------------------------------------------------------
# the advisor
# ------------------------------------------------------------------------------------------------
def _name(effects):
    for k, v in PRESETS.items():
        if v == effects:
            return k
    return "{" + ",".join(e for e in EFFECTS if e in effects) + "}"


def advise(scene, *, tol_rel=TOL_REL, tol_abs=TOL_ABS, n_axial=None, n_bending=None, backend="auto",
           pilot_bending=None, basis=None, reference="F") -> Advice:
    """The cheapest configuration (effects, mode counts, method) that keeps the scene's tracked points
    within ``max(tol_rel × peak deflection, tol_abs)`` of the reference (F, converged modes).

    ``n_axial``/``n_bending`` fix a mode count instead of choosing it. Returns an :class:`Advice`.
    ``reference``: the model whose converged answer the tolerance is measured against — 'F' (the
    paper's first-order model, default, as validated in docs/advisor.md) or 'FR' (F + `relief`, the
    mean of w_c: issue 22). The relief channel (the error of leaving `relief` out) is computed and
    reported in both cases; with 'FR' it takes part in the choice (a towed or pushed beam keeps it).
    The advisor's error estimates (mode truncation, pilot, quasi-static stiffness) assume the plain
    free-free modes: ``basis`` must be None, 'free-free' or ``Basis()``; any other basis (e.g. the
    load-adapted one) is refused with an OptionError rather than advised on wrongly.
    Point moments and controllers are advised (module docstring): under point moments the reference
    has PM_REFERENCE_BENDING bending modes (``n_bending`` up to it); a closed loop is judged along the
    commands its pilot held.
    """
    from flexbeam.structure.modes import Basis

    if not (basis is None or basis == "free-free" or (isinstance(basis, Basis) and basis.is_default)):
        desc = basis.describe() if isinstance(basis, Basis) else repr(basis)
        raise OptionError(f"the advisor assumes the plain free-free modal basis; basis {desc} is not supported: "
                          "its error estimates (mode truncation, pilot runs) would not hold for other shapes. "
                          "Choose the model and n_bending yourself (docs/control.md, load-adapted basis)")
    from flexbeam.runtime.simulate import default_method, simulate

    if isinstance(scene, str):
        from flexbeam.scenes import load_scene

        scene = load_scene(scene)
    from flexbeam.scenes.hub import uniform_beam_only

    uniform_beam_only(scene, "the advisor")
    if reference not in ("F", "FR"):
        raise OptionError(f"reference = {reference!r}: choose 'F' (the paper's first-order model) or 'FR' (F + relief)")
    ref_effects = PRESETS[reference]
    tol_rel = _check_tol("tol_rel", tol_rel)
    tol_abs = _check_tol("tol_abs", tol_abs)
    if getattr(scene, "hub", None) is not None:
        raise OptionError(f"scene {scene.name!r} is a hub with appendages: the advisor knows the free-free beam only "
                          "(its pilot run and error channels are built on it); choose the model yourself — for a "
                          "spin-up beyond the first clamped-free frequency the first-order effects (foreshortening) "
                          "are needed, see docs/hub.md")
    if tol_rel == 0 and tol_abs == 0:
        raise OptionError("tol_rel and tol_abs are both 0: no model but the reference meets that; give a tolerance > 0")
    has_pm = bool(scene.point_moments) or any(c.actuator == "point_moment" for c in scene.controllers)
    max_b = PM_REFERENCE_BENDING if has_pm else MAX_BENDING
    for nm, v, hi in (("n_axial", n_axial, MAX_AXIAL), ("n_bending", n_bending, max_b)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= hi):
            raise OptionError(f"{nm} = {v!r} is not allowed: the advisor chooses from 0 to {hi} (or leave it unset)")
    cpu0 = time.process_time()
    beam = scene.beam
    nb_min = max([m for m, _ in scene.initial.bending] + [1])
    na_min = max([m for m, _ in scene.initial.axial] + [0])
    for g in scene.generalized:
        if g.dof.startswith("eta"):
            nb_min = max(nb_min, int(g.dof[3:]))
        if g.dof.startswith("q"):
            na_min = max(na_min, int(g.dof[1:]))
    if n_bending is not None and n_bending < nb_min:
        raise OptionError(f"n_bending = {n_bending}: the advisor needs at least {nb_min} bending "
                          f"mode{'s' if nb_min != 1 else ''} (the scene's perturbed or loaded modes, and at least one)")
    if n_axial is not None and n_axial < na_min:
        raise OptionError(f"n_axial = {n_axial}: the scene perturbs or loads axial mode {na_min}, so it needs at "
                          f"least {na_min} axial modes")
    nb_ref, na_ref = (PM_REFERENCE_BENDING if has_pm else REFERENCE_BENDING), REFERENCE_AXIAL
    npil = max(pilot_bending or PILOT_BENDING, nb_min)
    if scene.controllers:  # the loop may feed back any mode of the reference (spillover): fly them all
        npil = max(npil, nb_ref)
    pilot_eff = frozenset(EFFECTS) - {"axial", "relief"}
    if scene.initial.axial:
        pilot_eff = frozenset(EFFECTS) - {"relief"}
    res = simulate(scene, effects=pilot_eff, n_axial=na_min if "axial" in pilot_eff else None, n_bending=npil,
                   rtol=PILOT_RTOL, atol=PILOT_RTOL, backend=backend, axial="dynamic")
    compiled = res.backend in ("c", "numba")
    w1 = first_bending_frequency(beam)
    reasons = []
    if res.status != "success" or len(res.t) < 2:
        # the pilot left its validity range: only the reference can be trusted
        eff = ref_effects
        from flexbeam.runtime.model import load_model

        mdl = load_model(effects=eff, n_axial=n_axial if n_axial is not None else na_ref,
                         n_bending=n_bending if n_bending is not None else nb_ref, beam=beam)
        method, _ = default_method(mdl, "dynamic", scene, compiled=compiled)
        return Advice(
            scene=scene.name, effects=eff, model_name=reference, n_axial=mdl.n_axial, n_bending=mdl.n_bending,
            output_foreshortening=False, method=method, tol_rel=tol_rel, tol_abs=tol_abs, tolerance=math.nan,
            peak_deflection=math.nan, predicted_error=math.nan,
            predicted_cpu=predicted_cpu(scene, mdl.n_axial, mdl.n_bending, compiled), omitted={}, kept={},
            truncation={}, tracked_points=tuple(n for n, _ in scene.points),
            reasons=(f"the pilot run (F without axial dofs, {npil} bending modes) ended with status {res.status!r} "
                     f"({res.message}): no estimate can be made along it, so the reference model is advised",),
            advice_cpu=time.process_time() - cpu0, pilot={"status": res.status, "cpu": res.cpu_time}, candidates=0)

    I = modal_integrals(beam, na_ref, nb_ref)
    closed = bool(scene.controllers)
    # a closed loop: the error channels see the loads the controllers commanded along the pilot
    loads = open_loop_equivalent(scene, res) if closed else scene
    al = _Along(loads, res, I, nb_ref, na_ref, commanded=range(len(scene.point_forces), len(loads.point_forces)))
    Pt, Pl = al.Pt, al.Pl
    phi_t = np.asarray(Pt.phi)  # (np, nb_ref)
    phi_p = phi_t[:, :npil]
    eta = al.eta
    # the pilot's own deflection of the tracked points (floating frame): u2 = φη, u1 = w_c (+ ψq)
    u2 = eta @ phi_p.T
    Cp = np.asarray(Pt.C)[:, :npil, :npil]
    wc = -0.5 * np.einsum("ti,jik,tk->tj", eta, Cp, eta)
    peak = float(np.max(np.hypot(u2, wc)))
    tol = max(tol_rel * peak, tol_abs)
    n = len(al.t)
    nP = len(al.xs)

    # ---- per-group errors relative to the pilot (n, np) ------------------------------------------
    Mfull = np.asarray(I.Mphiphi)[:npil, :npil]
    R = np.asarray(I.Rphiphi)[:npil, :npil]
    G = np.asarray(I.G)[:npil, :npil]
    K = np.asarray(I.Kphi)[:npil, :npil]
    Z = np.zeros_like(K)

    def q_form(A):
        return np.einsum("ti,ij,tj->t", eta, A, eta)

    # loads' moment about the centroid, with the pilot's deformed arms: ΔF_θ when an arm term is dropped
    if Pl is not None:
        ul2 = eta @ np.asarray(Pl.phi)[:, :npil].T  # (n, nl)
        Cl = np.asarray(Pl.C)[:, :npil, :npil]
        wcl = -0.5 * np.einsum("ti,jik,tk->tj", eta, Cl, eta)
        arm_u2 = -np.sum(-ul2 * al.bx, axis=1)  # dropping u2: ΔF_θ = +Σ u2 b_x
        arm_wc = -np.sum(wcl * al.by, axis=1)  # dropping w_c from u1
        # the C-term of the foreshortening load on η: −C(x_j)η b_x
        Qc = -np.einsum("jik,tk,tj->ti", Cl, eta, al.bx)
    else:
        arm_u2 = arm_wc = np.zeros(n)
        Qc = np.zeros((n, npil))

    def freq(M_E, K2_E, geometric=True):
        return _frequency_error(al, M_E, K, K2_E, Mfull + R, K, G - Mfull - R, phi_p, geometric)

    # the reference itself unstable along the run (a compressive load above the buckling load, or a
    # spin at which even F loses stiffness): its motion grows exponentially and is sensitive to every
    # term, so no reduced model can be predicted to stay within the tolerance
    MRf = np.asarray(I.Mphiphi) + np.asarray(I.Rphiphi)
    LRf = _eigs(al, MRf, np.asarray(I.Kphi), np.asarray(I.G) - MRf, True)
    ref_unstable = bool(np.any(LRf <= 0.0))
    if peak > 0.05 * beam.length:
        reasons.append(f"the peak deflection {peak:.3g} m exceeds 5 % of L ({0.05 * beam.length:g} m): beyond the "
                       "small-deformation assumption of every model here, the reference included")

    groups = {}
    # coupling (inertial + centrifugal + coriolis) left out: Un-like dynamics with the pilot's foreshortening/rotary kept
    rot_c = _rotation_error(al, I, -q_form(Mfull + R - G), arm_u2 + arm_wc)
    fr_c, div_c = freq(Mfull + R, Z)
    groups["coupling"] = (rot_c + fr_c, div_c)
    # foreshortening left out (dynamics): m33 lacks −ηᵀGη, K55 lacks θ̇²G, loads lack the C-term and w_c in the arm
    rot_f = _rotation_error(al, I, q_form(G), arm_wc)
    fr_f, div_f = freq(Mfull + R, -Mfull - R, False)
    stat_f = 2.0 * np.abs(((Qc / np.diag(K)[None, :]) @ phi_p.T))
    groups["foreshortening"] = (rot_f + fr_f + stat_f, div_f)
    groups["foreshortening-kinematics"] = (np.abs(wc), False)
    # relief (the mean of w_c, issue 22) left out with foreshortening kept: (dynamics) the loads' geometric
    # stiffness of the whole beam carrying Σb_x instead of the linearly falling tension, as a phase error
    # and a static response 2|(Σb_x)C̄η / K|, and the θ row's arm ½ηᵀC̄η Σb_y; (kinematics) every point
    # shifted along the axis by the mean of w_c, ½ηᵀC̄η
    Cbar = al.Cbar[:npil, :npil]
    if Pl is not None:
        LEr = _eigs(al, Mfull + R, K, G - Mfull - R, True)
        LRr = _eigs(al, Mfull + R, K, G - Mfull - R, True, al.Kg + al.Kg_relief)
        fr_m, div_m = _phase_error(al, LEr, LRr, phi_p)
        Qm = al.bx.sum(axis=1)[:, None] * (eta @ Cbar.T)
        stat_m = 2.0 * np.abs((Qm / np.diag(K)[None, :]) @ phi_p.T)
        rot_m = _rotation_error(al, I, np.zeros(n), 0.5 * q_form(Cbar) * al.by.sum(axis=1))
    else:
        fr_m, div_m, stat_m, rot_m = np.zeros((n, nP)), False, np.zeros((n, nP)), np.zeros((n, nP))
    groups["relief"] = (fr_m + stat_m + rot_m, div_m)
    groups["relief-kinematics"] = (np.repeat(0.5 * np.abs(q_form(Cbar))[:, None], nP, axis=1), False)
    # rotary inertia left out
    rot_r = _rotation_error(al, I, -q_form(R), np.zeros(n))
    fr_r, div_r = freq(Mfull, G - Mfull)
    groups["rotary"] = (rot_r + fr_r, div_r)

    # axial: quasi-static stretch along the pilot
    q_load, q_spin = _axial_quasistatic(al, I, Pl)
    psi_t = np.asarray(Pt.psi)  # (np, na_ref)
    excited = scene.initial.omega != 0.0 or bool(loads.breakpoints()) or bool(scene.initial.axial)
    amp = 2.0 if excited else 1.0

    def axial_error(q, modes):
        """Error from the part `q` (n, na_ref) of the axial response on `modes` (a slice)."""
        qq = np.zeros_like(q)
        qq[:, modes] = q[:, modes]
        direct = amp * np.abs(qq @ psi_t.T)
        qbar = np.zeros_like(q)
        qbar[:, modes] = q[:, modes]
        qfull = q_load + q_spin
        dm33 = -(2.0 * (qbar @ I.Sxpsi) + np.sum(qbar * (2 * qfull - qbar), axis=1))
        rot = _rotation_error(al, I, dm33, np.zeros(n))
        return direct + rot

    q_all = q_load + q_spin
    ax_err = [axial_error(q_all, slice(k, None)) for k in range(na_ref + 1)]  # ax_err[k]: n_axial = k
    ax_err.append(np.zeros((n, nP)))
    # reduced axial dofs: exact to O(ε²) on the slow manifold; the free vibration of an excited start is lost
    red_ok, red_why, red_eps = _reduction_check(scene, beam, na_ref, min(nb_ref, 6))
    red_direct = (1.0 if excited else red_eps**2) * np.abs(q_all @ psi_t.T)
    red_err = [red_direct + red_eps**2 * ax_err[0] + ax_err[k] for k in range(na_ref + 1)]
    red_nb = {k: _reduction_check(scene, beam, na_ref, k)[0] for k in range(nb_min, max_b + 1)}
    # Un-like candidates with axial dofs: their q has no spin part
    ax_err_uncoupled = [axial_error(q_spin, slice(0, None)) + ax_err[k] for k in range(na_ref + 1)]
    trunc = _static_truncation(al, I, Pl, Pt, nb_ref, al.Kg + al.Kg_relief if reference == "FR" else None)  # (n, np, nb_ref+1)

    # ---- candidates -------------------------------------------------------------------------------
    nb_choices = [n_bending] if n_bending is not None else list(range(nb_min, max_b + 1))
    na_all = [n_axial] if n_axial is not None else [0] + list(range(max(1, na_min), MAX_AXIAL + 1))
    if na_min:
        na_all = [k for k in na_all if k >= na_min]
    thd_max = float(np.max(np.abs(al.thd)))
    cands = []
    # relief (issue 22) is a candidate when its dynamics matter (loads along the beam); its output
    # kinematics alone (the along-axis shift) is reported but, as the validation reference of the scenes
    # without such loads is the paper's F, not counted
    relief_matters = reference == "FR" and SAFETY * worst_of(groups["relief"]) > tol
    if reference == "F" and SAFETY * worst_of(groups["relief"]) > tol:
        reasons.append(f"relief (the mean of w_c, issue 22) is predicted to move the tracked points by "
                       f"{_fmt_err(worst_of(groups['relief']))} (tolerance {tol:.3g} m) against FR: this scene loads the "
                       "beam along its axis, and the paper's F, the reference here, stiffens it as if the whole beam "
                       "carried the load; advise(..., reference='FR') measures against F + relief")
    for coupled in (True, False):
        for fore, rel_on in ([(True, True), (True, False), (False, False)] if coupled else [(False, False)]):
            if rel_on and not relief_matters:
                continue
            for rot in (True, False):
                for na, red in [(k, r) for k in na_all for r in ((False, True) if (k and coupled and red_ok) else (False,))]:
                    for okin in ((False, True) if not fore else (False,)):
                        eff = set()
                        if coupled:
                            eff |= set(COUPLING)
                        if fore:
                            eff.add("foreshortening")
                        if rel_on:
                            eff.add("relief")
                        if rot:
                            eff.add("rotary")
                        if na:
                            eff.add("axial")
                        err = np.zeros((n, nP))
                        diverges = False
                        parts = {}
                        if not coupled:
                            e, d = groups["coupling"]
                            parts["inertial+centrifugal+coriolis"] = e
                            diverges |= d
                        if not fore:
                            e, d = groups["foreshortening"]
                            parts["foreshortening (dynamics)"] = e
                            diverges |= d
                            if not okin:
                                parts["foreshortening (output kinematics)"] = groups["foreshortening-kinematics"][0]
                        if not rel_on and relief_matters:  # without w_c the mean of w_c is missing too
                            parts["relief (dynamics)"] = groups["relief"][0]
                            diverges |= groups["relief"][1]
                        if not rot:
                            parts["rotary"] = groups["rotary"][0]
                            diverges |= groups["rotary"][1]
                        if na == 0:
                            parts["axial"] = ax_err[0]
                        elif red:
                            parts["axial (reduced)"] = red_err[na]
                        else:
                            parts["axial"] = (ax_err[na] if coupled else ax_err_uncoupled[na])
                        for v in parts.values():
                            err = err + v
                        for nb in nb_choices:
                            tot = err + trunc[:, :, nb]
                            pred = math.inf if diverges else PREDICTION_SCALE * float(np.max(tot))
                            if red and not red_nb.get(nb, False):
                                continue
                            if red:  # (relief has C kernels too: every candidate on the compiled backend)
                                cost = REDUCED_EVAL_FACTOR * predicted_cpu(scene, 0, nb, compiled, thd_max)
                            else:
                                cost = predicted_cpu(scene, na, nb, compiled, thd_max)
                            cands.append((pred, cost, frozenset(eff), na, nb, okin, parts, diverges, red))
    global LAST_CHANNELS
    LAST_CHANNELS = {"rotation (coupling)": float(rot_c.max()), "frequency (coupling)": float(fr_c.max()),
                     "rotation (foreshortening)": float(rot_f.max()), "frequency (foreshortening)": float(fr_f.max()),
                     "load C-term (foreshortening)": float(stat_f.max()), "kinematics (foreshortening)": float(np.abs(wc).max()),
                     "rotation (rotary)": float(rot_r.max()), "frequency (rotary)": float(fr_r.max()),
                     "frequency (relief)": float(fr_m.max()), "load C̄-term (relief)": float(stat_m.max()),
                     "kinematics (relief)": float(groups["relief-kinematics"][0].max()),
                     **{f"truncation n_b={k}": float(trunc[:, :, k].max()) for k in range(nb_ref + 1)},
                     **{f"axial n_a={k}": float(ax_err[k].max()) for k in range(na_ref + 1)}}
    ok = [c for c in cands if SAFETY * c[0] <= tol]
    loop_grows = False
    if closed:
        # does the loop amplify a small error? A second pilot from every mode perturbed by LOOP_PERTURBATION × L
        # at the right end: in a stable loop the difference stays at its start (the loop may damp it), in a loop
        # that feeds a mode back unstably (spillover) it grows exponentially; a model error would grow with it,
        # so no first-order estimate bounds it
        gain = _loop_gain(scene, res, pilot_eff, npil, backend)
        loop_grows = not gain <= LOOP_GROWTH
        if loop_grows:
            full = ref_effects if relief_matters or reference == "F" else ref_effects - {"relief"}
            ok = [c for c in cands if c[2] == full and c[3] == na_all[-1] and c[4] == nb_choices[-1]]
            reasons.append(f"the closed loop amplifies a perturbation of every mode by {gain:.3g} along the pilot "
                           f"({npil} bending modes; > {LOOP_GROWTH:g}): a controller feeding a mode back unstably "
                           "(spillover); the error of a reduced model then grows with the motion, so the reference "
                           "configuration is advised")
    if ref_unstable:
        full = ref_effects if relief_matters or reference == "F" else ref_effects - {"relief"}
        ok = [c for c in cands if c[2] == full and c[3] == na_all[-1] and c[4] == nb_choices[-1]]
        reasons.append("the reference model's own bending stiffness becomes indefinite along the pilot run (a "
                       "compressive load above the buckling load or a spin beyond F's critical rate): the motion "
                       "grows exponentially and depends on every term, so the reference configuration is advised")
    if not ok:
        best = min(cands, key=lambda c: (c[0], c[1]))
        fallback = True
    else:
        best = min(ok, key=lambda c: (c[1], len(c[2]), c[5]))
        fallback = False
    pred, cost, eff, na, nb, okin, parts, _, red = best
    if "foreshortening" in eff:
        okin = False

    # per-effect predicted errors (for the report)
    def worst(e):
        return float(np.max(e)) if e is not None else 0.0

    group_err = {
        "inertial+centrifugal+coriolis": math.inf if groups["coupling"][1] else worst(groups["coupling"][0]),
        "foreshortening (dynamics)": math.inf if groups["foreshortening"][1] else worst(groups["foreshortening"][0]),
        "foreshortening (output kinematics)": worst(groups["foreshortening-kinematics"][0]),
        "rotary": worst(groups["rotary"][0]),
        "axial": worst(ax_err[0]),
        "relief (dynamics)": math.inf if groups["relief"][1] else worst(groups["relief"][0]),
        "relief (output kinematics)": worst(groups["relief-kinematics"][0]),
    }
    omitted, kept = {}, {}
    for k, v in group_err.items():
        if k == "inertial+centrifugal+coriolis":
            left = not (set(COUPLING) <= eff)
        elif k == "foreshortening (dynamics)":
            left = "foreshortening" not in eff
        elif k == "foreshortening (output kinematics)":
            left = "foreshortening" not in eff and not okin
        elif k.startswith("relief"):
            left = "relief" not in eff
        else:
            left = k not in eff
        (omitted if left else kept)[k] = v
    trunc_b = float(np.max(trunc[:, :, nb]))
    trunc_a = float(np.max(ax_err[na])) if na else 0.0

    from flexbeam.runtime.model import load_model

    mdl = load_model(effects=eff, n_axial=na if na else None, n_bending=nb, beam=beam)
    method, method_reason = default_method(mdl, "reduced" if red else "dynamic", scene, compiled=compiled)
    if red:
        reasons.append(f"axial dofs reduced (stretch and its rate on the slow manifold, axial='reduced'): {red_why}; "
                       f"predicted {_fmt_err(float(np.max(red_err[na])))} against {_fmt_err(float(np.max(ax_err[na])))} "
                       "integrated, at the cost of the model without axial dofs")
    elif na and coupled_best(eff) and not red_ok:
        reasons.append(f"axial dofs integrated, not reduced: {red_why}")
    name = _name(eff)
    reasons.append(
        f"pilot run: F without axial dofs, {npil} bending modes, rtol {PILOT_RTOL:g} ({res.backend}); peak spin rate "
        f"{thd_max:.4g} rad/s = {thd_max / w1:.3g} ω_1 (ω_1 = {w1:.5g} rad/s); peak deflection of the tracked points "
        f"{peak:.3g} m")
    if has_pm:
        reasons.append(f"point moments: advised against F with {nb_ref} free-free bending modes (they converge slowly "
                       f"under a concentrated moment); the modes {nb_ref + 1}..{PM_TAIL_BENDING} are predicted to move "
                       f"the tracked points by {float(np.max(al.pm_tail)):.3g} m, included in every prediction")
    if closed:
        reasons.append(f"closed loop ({len(scene.controllers)} controller{'s' if len(scene.controllers) != 1 else ''}): "
                       f"the pilot flew it with {npil} bending modes and the error channels take the commands it held "
                       "as open-loop loads; how the controller reacts to a model error (damping or amplifying it) is "
                       "not modelled")
    if fallback:
        reasons.append(f"no configuration is predicted within the tolerance {tol:.3g} m: the one with the smallest "
                       f"predicted error ({_fmt_err(pred)}) is advised")
    for k, v in omitted.items():
        reasons.append(f"{k} left out: predicted to move the tracked points by at most {_fmt_err(v)} "
                       f"(tolerance {tol:.3g} m)")
    for k, v in kept.items():
        if k == "foreshortening (output kinematics)" and okin:
            reasons.append(f"foreshortening matters to the output kinematics only ({_fmt_err(v)} at the tracked points, "
                           "its dynamics is negligible): evaluated in the output points (w_c), not in the dynamics")
            continue
        why = "diverges without it" if not math.isfinite(v) else f"would move the tracked points by {v:.3g} m"
        reasons.append(f"{k} kept: {why}")
    if okin:
        omitted.pop("foreshortening (output kinematics)", None)
        kept["foreshortening (output kinematics)"] = group_err["foreshortening (output kinematics)"]
    reasons.append(f"{nb} bending modes: leaving out modes {nb + 1}..{nb_ref} is predicted to move the tracked points "
                   f"by {trunc_b:.3g} m (their static response, their share of w_c and of the loads' moment, the "
                   "frequency shift of the kept modes)"
                   + (f"; {na} axial modes: the axial modes left out {trunc_a:.3g} m" if na else ""))
    reasons.append(f"method: {method_reason}")
    reasons.append(f"predicted CPU {cost:.3g} s (cost model: evaluations ∝ t_end × highest frequency kept; "
                   f"{len(cands)} configurations compared)")
    return Advice(
        scene=scene.name, effects=eff, model_name=name, n_axial=na, n_bending=nb, output_foreshortening=okin,
        method=method, tol_rel=tol_rel, tol_abs=tol_abs, tolerance=tol, peak_deflection=peak, predicted_error=pred,
        predicted_cpu=cost, omitted=omitted, kept=kept, truncation={"bending": trunc_b, "axial": trunc_a},
        tracked_points=tuple(al.names), reasons=tuple(reasons), advice_cpu=time.process_time() - cpu0,
        pilot={"status": res.status, "cpu": res.cpu_time, "nfev": res.nfev, "backend": res.backend,
               "n_bending": npil}, candidates=len(cands), axial="reduced" if red else "dynamic")
