"""The plan of a sweep: every run, validated before anything runs (:func:`plan`).

Part of :mod:`flexbeam.tools.sweep` (its docstring describes the sweep).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from flexbeam.errors import FlexbeamError, OptionError, SceneError

from flexbeam.tools.sweep.spec import ModelChoice, SweepSpec, _AXIAL, _BACKENDS, _metrics
from flexbeam.tools.sweep.worker import _build_model, _structure_key

# ============================================================================================
# the plan: every run, validated before anything runs
# ============================================================================================
@dataclass(frozen=True)
class RunTask:
    """One run, as shipped to a worker."""

    run_id: str
    scene: Any
    label: str
    effects: frozenset
    n_axial: int
    n_bending: int
    rtol: float | None
    atol: float | None
    method: str | None
    backend: str
    axial: str
    csv: str  #: absolute path of the trajectory CSV
    basis: str = "free-free"


@dataclass
class PlannedRun:
    task: RunTask
    point: int  #: grid point index
    values: dict  #: grid values of the point
    rtol: float | None
    role: str  #: "run" or "reference"
    ref_id: str | None  #: run id of the reference at this point (None: no reference)


@dataclass
class Plan:
    spec: SweepSpec
    out: Path
    points: list[dict]
    runs: list[PlannedRun]  #: rows of results.csv, in order (grid point, then model)

    @property
    def tasks(self) -> dict[str, RunTask]:
        """Unique tasks by run id (a reference identical to a model run is one task)."""
        out: dict[str, RunTask] = {}
        for r in self.runs:
            out.setdefault(r.task.run_id, r.task)
        return out


def _strip_set_prefix(msg: str) -> str:
    return re.sub(r"^--set [^:]*: ", "", msg)


def _scene_for(spec: SweepSpec, values: Mapping[str, Any], texts: Mapping[str, str]):
    from flexbeam.scenes import load_scene

    overrides = dict(spec.base_set)
    overrides.update(values)
    try:
        return load_scene(spec.scene, overrides)
    except SceneError as exc:
        msg = str(exc)
        path = getattr(exc, "path", None)
        named = [k for k in values if path and (k == path or path.startswith(k + ".")
                                                  or path.startswith(k + "["))]
        named = named or [k for k in values if re.search(rf"(?<![\w.\[]){re.escape(k)}(?![\w\]])", msg)]
        if not named and spec.grid:
            # load each grid key alone to find the one the scene rejects
            for k in values:
                try:
                    load_scene(spec.scene, {**spec.base_set, k: values[k]})
                except SceneError:
                    named = [k]
                    break
        if named:
            key = named[0]
            others = ", ".join(f"{k}={texts[k]}" for k in values if k != key)
            raise OptionError(f"--grid {key}={texts[key]}"
                              + (f" (with {others})" if others else "")
                              + f": {_strip_set_prefix(msg)}") from None
        raise


def _run_id(label: str, scene_toml: str, effects: frozenset, na: int, nb: int, rtol, atol,
            method, backend: str, axial: str, gen_hash: str, basis: str = "free-free") -> str:
    payload = json.dumps({"scene": scene_toml, "effects": sorted(effects), "n_axial": na,
                          "n_bending": nb, "rtol": rtol, "atol": atol, "method": method,
                          "backend": backend, "axial": axial, "generated": gen_hash,
                          **({"basis": basis} if basis != "free-free" else {})},
                         sort_keys=True)
    h = hashlib.sha256(payload.encode()).hexdigest()[:16]
    safe = re.sub(r"[^A-Za-z0-9_+-]", "", label)[:24] or "model"
    return f"{safe}-na{na}-nb{nb}-{h}"


def _gen_hash(effects: frozenset) -> str:
    import importlib

    import flexbeam_generated as gen

    mod = importlib.import_module("flexbeam_generated." + gen.MODULES[frozenset(effects)])
    return str(getattr(mod, "CONTENT_HASH", ""))


def plan(spec: SweepSpec, out: str | os.PathLike) -> Plan:
    """Validate a sweep and expand it into runs; raises OptionError (naming the grid key or the
    option) before anything runs."""
    from flexbeam.runtime.simulate import METHODS

    out = Path(out)
    if not spec.models:
        raise OptionError("give the models of the sweep: --model Sz,F and/or --effects "
                          "[NAME=]LIST")
    if spec.backend not in _BACKENDS:
        raise OptionError(f"backend {spec.backend!r}: choose one of {', '.join(_BACKENDS)}")
    if spec.axial not in _AXIAL:
        raise OptionError(f"axial {spec.axial!r}: choose one of {', '.join(_AXIAL)}")
    if spec.basis not in ("free-free", "load-adapted"):
        raise OptionError(f"basis {spec.basis!r}: choose 'free-free' or 'load-adapted'")
    if spec.method is not None and spec.method not in METHODS:
        raise OptionError(f"method {spec.method!r}: choose one of {', '.join(METHODS)}")
    if spec.backend == "numba":
        from flexbeam.runtime import fast
        if not fast.HAVE_NUMBA:
            raise OptionError("backend 'numba' needs numba: pip install 'flexbeam[fast]'")
    keys = [a.key for a in spec.grid]
    dup = [k for k in keys if keys.count(k) > 1]
    if dup:
        raise OptionError(f"--grid {dup[0]}: the key is given twice (give all its values in one "
                          "--grid)")
    clash = [k for k in keys if k in spec.base_set]
    if clash:
        raise OptionError(f"--grid {clash[0]} and --set {clash[0]}: a key is either swept or "
                          "set, not both")
    spec.metrics = _metrics(spec.metrics, "metrics")
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {str(out)!r} is not a directory: give the directory of the sweep")
    # each key alone first, so that a bad key or value is named even in a large grid
    from flexbeam.scenes import load_scene

    try:
        load_scene(spec.scene, dict(spec.base_set))
    except SceneError as exc:
        raise OptionError(f"the base scene {spec.scene!r}: {exc}") from None
    for a in spec.grid:
        for v, t in zip(a.values, a.texts):
            _scene_for(spec, {a.key: v}, {a.key: t})
    points, scenes = [], []
    for combo in itertools.product(*[list(zip(a.values, a.texts)) for a in spec.grid]):
        values = {a.key: vt[0] for a, vt in zip(spec.grid, combo)}
        texts = {a.key: vt[1] for a, vt in zip(spec.grid, combo)}
        scenes.append(_scene_for(spec, values, texts))
        points.append(values)
    # models and mode counts (load_model validates the counts; cheap)
    built: dict = {}

    def check_model(m: ModelChoice, na: int, nb: int, scene) -> None:
        key = (m.effects, na, nb, spec.basis) + _structure_key(scene)
        if key in built:
            return
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                _build_model(scene, m.effects, na if m.has_axial else None, nb, spec.basis)
            except FlexbeamError as exc:
                raise OptionError(f"model {m.label} with n_axial={na}, n_bending={nb}: {exc}") from None
        built[key] = True

    gen_hash = {m.effects: _gen_hash(m.effects) for m in spec.models}
    if spec.reference is not None:
        gen_hash[spec.reference.model.effects] = _gen_hash(spec.reference.model.effects)
    default_na = next((v for v in spec.n_axial if v is not None), 2)
    runs: list[PlannedRun] = []
    rundir = (out / "runs").resolve()

    ref_axial = "dynamic" if spec.axial in ("auto", "reduced") else spec.axial  # the reference: integrated

    def task_for(scene, toml, m: ModelChoice, na, nb, rtol, axial=spec.axial) -> RunTask:
        na = (na if na is not None else 2) if m.has_axial else 0
        check_model(m, na, nb, scene)
        axial = axial if m.has_axial else "dynamic"  # no axial dofs: one run id whatever the option
        basis = spec.basis
        rid = _run_id(m.label, toml, m.effects, na, nb, rtol, spec.atol, spec.method,
                      spec.backend, axial, gen_hash[m.effects], basis)
        return RunTask(rid, scene, m.label, m.effects, na, nb, rtol, spec.atol, spec.method,
                       spec.backend, axial, str(rundir / f"{rid}.csv"), basis)

    for ip, (scene, values) in enumerate(zip(scenes, points)):
        toml = scene.to_toml()
        seen: set[str] = set()
        point_runs: list[PlannedRun] = []
        for m in spec.models:
            nas = spec.n_axial if m.has_axial else (None,)
            for na, nb, rtol in itertools.product(nas, spec.n_bending, spec.rtol):
                t = task_for(scene, toml, m, na, nb, rtol)
                if t.run_id in seen:
                    continue
                seen.add(t.run_id)
                ref_id = None
                if spec.reference is not None:
                    ref = spec.reference
                    rna = ref.n_axial if ref.n_axial is not None else (
                        t.n_axial if m.has_axial else default_na)
                    rnb = ref.n_bending if ref.n_bending is not None else nb
                    rrt = ref.rtol if ref.rtol is not None else rtol
                    rt = task_for(scene, toml, ref.model, rna, rnb, rrt, ref_axial)
                    ref_id = rt.run_id
                    if rt.run_id not in seen and not any(
                            r.task.run_id == rt.run_id for r in point_runs):
                        point_runs.append(PlannedRun(rt, ip, values, rrt, "reference", rt.run_id))
                point_runs.append(PlannedRun(t, ip, values, rtol, "run", ref_id))
        # a reference that is also a model run of the point is listed once, as a run
        run_ids = {r.task.run_id for r in point_runs if r.role == "run"}
        point_runs = [r for r in point_runs if r.role == "run" or r.task.run_id not in run_ids]
        runs.extend(point_runs)
    return Plan(spec, out, points, runs)
