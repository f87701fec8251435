"""Throughput of parameter sweeps: ``python -m flexbeam.bench.sweep_throughput [--runs N]``.

The same N runs (scene ``spinup`` with the Sz model, n_b = 4, t_end = 60 s, the final spin rate
``fac`` on N evenly spaced values from 0.2 to 1.4, default backend) made four ways:

* ``cli``: ``flexbeam simulate`` once per point (a new process each: imports, kernel load from
  the disk cache, the run, the files);
* ``one-process``: one Python process that builds the model once and calls
  ``flexbeam.simulate(scene, model=<Model>)`` and ``flexbeam.io.write_result`` per point;
* ``sweep-1`` / ``sweep-2``: ``flexbeam.tools.sweep.run_sweep`` on a local Dask cluster of 1 / 2
  worker processes (each run also writes its record; the distances to a reference are off).

Reported: wall time and runs/s of the whole job (for the sweeps including the start of the
cluster and the kernel load in each worker), and for the sweeps the steady rate between the first
and the last finished run.  The compiled kernels are warmed up (the C library built, or numba's
disk cache filled, for the default backend) before anything is timed.  Writes ``bench/data/sweep_throughput.csv`` and the Markdown fragment
``bench/SWEEP.md``.  The machine's other load is recorded (load average): on a shared machine the
ratios mean more than the seconds.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flexbeam.bench.common import machine_info, write_csv


def _points(n: int) -> list[float]:
    return [round(0.2 + 1.2 * i / max(n - 1, 1), 6) for i in range(n)]


def _cli(points, work: Path) -> float:
    t0 = time.perf_counter()
    for i, fac in enumerate(points):
        subprocess.run([sys.executable, "-m", "flexbeam.cli", "simulate", "spinup", "--model", "Sz",
                        "--n-bending", "4", "--set", f"fac={fac}", "--set", "t_end=60",
                        "--out", str(work / f"cli_{i}.csv"), "--no-progress", "-q"], check=True)
    return time.perf_counter() - t0


def _one_process(points, work: Path) -> float:
    import flexbeam
    from flexbeam.io import write_result
    from flexbeam.scenes import builtin_scene

    t0 = time.perf_counter()
    model = flexbeam.load_model("Sz", n_bending=4)
    for i, fac in enumerate(points):
        res = flexbeam.simulate(builtin_scene("spinup", fac=fac, t_end=60.0), model)
        write_result(res, work / f"one_{i}.csv")
    return time.perf_counter() - t0


def _sweep(points, work: Path, workers: int) -> tuple[float, float]:
    from flexbeam.tools import sweep as sw
    spec = sw.SweepSpec(scene="spinup", models=sw.parse_models("Sz"),
                        grid=[sw.parse_grid("fac=" + ",".join(repr(p) for p in points))],
                        base_set={"t_end": 60.0}, reference=None,
                        metrics=("peak_deflection", "final_theta"))
    stamps: list[float] = []
    t0 = time.perf_counter()
    sw.run_sweep(spec, work / f"sweep{workers}", workers=workers,
                 progress=lambda done, total: stamps.append(time.perf_counter()))
    wall = time.perf_counter() - t0
    done = stamps[1:]  # the first call is progress(0, total)
    steady = (len(done) - 1) / (done[-1] - done[0]) if len(done) > 2 and done[-1] > done[0] else float("nan")
    return wall, steady


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.bench.sweep_throughput",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=120, help="runs per way (default 120)")
    ap.add_argument("--cli-runs", type=int, default=8, help="runs of the once-per-point CLI way "
                    "(default 8: each costs a process start)")
    ap.add_argument("--out", default="bench", help="folder of data/sweep_throughput.csv and SWEEP.md")
    a = ap.parse_args(argv)
    out = Path(a.out)
    points = _points(a.runs)
    work = Path(tempfile.mkdtemp(prefix="flexbeam-sweep-bench-"))
    info = machine_info()
    try:
        import flexbeam
        from flexbeam.scenes import builtin_scene

        warm = flexbeam.simulate(builtin_scene("spinup", t_end=1.0), "Sz", n_bending=4)
        backend = warm.backend
        rows = []
        wall = _cli(_points(a.cli_runs), work)
        rows.append(dict(way="cli", workers=1, runs=a.cli_runs, wall_s=wall, runs_per_s=a.cli_runs / wall,
                         steady_runs_per_s=None))
        wall = _one_process(points, work)
        rows.append(dict(way="one-process", workers=1, runs=len(points), wall_s=wall,
                         runs_per_s=len(points) / wall, steady_runs_per_s=None))
        for w in (1, 2):
            wall, steady = _sweep(points, work, w)
            rows.append(dict(way=f"sweep-{w}", workers=w, runs=len(points), wall_s=wall,
                             runs_per_s=len(points) / wall, steady_runs_per_s=steady))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load = os.getloadavg()
    for r in rows:
        r["backend"] = backend
    write_csv(out / "data" / "sweep_throughput.csv", rows,
              ["way", "workers", "runs", "wall_s", "runs_per_s", "steady_runs_per_s", "backend"])
    cli_rate = rows[0]["runs_per_s"]
    lines = [
        "## Sweep throughput (`python -m flexbeam.bench.sweep_throughput`)",
        "",
        f"The same runs made four ways: scene `spinup`, model Sz, n_b = 4, t_end = 60 s, `fac` from "
        f"0.2 to 1.4 ({len(points)} runs; {a.cli_runs} for the CLI), backend `{backend}`, kernels "
        + {"c": "already built (the model's C library cached on disk)", "numba": "already in numba's disk cache"}.get(
            backend, "(NumPy: nothing compiled)") + ". Wall times of the whole job; for the sweeps including the "
        "start of the local Dask cluster (and the kernel load in each worker), and the steady rate "
        "between the first and the last finished run. "
        f"Machine: {info.get('cpus')} cores, load average {info.get('loadavg_start', ('?',))[0]:.2f} "
        f"at the start and {load[0]:.2f} at the end (shared with other jobs: compare ratios).",
        "",
        "| way | workers | runs | wall [s] | runs/s | steady runs/s | vs CLI per point |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        steady = f"{r['steady_runs_per_s']:.1f}" if r["steady_runs_per_s"] is not None else "–"
        lines.append(f"| {r['way']} | {r['workers']} | {r['runs']} | {r['wall_s']:.1f} | "
                     f"{r['runs_per_s']:.2f} | {steady} | {r['runs_per_s'] / cli_rate:.1f}× |")
    lines += ["", "Data: [data/sweep_throughput.csv](data/sweep_throughput.csv).", ""]
    from flexbeam.io import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "SWEEP.md", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
