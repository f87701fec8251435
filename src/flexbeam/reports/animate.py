"""Animations of the beam's deformed shape from result CSVs (``flexbeam animate``).

Each frame draws the whole beam of every run: ``n_points`` material points along
x ∈ [−L/2, L/2], placed by the generated ``point_positions`` of the run's model from the
generalized coordinates in the CSV (``xc, yc, theta`` and the modal columns ``q<k>``, ``eta<k>``),
linearly interpolated to the frame time.  Several runs are overlaid (one colour and legend entry
each); a time stamp is drawn in the corner.  ``exaggerate=K`` multiplies the modal coordinates by
K before drawing (the rigid motion is unchanged) and says so on the figure; ``follow="centroid"``
keeps the first run's centroid in the middle of the view.

The model is rebuilt from the sidecar ``.meta.json`` (effects, modes, beam parameters), so the CSV
must come with its metadata.  GIF files are written with matplotlib's Pillow writer, MP4 files
with its ffmpeg writer (ffmpeg must be on the PATH).  The file is written atomically.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from flexbeam.errors import OptionError
from flexbeam.io import RunData, read_csv

__all__ = ["animate_runs", "build_animation", "RunShape", "FORMATS", "MAX_FRAMES"]

FORMATS = (".gif", ".mp4")
FOLLOW = (None, "centroid")
#: a guard against a forgotten --speed (10 minutes of a long run at 20 fps)
MAX_FRAMES = 5000


@dataclass
class RunShape:
    """One run prepared for drawing: its model, its points and its coordinate samples."""

    label: str
    model: object  #: flexbeam.runtime.model.Model
    points: object  #: PointEval of the drawn material points
    t: np.ndarray  #: (ns,) sample times
    nu: np.ndarray  #: (ns, n) generalized coordinates

    def coordinates(self, t: float, exaggerate: float = 1.0) -> np.ndarray:
        """ν at time t (linear interpolation; held at the ends), modal part scaled."""
        tt = min(max(float(t), float(self.t[0])), float(self.t[-1]))
        nu = np.array([np.interp(tt, self.t, self.nu[:, j]) for j in range(self.nu.shape[1])])
        nu[3:] *= exaggerate
        return nu

    def shape(self, t: float, exaggerate: float = 1.0) -> np.ndarray:
        """(n_points, 2) inertial positions of the drawn points at time t."""
        return np.asarray(self.model.point_positions(self.coordinates(t, exaggerate), self.points))


def _beam_from_meta(meta: dict):
    from flexbeam.structure.modes import Beam

    params = meta.get("params") or {}
    paper = Beam.paper()
    kw = {}
    for k in ("length", "mass", "area", "inertia", "youngs_modulus"):
        v = params.get(f"beam.{k}") if isinstance(params, dict) else None
        kw[k] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else getattr(paper, k)
    return Beam(**kw)


class _HubDrawing:
    """A hub run drawn as the hub's spokes and each appendage (NaN rows break the line between them)."""

    def __init__(self, model, n_points: int):
        self.model = model
        r = model.hub.radius
        self.stations = [(k, x) for k, a in enumerate(model.appendages) for x in np.linspace(0.0, a.beam.length, n_points)]
        self.n_points = n_points
        self.points = model.points(self.stations)
        import types

        self.beam = types.SimpleNamespace(length=2.0 * (r + max(a.beam.length for a in model.appendages)))

    def point_positions(self, nu, points=None) -> np.ndarray:
        xy = self.model.point_positions(nu, self.points)
        out = []
        for k in range(len(self.model.appendages)):
            out.append(np.asarray(nu[:2], float)[None])  # the hub centre, then the spoke to the root
            out.append(xy[k * self.n_points:(k + 1) * self.n_points])
            out.append(np.full((1, 2), np.nan))
        return np.concatenate(out)


def _hub_run(data: RunData, meta: dict, where: str, n_points: int, label):
    import warnings

    from flexbeam.runtime.hub import load_hub_model
    from flexbeam.runtime.model import ModelWarning
    from flexbeam.scenes import scene_from_toml

    text = meta.get("scene_toml")
    if not isinstance(text, str):
        raise OptionError(f"{where}: a hub run whose scene has no TOML form (a Python motion) cannot be redrawn: "
                          "its metadata lacks scene_toml")
    scene = scene_from_toml(text, where)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        model = load_hub_model(scene, effects=frozenset(meta["effects"]), n_axial=int(meta["n_axial"]) or None,
                               n_bending=int(meta["n_bending"]), basis=meta.get("stations"))
    names = model.coordinate_names()
    missing = [c for c in names[2:] if c not in data]
    if missing:
        raise OptionError(f"{where}: the columns {', '.join(missing)} are missing (the animation draws the hub and "
                          "its appendages from the generalized coordinates)")
    if len(data["t"]) == 0:
        raise OptionError(f"{where} has no rows")
    cols = [data["xc"] if "xc" in data else np.zeros(len(data["t"])),
            data["yc"] if "yc" in data else np.zeros(len(data["t"]))] + [data[c] for c in names[2:]]
    drawing = _HubDrawing(model, n_points)
    return RunShape(label or data.label, drawing, None, np.asarray(data["t"]), np.column_stack(cols))


