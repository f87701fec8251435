"""The ANCF cross-check of a hub scene: a model run against the Exudyn bus with cable appendages.

:func:`crosscheck_hub` is what :func:`flexbeam.references.crosscheck.crosscheck` does for a hub scene
(:class:`flexbeam.scenes.hub.HubScene`): it runs the model (:func:`flexbeam.simulate`, the scene's basis,
effects and mode counts) and the geometrically exact reference (:func:`flexbeam.references.ancf_bus.simulate_ancf_hub`:
a rigid bus, the appendages as clamped ANCF cables with their sections, lumped bodies and damping, the
loads at the same stations, the controllers closed on the ANCF side), then the reference again with twice
the elements and half the step (its convergence), and compares:

* per appendage tip: the inertial distance |Δr|, the transverse deflection in the mount frame |Δtip_v|
  and the axial one |Δtip_u|, each as max, RMS, time of the max and final value;
* the bus: its angle |Δθ| and its centre |Δ(x_c, y_c)|;
* energy and angular momentum (about the inertial origin) of both runs, and the reference's balance
  E − E0 − W and H − H0 − ∫M dt (W, ∫M dt: the work and angular impulse of its loads, the controllers'
  included; the generalized-α method's numerical damping and the cables' damping show in the energy).
"""

from __future__ import annotations

import io as _io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from flexbeam.errors import OptionError, SolverError
from flexbeam.references.ancf_bus import DEFAULT_HUB_ELEMENTS, AncfHubResult, default_hub_step, simulate_ancf_hub

__all__ = ["HubCrosscheck", "crosscheck_hub", "compare_hub_runs", "write_hub_crosscheck"]


def _stats(d: np.ndarray, t: np.ndarray) -> dict:
    if d.size == 0:
        return {"max": math.nan, "rms": math.nan, "t_max": math.nan, "final": math.nan}
    i = int(np.nanargmax(d))
    return {"max": float(d[i]), "rms": float(np.sqrt(np.mean(d**2))), "t_max": float(t[i]), "final": float(d[-1])}


def _suffix(k: int) -> str:
    return "" if k == 0 else f"_{k + 1}"


def compare_hub_runs(a: dict, b: dict, n_appendages: int) -> dict:
    """Distances between two hub runs' columns (t, theta, tip_u/tip_v, xtip/ytip per appendage, xc, yc)."""
    n = min(len(a["t"]), len(b["t"]))
    t = np.asarray(a["t"][:n], float)
    if n and not np.allclose(t, b["t"][:n], rtol=0, atol=1e-9 * max(1.0, float(t[-1]))):
        raise OptionError("the two runs are not sampled at the same times")
    out: dict[str, Any] = {"samples": n, "t_end": float(t[-1]) if n else 0.0, "tips": {}}
    for k in range(n_appendages):
        s = _suffix(k)
        d = np.hypot(a["xtip" + s][:n] - b["xtip" + s][:n], a["ytip" + s][:n] - b["ytip" + s][:n])
        out["tips"]["tip" + s] = {
            "position": _stats(d, t),
            "deflection": _stats(np.abs(a["tip_v" + s][:n] - b["tip_v" + s][:n]), t),
            "axial": _stats(np.abs(a["tip_u" + s][:n] - b["tip_u" + s][:n]), t),
            "peak_deflection": float(max(np.max(np.abs(a["tip_v" + s][:n])), np.max(np.abs(b["tip_v" + s][:n])))),
        }
    out["theta"] = _stats(np.abs(a["theta"][:n] - b["theta"][:n]), t)
    if "xc" in a and "xc" in b:
        out["centre"] = _stats(np.hypot(a["xc"][:n] - b["xc"][:n], a["yc"][:n] - b["yc"][:n]), t)
    return out


