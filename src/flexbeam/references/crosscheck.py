"""Cross-check a scene against a geometrically exact beam: an Exudyn ANCF adapter.

The question a user of a reduced (assumed-modes) model asks before trusting it is *how far is it
from the real, geometrically nonlinear beam on my maneuver?*  This module answers it with an
established engine, `Exudyn <https://github.com/jgerstmayr/EXUDYN>`_ (optional dependency:
``pip install 'flexbeam[crosscheck]'``): the scene is rebuilt as a free-free chain of 2D ANCF
cable elements (``ObjectANCFCable2D``: axial strain ε = |r'| − 1 with stiffness EF, material
curvature K = r' × r'' / |r'|² with stiffness EI, no damping, no rotary inertia of the section),
integrated by Exudyn's explicit RK4 (``RK44``) with a fixed step just under its stability limit,
and compared with a model run (:func:`flexbeam.simulate`).

What is "the same scene" on the ANCF side
-----------------------------------------
* **Initial state.**  The modal perturbations of ``scene.initial`` become nodal positions and
  slopes of the *inextensible* shape: axial u1 = ψq + w_c with the foreshortening
  w_c(x) = −½∫₀ˣ w2'² dξ (counted from the centre, so that the shape is not pushed to one
  side), transverse u2 = φη; slopes (1 + u1', u2').  The discrete beam is then translated and
  rotated so that its mass centroid is exactly (x, y) and its mean axis exactly θ of the scene.
  The velocity is the rigid-body field v = (vx, vy) + ω E (r − r_c) (slopes: ω E r').
* **Loads.**  A point force at the material point x acts at that point of the centreline
  (consistent nodal forces from the cubic shape functions).  ``frame = "inertial"``: dead;
  ``frame = "body"``: its components are taken along the axes of the *mean-axis frame* of the
  current deformed beam (the counterpart of the model's floating frame).  Couples are two such
  body forces ±M/L at the ends, exactly as in the model (their moment is M × chord/L on both
  sides; see docs/crosscheck.md).  Generalized loads: ``theta`` (a torque) is the distributed
  field f = τ γF E (r − r_c)/J_c, whose virtual work is τ δθ for every rigid rotation and zero
  for translations; ``x``, ``y`` are mass-proportional (a uniform acceleration); ``q<k>`` and
  ``eta<k>`` are distributed loads γF ψ_k, γF φ_k along the mean-axis frame (the virtual work of
  a mass-normalised mode coordinate).
* **Output.**  The SPEC §6 columns from the deformed ANCF beam: points by cubic interpolation at
  their material coordinate, the centroid as the mass-weighted mean (consistent mass), ``theta``
  as the orientation of the mass-weighted best-fit line (the principal axis of the mass
  distribution, unwrapped continuously).  Energy (kinetic with the consistent mass matrix plus
  strain energy with Exudyn's own Gauss rules), angular momentum about the centroid (exact for
  the cubic interpolation), the work of the loads and their angular impulse about the centroid
  (accumulated at every step).

The report (:meth:`Crosscheck.report`) gives, for each tracked point, the maximum and RMS
distance between the model and the ANCF beam -- in position and in deflection relative to each
run's own mean axis --, the energy and angular-momentum balance of both runs, their wall and CPU
times, and the convergence of the ANCF side: the mesh and step used and the change when both are
refined once.  See ``docs/crosscheck.md``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from flexbeam.references.crosscheck_report import _deflection
from flexbeam.errors import OptionError, SolverError
from flexbeam.structure.modes import Beam, axial_modes, bending_modes

from flexbeam.references.ancf import (  # noqa: F401 - the ANCF side, re-exported
    DEFAULT_ELEMENTS, DEFAULT_SAFETY, DIVERGED_DEFLECTION, EXUDYN_TESTED, RK4_LIMIT, TRACKED,
    _DOF_RE, _E, _POINT_LABEL, AncfLoads, AncfMesh, AncfResult, _exudyn, _rot, default_step,
    exudyn_available, exudyn_version, initial_rows, resolve_step, simulate_ancf)

__all__ = [
    "EXUDYN_TESTED",
    "exudyn_available",
    "exudyn_version",
    "AncfMesh",
    "AncfResult",
    "simulate_ancf",
    "default_step",
    "resolve_step",
    "compare_runs",
    "Crosscheck",
    "crosscheck",
    "write_crosscheck",
    "TRACKED",
]


# ============================================================================================
# the model side: a finer internal grid for the balance of work and angular impulse
# ============================================================================================
#: The model's work and angular impulse are summed on an internal grid of at most this step [s].
BALANCE_STEP = 0.01


def _model_loads(scene, model):
    """[(kind, ...)] of the scene's loads for the model's balance (see _model_balance)."""
    gen = [(model.dof_index(g.dof), g.profile) for g in scene.generalized]
    return list(scene.point_forces), gen


def _section_angles(mdl, nu, xs) -> np.ndarray:
    """(n_t, n_x) section angles θ + φ'(x)·η at stations xs (what a point moment works on)."""
    if not len(xs):
        return np.zeros((len(nu), 0))
    P = mdl.points(list(xs))
    ie = 3 + mdl.n_axial
    return nu[:, 2:3] + nu[:, ie:ie + mdl.n_bending] @ np.asarray(P.dphi).T


