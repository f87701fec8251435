"""Derivation cost: ``python -m derive --out <tmpdir> --quiet`` timed in a subprocess, and the
operation counts (OPS) of the generated code per module, with the number of derived terms.

The derivation works on the modal matrices as symbols (Mφφ, G, ...), so its cost and the size
of the generated code do not depend on n_a or n_b: the same 64 modules serve any mode count.
"""

from __future__ import annotations

import filecmp
import importlib
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flexbeam.bench.common import median
from flexbeam.bench.context import Context

FUNCS = ("mass_matrix", "stiffness", "forces", "rhs", "residual_jacobians", "load_projection_body",
         "load_jacobian_body", "point_positions", "kinetic_energy", "potential_energy")


def repo_root() -> Path | None:
    """The source tree holding derive/ (the bench runs from a checkout)."""
    import flexbeam

    for p in [Path(flexbeam.__file__).resolve().parents[2], Path.cwd()]:
        if (p / "derive" / "__main__.py").exists() and (p / "generated").is_dir():
            return p
    return None


def time_derive(root: Path, runs: int, log) -> list[dict]:
    out = []
    env = dict(os.environ, PYTHONHASHSEED="0")
    for i in range(runs):
        with tempfile.TemporaryDirectory(prefix="flexbeam-derive-") as tmp:
            log("derivation", f"python -m derive --out {tmp} --quiet (run {i + 1}/{runs}) ...")
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            p = subprocess.run([sys.executable, "-m", "derive", "--out", tmp, "--quiet"], cwd=root, env=env,
                               capture_output=True, text=True)
            wall = time.perf_counter() - t0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            same = None
            if p.returncode == 0:
                files = sorted(q.name for q in Path(tmp).glob("*.py"))
                match, mismatch, errors = filecmp.cmpfiles(Path(tmp), root / "generated", files, shallow=False)
                same = not mismatch and not errors
            out.append(dict(run=i + 1, wall_s=wall, cpu_s=cpu, returncode=p.returncode, identical=same,
                            files=len(list(Path(tmp).glob("*.py"))), stderr=p.stderr[-400:]))
            log("derivation", f"run {i + 1}: wall {wall:.1f} s, cpu {cpu:.1f} s, rc {p.returncode}, "
                              f"identical to generated/: {same}")
    return out


def ops_table() -> list[dict]:
    import flexbeam_generated as gen

    try:
        terms = importlib.import_module("flexbeam_generated.terms").TERMS
    except ImportError:  # pragma: no cover
        terms = []
    presets = {v: k for k, v in gen.PRESETS.items()}
    rows = []
    for eff, name in gen.MODULES.items():
        mod = importlib.import_module(f"flexbeam_generated.{name}")
        ops = dict(getattr(mod, "OPS", {}))
        eq_terms = [t for t in terms if set(t[2]) <= set(eff) and t[0] in ("inertia", "strain", "load")]
        row = dict(module=name, effects=sorted(eff), n_effects=len(eff), preset=presets.get(frozenset(eff), ""),
                   n_terms=len(eq_terms), total_ops=sum(ops.values()))
        if frozenset(eff) == frozenset({"inertial", "centrifugal", "coriolis", "foreshortening", "rotary"}):
            row["preset"] = "F-ax"
        for f in FUNCS:
            row[f"ops_{f}"] = ops.get(f)
        rows.append(row)
    rows.sort(key=lambda r: (r["n_effects"], r["module"]))
    return rows


def run(ctx: Context) -> dict:
    cfg, log = ctx.cfg, ctx.log
    root = repo_root()
    runs = []
    if root is None:
        log("derivation", "derive/ not found next to the installed package: derivation timing skipped")
    elif cfg.derive_runs > 0:
        runs = time_derive(root, cfg.derive_runs, log)
    ok = [r for r in runs if r["returncode"] == 0]
    return {
        "runs": runs,
        "wall_median_s": median(r["wall_s"] for r in ok) if ok else None,
        "cpu_median_s": median(r["cpu_s"] for r in ok) if ok else None,
        "ops": ops_table(),
        "root": str(root) if root else None,
    }
