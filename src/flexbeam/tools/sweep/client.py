"""The client side of a sweep: records, the results table, the Dask client, :func:`run_sweep`.

Part of :mod:`flexbeam.tools.sweep` (its docstring describes the sweep).
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from flexbeam.errors import FlexbeamError, OptionError

from flexbeam.tools.sweep.spec import SweepSpec, _EFFECTS, _STATUS_FINAL_ERRORS, require_dask
from flexbeam.tools.sweep.planning import Plan, plan
from flexbeam.tools.sweep.worker import _check_dir, _tracked, run_task

# ============================================================================================
# the client side
# ============================================================================================
@dataclass
class SweepSummary:
    """What :func:`run_sweep` did."""

    out: Path
    results: Path
    rows: list[dict]
    ran: int
    skipped: int
    counts: dict
    wall_s: float
    workers: int
    interrupted: bool = False


def _record_path(out: Path, run_id: str) -> Path:
    return out / "runs" / f"{run_id}.json"


def _write_record(out: Path, rec: Mapping) -> None:
    from flexbeam.io import _jsonable, atomic_write_text

    data = {k: v for k, v in rec.items() if not k.startswith("_")}
    atomic_write_text(_record_path(out, rec["run_id"]),
                      json.dumps(_jsonable(data), indent=1, allow_nan=False) + "\n")


def _read_record(out: Path, run_id: str) -> dict | None:
    p = _record_path(out, run_id)
    try:
        rec = json.loads(p.read_text(encoding="utf-8"))
    except (FileNotFoundError, ValueError, OSError):
        return None
    if not isinstance(rec, dict) or rec.get("run_id") != run_id:
        return None
    if rec.get("csv") and not (out / rec["csv"]).exists():
        return None  # the trajectory is gone: run again
    return rec


def _load_tracked(out: Path, rec: Mapping, point_names: Sequence[str]) -> dict | None:
    import numpy as np

    from flexbeam.io import read_csv

    if not rec.get("csv"):
        return None
    try:
        d = read_csv(out / rec["csv"])
    except FlexbeamError:
        return None
    pts = {n: np.column_stack([d[f"x{n}"], d[f"y{n}"]]) for n in point_names
           if f"x{n}" in d and f"y{n}" in d}
    return _tracked(d["t"], pts, d["theta"])


def _distance(a: Mapping, b: Mapping) -> dict:
    import numpy as np

    n = min(len(a["t"]), len(b["t"]))
    if n == 0:
        return {"ref_distance": None, "ref_theta_error": None, "ref_t": 0.0}
    if not np.allclose(a["t"][:n], b["t"][:n], rtol=0, atol=1e-9):
        raise RuntimeError("the run and its reference have different output times")
    d = 0.0
    for name, xy in a["points"].items():
        if name in b["points"]:
            diff = xy[:n] - b["points"][name][:n]
            dd = np.hypot(diff[:, 0], diff[:, 1])
            dd = dd[np.isfinite(dd)]
            if dd.size:
                d = max(d, float(dd.max()))
    th = np.abs(a["theta"][:n] - b["theta"][:n])
    th = th[np.isfinite(th)]
    return {"ref_distance": d, "ref_theta_error": float(th.max()) if th.size else None,
            "ref_t": float(a["t"][n - 1])}


def _fmt_value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return ";".join(_fmt_value(x) for x in v)
    return str(v)


def _columns(spec: SweepSpec) -> list[str]:
    cols = [a.key for a in spec.grid] + ["model", "effects", "n_axial", "n_bending", "rtol",
                                         "role", "status", "cpu_s", "nfev"]
    cols += [m for m in spec.metrics]
    if any(m.startswith("ref_") for m in spec.metrics):
        cols += ["ref_t"]
    cols += ["t_reached", "method", "backend", "wall_s", "compile_s", "message", "csv", "run_id"]
    return cols


def _rows(plan_: Plan, records: Mapping[str, dict], dists: Mapping[tuple, dict]) -> list[dict]:
    rows = []
    for r in plan_.runs:
        rec = records.get(r.task.run_id)
        row: dict[str, Any] = dict(r.values)
        row.update(model=r.task.label, effects=[e for e in _EFFECTS if e in r.task.effects],
                   n_axial=r.task.n_axial, n_bending=r.task.n_bending, rtol=r.rtol, role=r.role,
                   run_id=r.task.run_id)
        if rec is None:
            row["status"] = "missing"
        else:
            for k in ("status", "cpu_s", "nfev", "peak_deflection", "final_theta", "t_reached",
                      "method", "backend", "wall_s", "compile_s", "message"):
                row[k] = rec.get(k)
            row["csv"] = rec.get("csv")
            if r.ref_id is not None:
                row.update(dists.get((r.task.run_id, r.ref_id), {}))
        rows.append(row)
    return rows


def _write_results(plan_: Plan, rows: list[dict]) -> Path:
    from flexbeam.io import atomic_write_bytes, atomic_write_text

    cols = _columns(plan_.spec)
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in rows:
        w.writerow([_fmt_value(row.get(c)) for c in cols])
    path = plan_.out / "results.csv"
    atomic_write_text(path, buf.getvalue())
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return path
    data = {}
    for c in cols:
        vals = [row.get(c) for row in rows]
        vals = [";".join(map(str, v)) if isinstance(v, list) else v for v in vals]
        kinds = {type(v) for v in vals if v is not None}
        if kinds - {int, float, bool}:  # mixed or text: a text column
            vals = [None if v is None else _fmt_value(v) for v in vals]
        elif float in kinds:
            vals = [None if v is None else float(v) for v in vals]
        data[c] = vals
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(data), sink)
    atomic_write_bytes(plan_.out / "results.parquet", sink.getvalue().to_pybytes())
    return path


def read_results(path: str | os.PathLike) -> tuple[list[str], list[dict]]:
    """(columns, rows) of a results.csv; numbers as floats, empty cells as None."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.csv"
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise OptionError(f"{str(p)!r} not found: give the output directory of a flexbeam sweep"
                          ) from None
    reader = csv.reader(_io.StringIO(text))
    try:
        cols = next(reader)
    except StopIteration:
        raise OptionError(f"{str(p)!r} is empty") from None
    rows = []
    for line in reader:
        row = {}
        for c, v in zip(cols, line):
            if v == "":
                row[c] = None
                continue
            try:
                row[c] = float(v) if c not in ("model", "status", "role", "run_id", "csv",
                                               "method", "backend", "message", "effects") else v
            except ValueError:
                row[c] = v
        rows.append(row)
    return cols, rows


