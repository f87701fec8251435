"""What a run costs end to end: the command a user types, and repeated runs in one process.

* CLI: ``flexbeam simulate transport --model Sz --n-bending 4 --rtol 1e-8 --atol 1e-8`` in a fresh
  process (warm caches; ``$FLEXBEAM_BACKEND`` = the measured backend, so 'auto' is ours), its CPU time (user + system of the child) against
  ``python -c "import numpy, scipy.integrate"`` (the start-up every SciPy user pays), and the
  hand-written NumPy baseline (b) as a script, against its own imports. Interleaved, medians.
* Phases of that run on the measured backend (C: the cached library's load; numba: its import and
  first cache loads), measured in a child process (what the fixed cost is made of).
* In one process: the second and later runs of the same scene and model, whole ``simulate`` call
  against its integration time.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

from flexbeam.bench.common import median
from flexbeam.bench.context import Context

CLI_ARGS = ["simulate", "transport", "--model", "Sz", "--n-bending", "4", "--rtol", "1e-8", "--atol", "1e-8"]
BASE = "import numpy, scipy.integrate"
HAND_IMPORTS = "import numpy, scipy.integrate; import flexbeam.bench.handwritten, flexbeam.scenes"
HAND = (HAND_IMPORTS + "; from flexbeam.scenes import builtin_scene; "
        "from flexbeam.bench.handwritten import simulate_handwritten; "
        "r = simulate_handwritten(builtin_scene('transport'{params}), 4, 0, False, rtol=1e-8); "
        "assert r['status'] == 'success', r['status']")

#: the phases of the CLI run on the numba backend (numba's import and first cache loads)
PHASES_NUMBA = r'''
import json, sys, time
T = time.process_time
out = {}
t = T()
import numpy, scipy.integrate
out["numpy + scipy.integrate"] = T() - t; t = T()
import flexbeam, flexbeam.cli, flexbeam.io
out["import flexbeam (CLI modules)"] = T() - t; t = T()
import numba
out["import numba"] = T() - t; t = T()
from flexbeam.scenes import builtin_scene
from flexbeam.runtime.model import load_model
from flexbeam.runtime import fast
import numpy as np, math
sc = builtin_scene("transport"{params})
m = load_model("Sz", n_bending=4)
out["scene and model (modal integrals)"] = T() - t; t = T()
drv = fast.driver(m.module.__name__)
I = fast.integral_tuple(m.integrals); LD = fast.loads(sc, m); n = m.n
out["driver import, loads as data"] = T() - t; t = T()
tip = np.ascontiguousarray(m.points([0.0]).phi)
drv.run(np.zeros(2 * n), 0.0, 1e-3, 0.0, np.zeros(1), 0, np.zeros((1, 2 * n)), 1e-6, 1e-6, math.inf, n, 0, I, LD,
        tip, 3, 1e9, 1e9, False, 0, *fast.coefficients())
out["numba: first cached load (target context + step loop)"] = T() - t; t = T()
P = m.points([0.0])
drv.samples(np.zeros((1, 2 * n)), 1, n, I, P.x, np.ascontiguousarray(P.psi), np.ascontiguousarray(P.phi),
            np.ascontiguousarray(P.C))
out["numba: cached load of the output kernel"] = T() - t; t = T()
r = flexbeam.simulate(sc, m, rtol=1e-8, atol=1e-8)
out["simulate (integration {integ:.3f} s)"] = T() - t
out["integration"] = r.cpu_time
t = T()
from flexbeam.io import write_result
write_result(r, sys.argv[1])
out["write CSV + meta"] = T() - t
print(json.dumps(out))
'''
PHASES = PHASES_NUMBA  # the name of earlier versions

#: the phases of the CLI run on the C backend (the model's library is cached: loaded with ctypes)
PHASES_C = r'''
import json, sys, time
T = time.process_time
out = {}
t = T()
import numpy, scipy.integrate
out["numpy + scipy.integrate"] = T() - t; t = T()
import flexbeam, flexbeam.cli, flexbeam.io
out["import flexbeam (CLI modules)"] = T() - t; t = T()
from flexbeam.scenes import builtin_scene
from flexbeam.runtime.model import load_model
from flexbeam.runtime import fast
sc = builtin_scene("transport"{params})
m = load_model("Sz", n_bending=4)
out["scene and model (modal integrals)"] = T() - t; t = T()
from flexbeam.runtime import cbackend
cbackend.library(m.module.__name__)
out["C: load of the cached library (ctypes)"] = T() - t; t = T()
LD = fast.loads(sc, m)
out["loads as data"] = T() - t; t = T()
r = flexbeam.simulate(sc, m, rtol=1e-8, atol=1e-8, backend="c")
out["simulate (integration {integ:.3f} s)"] = T() - t
out["integration"] = r.cpu_time
t = T()
from flexbeam.io import write_result
write_result(r, sys.argv[1])
out["write CSV + meta"] = T() - t
print(json.dumps(out))
'''


def _child_cpu(cmd, env=None) -> float:
    """CPU seconds (user + system) of a child process run to completion."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:4])} ... failed ({p.returncode}): {p.stderr[-800:]}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _params(cfg) -> str:
    return "".join(f", {k}={v!r}" for k, v in cfg.transport_target)


