"""Result files: CSV time series plus a JSON sidecar of metadata, written atomically.

Layout for ``--out run.csv``:

* success (``result.ok``): ``run.csv`` and ``run.meta.json``;
* failure / divergence / stopped invalid: ``run.partial.csv`` and ``run.partial.meta.json``
  (status and reason inside); a previous good ``run.csv`` is left untouched.

The CSV has one header line with the column names exactly as ``result.columns()`` gives them
(``t, xl, yl, xm, ym, xr, yr, xc, yc, theta`` first, SPEC §6), then one row per output time,
floats in shortest round-trip ``repr`` form.  Rows containing NaN or ±inf are never written: they
are dropped and the sidecar records how many and from which time (``dropped_nonfinite_rows``,
``first_nonfinite_t``), and a warning is added.  Every file is written to a temporary file in the
same directory, flushed, fsync'ed and moved into place with :func:`os.replace`, so a reader sees
either the old file or the complete new one.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from flexbeam.errors import OptionError

__all__ = ["WrittenFiles", "write_result", "read_csv", "RunData", "meta_path_for",
           "partial_paths", "atomic_write_bytes", "atomic_write_text"]


@dataclass(frozen=True)
class WrittenFiles:
    """What :func:`write_result` wrote."""

    csv: Path  #: the CSV written (``path`` or its ``.partial.csv``)
    meta: Path  #: its JSON sidecar
    partial: bool  #: True when the result was not ok (partial files)
    rows: int  #: data rows written
    dropped_rows: int  #: rows dropped because they contained NaN/inf


def _stem_path(path: Path) -> Path:
    return path.with_suffix("") if path.suffix.lower() == ".csv" else path


def meta_path_for(csv_path: str | os.PathLike) -> Path:
    """``run.csv`` -> ``run.meta.json``; ``run.partial.csv`` -> ``run.partial.meta.json``."""
    p = Path(csv_path)
    return p.with_name(_stem_path(p).name + ".meta.json")


def partial_paths(path: str | os.PathLike) -> tuple[Path, Path]:
    """The partial CSV and its sidecar used for a failed run aimed at ``path``."""
    p = Path(path)
    stem = _stem_path(p).name
    return p.with_name(stem + ".partial.csv"), p.with_name(stem + ".partial.meta.json")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same directory + os.replace)."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    try:
        try:  # mkstemp creates 0600 files: give the result the usual permissions
            os.chmod(tmp, 0o666 & ~_umask())
        except OSError:  # pragma: no cover - e.g. filesystems without modes
            pass
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def _jsonable(obj: Any) -> Any:
    """A JSON-safe copy: NumPy scalars/arrays to Python, sets sorted, non-finite floats to str."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (set, frozenset)):
        return sorted(_jsonable(v) for v in obj)
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)  # 'nan', 'inf', '-inf' (JSON has no such numbers)
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


def _csv_text(names: list[str], data: np.ndarray) -> str:
    # Shortest round-trip repr per value.  NumPy's writers were measured against it (issue 16,
    # 200 000 rows x 20 columns on the shared 2-core machine): this 4.4-4.8 s, np.savetxt with
    # '%.17g' 4.0 s (longer numbers: 0.1 -> 0.10000000000000001), ndarray.astype(str) + join
    # 9.0 s, np.strings.mod 10.5 s -- they format row by row too, so they are not kept.
    lines = [",".join(names)]
    lines.extend(",".join(map(repr, row)) for row in data.tolist())
    return "\n".join(lines) + "\n"