def load_run(path: str | os.PathLike, n_points: int = 41, label: str | None = None) -> RunShape:
    """Read a result CSV and its sidecar and rebuild the model that wrote it (a hub run: the hub and
    every appendage, from the scene recorded in the metadata)."""
    import warnings

    from flexbeam.runtime.model import ModelWarning, load_model
    from flexbeam.structure.modes import Beam

    data: RunData = read_csv(path)
    meta = data.meta
    where = f"result file {str(path)!r}"
    if not meta:
        raise OptionError(f"{where} has no metadata ({Path(path).with_suffix('').name}.meta.json "
                          "next to it): the animation needs the model and the modes from it")
    if meta.get("configuration") == "hub":
        return _hub_run(data, meta, where, n_points, label)
    try:
        effects = frozenset(meta["effects"])
        n_axial, n_bending = int(meta["n_axial"]), int(meta["n_bending"])
    except (KeyError, TypeError, ValueError):
        raise OptionError(f"{where}: its metadata lacks effects, n_axial or n_bending") from None
    if meta.get("output_foreshortening"):  # points were written with the first-order kinematics
        effects = effects | {"foreshortening"}
    names = ["xc", "yc", "theta"] + [f"q{i + 1}" for i in range(n_axial)] \
        + [f"eta{i + 1}" for i in range(n_bending)]
    missing = [c for c in names if c not in data]
    if missing:
        raise OptionError(f"{where}: the columns {', '.join(missing)} are missing (the animation "
                          "draws the beam from the generalized coordinates)")
    if len(data["t"]) == 0:
        raise OptionError(f"{where} has no rows")
    beam = _beam_from_meta(meta)
    member = None
    if isinstance(meta.get("member"), dict):  # [[section]] / [[mass]]: the run's own FE modes
        from flexbeam.structure import Member

        member = Member.from_dict(meta["member"])
        beam = Beam(length=member.length, mass=beam.mass, area=beam.area, inertia=beam.inertia,
                    youngs_modulus=beam.youngs_modulus)
    basis = None
    b = meta.get("basis")
    if isinstance(b, dict) and b.get("stations"):  # the load-adapted basis of the run
        from flexbeam.structure.modes import Basis

        try:
            basis = Basis(family=b.get("family", "free-free"), stations=tuple(tuple(st) for st in b["stations"]),
                          root=float(b.get("root", 0.0)))
        except (TypeError, ValueError, OptionError) as exc:
            raise OptionError(f"{where}: its metadata's basis {b!r} is not readable: {exc}") from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)  # a non-Lagrangian effect set: drawn as run
        model = load_model(effects=effects, n_axial=n_axial or None, n_bending=n_bending, beam=beam, member=member,
                           basis=basis)
    xs = np.linspace(-0.5 * beam.length, 0.5 * beam.length, n_points)
    nu = np.column_stack([data[c] for c in names])
    return RunShape(label or data.label, model, model.points(xs), np.asarray(data["t"]), nu)


def _labels(runs_paths: Sequence[str], shapes: list[RunShape]) -> None:
    seen: dict[str, int] = {}
    for s in shapes:
        seen[s.label] = seen.get(s.label, 0) + 1
    for p, s in zip(runs_paths, shapes):
        if seen[s.label] > 1:
            s.label = f"{s.label} ({Path(p).name})"


