"""The C backend (issue 23): cold start, warm CLI cost and cost per evaluation against numba.

* Cold start: ``flexbeam simulate transport --model F --n-axial 2 --n-bending 4 --backend c`` in a
  fresh process with an empty ``$FLEXBEAM_CACHE`` (the model's library is built by the system C
  compiler, then the run), wall time; target ≤ 5 s.
* Warm CLI: the same command (and Sz, n_b 4) with the library cached, CPU (user + system of the
  child) beyond ``python -c "import numpy, scipy.integrate"``; target ≤ 0.15 s. Interleaved, medians.
* Per evaluation: transport with Sz, n_b 4, rtol 1e-8, DOP853, in one process: integration wall
  time / right-hand-side evaluations, C against numba (when installed), interleaved repeats,
  medians and the same-run ratio.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

from flexbeam.bench.common import median, warm_env
from flexbeam.bench.context import Context
from flexbeam.bench.fixedcost import BASE, _child_cpu

COLD = ["simulate", "transport", "--model", "F", "--n-axial", "2", "--n-bending", "4", "--backend", "c"]
WARM = {
    "Sz, n_b 4": ["simulate", "transport", "--model", "Sz", "--n-bending", "4", "--rtol", "1e-8", "--atol", "1e-8",
                  "--backend", "c"],
    "F, n_a 2, n_b 4": COLD + ["--rtol", "1e-8", "--atol", "1e-8"],
}


def _wall(cmd, env) -> float:
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:6])} ... failed ({p.returncode}): {p.stderr[-800:]}")
    return time.perf_counter() - t


def per_eval(repeats=5, log=None, numba=True) -> dict:
    """µs per right-hand-side evaluation in the step loop, C and numba, transport Sz n_b 4."""
    import flexbeam
    from flexbeam.runtime import fast
    from flexbeam.scenes import builtin_scene

    sc = builtin_scene("transport")
    backends = ["c"] + (["numba"] if numba and fast.HAVE_NUMBA else [])
    runs = {b: [] for b in backends}
    nfev = {}
    for b in backends:  # build / compile outside the timing
        flexbeam.simulate(sc, "Sz", n_bending=4, rtol=1e-8, atol=1e-8, method="DOP853", backend=b)
    for i in range(repeats):
        for b in backends:
            r = flexbeam.simulate(sc, "Sz", n_bending=4, rtol=1e-8, atol=1e-8, method="DOP853", backend=b)
            runs[b].append(r.wall_time / r.nfev * 1e6)
            nfev[b] = r.nfev
        if log:
            log("cbackend", "per evaluation " + ", ".join(f"{b} {runs[b][-1]:.2f} µs" for b in backends))
    out = {"backends": backends, "runs_us": runs, "nfev": nfev, "us": {b: median(v) for b, v in runs.items()}}
    if "numba" in runs:
        pairs = [c / n for c, n in zip(runs["c"], runs["numba"])]
        out["ratio_c_over_numba_runs"] = pairs
        out["ratio_c_over_numba"] = median(pairs)
        out["pass_per_eval"] = out["ratio_c_over_numba"] <= 1.0
    return out


def run(ctx: Context) -> dict:
    cfg, log = ctx.cfg, ctx.log
    repeats = max(1, cfg.fixed_cli_repeats)
    env = warm_env()
    env.pop("FLEXBEAM_BACKEND", None)
    out = {}
    with tempfile.TemporaryDirectory(prefix="flexbeam-cstart-") as tmp:
        csv = os.path.join(tmp, "run.csv")
        cli = [sys.executable, "-m", "flexbeam.cli"]
        cold = []
        for i in range(repeats):  # each in a fresh, empty cache
            cenv = dict(env, FLEXBEAM_CACHE=os.path.join(tmp, f"cold{i}"))
            cold.append(_wall(cli + COLD + ["--out", csv, "--no-progress"], cenv))
            log("cbackend", f"cold start {i + 1}: {cold[-1]:.2f} s wall (build + run)")
        out["cold_cli"] = " ".join(["flexbeam"] + COLD)
        out["cold_runs_s"] = cold
        out["cold_s"] = median(cold)
        out["pass_cold"] = out["cold_s"] <= 5.0
        wenv = dict(env, FLEXBEAM_CACHE=os.path.join(tmp, "warm"))
        warm = {}
        for label, args in WARM.items():
            cmd = cli + args + ["--out", csv, "--no-progress"]
            _child_cpu(cmd, wenv)  # build the library and the pyc files outside the timing
            base, ours = [], []
            for i in range(repeats):
                base.append(_child_cpu([sys.executable, "-c", BASE], wenv))
                ours.append(_child_cpu(cmd, wenv))
            beyond = [o - b for o, b in zip(ours, base)]
            warm[label] = dict(cli=" ".join(["flexbeam"] + args), base_cpu_s=median(base), cli_cpu_s=median(ours),
                               beyond_runs_s=beyond, beyond_s=median(beyond), pass_fixed=median(beyond) <= 0.15)
            log("cbackend", f"warm CLI {label}: {median(beyond):.3f} s CPU beyond start-up")
        out["warm"] = warm
    # C against numba wherever a compiled backend is measured (not in the NumPy tiny runs: no numba compile)
    out["per_eval"] = per_eval(repeats=repeats, log=log, numba=cfg.backend != "numpy")
    return out


def _pf(ok):
    return "met" if ok else "NOT met"


def section(cb: dict) -> list[str]:
    """Markdown lines of the report's C-backend section."""
    L = ["| measure | target | measured | result |", "|---|---|---|---|"]
    L.append(f"| cold start: `{cb['cold_cli']}`, empty cache (build + run), wall | ≤ 5 s | "
             f"{cb['cold_s']:.2f} s (runs {', '.join(f'{x:.2f}' for x in cb['cold_runs_s'])}) | {_pf(cb['pass_cold'])} |")
    for label, w in cb["warm"].items():
        L.append(f"| warm CLI ({label}): `{w['cli']}`, CPU beyond `{BASE}` | ≤ 0.15 s | {w['beyond_s']:.3f} s "
                 f"(start-up {w['base_cpu_s']:.2f} s) | {_pf(w['pass_fixed'])} |")
    pe = cb["per_eval"]
    us = pe["us"]
    if "numba" in us:
        L.append(f"| per evaluation in the step loop (transport, Sz, n_b 4, rtol 1e-8): C vs numba | C ≤ numba | "
                 f"C {us['c']:.2f} µs, numba {us['numba']:.2f} µs: C/numba **{pe['ratio_c_over_numba']:.2f}** "
                 f"(same-run pairs {min(pe['ratio_c_over_numba_runs']):.2f}–{max(pe['ratio_c_over_numba_runs']):.2f}) "
                 f"| {_pf(pe['pass_per_eval'])} |")
    else:
        L.append(f"| per evaluation in the step loop (transport, Sz, n_b 4, rtol 1e-8) | — | C {us['c']:.2f} µs "
                 f"(numba not installed) | — |")
    L.append("")
    L.append(f"Evaluations per run: {', '.join(f'{b} {n}' for b, n in pe['nfev'].items())} (the same step control).")
    return L
