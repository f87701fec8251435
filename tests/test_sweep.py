"""flexbeam sweep: Dask execution, resume, failures, validation, the sweep file and the plot.

The sweeps here are tiny (2x2 grids, seconds of simulated time) and run on the NumPy backend
(conftest) with models whose default integrator is the explicit DOP853 (no axial dofs), except
the fidelity preset test, which runs the shipped file's five models on a 2x2 grid.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dask.distributed")

import cloudpickle  # noqa: E402  (installed with distributed)

import flexbeam  # noqa: E402
from flexbeam.tools import sweep as sw  # noqa: E402
from flexbeam.cli import main  # noqa: E402
from flexbeam.io import read_csv, write_result  # noqa: E402
from flexbeam.scenes import builtin_scene  # noqa: E402

# the run functions below are shipped to the worker processes by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])

FNA = "inertial,centrifugal,coriolis,foreshortening,rotary"  # F without axial dofs


@pytest.fixture(scope="module")
def client():
    import dask
    from dask.distributed import Client, LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                            "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _spec(**kw) -> sw.SweepSpec:
    base = dict(scene="spinup", models=sw.parse_models("Sz", [f"Fna={FNA}"]),
                grid=[sw.parse_grid("fac=0.8,1.2"), sw.parse_grid("T_e=4:8:2")],
                base_set={"t_end": 20.0}, backend="numpy")
    base.update(kw)
    spec = sw.SweepSpec(**base)
    if "reference" not in kw:
        spec.reference = sw.parse_reference("Fna", spec.models)
    return spec


def _records(out: Path) -> dict:
    return {p.stem: json.loads(p.read_text()) for p in (out / "runs").glob("*.json")
            if not p.name.endswith(".meta.json")}


# ============================================================================================
def test_two_workers_equal_runs_one_by_one(client, tmp_path):
    """A two-worker local-cluster sweep gives the trajectories of the same runs made one by one
    (identical CSV text), its metrics agree with independent computations, each worker builds
    each model once."""
    out = tmp_path / "sw"
    summary = sw.run_sweep(_spec(), out, client=client)
    assert summary.ran == 8 and summary.skipped == 0 and summary.counts == {"success": 8}
    cols, rows = sw.read_results(out)
    for c in ("fac", "T_e", "model", "n_axial", "n_bending", "status", "cpu_s", "nfev",
              "peak_deflection", "final_theta", "ref_distance", "csv"):
        assert c in cols
    assert len(rows) == 8
    alone = tmp_path / "alone"
    alone.mkdir()
    for row in rows:
        scene = builtin_scene("spinup", fac=row["fac"], T_e=row["T_e"], t_end=20.0)
        effects = None if row["model"] == "Sz" else FNA.split(",")
        res = flexbeam.simulate(scene, "Sz" if effects is None else None, effects=effects,
                                n_bending=4, backend="numpy")
        w = write_result(res, alone / f"{row['run_id']}.csv")
        assert (out / row["csv"]).read_text() == w.csv.read_text()  # identical trajectories
        assert row["nfev"] == res.nfev
        assert row["final_theta"] == res.nu[-1, 2]
        d = read_csv(out / row["csv"])
        if row["model"] == "Sz":
            # no axial dofs, no foreshortening: an end sits at r0 + A(±L/2, u2), so |u2| is its
            # distance from the frame's axis through the centroid
            th = d["theta"]
            u2 = [np.abs(-np.sin(th) * (d[f"x{e}"] - d["xc"]) + np.cos(th) * (d[f"y{e}"] - d["yc"]))
                  for e in ("l", "r")]
            assert row["peak_deflection"] == pytest.approx(max(u.max() for u in u2), rel=1e-9)
    # distance to the reference (Fna at the same point), from the CSVs
    by = {(r["fac"], r["T_e"], r["model"]): r for r in rows}
    for (fac, te, m), r in by.items():
        ref = read_csv(out / by[(fac, te, "Fna")]["csv"])
        run = read_csv(out / r["csv"])
        dist = max(np.hypot(run[f"x{p}"] - ref[f"x{p}"], run[f"y{p}"] - ref[f"y{p}"]).max()
                   for p in ("l", "m", "r"))
        assert r["ref_distance"] == pytest.approx(dist, rel=1e-12, abs=0)
    # the zero-order model fails above the critical rate, not below it
    assert by[(1.2, 8.0, "Sz")]["ref_distance"] > 10 * by[(0.8, 8.0, "Sz")]["ref_distance"]
    # both workers ran, and each built each model once (then reused it)
    recs = _records(out)
    workers = {r["worker"] for r in recs.values()}
    assert len(workers) == 2
    for wk in workers:
        for m in ("Sz", "Fna"):
            built = [r["model_reused"] for r in recs.values() if r["worker"] == wk
                     and r["model"] == m]
            assert built.count(False) <= 1 and built.count(True) == len(built) - built.count(False)


def test_resume_runs_only_what_is_missing(client, tmp_path):
    out = tmp_path / "sw"
    first = sw.run_sweep(_spec(grid=[sw.parse_grid("fac=0.8"), sw.parse_grid("T_e=4")]), out,
                         client=client)
    assert first.ran == 2
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    # interrupted: stop after the first finished run of the bigger sweep
    calls = []

    def stop(done, total):
        calls.append(done)
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(sw.SweepInterrupted) as exc:
        sw.run_sweep(_spec(), out, client=client, progress=stop)
    s = exc.value.summary
    assert s.skipped == 2 and s.ran == 1 and s.counts.get("missing") == 5
    _, rows = sw.read_results(out)
    assert sum(r["status"] == "missing" for r in rows) == 5  # results.csv written on interrupt
    again = sw.run_sweep(_spec(), out, client=client)
    assert again.skipped == 3 and again.ran == 5 and again.counts == {"success": 8}
    # the runs of the first sweep were not touched (their records only gained the distance)
    for name, t in before.items():
        if name.endswith(".csv") or name.endswith(".meta.json"):
            assert (out / "runs" / name).stat().st_mtime_ns == t
    # a lost record is run again, the rest is kept
    recs = sorted((out / "runs").glob("Sz-*.json"))
    victim = [p for p in recs if not p.name.endswith(".meta.json")][0]
    victim.unlink()
    third = sw.run_sweep(_spec(), out, client=client)
    assert third.ran == 1 and third.skipped == 7


def _raising(task):
    if task.scene.params["fac"] == 1.2 and task.label == "Sz":
        raise RuntimeError("boom in the task function")
    if task.scene.params["fac"] == 1.2 and task.label == "Fna":
        # an error inside the run itself (simulate rejects the tolerance)
        task = dataclasses.replace(task, rtol=-1.0)
    return sw.run_task(task)


def test_failed_and_diverged_runs_are_rows(client, tmp_path):
    out = tmp_path / "sw"
    spec = _spec(scene="freespin", grid=[sw.parse_grid("fac=0.8,1.2,3.0")],
                 base_set={"t_end": 5.0})
    summary = sw.run_sweep(spec, out, client=client, run_fn=_raising)
    _, rows = sw.read_results(out)
    by = {(r["fac"], r["model"]): r for r in rows}
    assert len(rows) == 6
    assert by[(1.2, "Sz")]["status"] == "error"
    assert "boom in the task function" in by[(1.2, "Sz")]["message"]
    assert by[(1.2, "Fna")]["status"] == "error" and "rtol" in by[(1.2, "Fna")]["message"]
    # zero-order model far above the critical rate: diverges (growth sqrt(fac^2-1) omega_1)
    assert by[(3.0, "Sz")]["status"] == "diverged"
    assert by[(3.0, "Sz")]["csv"].endswith(".partial.csv")
    assert by[(3.0, "Sz")]["t_reached"] < 5.0
    assert by[(3.0, "Fna")]["status"] == by[(0.8, "Sz")]["status"] == "success"
    assert summary.counts == {"success": 3, "error": 2, "diverged": 1}
    # an error is final on resume unless asked
    assert sw.run_sweep(spec, out, client=client, run_fn=_raising).ran == 0
    assert sw.run_sweep(spec, out, client=client, retry_failed=True).ran == 2


def _dies(task):
    """Kill the worker process: the first attempt of the 'once' run, every attempt of 'always'."""
    marker = Path(task.csv).parent.parent / f"attempts-{task.scene.params['fac']}"
    with open(marker, "a") as fh:
        fh.write("x")
    n = len(marker.read_text())
    if task.label == "Sz" and (task.scene.params["fac"] == 1.2 or n == 1):
        os._exit(3)
    return sw.run_task(task)


def test_dead_worker_retried_once(tmp_path):
    """A worker that dies has its run retried once: a run killing its worker on the first
    attempt succeeds on the second; one killing it every time is recorded after two attempts
    (separate sweeps, so that no other run shares a dying worker)."""
    for fac, status, attempts in ((0.8, "success", "xx"), (1.2, "worker-died", "xx")):
        out = tmp_path / f"sw{fac}"
        spec = _spec(models=sw.parse_models("Sz"), grid=[sw.parse_grid(f"fac={fac}")],
                     base_set={"t_end": 2.0}, reference=None)
        summary = sw.run_sweep(spec, out, workers=2, run_fn=_dies)
        _, (row,) = sw.read_results(out)
        assert row["status"] == status, row
        assert (out / f"attempts-{fac}").read_text() == attempts  # two attempts, not more
        assert summary.counts == {status: 1}
    assert "KilledWorker" in row["message"]


# ============================================================================================
@pytest.mark.parametrize("grid, named", [
    (["fcc=1,2"], "fcc"),                 # not a parameter of the scene
    (["fac=0.8,abc"], "fac=abc"),         # not a number
    (["T_e=20,0"], "T_e=0"),              # not allowed (> 0)
    (["fac=0.8", "perturbation=0,500"], "perturbation=500"),  # beyond L/2
    (["fac=1:2"], "fac=1:2"),             # a bad range
    (["fac=0.8,0.8"], "fac"),             # a value twice
])
def test_bad_grid_rejected_before_running(tmp_path, capsys, grid, named):
    out = tmp_path / "sw"
    argv = ["sweep", "spinup", "--model", "Sz", "--out", str(out)]
    for g in grid:
        argv += ["--grid", g]
    assert main(argv) == 2
    msg = capsys.readouterr().err
    assert msg.startswith("flexbeam: error: --grid ") and named in msg, msg
    assert "Traceback" not in msg
    assert not out.exists()  # nothing ran, nothing written


def test_bad_combination_and_options(tmp_path, capsys):
    out = tmp_path / "sw"
    # tau must be <= T_e: each value is fine alone, one combination is not
    assert main(["sweep", "transport", "--model", "Sz", "--grid", "T_e=5,200",
                 "--grid", "tau=2,10", "--out", str(out)]) == 2
    msg = capsys.readouterr().err
    assert "--grid tau=10 (with T_e=5)" in msg and "smoothing time" in msg
    for argv, text in [
        (["--model", "Sx"], "unknown model 'Sx'"),
        (["--model", "Sz", "--n-bending", "4,x"], "--n-bending 'x'"),
        (["--model", "Sz", "--effects", "bad=inertial,foo"], "unknown effect 'foo'"),
        (["--model", "Sz", "--rtol", "0"], "--rtol"),
        (["--model", "Sz", "--grid", "fac=1", "--set", "fac=2"], "either swept or set"),
        (["--model", "Sz", "--metrics", "peak"], "unknown metric"),
    ]:
        assert main(["sweep", "spinup", *argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert text in err, (argv, err)
    assert not out.exists()


def test_without_dask_says_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails
    assert main(["sweep", "spinup", "--model", "Sz", "--grid", "fac=0.8",
                 "--out", str(tmp_path / "sw")]) == 2
    msg = capsys.readouterr().err
    assert "pip install 'flexbeam[distributed]'" in msg and "Traceback" not in msg


# ============================================================================================
def test_fidelity_preset_file():
    spec = sw.load_sweep_file(sw.preset_path("fidelity"))
    assert [m.label for m in spec.models] == ["Un", "Z", "Sz", "F-noaxial", "F"]
    assert "axial" not in spec.models[3].effects and "foreshortening" in spec.models[3].effects
    fac, te = spec.grid
    assert fac.key == "fac" and len(fac.values) == 15
    assert fac.values[0] == pytest.approx(0.1) and fac.values[-1] == pytest.approx(1.5)
    assert te.key == "T_e" and min(te.values) == 5.0 and max(te.values) == 100.0
    assert spec.reference.model.label == "F"
    assert {(m["fac"], m["T_e"]) for m in spec.marks} == {(0.8, 20.0), (1.2, 20.0)}
    assert spec.base_set["t_end"] > max(te.values)
    with pytest.raises(flexbeam.OptionError, match="unknown preset"):
        sw.preset_path("fidelty")


def test_fidelity_preset_tiny_and_plot(tmp_path, capsys):
    """The shipped fidelity sweep on a 2x2 grid through the CLI, then its figure."""
    out = tmp_path / "fid"
    rc = main(["sweep", "--preset", "fidelity", "--grid", "fac=0.5,1.3", "--grid", "T_e=4,8",
               "--set", "t_end=10", "--workers", "2", "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "20 rows (20 success)" in err
    _, rows = sw.read_results(out)
    by = {(r["fac"], r["T_e"], r["model"]): r for r in rows}
    assert all(by[(f, t, "F")]["ref_distance"] == 0.0 for f in (0.5, 1.3) for t in (4.0, 8.0))
    # the zero-order models leave F above the critical rate; F without axial dofs stays close
    for m in ("Z", "Sz"):
        assert by[(1.3, 4.0, m)]["ref_distance"] > 10 * by[(0.5, 4.0, m)]["ref_distance"]
        assert by[(1.3, 4.0, m)]["ref_distance"] > 10 * by[(1.3, 4.0, "F-noaxial")]["ref_distance"]
    info = json.loads((out / "sweep.json").read_text())
    assert info["finished"] and info["counts"] == {"success": 20} and info["wall_s"] > 0
    assert main(["plot-sweep", str(out), "--summary"]) == 0
    table = capsys.readouterr().out
    sz = [r["ref_distance"] for r in rows if r["model"] == "Sz"]
    line = next(ln for ln in table.splitlines() if ln.startswith("| Sz |"))
    assert line.split("|")[2].strip() == f"{np.median(sz):.3g}"
    assert line.split("|")[3].strip() == f"{max(sz):.3g}"
    png = out / "sweep.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000
    # resume: the same command runs nothing
    assert main(["sweep", "--preset", "fidelity", "--grid", "fac=0.5,1.3", "--grid", "T_e=4,8",
                 "--set", "t_end=10", "--workers", "2", "--no-progress", "--out", str(out)]) == 0
    assert "ran 0, 20 already done" in capsys.readouterr().err


def test_user_sweep_file(tmp_path):
    """A user sweep file: named effect sets, a list and a range, a quoted --set key."""
    f = tmp_path / "my.toml"
    f.write_text('scene = "endpulse"\nmodels = ["Un", "Sz", "stiff"]\nn_bending = [2, 4]\n'
                 'reference = "Sz:n_bending=6"\n[effects]\nstiff = "' + FNA + '"\n'
                 '[set]\nt_end = 5.0\n[grid]\nforce = [25.0, 50.0]\n'
                 '"beam.mass" = {start = 500, stop = 700, num = 3}\n')
    spec = sw.load_sweep_file(f)
    p = sw.plan(spec, tmp_path / "out")
    assert [a.key for a in spec.grid] == ["force", "beam.mass"]
    assert len(p.points) == 6
    runs = [r for r in p.runs if r.role == "run"]
    refs = [r for r in p.runs if r.role == "reference"]
    assert len(runs) == 6 * 3 * 2 and len(refs) == 6  # one Sz n_b = 6 reference per point
    assert all(r.task.n_bending == 6 and r.task.label == "Sz" for r in refs)
    assert {r.task.scene.beam.mass for r in runs} == {500.0, 600.0, 700.0}
    with pytest.raises(flexbeam.OptionError, match="unknown key 'modles'"):
        f2 = tmp_path / "bad.toml"
        f2.write_text('scene = "endpulse"\nmodles = ["Un"]\n')
        sw.load_sweep_file(f2)


def test_external_scheduler(tmp_path, capsys):
    """--scheduler: a sweep on a running Dask scheduler and worker (started here as the
    docs/sweeps.md steps do), given by its scheduler file, then by its address."""
    import subprocess
    import time

    sfile = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--scheduler-file",
                               str(sfile), "--port", "0", "--dashboard-address", ":0"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(600):
            if sfile.exists() and sfile.stat().st_size:
                break
            time.sleep(0.1)
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                       "--scheduler-file", str(sfile), "--nthreads", "1",
                                       "--nworkers", "2"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "sw"
        args = ["sweep", "endpulse", "--model", "Sz", "--grid", "force=25,50", "--set",
                "t_end=3", "--backend", "numpy", "--no-progress", "--out", str(out)]
        assert main(args + ["--scheduler", str(sfile)]) == 0, capsys.readouterr().err
        _, rows = sw.read_results(out)
        assert [r["status"] for r in rows] == ["success", "success"]
        info = json.loads((out / "sweep.json").read_text())
        assert info["scheduler"] == str(sfile) and info["workers"] >= 1
        # by address; a resumed sweep on another cluster skips what is there
        address = json.loads(sfile.read_text())["address"]
        assert main(args[:5] + ["force=25,50,75"] + args[6:] + ["--scheduler", address]) == 0
        assert "ran 1, 2 already done" in capsys.readouterr().err
        # a scheduler that is not there: a clear error, no traceback
        assert main(args + ["--scheduler", "tcp://127.0.0.1:9"]) == 0  # nothing to run: no connect
        assert main(args[:5] + ["force=10"] + args[6:] + ["--scheduler", "tcp://127.0.0.1:9"]) == 2
        assert "cannot connect to a Dask scheduler" in capsys.readouterr().err
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_docs_sweep_file(tmp_path):
    """The sweep file of docs/sweeps.md loads and plans (and its options mean what it says)."""
    import re

    doc = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n(.*?)```", doc, re.S).group(1)
    f = tmp_path / "docs_sweep.toml"
    f.write_text(block)
    spec = sw.load_sweep_file(f)
    assert [m.label for m in spec.models] == ["Sz", "Fna"] and spec.n_bending == (2, 4)
    assert spec.reference.model.label == "Fna" and spec.reference.n_bending == 6
    assert spec.metrics == ("peak_deflection", "ref_distance")
    p = sw.plan(spec, tmp_path / "out")
    assert len(p.points) == 6 and len(p.tasks) == 6 * (2 * 2 + 1)
    assert spec.marks[0]["beam.mass"] == 600.0


def test_check_advisor_over_a_grid(tmp_path):
    """--check-advisor's table holds, per grid point, what flexbeam.tools.advisor_check.run_case gives
    for that point's scene (advice, predicted and actual error, tolerance); plot-sweep draws it."""
    from flexbeam.tools.advisor_check import run_case

    spec = _spec(grid=[sw.parse_grid("fac=0.5,1.3"), sw.parse_grid("T_e=4")],
                 base_set={"t_end": 6.0})
    out = tmp_path / "sw"
    sw.run_sweep(spec, out, workers=2)
    path, table = sw.check_advisor(spec, out, workers=2)
    assert path == out / "advisor.csv" and len(table) == 2
    direct = run_case("x", builtin_scene("spinup", fac=1.3, T_e=4.0, t_end=6.0))
    row = next(r for r in table if r["fac"] == 1.3)
    for k in ("advice", "n_axial", "n_bending", "within"):
        assert row[k] == direct[k], k
    # the reference here is integrated by Radau (NumPy backend) whose LU goes through BLAS/LAPACK:
    # Dask workers run them single-threaded (OMP_NUM_THREADS=1), this process may not, so the
    # last bits differ
    for k in ("tolerance", "predicted_error", "actual_error"):
        assert row[k] == pytest.approx(direct[k], rel=1e-6), k
    _, again = sw.check_advisor(spec, out, workers=2)  # resumed: from the records
    assert again == table
    assert main(["plot-sweep", str(out)]) == 0
    assert (out / "sweep_advisor.png").stat().st_size > 10000