def build_animation(csvs: Sequence[str | os.PathLike], *, speed: float = 1.0, fps: float = 20.0,
                    follow: str | None = None, exaggerate: float = 1.0, n_points: int = 41,
                    labels: Sequence[str] | None = None,
                    window: tuple[float, float] | None = None, title: str | None = None):
    """The figure and its frames; returns ``(fig, info)`` where ``info`` holds the frame times,
    the runs (:class:`RunShape`), the beam lines and ``update(k)`` that draws frame k."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if not csvs:
        raise OptionError("give at least one result CSV")
    for name, v in (("--speed", speed), ("--fps", fps), ("--exaggerate", exaggerate)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise OptionError(f"{name} {v!r} is not allowed: it must be a finite number > 0")
    if follow not in FOLLOW:
        raise OptionError(f"--follow {follow!r} is not allowed: give 'centroid' or leave it out")
    if labels is not None and len(labels) != len(csvs):
        raise OptionError(f"--labels: {len(labels)} labels for {len(csvs)} runs")
    shapes = [load_run(p, n_points, labels[i] if labels else None) for i, p in enumerate(csvs)]
    if labels is None:
        _labels([str(p) for p in csvs], shapes)
    t0 = min(float(s.t[0]) for s in shapes)
    t1 = max(float(s.t[-1]) for s in shapes)
    if window is not None:
        w0, w1 = float(window[0]), float(window[1])
        if not (math.isfinite(w0) and math.isfinite(w1) and w0 < w1):
            raise OptionError(f"--window {w0:g} {w1:g} is not allowed: it must be T0 < T1")
        t0, t1 = max(t0, w0), min(t1, w1)
        if not t0 < t1:
            raise OptionError(f"--window {w0:g} {w1:g} does not overlap the runs' times")
    dt = speed / fps  # simulated seconds per frame
    n_frames = int(math.floor((t1 - t0) / dt * (1 + 1e-12))) + 1
    if n_frames > MAX_FRAMES:
        raise OptionError(f"{n_frames} frames ({t1 - t0:g} s of simulated time at --speed {speed:g} "
                          f"and --fps {fps:g}); at most {MAX_FRAMES}: raise --speed (e.g. --speed "
                          f"{math.ceil((t1 - t0) / (MAX_FRAMES / fps)):g}) or give a --window")
    times = t0 + dt * np.arange(n_frames)
    L = shapes[0].model.beam.length

    # view limits: fixed (the whole motion of every run) or a box following the centroid
    if follow is None:
        probe = np.linspace(t0, t1, min(n_frames, 200))
        pts = np.concatenate([s.shape(t, exaggerate) for s in shapes for t in probe])
        lo, hi = np.nanmin(pts, axis=0), np.nanmax(pts, axis=0)
        span = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.2 * L))
        mid = 0.5 * (lo + hi)
        half = 0.55 * span
    else:
        half = 0.6 * L  # a box the size of the beam around the centroid

    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=80)
    ax.set_aspect("equal")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.grid(True, alpha=0.3)
    scale_note = f"deflections ×{exaggerate:g}" if exaggerate != 1.0 else "deflections to scale"
    ax.set_title(title or f"beam shape, {scale_note}"
                 + (", following the centroid" if follow else ""), fontsize=10)
    colours = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0", "C1", "C2", "C3"])
    lines, marks = [], []
    for i, s in enumerate(shapes):
        (ln,) = ax.plot([], [], "-", lw=2.0, color=colours[i % len(colours)], label=s.label)
        (mk,) = ax.plot([], [], "o", ms=4, color=colours[i % len(colours)])
        lines.append(ln)
        marks.append(mk)
    ax.legend(loc="upper right", fontsize=9)
    stamp = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
    if follow is None:
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)

    def update(k: int):
        t = float(times[k])
        for s, ln, mk in zip(shapes, lines, marks):
            xy = s.shape(t, exaggerate)
            ln.set_data(xy[:, 0], xy[:, 1])
            c = s.coordinates(t)
            mk.set_data([c[0]], [c[1]])
        if follow == "centroid":
            c = shapes[0].coordinates(t)
            ax.set_xlim(c[0] - half, c[0] + half)
            ax.set_ylim(c[1] - half, c[1] + half)
        ended = [s.label for s in shapes if t > float(s.t[-1]) + 1e-9]
        stamp.set_text(f"t = {t:.2f} s" + (f"\nended: {', '.join(ended)}" if ended else ""))
        return (*lines, *marks, stamp)

    update(0)
    info = {"times": times, "runs": shapes, "lines": lines, "update": update, "fps": fps,
            "frames": n_frames}
    return fig, info


def animate_runs(csvs: Sequence[str | os.PathLike], out: str | os.PathLike, **kwargs) -> dict:
    """Write the animation of :func:`build_animation` to ``out`` (.gif or .mp4); returns its info."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise OptionError(f"--out {str(out)!r} is not allowed: give a file name ending in .gif "
                          "or .mp4")
    from matplotlib import animation

    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise OptionError(f"--out {str(out)!r}: MP4 needs ffmpeg, which was not found on the "
                          "PATH; install it (e.g. apt-get install ffmpeg) or write a .gif")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OptionError(f"--out {str(out)!r}: cannot create the directory {str(parent)!r}: "
                              f"{exc.strerror}") from None
    try:  # the destination is checked before the frames are drawn
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{out.stem}.", suffix=suffix)
    except OSError as exc:
        raise OptionError(f"--out {str(out)!r}: the directory {str(parent)!r} does not accept new "
                          f"files ({exc.strerror or exc}); choose a writable directory") from None
    os.close(fd)
    try:
        fig, info = build_animation(csvs, **kwargs)
    except BaseException:
        os.unlink(tmp)
        raise
    import matplotlib.pyplot as plt

    anim = animation.FuncAnimation(fig, info["update"], frames=info["frames"],
                                   interval=1000.0 / info["fps"], blit=False, repeat=False)
    try:
        fps = info["fps"]
        writer = (animation.PillowWriter(fps=fps) if suffix == ".gif"
                  else animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"]))
        anim.save(tmp, writer=writer)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    finally:
        plt.close(fig)
    info["out"] = out
    return info
