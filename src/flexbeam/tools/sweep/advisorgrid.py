"""The advisor over a sweep's grid (``flexbeam sweep ... --check-advisor``).

Part of :mod:`flexbeam.tools.sweep` (its docstring describes the sweep).
"""

from __future__ import annotations

import csv
import hashlib
import io as _io
import json
import os
from pathlib import Path
from typing import Any

from flexbeam.errors import OptionError

from flexbeam.tools.sweep.spec import SweepSpec, require_dask
from flexbeam.tools.sweep.planning import plan
from flexbeam.tools.sweep.client import _fmt_value, _json_dump, _open_client

# ============================================================================================
# the advisor over a sweep's grid (flexbeam sweep ... --check-advisor)
# ============================================================================================
ADVISOR_COLUMNS = ("advice", "effects", "n_axial", "n_bending", "output_foreshortening", "method",
                   "tolerance", "predicted_error", "actual_error", "within", "peak_deflection",
                   "advice_cpu", "advised_cpu", "reference_cpu", "cpu_ratio", "advised_status",
                   "reference_status", "message")


def _advisor_task(label: str, scene: Any, tol_rel: float | None, tol_abs: float | None) -> dict:
    """Worker side: flexbeam.tools.advisor_check.run_case at one grid point (advice, the advised run,
    the advisor's reference run F with converged modes, the distance of their tracked points)."""
    from flexbeam.tools.advisor import TOL_ABS, TOL_REL
    from flexbeam.tools.advisor_check import run_case

    try:
        row = run_case(label, scene, TOL_REL if tol_rel is None else tol_rel,
                       TOL_ABS if tol_abs is None else tol_abs)
        row["message"] = ""
    except Exception as exc:  # recorded, the check goes on
        row = {"case": label, "advised_status": "error", "message": f"{type(exc).__name__}: {exc}"}
    return row


def check_advisor(spec: SweepSpec, out: str | os.PathLike, *, workers: int | None = None,
                  scheduler: str | None = None, client=None, tol_rel: float | None = None,
                  tol_abs: float | None = None) -> tuple[Path, list[dict]]:
    """Run the advisor at every grid point of a sweep and check its advice against the advisor's
    own reference (F with converged modes; ``flexbeam.tools.advisor_check.run_case``).

    Writes ``out/advisor.csv`` (``advisor_rel<tol_rel>_abs<tol_abs>.csv`` for other tolerances
    than the advisor's defaults; one row per grid point: the grid values, the advice, predicted
    and actual error, tolerance, whether the actual error is within it, CPU times) and a record
    per point under ``out/advisor/`` (a restarted check runs only the missing points).
    """
    require_dask()
    try:
        from flexbeam.tools import advisor as _adv
    except ImportError:  # pragma: no cover
        raise OptionError("the advisor check needs flexbeam.tools.advisor") from None
    if not hasattr(_adv, "Advice"):
        raise OptionError("--check-advisor needs the advisor that returns an Advice (issue 10)")
    p = plan(spec, out)
    out = p.out
    (out / "advisor").mkdir(parents=True, exist_ok=True)
    tr = _adv.TOL_REL if tol_rel is None else tol_rel
    ta = _adv.TOL_ABS if tol_abs is None else tol_abs
    scenes = {}
    for r in p.runs:
        scenes.setdefault(r.point, r.task.scene)
    keys = {}
    for ip, scene in scenes.items():
        h = hashlib.sha256(json.dumps({"scene": scene.to_toml(), "tol_rel": tr, "tol_abs": ta,
                                       "reference": [_adv.REFERENCE_AXIAL, _adv.REFERENCE_BENDING]},
                                      sort_keys=True).encode()).hexdigest()[:16]
        keys[ip] = h
    rows: dict[int, dict] = {}
    for ip, h in keys.items():
        try:
            rows[ip] = json.loads((out / "advisor" / f"{h}.json").read_text(encoding="utf-8"))
        except (FileNotFoundError, ValueError):
            pass
    todo = [ip for ip in keys if ip not in rows]
    own = None
    try:
        if todo:
            if client is None:
                client, own = _open_client(workers, scheduler)
            dd = require_dask()
            futs = {client.submit(_advisor_task, f"point {ip}", scenes[ip], tr, ta, pure=False): ip
                    for ip in todo}
            for fut in dd.as_completed(futs):
                ip = futs[fut]
                try:
                    row = fut.result()
                except Exception as exc:
                    row = {"advised_status": "worker-died", "message": f"{type(exc).__name__}: {exc}"}
                rows[ip] = row
                _json_dump(out / "advisor" / f"{keys[ip]}.json", row)
    finally:
        if own is not None:
            client.close()
            own.close()
    table = []
    for ip in sorted(keys):
        row = {**p.points[ip], **{k: rows[ip].get(k) for k in ADVISOR_COLUMNS}}
        table.append(row)
    cols = [a.key for a in spec.grid] + list(ADVISOR_COLUMNS)
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in table:
        w.writerow([_fmt_value(row.get(c)) for c in cols])
    from flexbeam.io import atomic_write_text

    default = tr == _adv.TOL_REL and ta == _adv.TOL_ABS
    path = out / ("advisor.csv" if default else f"advisor_rel{tr:g}_abs{ta:g}.csv")
    atomic_write_text(path, buf.getvalue())
    return path, table