def _model_balance(result, scene) -> tuple[np.ndarray, np.ndarray]:
    """(work, angular impulse) of the loads along a model run, cumulative at its samples.

    Work: Σ f(t_mid)·Δr_j at the load points (exact for piecewise-constant dead forces; a body
    force turns with the frame angle at mid-interval) plus Σ g(t_mid) Δν for generalized loads.
    Angular impulse: Σ F_θ,ext(t_mid, ν_mid) Δt, the generalized θ-force of all loads -- the
    rate of the model's angular momentum about the centroid.  Both sums are second order in
    the sample step; they are Richardson-extrapolated from the samples and every other sample
    (fourth order) at the even samples (the output times: see run_model).
    """
    mdl = result.model
    t, nu = result.t, result.nu
    n = len(t)
    W, I = np.zeros(n), np.zeros(n)
    pfs, gen = _model_loads(scene, mdl)
    pms = list(getattr(scene, "point_moments", ()))
    rec = result.control  # the controllers' held commands (zero-order hold from each sample instant)
    held = rec.held(t) if rec is not None else {}
    pm_held = [(float(k.split("@", 1)[1]), v) for k, v in held.items() if k.startswith("point_moment@")]
    if n < 2 or (not pfs and not gen and not pms and not held):
        return W, I
    P = mdl.points([p.x for p in pfs]) if pfs else None
    R = np.array([mdl.point_positions(nu[i], P) for i in range(n)]) if pfs else None
    ang = _section_angles(mdl, nu, [p.x for p in pms] + [x for x, _ in pm_held])
    L = mdl.beam.length
    if "couple" in held:
        Pe = mdl.points([-0.5 * L, 0.5 * L])
        Re = np.array([mdl.point_positions(nu[i], Pe) for i in range(n)])

    def increment(i: int, j: int) -> tuple[float, float]:
        tm = 0.5 * (t[i] + t[j])
        num = 0.5 * (nu[i] + nu[j])
        dW = 0.0
        Fth = 0.0
        if pfs:
            fb = np.zeros((len(pfs), 2))
            fi = np.zeros((len(pfs), 2))
            for k, p in enumerate(pfs):
                v = (p.fx(tm), p.fy(tm))
                if p.frame == "body":
                    fb[k] = v
                else:
                    fi[k] = v
            f_in = fb @ _rot(float(num[2])).T + fi
            dW += float(np.sum(f_in * (R[j] - R[i])))
            Fth += float(mdl.load_projection(num, P, fb, fi)[2])
        for k, prof in gen:
            g = prof(tm)
            dW += g * float(nu[j, k] - nu[i, k])
            if k == 2:
                Fth += g
        moments = [p.moment(tm) for p in pms] + [float(v[i]) for _, v in pm_held]
        for k, m in enumerate(moments):  # a moment works on the section angle; it is a pure couple
            dW += m * float(ang[j, k] - ang[i, k])
            Fth += m
        if "torque" in held:
            u = float(held["torque"][i])
            dW += u * float(nu[j, 2] - nu[i, 2])
            Fth += u
        if "couple" in held:  # body-frame end forces ∓u/L along the body y axis: a pure couple u
            u = float(held["couple"][i])
            A = _rot(float(num[2]))
            f = np.array([A @ np.array([0.0, -u / L]), A @ np.array([0.0, u / L])])
            dW += float(np.sum(f * (Re[j] - Re[i])))
            Fth += u
        return dW, Fth * (t[j] - t[i])

    for i in range(n - 1):
        dW, dI = increment(i, i + 1)
        W[i + 1] = W[i] + dW
        I[i + 1] = I[i] + dI
    Wc, Ic = 0.0, 0.0
    for i in range(0, n - 2, 2):
        dW, dI = increment(i, i + 2)
        Wc += dW
        Ic += dI
        j = i + 2
        W[j], I[j] = W[j] + (W[j] - Wc) / 3.0, I[j] + (I[j] - Ic) / 3.0
    return W, I


