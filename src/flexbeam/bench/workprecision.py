"""Work-precision sweeps: end-point error against a converged reference vs CPU time.

For every scene of the configuration and every model (presets Un, Z, Sz, F, F without axial
dofs, and F with quasi-static axial dofs when the runtime offers it) three one-dimensional
sweeps, not the cartesian product:

* ``nb``   -- n_b over ``cfg.nb_values`` at the tight tolerance ``cfg.rtol_tight`` (n_a fixed);
* ``rtol`` -- rtol over ``cfg.rtol_values`` at n_b = ``cfg.nb_fixed``;
* ``na``   -- F only, n_a over ``cfg.na_values`` at n_b = ``cfg.nb_fixed``, ``cfg.rtol_tight``;

all with DOP853 on ``cfg.backend`` (the C backend; atol = rtol; F-qs, which has no C form, on
numba when installed, else NumPy: every row records its backend), plus one run of the runtime's
defaults (and Radau with the generated Jacobian) for comparison. The error of a run is the largest
distance, over the output samples, of the left and right ends from those of the reference; the CPU
time is the median of ``cfg.repeats`` runs (``result.cpu_time``: the build or cached load of the C
library, or numba's compile, is excluded and reported separately as ``compile_time``).
"""

from __future__ import annotations

import math

from flexbeam.bench.common import ModelSpec, end_error, ends, median, no_c_form_backend, run_sim, timed_repeats
from flexbeam.bench.context import Context


def _plan(cfg):
    """[(sweep, spec, n_b, n_a, rtol)] for one scene, deduplicated in order."""
    plan = []
    for spec in cfg.models:
        na = cfg.na_fixed if spec.axial else 0
        for nb in cfg.nb_values:
            plan.append(("nb", spec, nb, na, cfg.rtol_tight))
        for rtol in cfg.rtol_values:
            plan.append(("rtol", spec, cfg.nb_fixed, na, rtol))
    fspec = next((s for s in cfg.models if s.label == "F"), ModelSpec("F", "F", True))
    for na in cfg.na_values:
        plan.append(("na", fspec, cfg.nb_fixed, na, cfg.rtol_tight))
    return plan


def run(ctx: Context) -> dict:
    cfg, log = ctx.cfg, ctx.log
    rows = []
    defaults = []
    total = len(cfg.scenes) * len(_plan(cfg))
    done = 0
    for sspec in cfg.scenes:
        scene = ctx.scene(sspec)
        ref = ctx.reference(sspec)
        ctx.reference(sspec, second=True)
        cache = {}
        for sweep, spec, nb, na, rtol in _plan(cfg):
            done += 1
            key = (spec.label, nb, na, rtol)
            if key not in cache:
                res, cpus = timed_repeats(
                    lambda: run_sim(scene, spec, nb, na, rtol=rtol, backend=cfg.backend), cfg.repeats, cfg.long_run)
                err, k = end_error(ends(res), ref)
                cache[key] = dict(
                    model=spec.label, n_b=nb, n_a=na if spec.axial else 0, rtol=rtol, method=res.method,
                    backend=res.backend, status=res.status, t_reached=float(res.t[-1]) if len(res.t) else 0.0,
                    error_m=err, samples=k, cpu_s=median(cpus), cpu_runs=cpus, repeats=len(cpus), nfev=res.nfev,
                    nsteps=res.nsteps, compile_s=res.compile_time, wall_s=res.wall_time,
                    warnings=len(res.warnings),
                )
                c = cache[key]
                log("work-precision", f"({done}/{total}) {sspec.key} {spec.label} n_b={nb} n_a={c['n_a']} rtol={rtol:g}: "
                                      f"err {err:.3g} m, cpu {c['cpu_s']:.3g} s x{len(cpus)}, {res.status}"
                                      + (f" (compile {res.compile_time:.1f} s)" if res.compile_time > 1 else ""))
            rows.append(dict(scene=sspec.key, sweep=sweep, **cache[key]))
        if cfg.default_method_run:
            # one run of the runtime's defaults (simulate.default_method, axial='auto'), plus Radau if that is not it
            fspec = ModelSpec("F", "F", True)
            res = run_sim(scene, fspec, cfg.nb_fixed, cfg.na_fixed, rtol=1e-8, method=None, backend="auto", axial="auto")
            err, k = end_error(ends(res), ref)
            dop = cache.get(("F", cfg.nb_fixed, cfg.na_fixed, 1e-8))
            if dop is None:
                r2 = run_sim(scene, fspec, cfg.nb_fixed, cfg.na_fixed, rtol=1e-8, backend=cfg.backend)
                e2, _ = end_error(ends(r2), ref)
                dop = dict(cpu_s=r2.cpu_time, error_m=e2, nfev=r2.nfev, method=r2.method, backend=r2.backend)
            runs = [res]
            if cfg.radau_always and res.method != "Radau":
                # Radau with the generated Jacobian and a compiled right-hand side: SciPy's Radau has no C
                # right-hand side (on 'c' it calls the NumPy one), so numba's where installed
                rb = cfg.backend if cfg.backend != "c" else no_c_form_backend()
                runs.append(run_sim(scene, fspec, cfg.nb_fixed, cfg.na_fixed, rtol=1e-8, method="Radau", backend=rb))
            for i, rr in enumerate(runs):
                e_r, _ = end_error(ends(rr), ref)
                defaults.append(dict(
                    scene=sspec.key, model="F", n_b=cfg.nb_fixed, n_a=cfg.na_fixed, rtol=1e-8, method=rr.method,
                    axial=rr.axial,
                    backend=rr.backend, is_default=i == 0, reason=rr.method_reason, status=rr.status, error_m=e_r,
                    cpu_s=rr.cpu_time, nfev=rr.nfev, njev=rr.njev, nlu=rr.nlu, nsteps=rr.nsteps,
                    dop853_cpu_s=dop["cpu_s"], dop853_error_m=dop["error_m"], dop853_nfev=dop["nfev"],
                    dop853_method=dop["method"], dop853_backend=dop.get("backend", cfg.backend),
                    rhs=rhs_kind(rr.backend, rr.method),
                ))
                log("work-precision", f"{sspec.key}: {'default method' if i == 0 else 'also'} {rr.method} "
                                      f"({rr.backend}): cpu {rr.cpu_time:.3g} s, err {e_r:.3g} m "
                                      f"(DOP853: cpu {dop['cpu_s']:.3g} s, err {dop['error_m']:.3g} m)")
    qs = qs_check(ctx)
    return {"rows": rows, "default_method": defaults, "references": [ctx.references[s.key] for s in cfg.scenes],
            "qs_check": qs}


