"""Trajectory figures like the paper's, overlaying several runs (matplotlib, Agg, PNG).

* ``kind="transport"`` (Figs. 2–3): for the left and the right end, X(t) in the time window and
  the X–Y path in the window;
* ``kind="paths"`` (Figs. 4–9): X–Y paths of the left end, the midpoint and the right end, equal
  aspect;
* ``kind="auto"``: ``transport`` for runs of the transport scene (from the metadata), ``paths``
  otherwise.

The window defaults to the scene's (``transport``: 195–230 s; ``spinup``: after the spin-up),
derived from the sidecar metadata; legend labels are the model names from the metadata (with the
file name added where they would clash), or the file names.  The PNG is written atomically.
"""

from __future__ import annotations

import io as _io
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from flexbeam.errors import OptionError
from flexbeam.io import RunData, atomic_write_bytes, read_csv

__all__ = ["plot_runs", "KINDS", "scene_window"]

KINDS = ("auto", "transport", "paths")
_POINTS = (("l", "left end"), ("m", "midpoint"), ("r", "right end"))
_STYLES = ("-", "--", "-.", ":")  # later runs dashed so that overlaid curves stay visible


def _scene_name(meta: dict) -> str | None:
    s = meta.get("scene")
    if isinstance(s, dict):
        s = s.get("name")
    return str(s) if s else None


def scene_window(meta: dict) -> tuple[float, float] | None:
    """The plot window of the scene a result came from (None if unknown or absent)."""
    s = meta.get("scene")
    if isinstance(s, dict) and s.get("window"):
        try:
            w0, w1 = s["window"]
            return float(w0), float(w1)
        except (TypeError, ValueError):
            pass
    params = meta.get("params") or {}
    if not isinstance(params, dict):
        return None
    if "source" in params:  # a TOML scene: the flattened document
        w = params.get("window")
        if isinstance(w, (list, tuple)) and len(w) == 2:
            return float(w[0]), float(w[1])
        return None
    name = _scene_name(meta)
    try:
        from flexbeam.scenes import BUILTINS, builtin_defaults, builtin_scene

        if name not in BUILTINS:
            return None
        allowed = builtin_defaults(name)
        scene = builtin_scene(name, **{k: v for k, v in params.items() if k in allowed})
    except Exception:  # noqa: BLE001 - a plot must not fail on odd metadata
        return None
    return scene.window


def _labels(runs: Sequence[RunData], labels: Sequence[str] | None) -> list[str]:
    if labels is not None:
        labels = [str(x) for x in labels]
        if len(labels) != len(runs):
            raise OptionError(f"--labels: {len(labels)} label(s) for {len(runs)} run(s)")
        return labels
    base = [r.label for r in runs]
    out = []
    for r, b in zip(runs, base):
        lab = b
        if base.count(b) > 1 and b != r.path.name:
            lab = f"{b} ({r.path.stem})"
        status = r.meta.get("status")
        if status and status != "success":
            lab += f" [{status}]"
        out.append(lab)
    return out