def _json_dump(path: Path, data: Mapping) -> None:
    from flexbeam.io import _jsonable, atomic_write_text

    atomic_write_text(path, json.dumps(_jsonable(data), indent=1, allow_nan=False) + "\n")


def _open_client(workers: int | None, scheduler: str | None):
    dd = require_dask()
    import dask

    if scheduler is not None:
        try:
            if os.path.isfile(scheduler):  # a scheduler file (dask scheduler --scheduler-file)
                client = dd.Client(scheduler_file=scheduler, timeout="10s")
            else:
                client = dd.Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise OptionError(f"--scheduler {scheduler!r}: cannot connect to a Dask scheduler "
                              f"there ({exc}); start one with 'dask scheduler' and workers with "
                              f"'dask worker {scheduler}'") from None
        return client, None
    n = workers if workers is not None else max(1, min(os.cpu_count() or 1, 4))
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}):
        cluster = dd.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                  dashboard_address=":0")
    return dd.Client(cluster), cluster


def run_sweep(spec: SweepSpec, out: str | os.PathLike, *, workers: int | None = None,
              scheduler: str | None = None, client=None, run_fn: Callable | None = None,
              retry_failed: bool = False, progress: Callable[[int, int], None] | None = None,
              results_every: float = 60.0) -> SweepSummary:
    """Run a sweep (see the module docstring) and write ``out/results.csv``.

    ``client``: an existing ``dask.distributed.Client`` (else a LocalCluster of ``workers``
    processes, or a connection to ``scheduler``); ``run_fn``: the task function (default
    :func:`run_task`; tests wrap it); ``retry_failed``: also rerun runs recorded as ``error`` or
    ``worker-died``; ``progress(done, total)``: called as runs finish.
    """
    require_dask()
    p = plan(spec, out)
    out = p.out
    (out / "runs").mkdir(parents=True, exist_ok=True)
    t_start = time.time()
    wall0 = time.perf_counter()
    record: dict[str, Any] = {"spec": spec.to_json(), "started": _iso(t_start), "finished": None,
                              "runs": len(p.tasks), "rows": len(p.runs)}
    try:  # earlier sessions of this directory (a resumed sweep keeps their record)
        old = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
        sessions = [x for x in old.get("sessions", []) if isinstance(x, dict)]
    except (FileNotFoundError, ValueError, AttributeError):
        sessions = []
    tasks = p.tasks
    records: dict[str, dict] = {}
    for rid in tasks:
        rec = _read_record(out, rid)
        if rec is not None and not (retry_failed and rec.get("status") in _STATUS_FINAL_ERRORS):
            records[rid] = rec
    todo = [rid for rid in tasks if rid not in records]
    skipped = len(tasks) - len(todo)
    # distances: (run, ref) pairs; cached in memory from the workers' results, else from the CSVs
    pairs = {(r.task.run_id, r.ref_id) for r in p.runs if r.ref_id is not None}
    dists: dict[tuple, dict] = {}
    for a, b in pairs:
        ra = records.get(a)
        if ra is not None and isinstance(ra.get("ref"), dict) and ra["ref"].get("run_id") == b \
                and b in records:
            dists[(a, b)] = {k: v for k, v in ra["ref"].items() if k != "run_id"}
    pending_pairs = {pr for pr in pairs if pr not in dists}
    involving: dict[str, set] = {}  # run id -> its pending pairs
    for pr in pending_pairs:
        for rid in set(pr):
            involving.setdefault(rid, set()).add(pr)
    tracked: dict[str, dict] = {}
    points_of = {rid: t.scene.point_names for rid, t in tasks.items()}

    def resolve(rid: str) -> None:
        """Compute the distances that involve a newly finished run."""
        for pr in list(involving.get(rid, ())):
            a, b = pr
            if a not in records or b not in records:
                continue
            pending_pairs.discard(pr)
            for x in set(pr):
                involving[x].discard(pr)
            ta = tracked.get(a) or _load_tracked(out, records[a], points_of[a])
            tb = tracked.get(b) or _load_tracked(out, records[b], points_of[b])
            if ta is None or tb is None:
                dists[pr] = {"ref_distance": None, "ref_theta_error": None, "ref_t": None}
            else:
                dists[pr] = _distance(ta, tb)
            recs = records[a]
            recs["ref"] = {"run_id": b, **dists[pr]}
            _write_record(out, recs)
        for key in [k for k in tracked if not involving.get(k)]:
            del tracked[key]

    for rid in list(records):
        resolve(rid)
    _json_dump(out / "sweep.json", record)
    fn = run_fn or run_task
    own = None
    interrupted = False
    n_workers = 0
    last_results = time.perf_counter()
    done = 0
    futures: dict = {}
    if progress is not None:
        progress(0, len(todo))
    try:
        if todo:
            if client is None:
                client, own = _open_client(workers, scheduler)
            dd = require_dask()
            try:
                client.wait_for_workers(1, timeout=120)
            except TimeoutError:
                raise OptionError(f"no Dask worker connected to the scheduler "
                                  f"{client.scheduler.address} within 120 s: start workers with "
                                  f"'dask worker {client.scheduler.address} --nthreads 1'") from None
            n_workers = len(client.nthreads())
            problems = [v for v in client.run(_check_dir, str((out / "runs").resolve())).values()
                        if v]
            if problems:
                raise OptionError(f"--out {str(out)!r}: the workers cannot write the runs: "
                                  f"{problems[0]}; give a directory on a file system the "
                                  "workers share (docs/sweeps.md)")
            futures.update({client.submit(fn, tasks[rid], pure=False): rid for rid in todo})
            for fut in dd.as_completed(futures):
                rid = futures[fut]
                try:
                    rec = fut.result()
                except Exception as exc:  # the worker died twice (KilledWorker) or similar
                    t = tasks[rid]
                    name = type(exc).__name__
                    rec = {"run_id": rid, "model": t.label, "n_axial": t.n_axial,
                           "n_bending": t.n_bending, "rtol": t.rtol, "csv": None,
                           "status": "worker-died" if name == "KilledWorker" else "error",
                           "message": f"{name}: {exc}"}
                trk = rec.pop("_tracked", None)
                if trk is not None and involving.get(rid):
                    tracked[rid] = trk
                records[rid] = rec
                _write_record(out, rec)
                resolve(rid)
                done += 1
                if done % 16 == 0:
                    n_workers = max(n_workers, len(client.nthreads()))
                if progress is not None:
                    progress(done, len(todo))
                if time.perf_counter() - last_results > results_every:
                    _write_results(p, _rows(p, records, dists))
                    last_results = time.perf_counter()
    except KeyboardInterrupt:
        interrupted = True
        try:
            client.cancel(list(futures))
        except Exception:  # pragma: no cover - the client may be gone already
            pass
    finally:
        if own is not None:
            try:
                client.close()
                own.close()
            except Exception:  # pragma: no cover - shutting down after an interrupt
                pass
    rows = _rows(p, records, dists)
    results = _write_results(p, rows)
    counts: dict[str, int] = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    wall = time.perf_counter() - wall0
    record.update(finished=None if interrupted else _iso(time.time()), wall_s=wall,
                  ran=done, skipped=skipped, workers=n_workers or workers,
                  scheduler=scheduler or ("local" if todo else None), counts=counts,
                  cpu_s_total=sum(float(r["cpu_s"]) for r in rows if r.get("cpu_s") is not None),
                  interrupted=interrupted)
    record["sessions"] = sessions + [{k: record[k] for k in (
        "started", "finished", "wall_s", "ran", "skipped", "workers", "scheduler", "interrupted")}]
    _json_dump(out / "sweep.json", record)
    summary = SweepSummary(out, results, rows, done, skipped, counts, wall, n_workers,
                           interrupted)
    if interrupted:
        raise SweepInterrupted(summary)
    return summary


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: the finished runs and results.csv are written (``.summary``)."""

    def __init__(self, summary: SweepSummary):
        super().__init__("sweep interrupted")
        self.summary = summary


def _iso(t: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))