def _balance(run: AncfHubResult) -> dict:
    out = {}
    for key, X, Y in (("energy", run.energy, run.work), ("angmom", run.angular_momentum, run.angular_impulse)):
        X, Y = np.asarray(X, float), np.asarray(Y, float)
        if X.size == 0:
            out[key] = {"initial": math.nan, "final": math.nan, "input": math.nan, "max_residual": math.nan,
                        "relative": math.nan}
            continue
        res = X - X[0] - Y
        scale = max(float(np.max(np.abs(X))), float(np.max(np.abs(Y))), 1e-300)
        out[key] = {"initial": float(X[0]), "final": float(X[-1]), "input": float(Y[-1]),
                    "max_residual": float(np.max(np.abs(res))), "relative": float(np.max(np.abs(res)) / scale)}
    return out


class _HubModelRun:
    """The model side (a flexbeam Result), with the free-beam cross-check's interface (``result``, ``name``);
    written under its fixed name even when the run did not succeed (see status)."""

    def __init__(self, result):
        self.result = result

    ok = property(lambda self: True)
    status = property(lambda self: self.result.status)
    message = property(lambda self: self.result.message)
    t = property(lambda self: self.result.t)
    cpu_time = property(lambda self: self.result.cpu_time)
    wall_time = property(lambda self: self.result.wall_time)
    name = property(lambda self: str(self.result.model.name))

    def columns(self) -> dict:
        return self.result.columns()

    def meta(self) -> dict:
        meta = self.result.meta()
        meta["written_by"] = "flexbeam crosscheck (model.csv is written under this name even when the run did not " \
                             "succeed: see status)"
        return meta


@dataclass
class HubCrosscheck:
    """Both runs of a hub scene, the refined reference and the comparison (see :func:`crosscheck_hub`)."""

    scene: object
    model: _HubModelRun  #: the model run (``.result``: its flexbeam Result)
    ancf: AncfHubResult
    refined: AncfHubResult | None
    distance: dict
    convergence: dict | None
    balances: dict

    @property
    def tips(self) -> tuple:
        return tuple(self.distance["tips"])

    def worst_tip(self) -> str:
        d = self.distance["tips"]
        return max(d, key=lambda p: d[p]["position"]["max"])

    def report(self) -> str:
        return report(self)

    def plot(self, path) -> Path:
        return plot(self, Path(path))


def crosscheck_hub(scene, model="F", *, n_axial=None, n_bending=None, effects=None, method=None, rtol=None,
                   atol=None, elements: int | None = None, step: float | None = None, refine: bool = True,
                   progress: Callable[[str, float, float], None] | None = None, basis=None,
                   backend=None) -> HubCrosscheck:
    """Run the hub ``scene`` with the model and with the ANCF bus and compare them (module docstring).

    elements: ANCF elements per appendage (default :data:`DEFAULT_HUB_ELEMENTS`); step: its fixed
    generalized-α step (default :func:`flexbeam.references.ancf_bus.default_hub_step`); refine: also run
    2 × elements with half the step and report the change."""
    from flexbeam.references.ancf import _exudyn
    from flexbeam.references.ancf_bus import _check_scene
    from flexbeam.runtime.simulate import simulate

    _check_scene(scene)
    _exudyn()  # fail before the model run when Exudyn is missing
    elements = DEFAULT_HUB_ELEMENTS if elements is None else elements
    h = default_hub_step(scene) if step is None else step

    def stage(name):
        return None if progress is None else (lambda t, te: progress(name, t, te))

    kw = {} if backend is None else {"backend": backend}
    res = simulate(scene, model, n_axial=n_axial, n_bending=n_bending, effects=effects, method=method, rtol=rtol,
                   atol=atol, progress=stage("model"), basis=basis, **kw)
    ts = np.asarray(scene.output_times(), float)
    if len(res.t) and not np.allclose(res.t, ts[:len(res.t)], rtol=0, atol=1e-9 * scene.t_end):
        raise SolverError("internal: the model's hub samples do not fall on the output times")
    ancf = simulate_ancf_hub(scene, elements, h, progress=stage("ancf"))
    refined = simulate_ancf_hub(scene, 2 * elements, 0.5 * ancf.step, progress=stage("refined")) if refine else None
    na = len(scene.appendages)
    mcols = res.columns()
    distance = compare_hub_runs(mcols, ancf.columns(), na)
    conv = compare_hub_runs(ancf.columns(), refined.columns(), na) if refined is not None else None
    bal = {"ancf": _balance(ancf)}
    if refined is not None:
        bal["refined"] = _balance(refined)
    return HubCrosscheck(scene, _HubModelRun(res), ancf, refined, distance, conv, bal)