class _ModelRun:
    """A model Result (subsampled to the scene's output times) with the balance columns."""

    def __init__(self, result, scene, idx, work, impulse):
        self.full = result
        self.result = dataclasses.replace(
            result, scene=scene, t=result.t[idx], nu=result.nu[idx], nud=result.nud[idx],
            points={k: v[idx] for k, v in result.points.items()}, energy=result.energy[idx],
            angular_momentum=result.angular_momentum[idx])
        self.work = work[idx]
        self.angular_impulse = impulse[idx]

    ok = property(lambda self: True)  # written under its fixed name even when it diverged
    status = property(lambda self: self.result.status)
    message = property(lambda self: self.result.message)
    t = property(lambda self: self.result.t)
    energy = property(lambda self: self.result.energy)
    angular_momentum = property(lambda self: self.result.angular_momentum)
    cpu_time = property(lambda self: self.result.cpu_time)
    wall_time = property(lambda self: self.result.wall_time)

    @property
    def name(self) -> str:
        return str(self.result.model.name)

    def columns(self) -> dict:
        cols = dict(self.result.columns())
        cols["work"] = self.work
        cols["ang_impulse"] = self.angular_impulse
        return cols

    def meta(self) -> dict:
        meta = self.result.meta()
        meta["written_by"] = "flexbeam crosscheck (model.csv is written under this name even " \
                             "when the run did not succeed: see status)"
        return meta


def run_model(scene, model="F", *, n_axial=None, n_bending=None, effects=None, method=None,
              rtol=None, atol=None, progress=None, axial="dynamic", basis=None) -> _ModelRun:
    """The model side of the crosscheck: :func:`flexbeam.simulate` sampled at the scene's output
    times, plus the work and angular impulse of its loads (from an internal grid of at most
    :data:`BALANCE_STEP` when the scene has loads). The axial dofs are integrated by default (the
    cross-check validates the model itself; the reduction has its own, docs/axial.md)."""
    from flexbeam.runtime.simulate import simulate

    has_loads = bool(scene.point_forces or scene.generalized or getattr(scene, "point_moments", ())
                     or getattr(scene, "controllers", ()))
    k = 2 * max(1, math.ceil(scene.dt_out / (2 * BALANCE_STEP) - 1e-9)) if has_loads else 1
    fine = dataclasses.replace(scene, dt_out=scene.dt_out / k) if k > 1 else scene
    res = simulate(fine, model, n_axial=n_axial, n_bending=n_bending, effects=effects,
                   method=method, rtol=rtol, atol=atol, progress=progress, axial=axial, basis=basis)
    W, I = _model_balance(res, scene)
    ts = np.asarray(scene.output_times(), float)
    idx = np.arange(0, len(res.t), k)
    idx = idx[: min(len(idx), len(ts))]
    if len(idx) and not np.allclose(res.t[idx], ts[: len(idx)], rtol=0, atol=1e-9 * scene.t_end):
        raise SolverError("internal: the model samples do not fall on the output times")
    return _ModelRun(res, scene, idx, W, I)