def _window_mask(t: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    if window is None:
        return np.ones(t.shape, bool)
    return (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)


def _need(run: RunData, names: Sequence[str]) -> None:
    missing = [n for n in names if n not in run]
    if missing:
        raise OptionError(f"{str(run.path)!r} has no column(s) {', '.join(missing)} "
                          f"(columns: {', '.join(run)})")


def plot_runs(csv_paths: Sequence[str | os.PathLike] | str | os.PathLike,
              out_png: str | os.PathLike, kind: str = "auto",
              window: tuple[float, float] | None = None,
              labels: Sequence[str] | None = None, title: str | None = None) -> Path:
    """Draw the trajectory figure of one or several result CSVs into ``out_png``; returns it."""
    if isinstance(csv_paths, (str, os.PathLike)):
        csv_paths = [csv_paths]
    if not csv_paths:
        raise OptionError("plot: give at least one result CSV")
    if kind not in KINDS:
        raise OptionError(f"plot kind = {kind!r} is not allowed: it must be one of "
                          f"{', '.join(KINDS)}")
    if window is not None:
        try:
            w0, w1 = (float(v) for v in window)
        except (TypeError, ValueError):
            raise OptionError(f"window = {window!r} is not allowed: it must be (t0, t1)") from None
        if not (math.isfinite(w0) and math.isfinite(w1) and w0 < w1):
            raise OptionError(f"window = {window!r} is not allowed: it must be finite with "
                              "t0 < t1")
        window = (w0, w1)
    out_png = Path(out_png)
    if not out_png.parent.exists():
        raise OptionError(f"plot output {str(out_png)!r}: the directory "
                          f"{str(out_png.parent)!r} does not exist")

    runs = [read_csv(p) for p in csv_paths]
    names = [_scene_name(r.meta) for r in runs]
    if kind == "auto":
        kind = "transport" if "transport" in names else "paths"
    if window is None:
        windows = [w for w in (scene_window(r.meta) for r in runs) if w is not None]
        window = windows[0] if windows else None
    legend = _labels(runs, labels)
    if all("tip_v" in r for r in runs):
        kind = "hub"  # hub scenes (docs/hub.md): tip deflection in the hub frame and the spin rate
    else:
        for r in runs:
            _need(r, ["t", "xl", "yl", "xm", "ym", "xr", "yr"])

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if kind == "hub":
        fig = Figure(figsize=(11, 4.5), layout="constrained")
        axes = fig.subplots(1, 2)
        for k, (r, lab) in enumerate(zip(runs, legend)):
            m = _window_mask(r["t"], window)
            ls = _STYLES[k % len(_STYLES)]
            axes[0].plot(r["t"][m], r["tip_v"][m], ls, label=lab, lw=1.2)
            axes[1].plot(r["t"][m], r["theta_dot"][m], ls, label=lab, lw=1.2)
        axes[0].set_ylabel("tip_v [m] (hub frame)")
        axes[0].set_title("transverse tip deflection")
        axes[1].set_ylabel("theta_dot [rad/s]")
        axes[1].set_title("hub spin rate")
        for ax in axes:
            ax.set_xlabel("t [s]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="small")
    elif kind == "transport":
        fig = Figure(figsize=(11, 8.5), layout="constrained")
        axes = fig.subplots(2, 2)
        for row, (pt, what) in enumerate((("l", "left end"), ("r", "right end"))):
            ax_t, ax_p = axes[row]
            for k, (r, lab) in enumerate(zip(runs, legend)):
                m = _window_mask(r["t"], window)
                ls = _STYLES[k % len(_STYLES)]
                ax_t.plot(r["t"][m], r["x" + pt][m], ls, label=lab, lw=1.2)
                ax_p.plot(r["x" + pt][m], r["y" + pt][m], ls, label=lab, lw=1.2)
            ax_t.set_xlabel("t [s]")
            ax_t.set_ylabel(f"X of the {what} [m]")
            ax_t.set_title(f"{what}: X(t)")
            ax_p.set_xlabel("X [m]")
            ax_p.set_ylabel("Y [m]")
            ax_p.set_title(f"{what}: X–Y path")
            for ax in (ax_t, ax_p):
                ax.grid(True, alpha=0.3)
                ax.legend(fontsize="small")
    else:
        fig = Figure(figsize=(15, 5.4), layout="constrained")
        axes = fig.subplots(1, 3)
        for ax, (pt, what) in zip(axes, _POINTS):
            for k, (r, lab) in enumerate(zip(runs, legend)):
                m = _window_mask(r["t"], window)
                ax.plot(r["x" + pt][m], r["y" + pt][m], _STYLES[k % len(_STYLES)], label=lab,
                        lw=1.0)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("X [m]")
            ax.set_ylabel("Y [m]")
            ax.set_title(f"{what}: X–Y path")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="small")
    scene_names = sorted({n for n in names if n})
    head = title or (" / ".join(scene_names) if scene_names else "flexbeam")
    if window is not None:
        head += f"  (t = {window[0]:g}–{window[1]:g} s)"
    fig.suptitle(head)
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(out_png, buf.getvalue())
    return out_png
