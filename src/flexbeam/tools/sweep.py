"""Parameter sweeps on Dask: ``flexbeam sweep`` (grid × models, in parallel, resumable).

A sweep is the cross product of a *grid* (any keys that ``--set`` accepts, each with a list of
values) and a list of *models* (presets or named effect sets), with optional lists of mode counts
and tolerances.  Every combination is one run of :func:`flexbeam.simulate`; the runs execute on a
Dask cluster (``dask.distributed``): a :class:`~dask.distributed.LocalCluster` of ``workers``
processes by default, or any running scheduler given by its address.

Files under the output directory ``DIR``::

    DIR/sweep.json            the sweep as planned and its record (times, counts, workers)
    DIR/results.csv           one row per run (and results.parquet when pyarrow is installed)
    DIR/runs/<id>.csv         the trajectory of each run (<id>.partial.csv for failed/diverged runs)
    DIR/runs/<id>.meta.json   its metadata (flexbeam.io)
    DIR/runs/<id>.json        the run's record: status, counters, metrics; written last, atomically

A run is identified by a hash of everything that determines its result (the scene as TOML, the
effects, mode counts, tolerances, method, backend, the generated module's source hash), so a
sweep restarted with the same command (or an extended grid) runs only the runs without a record.
A run that raises is recorded with ``status = "error"`` and its message; a worker process that
dies has its run rescheduled once by the Dask scheduler (``allowed-failures = 1`` on the local
cluster), and a second death is recorded as ``status = "worker-died"``.

Each worker process keeps the models it has built (one :class:`flexbeam.Model` per effect set,
mode counts and beam) and so loads every compiled kernel once (from numba's disk cache, shared
by all workers), not once per run.

Metrics (columns of results.csv):

* ``peak_deflection`` [m]: max over time and both ends of the bending deflection |u2(±L/2)|;
* ``final_theta`` [rad]: the frame angle at the last sample;
* ``ref_distance`` [m]: max over time and the tracked points (l, m, r and the scene's extra
  points) of the distance to the sweep's reference model at the same grid point (over the time
  both runs reached: ``ref_t``);
* ``ref_theta_error`` [rad]: max |θ − θ_ref| over the same samples.

The Python entry points are :func:`plan` (validate and expand, runs nothing) and
:func:`run_sweep`; :func:`load_sweep_file` reads a TOML sweep file (see docs/sweeps.md).
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import hashlib
import io as _io
import itertools
import json
import math
import os
import re
import socket
import sys
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence, TextIO

from flexbeam.errors import FlexbeamError, OptionError, SceneError

__all__ = ["Axis", "ModelChoice", "Reference", "SweepSpec", "RunTask", "Plan", "SweepSummary",
           "METRICS", "PRESETS_DIR", "parse_grid", "parse_models", "load_sweep_file",
           "preset_path", "plan", "run_sweep", "run_task", "read_results", "require_dask",
           "INSTALL_HINT", "check_advisor"]

#: Metric columns (name -> description); the ``ref_*`` ones need a reference model.
METRICS: dict[str, str] = {
    "peak_deflection": "max over time and both ends of the bending deflection |u2(±L/2)| [m]",
    "final_theta": "frame angle at the last sample [rad]",
    "ref_distance": "max distance of the tracked points to the reference run at the same grid "
                    "point [m]",
    "ref_theta_error": "max |theta - theta_ref| over the samples both runs reached [rad]",
}
#: Shipped sweep files (``--preset NAME`` -> PRESETS_DIR / NAME.toml).
PRESETS_DIR = Path(__file__).with_name("sweeps")
INSTALL_HINT = ("flexbeam sweep runs on Dask (dask.distributed), which is not installed: "
                "python -m pip install 'flexbeam[distributed]'  (or: python -m pip install "
                "'dask[distributed]')")
_MODEL_PRESETS = ("Un", "Z", "Sz", "F")
_EFFECTS = ("axial", "inertial", "centrifugal", "coriolis", "foreshortening", "rotary")
_BACKENDS = ("auto", "c", "numpy", "numba")
_AXIAL = ("auto", "dynamic", "reduced", "quasistatic", "dynamic-equilibrium")
_STATUS_FINAL_ERRORS = ("error", "worker-died")


def require_dask():
    """The ``dask.distributed`` module, or an OptionError that says how to install it."""
    try:
        import dask.distributed as dd  # noqa: F401
    except ImportError:
        raise OptionError(INSTALL_HINT) from None
    return dd


# ============================================================================================
# the sweep description
# ============================================================================================
@dataclass(frozen=True)
class Axis:
    """One grid dimension: a ``--set`` key and its values (``texts`` as given, for messages)."""

    key: str
    values: tuple
    texts: tuple


@dataclass(frozen=True)
class ModelChoice:
    """A model of the sweep: a preset name, or a named effect set."""

    label: str
    effects: frozenset

    @property
    def has_axial(self) -> bool:
        return "axial" in self.effects


@dataclass(frozen=True)
class Reference:
    """The reference model; ``None`` fields take the value of the run compared with it."""

    model: ModelChoice
    n_axial: int | None = None
    n_bending: int | None = None
    rtol: float | None = None


@dataclass
class SweepSpec:
    """Everything a sweep needs (built from the CLI or a sweep file)."""

    scene: str
    models: list[ModelChoice]
    grid: list[Axis] = field(default_factory=list)
    base_set: dict[str, Any] = field(default_factory=dict)
    n_axial: tuple = (None,)
    n_bending: tuple = (4,)
    rtol: tuple = (None,)
    atol: float | None = None
    method: str | None = None
    backend: str = "auto"
    axial: str = "auto"  #: of the model runs; a reference integrates its axial dofs ('dynamic') unless
    #: this is 'quasistatic' or 'dynamic-equilibrium'
    #: the shapes of every run (free beams and members): 'free-free' or 'load-adapted' (the scene's
    #: point-moment stations, as flexbeam simulate --basis; on a hub scene its appendages' clamped modes
    #: with a static-correction shape per station of an appendage)
    basis: str = "free-free"
    reference: Reference | None = None
    metrics: tuple = tuple(METRICS)
    marks: tuple = ()
    description: str = ""
    source: str = "command line"

    def to_json(self) -> dict:
        def model(m):
            return {"label": m.label, "effects": [e for e in _EFFECTS if e in m.effects]}

        ref = None
        if self.reference is not None:
            ref = {"model": model(self.reference.model), "n_axial": self.reference.n_axial,
                   "n_bending": self.reference.n_bending, "rtol": self.reference.rtol}
        return {"scene": self.scene, "source": self.source, "description": self.description,
                "set": dict(self.base_set),
                "grid": [{"key": a.key, "values": list(a.values)} for a in self.grid],
                "models": [model(m) for m in self.models], "n_axial": list(self.n_axial),
                "n_bending": list(self.n_bending), "rtol": list(self.rtol), "atol": self.atol,
                "method": self.method, "backend": self.backend, "axial": self.axial, "basis": self.basis,
                "reference": ref, "metrics": list(self.metrics), "marks": list(self.marks)}


# ============================================================================================
# parsing: grid values, model lists, number lists
# ============================================================================================
def _split_top(text: str) -> list[str]:
    """Split on commas outside brackets and quotes ("1,[2,3],'a,b'" -> 3 items)."""
    out, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = None
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur))
    return [s.strip() for s in out]


def _number(text: str, what: str) -> float:
    from flexbeam.scenes import parse_value

    v = parse_value(text)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise OptionError(f"{what}: {text!r} is not a finite number")
    return float(v)


def _range_values(key: str, text: str) -> tuple[list, list[str]]:
    import numpy as np

    parts = [p.strip() for p in text.split(":")]
    if len(parts) != 3 or not all(parts):
        raise OptionError(f"--grid {key}={text}: a range is START:STOP:N (N evenly spaced values "
                          "from START to STOP, both included), e.g. --grid fac=0.1:1.5:15")
    start = _number(parts[0], f"--grid {key}={text} (START)")
    stop = _number(parts[1], f"--grid {key}={text} (STOP)")
    try:
        n = int(parts[2])
    except ValueError:
        raise OptionError(f"--grid {key}={text}: N = {parts[2]!r} must be a whole number >= 1"
                          ) from None
    if n < 1:
        raise OptionError(f"--grid {key}={text}: N = {n} must be >= 1")
    # rounded to 12 significant digits: 0.8, not linspace's 0.7999999999999999
    vals = [start] if n == 1 else [float(f"{v:.12g}") for v in np.linspace(start, stop, n)]
    return vals, [repr(v) for v in vals]


def parse_grid(text: str) -> Axis:
    """``KEY=V1,V2,...`` or ``KEY=START:STOP:N`` -> :class:`Axis` (values parsed like --set)."""
    from flexbeam.scenes import parse_set_options, parse_value

    key, sep, rest = str(text).partition("=")
    key, rest = key.strip(), rest.strip()
    if not sep or not key or not rest:
        raise OptionError(f"--grid {text!r} is not allowed: expected KEY=V1,V2,... or "
                          "KEY=START:STOP:N (e.g. --grid fac=0.8,1.2 or --grid T_e=5:100:6)")
    try:
        parse_set_options([f"{key}=0"])  # the key syntax of --set
    except SceneError as exc:
        raise OptionError(f"--grid {text!r}: {str(exc).replace('--set', '--grid', 1)}") from None
    if ":" in rest and not rest.startswith(("[", "{", "\"", "'")):
        values, texts = _range_values(key, rest)
    else:
        texts = _split_top(rest)
        if any(not t for t in texts):
            raise OptionError(f"--grid {key}={rest}: empty value in the list")
        values = [parse_value(t) for t in texts]
    return _make_axis(key, values, texts)


def _make_axis(key: str, values: Sequence, texts: Sequence[str]) -> Axis:
    seen = set()
    for v, t in zip(values, texts):
        marker = json.dumps(v, sort_keys=True, default=str)
        if marker in seen:
            raise OptionError(f"--grid {key}: the value {t} appears twice")
        seen.add(marker)
    return Axis(key, tuple(values), tuple(texts))


def _model_choice(name: str, where: str) -> ModelChoice:
    from flexbeam.runtime.model import PRESETS

    table = {m.lower(): m for m in _MODEL_PRESETS}
    key = name.strip().lower()
    if key == "auto":
        raise OptionError(f"{where}: 'auto' is not a sweep model (the advisor's choice varies "
                          f"over the grid); give presets ({', '.join(_MODEL_PRESETS)}) or effect sets")
    if key not in table:
        close = difflib.get_close_matches(name, _MODEL_PRESETS, n=1, cutoff=0.5)
        raise OptionError(f"{where}: unknown model {name!r}: choose from "
                          f"{', '.join(_MODEL_PRESETS)}, or give --effects [NAME=]LIST"
                          + (f"; did you mean {close[0]!r}?" if close else ""))
    label = table[key]
    return ModelChoice(label, frozenset(PRESETS[label]))


def _effects_choice(text: str, where: str) -> ModelChoice:
    from flexbeam.runtime.model import parse_effects
    from flexbeam.runtime.model import resolve_effects

    name, sep, items = text.partition("=")
    if not sep:
        name, items = "", text
    name = name.strip()
    if sep and not re.match(r"^[A-Za-z][A-Za-z0-9_+-]*$", name):
        raise OptionError(f"{where} {text!r}: the name {name!r} must start with a letter and "
                          "hold only letters, digits, _, + or -")
    try:
        effects = parse_effects(items)
    except OptionError as exc:
        raise OptionError(f"{where} {text!r}: {str(exc).replace('--effects: ', '')}") from None
    label = name or resolve_effects(effects=effects)[1]
    return ModelChoice(label, effects)


def parse_models(models: str | Sequence[str] | None = None,
                 effects: Sequence[str] | None = None) -> list[ModelChoice]:
    """``"Sz,F"`` and ``["F-noaxial=inertial,centrifugal,..."]`` -> model choices (in order)."""
    out: list[ModelChoice] = []
    if models:
        items = models.split(",") if isinstance(models, str) else list(models)
        out += [_model_choice(m, "--model") for m in items if str(m).strip()]
    for e in effects or []:
        out.append(_effects_choice(e, "--effects"))
    labels = [m.label for m in out]
    dup = [m for m in labels if labels.count(m) > 1]
    if dup:
        raise OptionError(f"model {dup[0]!r} is given twice: give each model once (name effect "
                          "sets with --effects NAME=LIST)")
    return out


def _int_list(text: str | Sequence, what: str, lo: int = 0) -> tuple:
    from flexbeam.structure.modes import MAX_MODES

    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for it in items:
        s = str(it).strip()
        try:
            v = int(s)
        except ValueError:
            raise OptionError(f"{what} {s!r} is not allowed: give whole numbers from {lo} to "
                              f"{MAX_MODES}, comma-separated (e.g. {what} 4,8)") from None
        if not lo <= v <= MAX_MODES:
            raise OptionError(f"{what} {v} is not allowed: it must be from {lo} to {MAX_MODES}")
        if v in out:
            raise OptionError(f"{what}: {v} appears twice")
        out.append(v)
    if not out:
        raise OptionError(f"{what}: give at least one value")
    return tuple(out)


def _float_list(text: str | Sequence, what: str) -> tuple:
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for it in items:
        v = _number(str(it), what) if not isinstance(it, (int, float)) or isinstance(it, bool) \
            else float(it)
        if not v > 0:
            raise OptionError(f"{what} {it!r} is not allowed: it must be a finite number > 0")
        out.append(v)
    if not out:
        raise OptionError(f"{what}: give at least one value")
    return tuple(out)


def parse_reference(text: str | Mapping | None, models: Sequence[ModelChoice],
                    where: str = "--reference") -> Reference | None:
    """``"F"``, ``"F:n_bending=12:rtol=1e-10"``, a model label of the sweep, or ``"none"``."""
    if text is None:
        for m in models:
            if m.label == "F":
                return Reference(m)
        return None
    if isinstance(text, Mapping):
        items = dict(text)
        name = items.pop("model", None)
        if not isinstance(name, str):
            raise OptionError(f"{where}: give model = \"F\" (a preset or a model of the sweep)")
        opts = {k: str(v) for k, v in items.items()}
    else:
        parts = [p.strip() for p in str(text).split(":")]
        name, opts = parts[0], {}
        for p in parts[1:]:
            k, sep, v = p.partition("=")
            if not sep:
                raise OptionError(f"{where} {text!r}: options are KEY=VALUE after ':' "
                                  "(n_axial, n_bending, rtol), e.g. F:n_bending=12")
            opts[k.strip()] = v.strip()
    if name.lower() == "none":
        return None
    byname = {m.label: m for m in models}
    choice = byname.get(name) or _model_choice(name, where)
    kw: dict[str, Any] = {}
    for k, v in opts.items():
        if k in ("n_axial", "n_bending"):
            kw[k] = _int_list(v, f"{where} {k}")[0]
        elif k == "rtol":
            kw[k] = _float_list(v, f"{where} rtol")[0]
        else:
            raise OptionError(f"{where}: unknown option {k!r}; allowed: n_axial, n_bending, rtol")
    return Reference(choice, **kw)


# ============================================================================================
# sweep files (TOML)
# ============================================================================================
_FILE_KEYS = ("description", "scene", "set", "grid", "models", "effects", "n_axial", "n_bending",
              "rtol", "atol", "method", "backend", "axial", "basis", "reference", "metrics", "marks")


def preset_path(name: str) -> Path:
    """The shipped sweep file of ``--preset NAME``."""
    names = sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1, cutoff=0.5)
        raise OptionError(f"--preset {name!r}: unknown preset; the shipped sweeps are "
                          f"{', '.join(names)}" + (f"; did you mean {close[0]!r}?" if close else ""))
    return PRESETS_DIR / f"{name}.toml"


def is_sweep_file(path: str | os.PathLike) -> bool:
    """True for a TOML file with a top-level ``scene`` key (a sweep file, not a scene file)."""
    p = Path(path)
    if p.suffix.lower() != ".toml" or not p.is_file():
        return False
    try:
        return "scene" in tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def _grid_from_file(key: str, value: Any, where: str) -> Axis:
    if isinstance(value, Mapping):
        extra = set(value) - {"start", "stop", "num"}
        if extra or not {"start", "stop", "num"} <= set(value):
            raise OptionError(f"{where}: grid.{key} must be a list of values or "
                              "{start = .., stop = .., num = ..}")
        text = f"{value['start']}:{value['stop']}:{value['num']}"
        vals, texts = _range_values(key, text)
        return _make_axis(key, vals, texts)
    if not isinstance(value, list) or not value:
        raise OptionError(f"{where}: grid.{key} must be a non-empty list of values or "
                          "{start = .., stop = .., num = ..}")
    return _make_axis(key, list(value), [repr(v) if not isinstance(v, str) else v for v in value])


def load_sweep_file(path: str | os.PathLike) -> SweepSpec:
    """Read a TOML sweep file (keys: see docs/sweeps.md); a relative ``scene`` path is taken
    relative to the file."""
    p = Path(path)
    where = f"sweep file {str(p)!r}"
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise OptionError(f"{where} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OptionError(f"{where} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"{where}: TOML syntax error: {exc}") from None
    for k in doc:
        if k not in _FILE_KEYS:
            close = difflib.get_close_matches(k, _FILE_KEYS, n=1, cutoff=0.6)
            raise OptionError(f"{where}: unknown key {k!r}; allowed: {', '.join(_FILE_KEYS)}"
                              + (f"; did you mean {close[0]!r}?" if close else ""))
    scene = doc.get("scene")
    if not isinstance(scene, str) or not scene.strip():
        raise OptionError(f"{where}: give scene = \"<built-in name or .toml path>\"")
    from flexbeam.scenes import BUILTINS

    if scene not in BUILTINS and not Path(scene).is_absolute():
        scene = str((p.parent / scene))
    named = doc.get("effects", {})
    if not isinstance(named, Mapping):
        raise OptionError(f"{where}: effects must be a table NAME = \"effect,effect,...\"")
    models: list[ModelChoice] = []
    for m in doc.get("models", []):
        if not isinstance(m, str):
            raise OptionError(f"{where}: models must be a list of names")
        if m in named:
            eff = named[m]
            eff = ",".join(eff) if isinstance(eff, list) else str(eff)
            models.append(_effects_choice(f"{m}={eff}", f"{where}: effects.{m}"))
        else:
            models.append(_model_choice(m, f"{where}: models"))
    grid_doc = doc.get("grid", {})
    if not isinstance(grid_doc, Mapping):
        raise OptionError(f"{where}: grid must be a table KEY = [values] or KEY = {{start, stop, num}}")
    # dotted keys of --set (beam.mass, load[1].fy.t1) are given quoted: "beam.mass" = [..]
    grid = [_grid_from_file(k, v, where) for k, v in _flat_grid(grid_doc)]
    base = doc.get("set", {})
    if not isinstance(base, Mapping):
        raise OptionError(f"{where}: set must be a table KEY = VALUE")
    spec = SweepSpec(scene=scene, models=models, grid=grid,
                     base_set={k: v for k, v in _flat_grid(base)},
                     description=str(doc.get("description", "")), source=str(p))
    if "n_axial" in doc:
        spec.n_axial = _int_list(_as_list(doc["n_axial"]), f"{where}: n_axial")
    if "n_bending" in doc:
        spec.n_bending = _int_list(_as_list(doc["n_bending"]), f"{where}: n_bending")
    if "rtol" in doc:
        spec.rtol = _float_list(_as_list(doc["rtol"]), f"{where}: rtol")
    if "atol" in doc:
        spec.atol = _float_list([doc["atol"]], f"{where}: atol")[0]
    for k in ("method", "backend", "axial", "basis"):
        if k in doc:
            setattr(spec, k, str(doc[k]))
    if "metrics" in doc:
        spec.metrics = _metrics(doc["metrics"], f"{where}: metrics")
    if "marks" in doc:
        marks = doc["marks"]
        if not isinstance(marks, list) or not all(isinstance(m, Mapping) for m in marks):
            raise OptionError(f"{where}: marks must be a list of tables {{KEY = value, ..., "
                              "label = \"...\"}}")
        spec.marks = tuple(dict(m) for m in marks)
    spec.reference = parse_reference(doc.get("reference"), models, f"{where}: reference") \
        if "reference" in doc else parse_reference(None, models)
    return spec


def _flat_grid(table: Mapping, prefix: str = ""):
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, Mapping) and not {"start", "stop", "num"} & set(v):
            yield from _flat_grid(v, key)
        else:
            yield key, v


def _as_list(v):
    return v if isinstance(v, list) else [v]


def _metrics(value, where: str) -> tuple:
    items = value.split(",") if isinstance(value, str) else list(value)
    items = [str(s).strip() for s in items if str(s).strip()]
    for m in items:
        if m not in METRICS:
            close = difflib.get_close_matches(m, METRICS, n=1, cutoff=0.5)
            raise OptionError(f"{where}: unknown metric {m!r}; the metrics are "
                              f"{', '.join(METRICS)}" + (f"; did you mean {close[0]!r}?" if close else ""))
    return tuple(items)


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


# ============================================================================================
# command line (registered in flexbeam.cli)
# ============================================================================================


# -- the public surface of the sweep for its command (flexbeam.cli.sweep) ----------------------------
AXIAL_CHOICES = _AXIAL  #: the values of --axial
BACKEND_CHOICES = _BACKENDS  #: the values of --backend
float_list = _float_list  #: "1e-6,1e-8" -> floats, with the option named in errors
int_list = _int_list  #: "4,8" -> ints
format_value = _fmt_value  #: a grid value as the results table writes it
check_metrics = _metrics  #: a metrics list, validated
read_record = _read_record  #: a run's record (DIR/runs/<id>.json) or None