# ============================================================================================
# comparison
# ============================================================================================
def _stats(d: np.ndarray, t: np.ndarray) -> dict:
    if d.size == 0:
        return {"max": math.nan, "rms": math.nan, "t_max": math.nan, "final": math.nan}
    i = int(np.nanargmax(d)) if np.any(np.isfinite(d)) else 0
    return {"max": float(d[i]), "rms": float(np.sqrt(np.mean(d**2))), "t_max": float(t[i]),
            "final": float(d[-1])}


def compare_runs(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray],
                 points=TRACKED) -> dict:
    """Distances between two runs' columns (dicts with t, x<p>, y<p>, xc, yc, theta).

    Per point p: ``position`` -- |r_a − r_b|; ``deflection`` -- the difference of the transverse
    coordinates relative to each run's own mean axis (centroid and theta); each as max, RMS,
    time of the max, final value, over the common samples.  ``theta``: |θ_a − θ_b|.
    """
    n = min(len(a["t"]), len(b["t"]))
    t = np.asarray(a["t"][:n], float)
    if n and not np.allclose(t, b["t"][:n], rtol=0, atol=1e-9 * max(1.0, float(t[-1]))):
        raise OptionError("the two runs are not sampled at the same times")
    ca = np.column_stack([a["xc"][:n], a["yc"][:n]])
    cb = np.column_stack([b["xc"][:n], b["yc"][:n]])
    tha, thb = np.asarray(a["theta"][:n]), np.asarray(b["theta"][:n])
    out: dict[str, Any] = {"samples": n, "t_end": float(t[-1]) if n else 0.0, "points": {}}
    for p in points:
        ra = np.column_stack([a["x" + p][:n], a["y" + p][:n]])
        rb = np.column_stack([b["x" + p][:n], b["y" + p][:n]])
        entry = {"position": _stats(np.hypot(*(ra - rb).T), t)}
        if p != "c":
            dd = np.abs(_deflection(ra, ca, tha) - _deflection(rb, cb, thb))
            entry["deflection"] = _stats(dd, t)
        out["points"][p] = entry
    out["theta"] = _stats(np.abs(tha - thb), t)
    return out


def balance(run) -> dict:
    """Energy and angular-momentum balance of a run with ``t, energy, angular_momentum, work,
    angular_impulse``: residuals E − E0 − W and H − H0 − ∫M dt (max absolute and relative to
    the scale of the quantity)."""
    E, H = np.asarray(run.energy, float), np.asarray(run.angular_momentum, float)
    W, I = np.asarray(run.work, float), np.asarray(run.angular_impulse, float)
    out = {}
    for key, X, Y in (("energy", E, W), ("angmom", H, I)):
        if X.size == 0:
            out[key] = {"initial": math.nan, "final": math.nan, "max_residual": math.nan,
                        "relative": math.nan, "input": math.nan}
            continue
        res = X - X[0] - Y
        scale = max(float(np.max(np.abs(X))), float(np.max(np.abs(Y))), 1e-300)
        out[key] = {"initial": float(X[0]), "final": float(X[-1]), "input": float(Y[-1]),
                    "max_residual": float(np.max(np.abs(res))),
                    "relative": float(np.max(np.abs(res)) / scale)}
    return out


# ============================================================================================
# the crosscheck
# ============================================================================================
@dataclass
class Crosscheck:
    """Both runs, the refined reference and the comparison (see :func:`crosscheck`)."""

    scene: object
    model: _ModelRun
    ancf: AncfResult
    refined: AncfResult | None
    distance: dict
    convergence: dict | None
    balances: dict
    points: tuple

    def report(self) -> str:
        """The report as Markdown (flexbeam.references.crosscheck_report)."""
        from flexbeam.references.crosscheck_report import report

        return report(self)

    def plot(self, path) -> Path:
        """The overlay figure (PNG)."""
        from flexbeam.references.crosscheck_report import plot

        return plot(self, Path(path))


def _refined_step(scene, elements: int, step: float, safety: float) -> float:
    ref_default, _ = default_step(scene.beam, 2 * elements, scene.dt_out, safety,
                                  member=getattr(scene, "member", None))
    target = min(0.5 * step, ref_default)
    m = max(1, math.ceil(scene.dt_out / target - 1e-9))
    return scene.dt_out / m