def write_result(result: Any, path: str | os.PathLike) -> WrittenFiles:
    """Write a simulation result (see the module docstring for the files and guarantees).

    ``result`` needs ``.ok``, ``.status``, ``.message``, ``.columns()`` (ordered dict of equal
    length 1-D arrays) and ``.meta()`` (a JSON-serialisable dict).
    """
    path = Path(path)
    if path.exists() and path.is_dir():
        raise OptionError(f"--out {str(path)!r} is a directory; give a file name like run.csv")
    if not path.parent.exists():
        raise OptionError(f"--out {str(path)!r}: the directory {str(path.parent)!r} does not "
                          "exist")
    cols = result.columns()
    names = [str(n) for n in cols]
    if len(set(names)) != len(names):
        raise OptionError(f"result columns are not unique: {names}")
    if names:
        arrays = [np.asarray(cols[n], dtype=float).reshape(-1) for n in cols]
        length = min(a.size for a in arrays)
        if any(a.size != length for a in arrays):
            raise OptionError("result columns have different lengths: "
                              + ", ".join(f"{n}={a.size}" for n, a in zip(names, arrays)))
        data = np.column_stack(arrays) if length else np.empty((0, len(names)))
    else:
        data = np.empty((0, 0))
    finite = np.all(np.isfinite(data), axis=1) if data.size else np.ones(data.shape[0], bool)
    dropped = int(np.count_nonzero(~finite))
    meta = dict(result.meta())
    warnings = list(meta.get("warnings") or [])
    if dropped:
        first = int(np.flatnonzero(~finite)[0])
        t_first = float(data[first, 0]) if names and names[0] == "t" else None
        meta["dropped_nonfinite_rows"] = dropped
        meta["first_nonfinite_t"] = t_first
        warnings.append({
            "t": t_first,
            "message": f"{dropped} output row(s) containing NaN/inf were not written"
                       + (f" (from t = {t_first:g} s)" if t_first is not None
                          and math.isfinite(t_first) else "")})
        data = data[finite]
    else:
        meta["dropped_nonfinite_rows"] = 0
    meta["warnings"] = warnings
    ok = bool(result.ok)
    if ok:
        csv_path, meta_path = path, meta_path_for(path)
    else:
        csv_path, meta_path = partial_paths(path)
    meta["partial"] = not ok
    meta["columns"] = names
    meta["rows"] = int(data.shape[0])
    meta["file"] = csv_path.name
    if not ok:
        meta["intended_output"] = path.name
    meta.setdefault("status", getattr(result, "status", None))
    meta.setdefault("message", getattr(result, "message", None))

    csv_bytes = _csv_text(names, data).encode("utf-8")
    meta_bytes = (json.dumps(_jsonable(meta), indent=2, allow_nan=False) + "\n").encode("utf-8")
    # sidecar first, then the CSV: the CSV appearing means its metadata is in place
    atomic_write_bytes(meta_path, meta_bytes)
    atomic_write_bytes(csv_path, csv_bytes)
    return WrittenFiles(csv=csv_path, meta=meta_path, partial=not ok, rows=int(data.shape[0]),
                        dropped_rows=dropped)


class RunData(dict):
    """Columns of a result CSV (``dict[str, ndarray]``) with ``.meta`` (sidecar, or {}) and
    ``.path``."""

    meta: dict
    path: Path

    @property
    def label(self) -> str:
        """A legend label: the model (and effects) from the metadata, else the file name."""
        model = self.meta.get("model")
        if model:
            return str(model)
        return self.path.name


def read_csv(path: str | os.PathLike) -> RunData:
    """Read a CSV written by :func:`write_result` (and its sidecar ``.meta.json`` if present)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise OptionError(f"result file {str(path)!r} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OptionError(f"result file {str(path)!r} cannot be read: {exc}") from None
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise OptionError(f"result file {str(path)!r} is empty (no header line)")
    names = [n.strip() for n in lines[0].split(",")]
    if any(not n for n in names) or len(set(names)) != len(names):
        raise OptionError(f"result file {str(path)!r}, line 1: the header {lines[0]!r} must be "
                          "unique comma-separated column names")
    rows: list[list[float]] = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != len(names):
            raise OptionError(f"result file {str(path)!r}, line {i}: {len(fields)} values, "
                              f"expected {len(names)} ({', '.join(names)})")
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            raise OptionError(f"result file {str(path)!r}, line {i}: not a row of numbers: "
                              f"{line[:80]!r}") from None
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    out = RunData((n, data[:, j].copy()) for j, n in enumerate(names))
    out.path = path
    meta_file = meta_path_for(path)
    meta: dict = {}
    if meta_file.exists():
        try:
            meta = json.loads(meta_file.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise OptionError(f"metadata file {str(meta_file)!r} cannot be read: {exc}") from None
        if not isinstance(meta, dict):
            raise OptionError(f"metadata file {str(meta_file)!r} is not a JSON object")
    out.meta = meta
    return out