def rhs_kind(backend, method) -> str:
    """What evaluates the right-hand side of a run: "C" (the C DOP853), "numba" (compiled, in the
    numba DOP853 or called by SciPy's solvers) or "NumPy" (SciPy's solvers on the NumPy backend and,
    since SciPy's solvers have no C right-hand side, on the C backend too)."""
    if backend == "numba":
        return "numba"
    if backend == "c" and method == "DOP853":
        return "C"
    return "NumPy"


def qs_check(ctx: Context) -> list:
    """Angular momentum after the spin-up torque: F (dynamic axial dofs) vs F-qs (quasi-static).

    Both start from rest (axial equilibrium = unstretched), so they should agree closely; the
    torque impulse fixes the final angular momentum about the centroid."""
    cfg = ctx.cfg
    spec_qs = next((m for m in cfg.models if m.label == "F-qs"), None)
    if spec_qs is None:
        return []
    out = []
    for sspec in cfg.scenes:
        if sspec.name != "spinup":
            continue
        scene = ctx.scene(sspec)
        rf = run_sim(scene, ModelSpec("F", "F", True), cfg.nb_fixed, cfg.na_fixed, rtol=cfg.rtol_tight, backend=cfg.backend)
        rq = run_sim(scene, spec_qs, cfg.nb_fixed, cfg.na_fixed, rtol=cfg.rtol_tight, backend=cfg.backend)
        p = dict(scene.params)
        from flexbeam.structure.modes import first_bending_frequency

        impulse = p["fac"] * scene.beam.J_s * first_bending_frequency(scene.beam)
        out.append(dict(scene=sspec.key, n_b=cfg.nb_fixed, n_a=cfg.na_fixed, rtol=cfg.rtol_tight, torque_impulse=impulse,
                        H_end_F=float(rf.angular_momentum[-1]), H_end_Fqs=float(rq.angular_momentum[-1]),
                        omega_end_F=float(rf.nud[-1, 2]), omega_end_Fqs=float(rq.nud[-1, 2]),
                        theta_end_diff=float(rq.nu[-1, 2] - rf.nu[-1, 2]),
                        q1_max_diff=float(abs(rq.nu[:, 3] - rf.nu[:, 3]).max()), q1_max=float(abs(rf.nu[:, 3]).max()),
                        end_diff_m=end_error(ends(rq), ends(rf))[0]))
        ctx.log("work-precision", f"{sspec.key}: F-qs vs F: H_end {out[-1]['H_end_Fqs']:.7g} vs {out[-1]['H_end_F']:.7g}, "
                                  f"end points differ by {out[-1]['end_diff_m']:.3g} m")
    return out


def cheapest(rows, scene, thresholds=(10.0, 1.0, 0.1, 0.01)):
    """For each threshold X: the run (model, setting) of least CPU time whose error is below X.

    Only runs that reached the end time successfully qualify."""
    cand = {}
    for r in rows:
        if r["scene"] != scene or r["status"] != "success" or not math.isfinite(r["error_m"]):
            continue
        key = (r["model"], r["n_b"], r["n_a"], r["rtol"])
        cand[key] = r
    out = []
    for X in thresholds:
        ok = [r for r in cand.values() if r["error_m"] < X]
        best = min(ok, key=lambda r: (r["cpu_s"], r["error_m"])) if ok else None
        out.append((X, best))
    return out