def run(ctx: Context) -> dict:
    from flexbeam.bench.common import run_sim
    from flexbeam.bench.baselines import SZ

    cfg, log = ctx.cfg, ctx.log
    params = _params(cfg)
    from flexbeam.bench.common import warm_env

    env = warm_env()
    env["FLEXBEAM_BACKEND"] = cfg.backend  # the CLI's backend 'auto' is then ours
    with tempfile.TemporaryDirectory(prefix="flexbeam-fixed-") as tmp:
        csv = os.path.join(tmp, "run.csv")
        cli = [sys.executable, "-m", "flexbeam.cli"] + CLI_ARGS + ["--out", csv, "--no-progress"]
        for k, v in cfg.transport_target:  # shortened scene (tiny mode only)
            cli += ["--set", f"{k}={v}"]
        # warm the caches (compiled driver, pyc files) outside the timing
        _child_cpu(cli, env)
        base, ours, hand, hand_imp = [], [], [], []
        for i in range(max(1, cfg.fixed_cli_repeats)):
            base.append(_child_cpu([sys.executable, "-c", BASE], env))
            ours.append(_child_cpu(cli, env))
            hand_imp.append(_child_cpu([sys.executable, "-c", HAND_IMPORTS], env))
            hand.append(_child_cpu([sys.executable, "-c", HAND.format(params=params)], env))
            log("fixed cost", f"CLI run {i + 1}: {ours[-1]:.2f} s CPU (start-up {base[-1]:.2f} s); "
                              f"hand-written script {hand[-1]:.2f} s (its imports {hand_imp[-1]:.2f} s)")
        script = os.path.join(tmp, "phases.py")
        with open(script, "w") as fh:
            phases_src = {"numba": PHASES_NUMBA, "c": PHASES_C}.get(cfg.backend)
            fh.write((phases_src or "").replace("{params}", params))
        if phases_src:
            p = subprocess.run([sys.executable, script, csv], capture_output=True, text=True, env=env)
            phases = json.loads(p.stdout) if p.returncode == 0 else {"error": p.stderr[-800:]}
        else:  # the NumPy backend (tiny runs): no compiled phases to measure
            phases = {}
    integ = phases.pop("integration", None)
    phases = {k.replace("{integ:.3f}", f"{integ:.3f}" if integ is not None else "?"): v for k, v in phases.items()}
    out = dict(cli=" ".join(["flexbeam"] + CLI_ARGS), base_cpu_s=median(base), base_runs=base,
               cli_cpu_s=median(ours), cli_runs=ours, hand_cpu_s=median(hand), hand_runs=hand,
               hand_imports_cpu_s=median(hand_imp), hand_imports_runs=hand_imp, phases=phases,
               phases_integration_s=integ, backend=cfg.backend)
    out["cli_beyond_start_s"] = out["cli_cpu_s"] - out["base_cpu_s"]
    out["hand_beyond_imports_s"] = out["hand_cpu_s"] - out["hand_imports_cpu_s"]
    out["ratio_e2e"] = out["hand_beyond_imports_s"] / max(out["cli_beyond_start_s"], 1e-9)
    out["pass_e2e"] = out["ratio_e2e"] >= 30.0
    out["pass_fixed"] = out["cli_beyond_start_s"] <= 0.15
    # in one process: the same scene and model again
    scene = ctx.scene(next((s for s in cfg.scenes if s.name == "transport" and tuple(s.params) == tuple(cfg.transport_target)),
                           None) or _transport_spec(cfg))
    rows = []
    for i in range(max(2, cfg.fixed_inproc_repeats + 1)):
        c0 = time.process_time()
        r = run_sim(scene, SZ, 4, 0, rtol=1e-8, method=None, backend=cfg.backend)
        total = time.process_time() - c0
        rows.append(dict(run=i + 1, total_s=total, integration_s=r.cpu_time, ratio=total / max(r.cpu_time, 1e-9),
                         backend=r.backend))
    later = rows[1:]
    out["inproc"] = rows
    out["inproc_ratio"] = median([r["ratio"] for r in later])
    out["pass_inproc"] = out["inproc_ratio"] <= 1.3
    log("fixed cost", f"CLI {out['cli_beyond_start_s']:.3f} s beyond start-up, hand-written "
                      f"{out['hand_beyond_imports_s']:.2f} s beyond its imports: {out['ratio_e2e']:.1f}x; "
                      f"in one process later runs {out['inproc_ratio']:.2f}x their integration")
    return out


def _transport_spec(cfg):
    from flexbeam.bench.common import SceneSpec

    return SceneSpec("transport", "transport", tuple(cfg.transport_target), "transport")