# ============================================================================================
# report, figure, files
# ============================================================================================
def _g(x: float, digits: int = 3) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def report(cc: HubCrosscheck) -> str:
    sc, m, a = cc.scene, cc.model.result, cc.ancf
    labels = [ap.label or f"appendage {k + 1}" for k, ap in enumerate(sc.appendages)]
    lines = [f"# Crosscheck of hub scene `{sc.name}`: model {m.model.name} vs Exudyn ANCF", "",
             f"- model: {m.model.name}, {m.method} on the {m.backend} backend, status {m.status} ({m.message}); "
             f"CPU {_g(m.cpu_time)} s",
             f"- reference: {a.name}, generalized-α step {_g(a.step, 4)} s, {a.nsteps} steps, status {a.status} "
             f"({a.message}); CPU {_g(a.cpu_time)} s",
             f"- bus: {'prescribed motion' if sc.prescribed else 'free'}; {len(sc.appendages)} appendage(s); "
             f"{len(sc.point_forces)} point force(s), {len(sc.point_moments)} point moment(s), "
             f"{len(sc.controllers)} controller(s) (closed on both sides)", "",
             "## Distance between the model and the reference", "",
             "| tip | appendage | max distance [m] | max Δtip_v [m] | RMS Δtip_v [m] | max Δtip_u [m] | peak tip_v [m] "
             "| reference change on refinement [m] |",
             "|---|---|---|---|---|---|---|---|"]
    for k, (tip, d) in enumerate(cc.distance["tips"].items()):
        conv = cc.convergence["tips"][tip]["position"]["max"] if cc.convergence else math.nan
        lines.append(f"| {tip} | {labels[k]} | {_g(d['position']['max'])} | {_g(d['deflection']['max'])} | "
                     f"{_g(d['deflection']['rms'])} | {_g(d['axial']['max'])} | {_g(d['peak_deflection'])} | "
                     f"{_g(conv)} |")
    lines += ["", f"- bus angle: max |Δθ| = {_g(cc.distance['theta']['max'])} rad"
              + (f" (reference change {_g(cc.convergence['theta']['max'])} rad)" if cc.convergence else "")]
    if "centre" in cc.distance:
        lines.append(f"- bus centre: max |Δr_c| = {_g(cc.distance['centre']['max'])} m")
    mc, ac = m.columns(), a.columns()
    n = min(len(mc["t"]), len(ac["t"]))
    if n:
        dE = float(np.max(np.abs(mc["energy"][:n] - ac["energy"][:n])))
        dH = float(np.max(np.abs(mc["angmom"][:n] - ac["angmom"][:n])))
        lines.append(f"- energy: max |ΔE| = {_g(dE)} J (scale {_g(float(np.max(np.abs(ac['energy'][:n]))))} J); "
                     f"angular momentum about the origin: max |ΔH| = {_g(dH)} kg m²/s "
                     f"(scale {_g(float(np.max(np.abs(ac['angmom'][:n]))))})")
    lines += ["", "## Balance of the reference", "",
              "| run | E − E0 − W, max [J] | relative | H − H0 − ∫M dt, max [kg m²/s] | relative |", "|---|---|---|---|---|"]
    for key, b in cc.balances.items():
        lines.append(f"| {key} | {_g(b['energy']['max_residual'])} | {_g(b['energy']['relative'])} | "
                     f"{_g(b['angmom']['max_residual'])} | {_g(b['angmom']['relative'])} |")
    lines += ["", "The energy residual holds the cables' damping and the generalized-α method's numerical damping of "
              "the high (axial) frequencies; the angular-momentum residual checks the loads and the clamps.", ""]
    return "\n".join(lines)