def test_parquet_beside_the_csv(client, tmp_path):
    """With pyarrow installed, results.parquet holds the same table as results.csv."""
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "sw"
    sw.run_sweep(_spec(grid=[sw.parse_grid("fac=0.8,1.2")], base_set={"t_end": 2.0}), out,
                 client=client)
    cols, rows = sw.read_results(out)
    table = pq.read_table(out / "results.parquet").to_pydict()
    assert list(table) == cols
    for i, row in enumerate(rows):
        for c in ("fac", "model", "status", "cpu_s", "nfev", "ref_distance", "csv"):
            assert table[c][i] == row[c], c


# ============================================================================================
# every structure: hub scenes and members (issue 24 §3)
# ============================================================================================
BUS = """
name = "bus"
t_end = 1.5
dt_out = 0.05
[hub]
mass = 50.0
inertia = 20.0
torque = {kind = "constant", value = 5.0}
[[appendage]]
label = "a"
[[appendage]]
label = "b"
angle = 3.141592653589793
[[mass]]
appendage = "a"
x = 10.0
mass = 1.0
"""

TRUSS = """
name = "truss"
t_end = 1.5
dt_out = 0.05
[beam]
length = 20.0
mass = 24.0
area = 4e-4
inertia = 2e-7
youngs_modulus = 7e10
[[mass]]
x = 0.0
mass = 50.0
inertia = 20.0
[[load]]
type = "point_moment"
x = 0.0
moment = {kind = "constant", value = 5.0}
"""


