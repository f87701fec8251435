"""The sweep description (:class:`SweepSpec`, its axes, models and reference), parsing of grid
values, model lists and number lists, and sweep files (TOML).

Part of :mod:`flexbeam.tools.sweep` (its docstring describes the sweep).
"""

from __future__ import annotations

import difflib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from flexbeam.errors import OptionError, SceneError


#: Metric columns (name -> description); the ``ref_*`` ones need a reference model.
METRICS: dict[str, str] = {
    "peak_deflection": "max over time and both ends of the bending deflection |u2(±L/2)| [m]",
    "final_theta": "frame angle at the last sample [rad]",
    "ref_distance": "max distance of the tracked points to the reference run at the same grid "
                    "point [m]",
    "ref_theta_error": "max |theta - theta_ref| over the samples both runs reached [rad]",
}
#: Shipped sweep files (``--preset NAME`` -> PRESETS_DIR / NAME.toml).
PRESETS_DIR = Path(__file__).resolve().parents[1] / "sweeps"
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
