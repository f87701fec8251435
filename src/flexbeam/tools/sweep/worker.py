"""The worker side of a sweep: one run (:func:`run_task`), its model and metrics.

Part of :mod:`flexbeam.tools.sweep` (its docstring describes the sweep).
"""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping


from flexbeam.tools.sweep.spec import _EFFECTS

if TYPE_CHECKING:  # annotations only (the plan imports this module)
    import numpy as np

    from flexbeam.tools.sweep.planning import RunTask


# ============================================================================================
# the worker side
# ============================================================================================
_MODELS: dict = {}  # per worker process: (effects, n_axial, n_bending, structure) -> model


def _is_hub(scene) -> bool:
    return hasattr(scene, "appendages")


def _structure_key(scene) -> tuple:
    """What a model depends on besides its effects and mode counts: the beam (and member), or the hub
    and its appendages."""
    if _is_hub(scene):
        return ("hub", scene.hub, scene.appendages)
    return (scene.beam, getattr(scene, "member", None))


def _build_model(scene, effects, n_axial, n_bending, basis="free-free"):
    """The model of a run: flexbeam.load_model (a free beam or member, on the sweep's basis) or
    load_hub_model (a hub scene)."""
    if _is_hub(scene):
        from flexbeam.runtime.hub import load_hub_model

        return load_hub_model(scene, effects=effects, n_axial=n_axial, n_bending=n_bending,
                              basis=None if basis == "free-free" else basis)
    from flexbeam.runtime.model import load_model
    from flexbeam.runtime.options import scene_basis

    return load_model(effects=effects, n_axial=n_axial, n_bending=n_bending, beam=scene.beam,
                      member=getattr(scene, "member", None), basis=scene_basis(scene, basis))


def _run_metrics(scene, model, res):
    """(peak deflection samples (n_t, n_ends), tracked points {name: (n_t, 2)}) of a run: the beam's two
    ends, or each appendage's tip (transverse deflection in its mount frame; inertial positions)."""
    import numpy as np

    if _is_hub(scene):
        defl = np.abs(res.tips[:, :, 1]) if len(res.t) else np.zeros((0, len(model.appendages)))
        return defl, res.points
    tip = model.points([-0.5 * scene.beam.length, 0.5 * scene.beam.length]).phi
    eta = res.nu[:, 3 + model.n_axial:]
    defl = np.abs(eta @ tip.T) if eta.size and len(res.t) else np.zeros((0, 2))
    return defl, res.points


def _tracked(t, points: Mapping[str, np.ndarray], theta) -> dict:
    import numpy as np

    return {"t": np.asarray(t, float), "theta": np.asarray(theta, float),
            "points": {k: np.asarray(v, float) for k, v in points.items()}}


def run_task(task: RunTask) -> dict:
    """Run one task in a worker: simulate, write the trajectory, compute the run's own metrics.

    Never raises: an exception becomes ``status = "error"`` with its message.  Returns the
    record, plus the tracked points under ``"_tracked"`` (for the distances, not stored)."""
    import numpy as np

    import warnings as _w

    from flexbeam.io import write_result
    from flexbeam.runtime.simulate import simulate

    t0 = time.perf_counter()
    rec: dict[str, Any] = {"run_id": task.run_id, "model": task.label,
                           "effects": [e for e in _EFFECTS if e in task.effects],
                           "n_axial": task.n_axial, "n_bending": task.n_bending,
                           "rtol": task.rtol, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        scene = task.scene
        key = (task.effects, task.n_axial, task.n_bending, task.basis) + _structure_key(scene)
        model = _MODELS.get(key)
        rec["model_reused"] = model is not None
        if model is None:
            with _w.catch_warnings():
                _w.simplefilter("ignore")
                model = _build_model(scene, task.effects, task.n_axial if "axial" in task.effects else None,
                                     task.n_bending, task.basis)
            _MODELS[key] = model
        res = simulate(scene, model, method=task.method, rtol=task.rtol, atol=task.atol,
                       backend=task.backend, axial=task.axial)
        written = write_result(res, task.csv)
        csv_dir = Path(task.csv).parent.parent
        defl, tracked = _run_metrics(scene, model, res)
        finite = np.isfinite(defl).all(axis=1) if defl.size else np.zeros(0, bool)
        rec.update(
            status=res.status, message=res.message, cpu_s=float(res.cpu_time),
            compile_s=float(res.compile_time), nfev=int(res.nfev), nsteps=int(res.nsteps),
            method=res.method, backend=res.backend,
            t_reached=float(res.t[-1]) if len(res.t) else 0.0,
            peak_deflection=float(defl[finite].max()) if finite.any() else (
                0.0 if model.n_bending == 0 else None),
            final_theta=float(res.nu[-1, 2]) if len(res.t) else None,
            csv=os.path.relpath(written.csv, csv_dir),
            warnings=[m for _, m in res.warnings][:5])
        rec["_tracked"] = _tracked(res.t, tracked, res.nu[:, 2])
    except Exception as exc:  # recorded, the sweep goes on
        rec.update(status="error", message=f"{type(exc).__name__}: {exc}", csv=None)
    rec["wall_s"] = time.perf_counter() - t0
    return rec


def _check_dir(path: str) -> str | None:
    """Worker-side: None if ``path`` is a writable directory here, else the problem."""
    p = Path(path)
    if not p.is_dir():
        return f"{path!r} does not exist on worker {socket.gethostname()}"
    if not os.access(p, os.W_OK):
        return f"{path!r} is not writable on worker {socket.gethostname()}"
    return None