@pytest.mark.parametrize("text, grid", [
    (BUS, ["hub.mass=50,100", "appendage[1].damping=0,0.01", "mass[1].mass=1,3"]),
    (TRUSS, ["mass[1].mass=50,100", "beam.damping=0,0.01"]),
])
def test_sweep_on_a_hub_and_on_a_member_equals_the_runs_one_by_one(client, tmp_path, text, grid):
    """Grid keys of the bus, the appendages, the lumped bodies and the damping: every row's metrics are
    those of flexbeam.simulate on the same scene (built with the same --set), and they vary with the grid."""
    from flexbeam.scenes import load_scene

    p = tmp_path / "scene.toml"
    p.write_text(text)
    spec = sw.SweepSpec(scene=str(p), models=sw.parse_models("Sz", []), grid=[sw.parse_grid(g) for g in grid],
                        backend="numpy")
    out = tmp_path / "out"
    summary = sw.run_sweep(spec, out, client=client)
    _, rows = sw.read_results(out)
    assert len(rows) == 2 ** len(grid) and all(r["status"] == "success" for r in rows), rows
    peaks = []
    for r in rows[:3]:
        values = {a.key: r[a.key] for a in spec.grid}
        sc = load_scene(str(p), values)
        res = flexbeam.simulate(sc, "Sz", backend="numpy")
        if hasattr(sc, "appendages"):
            peak = float(np.max(np.abs(res.tips[:, :, 1])))
        else:
            m = res.model
            tip = m.points([-10.0, 10.0]).phi
            peak = float(np.max(np.abs(res.nu[:, 3 + m.n_axial:] @ tip.T)))
        assert abs(r["peak_deflection"] - peak) <= 1e-9 * peak, (r, peak)
        assert abs(r["final_theta"] - res.nu[-1, 2]) <= 1e-9 * abs(res.nu[-1, 2])
        peaks.append(peak)
    assert len({round(v, 12) for v in peaks}) > 1  # the grid changes the structure
    assert summary.ran == len(rows)


