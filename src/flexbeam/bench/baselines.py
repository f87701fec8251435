"""Baselines and targets, measured in the same run as ratios (interleaved runs, medians).

(a) the naive SymPy route (:mod:`flexbeam.bench.naive_sympy`, child process with a timeout);
(b) a hand-written NumPy implementation of (25)–(26) with solve_ivp (:mod:`.handwritten`);
(b′) the hand-written right-hand side of (b) compiled with numba in flexbeam's numba DOP853
(:mod:`.handwritten_numba`) against ours on the numba backend, in the same step loop: what the
generation buys beyond compilation (numba installed only; when ours is C, ours is run once more
on numba for this comparison alone);
(c) flexbeam's own Radau with a finite-difference Jacobian on the NumPy backend, at the tolerance
that gives the same integration error as ours (against the same model converged beyond both), and
(c2) Radau with the generated Jacobian and a compiled right-hand side (numba's: SciPy's Radau has
no C right-hand side; NumPy's when numba is not installed), likewise.

Targets (issue 5):
1. ``transport``, Sz, n_b = 4, rtol 1e-8: ≥ 30× faster than (b) and < 1 s of CPU;
2. ``freespin`` (60 s), F, n_a = 3, n_b = 4, rtol 1e-8: ≥ 30× faster than (c) at equal or
   better accuracy (both against the converged reference).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from flexbeam.bench.common import ModelSpec, SceneSpec, end_error, ends, median, no_c_form_backend, run_sim
from flexbeam.bench.context import Context
from flexbeam.bench.handwritten import simulate_handwritten

SZ = ModelSpec("Sz", "Sz", False)
F = ModelSpec("F", "F", True)


def _same_as_wp(ctx, spec):
    return any(s.name == spec.name and s.params == spec.params for s in ctx.cfg.scenes)


# ---------------------------------------------------------------------------------------------
def target_transport(ctx: Context) -> dict:
    cfg, log = ctx.cfg, ctx.log
    spec = SceneSpec("transport", "transport", tuple(cfg.transport_target),
                     "transport" + (" (shortened)" if cfg.transport_target else " (230 s)"))
    for s in cfg.scenes:  # reuse the WP scene object when identical
        if s.name == spec.name and s.params == spec.params:
            spec = s
    scene = ctx.scene(spec)
    ours, hand = [], []
    ours_res = hand_res = None
    n = max(1, cfg.baseline_b_repeats)
    for i in range(n):  # interleaved: ours, (b), ours, (b), ...
        r = run_sim(scene, SZ, 4, 0, rtol=1e-8, backend=cfg.backend)
        ours.append(r.cpu_time)
        ours_res = ours_res or r
        h = simulate_handwritten(scene, 4, 0, False, rtol=1e-8)
        hand.append(h["cpu_s"])
        hand_res = hand_res or h
        log("baselines", f"target 1 ({i + 1}/{n}): ours Sz DOP853 {r.backend} {r.cpu_time:.3f} s, "
                         f"(b) hand-written NumPy + solve_ivp {h['cpu_s']:.2f} s")
    from flexbeam.runtime import fast

    compiled = ours_res.backend in ("c", "numba")
    bp = bp_res = None
    bp_ours, bp_ours_res = [], None  # ours in the numba DOP853, the other side of (b′)
    bprime_note = None
    if compiled and fast.HAVE_NUMBA:  # (b′) the hand-written rhs compiled, in the same (numba) DOP853 as ours
        from flexbeam.bench import handwritten_numba

        bp = []
        for i in range(n):
            h2 = handwritten_numba.simulate(scene, 4, 1e-8, fast.cache_dir() / "bench")
            bp.append(h2["cpu_s"])
            bp_res = bp_res or h2
            r = run_sim(scene, SZ, 4, 0, rtol=1e-8, backend="numba")
            if ours_res.backend == "numba":
                ours.append(r.cpu_time)
            bp_ours.append(r.cpu_time)
            bp_ours_res = bp_ours_res or r
        log("baselines", f"target 1: (b') hand-written rhs compiled with numba in the numba DOP853: "
                         f"{median(bp):.3f} s, nfev {bp_res['nfev']}; ours on numba {median(bp_ours):.3f} s")
    elif compiled:
        bprime_note = ("numba is not installed: baseline (b'), the hand-written right-hand side compiled with numba "
                       "in the numba DOP853 against ours on numba, is not measured")
    r_np = run_sim(scene, SZ, 4, 0, rtol=1e-8, backend="numpy")
    log("baselines", f"target 1: ours on the NumPy backend {r_np.cpu_time:.2f} s")
    out = dict(scene=spec.key, scene_label=spec.label, ours_cpu_s=median(ours), ours_runs=ours,
               ours_backend=ours_res.backend, ours_method=ours_res.method, ours_nfev=ours_res.nfev,
               ours_compile_s=ours_res.compile_time, ours_wall_s=ours_res.wall_time,
               hand_cpu_s=median(hand), hand_runs=hand, hand_nfev=hand_res["nfev"], hand_status=hand_res["status"],
               ours_numpy_cpu_s=r_np.cpu_time, ours_numpy_nfev=r_np.nfev,
               hand_vs_ours_m=end_error(hand_res, ends(ours_res))[0])
    out["ratio"] = out["hand_cpu_s"] / out["ours_cpu_s"]
    out["ours_us_per_eval"] = out["ours_cpu_s"] / ours_res.nfev * 1e6
    if compiled:  # point 3: how far from the arithmetic limit (the count does not depend on the backend)
        from flexbeam.runtime.model import load_model

        from flexbeam.bench import kernelops

        ops = kernelops.count(load_model("Sz", n_bending=4, beam=scene.beam), scene)
        mhz = kernelops.cpu_mhz()
        out.update({f"kernel_{k}": v for k, v in ops.items()})
        out["cpu_mhz"] = mhz
        out["ops_per_us"] = ops["ops_per_eval"] / out["ours_us_per_eval"]
        if mhz:
            out["ops_per_cycle"] = out["ops_per_us"] / mhz
        out["pass_per_eval"] = out["ours_us_per_eval"] <= 0.5
    if bp:
        # ours on numba: the same runs as `ours` when ours is numba (as in earlier reports), else its own
        ob = ours if ours_res.backend == "numba" else bp_ours
        ob_res = ours_res if ours_res.backend == "numba" else bp_ours_res
        out.update(bprime_cpu_s=median(bp), bprime_runs=bp, bprime_nfev=bp_res["nfev"], bprime_status=bp_res["status"],
                   bprime_vs_ours_m=end_error(bp_res, ends(ob_res))[0],
                   bprime_ours_backend="numba", bprime_ours_cpu_s=median(ob), bprime_ours_runs=ob,
                   bprime_ours_nfev=ob_res.nfev)
        out["bprime_us_per_eval"] = out["bprime_cpu_s"] / bp_res["nfev"] * 1e6
        out["bprime_ours_us_per_eval"] = out["bprime_ours_cpu_s"] / ob_res.nfev * 1e6
        out["ratio_bprime"] = out["bprime_cpu_s"] / out["bprime_ours_cpu_s"]
        out["ratio_bprime_per_eval"] = out["bprime_us_per_eval"] / out["bprime_ours_us_per_eval"]
        out["pass_bprime"] = out["ratio_bprime_per_eval"] >= 1.0
    if bprime_note:
        out["bprime_note"] = bprime_note
    if _same_as_wp(ctx, spec) or cfg.mode == "tiny":
        ref = ctx.reference(spec)
        out["ours_error_m"] = end_error(ends(ours_res), ref)[0]
        out["hand_error_m"] = end_error(hand_res, ref)[0]
    out["pass_ratio"] = out["ratio"] >= 30.0
    out["pass_time"] = out["ours_cpu_s"] < 1.0
    return out


# ---------------------------------------------------------------------------------------------
def target_freespin(ctx: Context) -> dict:
    cfg, log = ctx.cfg, ctx.log
    wp = next((s for s in cfg.scenes if s.name == "freespin"), None)
    params = {"fac": 0.8, "t_end": float(cfg.freespin_target_t_end)}
    if wp is not None and "dt_out" in dict(wp.params):
        params["dt_out"] = dict(wp.params)["dt_out"]
    if wp is not None and dict(wp.params) == params:
        spec = wp  # the work-precision scene: its reference is reused
    else:
        spec = SceneSpec("freespin_target", "freespin", tuple(params.items()),
                         f"freespin fac 0.8 ({cfg.freespin_target_t_end:g} s)")
    scene = ctx.scene(spec)
    ref = ctx.reference(spec)
    # same-model tight run: isolates the integration error from the truncation error of F(3, 4)
    tight = run_sim(scene, F, 4, 3, rtol=1e-12, backend=cfg.backend)
    same = ends(tight)
    ours = []
    ours_res = None

    def one_ours():
        nonlocal ours_res
        r = run_sim(scene, F, 4, 3, rtol=1e-8, backend=cfg.backend)
        ours.append(r.cpu_time)
        ours_res = ours_res or r
        log("baselines", f"target 2: ours F(n_a=3, n_b=4) {r.method}: {r.cpu_time:.2f} s")

    one_ours()
    while len(ours) < 3:
        one_ours()
    e_ours_int = end_error(ends(ours_res), same)[0]
    # the same-model reference must be converged far beyond both runs, or "equal accuracy" means
    # nothing: a second one at a 10x looser tolerance measures its own error
    tight2 = run_sim(scene, F, 4, 3, rtol=1e-11, backend=cfg.backend)
    ref_conv = end_error(ends(tight2), same)[0]

    def matched(label, method_kw, grid):
        """The loosest rtol of `grid` (loose to tight) whose integration error is at most ours:
        Radau at the same integration error as ours, not over-resolved. Returns its summary."""
        tried = []
        pick = None
        for rt in grid:
            log("baselines", f"target 2: {label} at rtol {rt:g} ...")
            r = run_sim(scene, F, 4, 3, rtol=rt, method="Radau", **method_kw)
            e = end_error(ends(r), same)[0] if r.ok else math.inf
            tried.append(dict(rtol=rt, cpu_s=r.cpu_time, integration_error_m=e, nfev=r.nfev, njev=r.njev,
                              nlu=r.nlu, nsteps=r.nsteps, status=r.status))
            log("baselines", f"target 2: {label} rtol {rt:g}: {r.cpu_time:.2f} s, integration error {e:.3g} m "
                             f"(ours {e_ours_int:.3g} m)")
            if e <= e_ours_int:
                pick = (r, tried[-1])
                break
        if pick is None:  # no tolerance of the grid reaches our error: the tightest, and the check fails
            pick = (r, tried[-1])
        return pick, tried

    grid_c = list(cfg.baseline_c_rtols)
    (c_res, c_row), c_tried = matched("(c) Radau + finite-difference Jacobian, NumPy backend",
                                      dict(backend="numpy", jacobian="fd"), grid_c)
    cs = [c_row["cpu_s"]]
    for i in range(max(1, cfg.baseline_c_repeats) - 1):
        cs.append(run_sim(scene, F, 4, 3, rtol=c_row["rtol"], method="Radau", backend="numpy", jacobian="fd").cpu_time)
        one_ours()
    # (c2): SciPy's Radau calls a compiled right-hand side on the numba backend only (on 'c' it calls the NumPy one)
    c2_backend = cfg.backend if cfg.backend != "c" else no_c_form_backend()
    (g_res, g_row), g_tried = matched(f"(c2) Radau + {c2_backend} right-hand side + generated Jacobian",
                                      dict(backend=c2_backend, jacobian="analytic"), grid_c)
    # the runtime's default for F on this scene, for information
    d = run_sim(scene, F, 4, 3, rtol=1e-8, method=None, backend="auto")
    log("baselines", f"target 2: default method {d.method}: {d.cpu_time:.2f} s")
    e_ours = end_error(ends(ours_res), ref)[0]
    e_c = end_error(ends(c_res), ref)[0]
    out = dict(scene=spec.key, scene_label=spec.label, ours_cpu_s=median(ours), ours_runs=ours,
               ours_method=ours_res.method, ours_backend=ours_res.backend, ours_nfev=ours_res.nfev,
               ours_nsteps=ours_res.nsteps, c_cpu_s=median(cs), c_runs=cs, c_rtol=c_row["rtol"], c_nfev=c_res.nfev, c_njev=c_res.njev,
               c_nlu=c_res.nlu, c_nsteps=c_res.nsteps, c_status=c_res.status, c_tried=c_tried,
               c2_cpu_s=g_row["cpu_s"], c2_rtol=g_row["rtol"], c2_backend=g_res.backend, c2_nfev=g_res.nfev, c2_njev=g_res.njev,
               c2_nsteps=g_res.nsteps, c2_integration_error_m=g_row["integration_error_m"], c2_tried=g_tried,
               ours_error_m=e_ours, c_error_m=e_c,
               ours_integration_error_m=e_ours_int,
               c_integration_error_m=c_row["integration_error_m"],
               reference_self_error_m=ref_conv,
               default_method=d.method, default_backend=d.backend, default_cpu_s=d.cpu_time, default_nfev=d.nfev, default_njev=d.njev,
               default_nsteps=d.nsteps, default_error_m=end_error(ends(d), ref)[0],
               default_integration_error_m=end_error(ends(d), same)[0], tight_cpu_s=tight.cpu_time)
    out["ratio"] = out["c_cpu_s"] / out["ours_cpu_s"]
    out["ratio_c2"] = out["c2_cpu_s"] / out["ours_cpu_s"]
    out["pass_ratio"] = out["ratio"] >= 30.0
    # equal accuracy, a check that can fail: the integration errors (against the same model
    # converged at rtol 1e-12, whose own error must be < 1/10 of both) agree within a factor 3
    # (the rtol grid is half-decade), with (c) not less accurate than ours
    e_c_int = out["c_integration_error_m"]
    out["reference_converged"] = ref_conv < 0.1 * min(e_ours_int, e_c_int)
    out["pass_accuracy"] = bool(out["reference_converged"] and e_c_int <= e_ours_int <= 3.0 * e_c_int)
    out["pass_accuracy_c2"] = bool(out["reference_converged"] and out["c2_integration_error_m"] <= e_ours_int
                                   <= 3.0 * out["c2_integration_error_m"])
    return out


# ---------------------------------------------------------------------------------------------
def naive(ctx: Context, derive_s=None) -> dict:
    """Baseline (a): one child process per n_b (stops after the first that does not finish)."""
    cfg, log = ctx.cfg, ctx.log
    from flexbeam.bench.percall import _timeit

    rows = []
    t_end = cfg.naive_t_end
    spec = SceneSpec("freespin_naive", "freespin", (("fac", 0.8), ("t_end", float(t_end))),
                     f"freespin fac 0.8 ({t_end:g} s)")
    scene = ctx.scene(spec)
    for nb in cfg.naive_nbs:
        with tempfile.TemporaryDirectory(prefix="flexbeam-naive-") as tmp:
            path = os.path.join(tmp, "naive.json")
            cmd = [sys.executable, "-m", "flexbeam.bench.naive_sympy", "--nb", str(nb), "--t-end", str(t_end),
                   "--dt-out", str(scene.dt_out), "--out", path]
            log("baselines", f"(a) naive SymPy route, Sz n_b={nb}: derivation + lambdify + simulation "
                             f"(timeout {cfg.naive_timeout:g} s) ...")
            t0 = time.perf_counter()
            timed_out = False
            try:
                p = subprocess.run(cmd, capture_output=True, text=True, timeout=cfg.naive_timeout)
                rc = p.returncode
                err = p.stderr[-600:]
            except subprocess.TimeoutExpired:
                timed_out, rc, err = True, None, ""
            wall = time.perf_counter() - t0
            data = {}
            if os.path.exists(path):
                with open(path) as fh:
                    data = json.load(fh)
        row = dict(n_b=nb, wall_s=wall, timed_out=timed_out, returncode=rc, phase=data.get("phase"),
                   phases=data.get("phases", {}), derive_s=data.get("derive_s"), derive_cpu_s=data.get("derive_cpu_s"),
                   ops=data.get("ops"), rhs_us=data.get("rhs_us"), sim_cpu_s=data.get("sim_cpu_s"),
                   sim_nfev=data.get("sim_nfev"), stderr=err if rc else "")
        # ours on the same scene and model
        r = run_sim(scene, SZ, nb, 0, rtol=1e-8, backend=cfg.backend)
        rn = run_sim(scene, SZ, nb, 0, rtol=1e-8, backend="numpy")
        row.update(ours_sim_cpu_s=r.cpu_time, ours_sim_nfev=r.nfev, ours_sim_backend=r.backend,
                   ours_numpy_sim_cpu_s=rn.cpu_time)
        from flexbeam.runtime.model import load_model

        m = load_model("Sz", n_bending=nb)
        nu = np.zeros(m.n)
        nud = np.zeros(m.n)
        nud[2] = 1.0
        nu[3:] = 0.01

        def ode_rhs():
            M, f = m.rhs(nu, nud)
            return np.linalg.solve(M, f)

        row["ours_rhs_us"] = _timeit(ode_rhs, cfg.percall_budget)[0] * 1e6
        if data.get("done"):
            nv = {"t": np.asarray(data["t"]), "l": np.asarray(data["ends"]["l"]), "r": np.asarray(data["ends"]["r"])}
            row["naive_vs_ours_m"] = end_error(nv, ends(r))[0]
        if derive_s:
            row["ours_derive_s"] = derive_s
        rows.append(row)
        state = ("did not finish in %g s (in phase %r)" % (cfg.naive_timeout, row["phase"]) if timed_out else
                 f"derivation {row['derive_s']:.1f} s, rhs {row['rhs_us']:.0f} µs/call, simulation {row['sim_cpu_s']:.3f} s"
                 if data.get("done") else f"failed (rc {rc}, phase {row['phase']})")
        log("baselines", f"(a) n_b={nb}: {state}; ours: rhs {row['ours_rhs_us']:.0f} µs (NumPy), "
                         f"simulation {r.cpu_time:.3f} s")
        if not data.get("done"):
            break
    return {"rows": rows, "scene": spec.label, "timeout_s": cfg.naive_timeout}


def run(ctx: Context, derive_s=None) -> dict:
    out = {}
    out["target_transport"] = target_transport(ctx)
    out["target_freespin"] = target_freespin(ctx)
    if ctx.cfg.naive_nbs:
        out["naive"] = naive(ctx, derive_s)
    return out