def crosscheck(scene, model="F", *, n_axial=None, n_bending=None, effects=None, method=None,
               rtol=None, atol=None, elements: int | None = None, step: float | None = None,
               refine: bool = True, safety: float = DEFAULT_SAFETY,
               progress: Callable[[str, float, float], None] | None = None, basis=None) -> Crosscheck:
    """Run ``scene`` with the model and with the Exudyn ANCF beam and compare them.

    model, n_axial, n_bending, effects, method, rtol, atol: as for :func:`flexbeam.simulate`;
    elements (default 32), step (default: just under the RK4 stability limit): the ANCF
    reference; refine: also run 2×elements with at most half the step, and report the change
    (the accuracy of the reference).  progress: callable(stage, t, t_end) with stage 'model',
    'ancf' or 'refined'.  basis: the model's basis (flexbeam.simulate's: 'load-adapted' for point
    moments). The scene's point moments, controllers (closed on both sides), damping (β), sections and
    lumped bodies are on both sides. A hub scene (flexbeam.scenes.hub.HubScene) is cross-checked against a
    rigid bus with ANCF cable appendages (:func:`flexbeam.references.crosscheck_hub.crosscheck_hub`: elements
    per appendage, default 16; step: the generalized-α step; ``safety`` does not apply) and returns a
    :class:`flexbeam.references.crosscheck_hub.HubCrosscheck`.
    """
    if isinstance(scene, str):
        from flexbeam.scenes import load_scene

        scene = load_scene(scene)
    if hasattr(scene, "appendages"):  # a hub scene: the bus with cable appendages (references.crosscheck_hub)
        from flexbeam.references.crosscheck_hub import crosscheck_hub

        return crosscheck_hub(scene, model, n_axial=n_axial, n_bending=n_bending, effects=effects, method=method,
                              rtol=rtol, atol=atol, elements=elements, step=step, refine=refine, progress=progress,
                              basis=basis)
    _exudyn()  # fail before the model run when Exudyn is missing
    elements = DEFAULT_ELEMENTS if elements is None else elements
    member = getattr(scene, "member", None)
    resolve_step(scene.beam, elements, scene.dt_out, step, safety, member=member)  # bad options: fail early
    AncfMesh(scene.beam, elements, member)  # lumped bodies at nodes

    def stage(name):
        return None if progress is None else (lambda t, te: progress(name, t, te))

    mrun = run_model(scene, model, n_axial=n_axial, n_bending=n_bending, effects=effects,
                     method=method, rtol=rtol, atol=atol, progress=stage("model"), basis=basis)
    ancf = simulate_ancf(scene, elements, step, safety=safety, progress=stage("ancf"))
    refined = None
    if refine:
        h2 = _refined_step(scene, elements, ancf.step, safety)
        refined = simulate_ancf(scene, 2 * elements, h2, safety=safety,
                                progress=stage("refined"))
    points = tuple(TRACKED) + tuple(nm for nm, _ in scene.points if nm not in TRACKED)
    distance = compare_runs(mrun.columns(), ancf.columns(), points)
    conv = compare_runs(ancf.columns(), refined.columns(), points) if refined else None
    bal = {"model": balance(mrun), "ancf": balance(ancf)}
    if refined is not None:
        bal["refined"] = balance(refined)
    return Crosscheck(scene, mrun, ancf, refined, distance, conv, bal, points)




def write_crosscheck(cc: "Crosscheck", out_dir) -> dict:
    """Write model.csv, ancf.csv (+ .meta.json sidecars), ancf_refined.csv, report.md and
    overlay.png into ``out_dir`` (created if missing); returns {name: path}."""
    if not isinstance(cc, Crosscheck):  # a hub scene's (references.crosscheck_hub.HubCrosscheck)
        from flexbeam.references.crosscheck_hub import write_hub_crosscheck

        return write_hub_crosscheck(cc, out_dir)
    from flexbeam.references.crosscheck_report import write_crosscheck as _write

    return _write(cc, out_dir)