WHEEL = """
name = "wheel"
t_end = 2.0
dt_out = 0.05
[[load]]
type = "point_moment"
x = 30.0
moment = {kind = "cosine_torque", amplitude = 2.0e4, T_e = 2.0}
"""


def test_sweep_on_the_load_adapted_basis(client, tmp_path):
    """`basis = "load-adapted"`: every run uses the scene's point-moment shapes (its peak deflection is
    flexbeam.simulate's with basis='load-adapted', not the free-free one's)."""
    from flexbeam.scenes import load_scene

    p = tmp_path / "wheel.toml"
    p.write_text(WHEEL)
    rows = {}
    for basis in ("free-free", "load-adapted"):
        spec = sw.SweepSpec(scene=str(p), models=sw.parse_models("Sz", []), grid=[sw.parse_grid("t_end=1.5,2")],
                            backend="numpy", basis=basis)
        out = tmp_path / basis
        sw.run_sweep(spec, out, client=client)
        _, rows[basis] = sw.read_results(out)
    for basis, rr in rows.items():
        r = rr[1]
        res = flexbeam.simulate(load_scene(str(p), {"t_end": r["t_end"]}), "Sz", backend="numpy", basis=basis)
        m = res.model
        tip = m.points([-100.0, 100.0]).phi
        peak = float(np.max(np.abs(res.nu[:, 3:] @ tip.T)))
        assert abs(r["peak_deflection"] - peak) <= 1e-9 * peak, (basis, r["peak_deflection"], peak)
    a, b = rows["free-free"][1]["peak_deflection"], rows["load-adapted"][1]["peak_deflection"]
    assert abs(a - b) > 1e-3 * b  # the basis matters for a wheel