def plot(cc: HubCrosscheck, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flexbeam.io import atomic_write_bytes

    mc, ac = cc.model.columns(), cc.ancf.columns()
    n = min(len(mc["t"]), len(ac["t"]))
    t = ac["t"][:n]
    fig = Figure(figsize=(13, 8), layout="constrained")
    (ax_v, ax_t), (ax_e, ax_x) = fig.subplots(2, 2)
    mname = cc.model.name
    for k in range(len(cc.scene.appendages)):
        s = _suffix(k)
        ax_v.plot(t, mc["tip_v" + s][:n], "-", color=f"C{k}", lw=1.0, label=f"tip{s}, {mname}")
        ax_v.plot(t, ac["tip_v" + s][:n], "--", color="k", lw=0.7)
        d = np.hypot(mc["xtip" + s][:n] - ac["xtip" + s][:n], mc["ytip" + s][:n] - ac["ytip" + s][:n])
        ax_e.semilogy(t, np.maximum(d, 1e-12), "-", color=f"C{k}", lw=1.0, label=f"tip{s}: {mname} − ANCF")
        if cc.refined is not None:
            rc = cc.refined.columns()
            j = min(n, len(rc["t"]))
            d = np.hypot(ac["xtip" + s][:j] - rc["xtip" + s][:j], ac["ytip" + s][:j] - rc["ytip" + s][:j])
            ax_e.semilogy(t[:j], np.maximum(d, 1e-12), ":", color=f"C{k}", lw=1.2,
                          label=f"tip{s}: ANCF change on refinement")
    ax_v.plot([], [], "--", color="k", lw=0.7, label="ANCF")
    ax_v.set_title("tip deflection in the mount frame")
    ax_v.set_ylabel("tip_v [m]")
    ax_t.plot(t, mc["theta"][:n], "-", color="C0", lw=1.0, label=mname)
    ax_t.plot(t, ac["theta"][:n], "--", color="k", lw=0.7, label="ANCF")
    ax_t.set_title("bus angle")
    ax_t.set_ylabel("θ [rad]")
    ax_e.set_title("distance between the runs")
    ax_e.set_ylabel("|Δr| [m]")
    ax_x.plot(t, mc["energy"][:n], "-", color="C0", lw=1.0, label=f"energy, {mname}")
    ax_x.plot(t, ac["energy"][:n], "--", color="k", lw=0.7, label="energy, ANCF")
    ax_x.set_title("energy")
    ax_x.set_ylabel("E [J]")
    for ax in (ax_v, ax_t, ax_e, ax_x):
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    fig.suptitle(f"crosscheck {cc.scene.name}: model {mname} vs {cc.ancf.name}")
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())
    return path


def write_hub_crosscheck(cc: HubCrosscheck, out_dir) -> dict:
    """model.csv, ancf.csv (+ sidecars), ancf_refined.csv, report.md and overlay.png in ``out_dir``."""
    from flexbeam.io import atomic_write_text, write_result

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {str(out)!r} is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    files = {"model": write_result(cc.model, out / "model.csv").csv, "ancf": write_result(cc.ancf, out / "ancf.csv").csv}
    if cc.refined is not None:
        files["refined"] = write_result(cc.refined, out / "ancf_refined.csv").csv
    files["plot"] = cc.plot(out / "overlay.png")
    text = cc.report() + "\n## Files\n\n" + "\n".join(f"- `{Path(p).name}`" for p in files.values()) \
        + "\n- `report.md` (this file)\n"
    files["report"] = out / "report.md"
    atomic_write_text(files["report"], text)
    return files
