"""The crosscheck report (Markdown), the overlay figure and the files (flexbeam.references.crosscheck)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flexbeam.references.ancf import TRACKED, _POINT_LABEL, AncfResult
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: flexbeam.references.crosscheck imports this module
    from flexbeam.references.crosscheck import Crosscheck, _ModelRun  # noqa: F401
from flexbeam.errors import OptionError

def _deflection(xy: np.ndarray, c: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Transverse coordinate of a point relative to a run's own mean axis (centroid, theta)."""
    return -np.sin(theta) * (xy[:, 0] - c[:, 0]) + np.cos(theta) * (xy[:, 1] - c[:, 1])


# ============================================================================================
# report
# ============================================================================================
def _g(x: float, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def _model_desc(run: _ModelRun) -> tuple[str, str]:
    r = run.result
    m = r.model
    eff = ", ".join(e for e in ("axial", "inertial", "centrifugal", "coriolis",
                                "foreshortening", "rotary", "relief") if e in m.effects) or "none"
    return (f"model {m.name} (effects {eff}; n_axial = {m.n_axial}, n_bending = {m.n_bending})",
            f"{r.method}, rtol = {r.rtol:g}, atol = {r.atol:g}")


def _ancf_desc(a: AncfResult) -> tuple[str, str]:
    return (f"{a.elements} ANCF cable elements (element length {a.scene.beam.length / a.elements:.4g} m)",
            f"RK44, h = {a.step:.4g} s ({a.step / a.stability_limit:.2f} × the stability limit "
            f"{a.stability_limit:.4g} s), {a.nsteps} steps")


def _resolution(cc: Crosscheck, p: str, what: str = "position") -> float:
    if cc.convergence is None:
        return math.nan
    return cc.convergence["points"][p][what]["max"]


def _mean_wc(run: _ModelRun) -> float | None:
    """max |∫γ w_c dV| / M_b = max |½ ηᵀ Cmean η| / M_b along a run with foreshortening."""
    r = run.result
    m = r.model
    if "foreshortening" not in m.effects or "relief" in m.effects or m.n_bending == 0 or len(r.t) == 0:
        return None  # with `relief` the mean of w_c is kept: the frame is at the deformed centroid
    eta = r.nu[:, 3 + m.n_axial:]
    C = np.asarray(m.integrals.Cmean, float)
    vals = 0.5 * np.einsum("ti,ij,tj->t", eta, C, eta) / float(m.integrals.Mb)
    vals = vals[np.isfinite(vals)]
    return float(np.max(np.abs(vals))) if vals.size else None


def report(cc) -> str:
    sc, mr, an, rf = cc.scene, cc.model, cc.ancf, cc.refined
    mname = mr.name
    lines: list[str] = []
    add = lines.append
    add(f"# Cross-check of scene `{sc.name}`: model {mname} vs a geometrically exact beam "
        f"(Exudyn ANCF)")
    add("")
    add(sc.describe().replace("\n", "  \n"))
    add("")
    params = dict(getattr(sc, "params", {}))
    if params and "source" not in params:  # a built-in: show what differs from its defaults
        try:
            from flexbeam.scenes import builtin_defaults

            defaults = builtin_defaults(sc.name)
        except Exception:  # noqa: BLE001 - a scene built by hand
            defaults = {}
        changed = {k: v for k, v in params.items() if defaults.get(k) != v}
        add("Parameters: " + (", ".join(f"`{k} = {v:g}`" if isinstance(v, float) else
                                        f"`{k} = {v}`" for k, v in changed.items())
                              or "the defaults") + ".")
        add("")
    elif params:
        add(f"Scene file: `{params['source']}`.")
        add("")
    add("## Runs")
    add("")
    mdesc, mint = _model_desc(mr)
    adesc, aint = _ancf_desc(an)
    head = ["", f"model {mname}", "ANCF reference"]
    rows = [["what", mdesc, adesc], ["integrator", mint, aint],
            ["status", f"{mr.status}: {mr.message}", f"{an.status}: {an.message}"],
            ["samples", str(len(mr.t)), str(len(an.t))],
            ["wall time [s]", _g(mr.wall_time), _g(an.wall_time)],
            ["CPU time [s]", _g(mr.cpu_time), _g(an.cpu_time)]]
    if rf is not None:
        head.append("ANCF refined")
        rdesc, rint = _ancf_desc(rf)
        for row, v in zip(rows, [rdesc, rint, f"{rf.status}: {rf.message}", str(len(rf.t)),
                                 _g(rf.wall_time), _g(rf.cpu_time)]):
            row.append(v)
    add("| " + " | ".join(head) + " |")
    add("|" + "---|" * len(head))
    for row in rows:
        add("| " + " | ".join(row) + " |")
    add("")
    if mr.status != "success":
        add(f"**The model run did not succeed ({mr.status}: {mr.message}).** The distances "
            f"below cover its samples up to t = {mr.t[-1] if len(mr.t) else 0:g} s.")
        add("")
    if an.status != "success":
        add(f"**The ANCF reference did not succeed ({an.status}: {an.message}): the comparison "
            "is not trustworthy.**")
        add("")
    d = cc.distance
    add(f"## Distance model {mname} − ANCF")
    add("")
    add(f"Over {d['samples']} common samples, t = 0 … {d['t_end']:g} s.  *Position*: "
        "|r_model − r_ANCF|.  *Deflection*: difference of the transverse coordinate of the point "
        "relative to each run's own mean axis (centroid and theta).  *Reference accuracy*: the "
        "largest change of the ANCF solution when mesh and step are refined once.")
    add("")
    add("| point | max position [m] | RMS position [m] | at t [s] | final [m] | max deflection [m] "
        "| RMS deflection [m] | reference accuracy [m] |")
    add("|---|---|---|---|---|---|---|---|")
    worst = (None, -1.0)
    for p in cc.points:
        e = d["points"][p]
        pos = e["position"]
        de = e.get("deflection")
        res = _resolution(cc, p)
        label = _POINT_LABEL.get(p, f"point {p}")
        add(f"| {label} | {_g(pos['max'])} | {_g(pos['rms'])} | {_g(pos['t_max'], 4)} | "
            f"{_g(pos['final'])} | {_g(de['max']) if de else '–'} | "
            f"{_g(de['rms']) if de else '–'} | {_g(res)} |")
        if p != "c" and math.isfinite(pos["max"]) and pos["max"] > worst[1]:
            worst = (p, pos["max"])
    th = d["theta"]
    add(f"| theta [rad] | {_g(th['max'])} | {_g(th['rms'])} | {_g(th['t_max'], 4)} | "
        f"{_g(th['final'])} | | | "
        f"{_g(cc.convergence['theta']['max']) if cc.convergence else '–'} |")
    add("")
    if worst[0] is not None:
        p, dist = worst
        res = _resolution(cc, p)
        label = _POINT_LABEL.get(p, f"point {p}")
        if math.isfinite(res):
            if dist > 10.0 * res:
                add(f"The largest distance, {dist:.3g} m at the {label}, is {dist / max(res, 1e-300):.2g} "
                    f"times the accuracy of the reference ({res:.2g} m): it is the model's error "
                    "on this maneuver, not the reference's.")
            else:
                add(f"The largest distance, {dist:.3g} m at the {label}, is not well above the "
                    f"accuracy of the reference ({res:.2g} m): refine the reference "
                    f"(`--elements {2 * an.elements}`) before reading it as the model's error.")
        else:
            add(f"The largest distance is {dist:.3g} m at the {label} (reference accuracy not "
                "estimated: run without `--no-refine`).")
        add("")
    wc = _mean_wc(mr)
    if wc is not None:
        add(f"Diagnostic: model {mname} leaves the mean of the foreshortening w_c uncompensated "
            f"(SPEC §1); it shifts all the model's points along its axis with respect to the "
            f"true centroid by up to {wc:.3g} m (the preset FR keeps it: effect 'relief').")
        add("")
    add("## Convergence of the ANCF reference")
    add("")
    add(f"Used: {adesc}; {aint}.")
    if rf is not None and cc.convergence is not None:
        rdesc, rint = _ancf_desc(rf)
        add(f"Refined once: {rdesc}; {rint}.")
        add("")
        add("| point | max change, position [m] | RMS change [m] | max change, deflection [m] |")
        add("|---|---|---|---|")
        for p in cc.points:
            e = cc.convergence["points"][p]
            de = e.get("deflection")
            add(f"| {_POINT_LABEL.get(p, f'point {p}')} | {_g(e['position']['max'])} | "
                f"{_g(e['position']['rms'])} | {_g(de['max']) if de else '–'} |")
        add(f"| theta [rad] | {_g(cc.convergence['theta']['max'])} | "
            f"{_g(cc.convergence['theta']['rms'])} | |")
    else:
        add("")
        add("Not refined (`--no-refine`): the accuracy of the reference is not estimated.")
    add("")
    add("## Energy and angular-momentum balance")
    add("")
    add("Residuals E(t) − E(0) − W(t) and H(t) − H(0) − ∫M dt, with W the work of the loads and "
        "∫M dt their angular impulse about the centroid (zero without loads: then these are the "
        "drifts of the conserved quantities).  Relative: to the largest |E|, |W| (|H|, |∫M|).")
    add("")
    add("| run | E(0) [J] | W(end) [J] | max energy residual [J] | relative | H(0) [kg m²/s] "
        "| ∫M dt (end) | max H residual | relative |")
    add("|---|---|---|---|---|---|---|---|---|")
    names = {"model": f"model {mname}", "ancf": f"ANCF {an.elements} el",
             "refined": f"ANCF {rf.elements} el" if rf else ""}
    for key, b in cc.balances.items():
        e, h = b["energy"], b["angmom"]
        add(f"| {names[key]} | {_g(e['initial'], 10)} | {_g(e['input'], 6)} | "
            f"{_g(e['max_residual'])} | {_g(e['relative'])} | {_g(h['initial'], 10)} | "
            f"{_g(h['input'], 6)} | {_g(h['max_residual'])} | {_g(h['relative'])} |")
    add("")
    add("The ANCF run has no rotary inertia of the section (the model's `rotary` effect, R_phiphi, "
        "has no counterpart) and its initial shape is the inextensible one centred on the "
        "scene's centroid (see docs/crosscheck.md).")
    add("")
    add(f"Exudyn {an.exudyn_version}; initial centroid correction {an.initial_info.get('centroid_shift', 0):.2g} m, "
        f"mean-axis correction {an.initial_info.get('axis_rotation', 0):.2g} rad.")
    add("")
    return "\n".join(lines)


# ============================================================================================
# plot
# ============================================================================================
def plot(cc, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    import io as _io

    from flexbeam.io import atomic_write_bytes

    mc, ac = cc.model.columns(), cc.ancf.columns()
    n = min(len(mc["t"]), len(ac["t"]))
    t = ac["t"][:n]
    fig = Figure(figsize=(13, 9), layout="constrained")
    (ax_p, ax_d), (ax_e, ax_b) = fig.subplots(2, 2)
    colors = {"l": "C0", "m": "C1", "r": "C2", "c": "C3"}
    mname = cc.model.name
    for p in ("l", "m", "r"):
        ax_p.plot(mc["x" + p][:n], mc["y" + p][:n], "-", color=colors[p], lw=1.0,
                  label=f"{_POINT_LABEL[p]}, {mname}")
        ax_p.plot(ac["x" + p][:n], ac["y" + p][:n], "--", color="k", lw=0.7)
    ax_p.plot([], [], "--", color="k", lw=0.7, label="ANCF")
    ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.set_xlabel("X [m]")
    ax_p.set_ylabel("Y [m]")
    ax_p.set_title("X–Y paths")
    cm = np.column_stack([mc["xc"][:n], mc["yc"][:n]])
    ca = np.column_stack([ac["xc"][:n], ac["yc"][:n]])
    for p in ("l", "m", "r"):
        dm = _deflection(np.column_stack([mc["x" + p][:n], mc["y" + p][:n]]), cm, mc["theta"][:n])
        da = _deflection(np.column_stack([ac["x" + p][:n], ac["y" + p][:n]]), ca, ac["theta"][:n])
        ax_d.plot(t, dm, "-", color=colors[p], lw=1.0, label=f"{_POINT_LABEL[p]}, {mname}")
        ax_d.plot(t, da, "--", color="k", lw=0.7)
    ax_d.plot([], [], "--", color="k", lw=0.7, label="ANCF")
    ax_d.set_xlabel("t [s]")
    ax_d.set_ylabel("deflection from the mean axis [m]")
    ax_d.set_title("deflection relative to the mean axis")
    tiny = 1e-12
    for p in cc.points[:4]:
        d = np.hypot(mc["x" + p][:n] - ac["x" + p][:n], mc["y" + p][:n] - ac["y" + p][:n])
        ax_e.semilogy(t, np.maximum(d, tiny), "-", color=colors.get(p), lw=1.0,
                      label=f"{_POINT_LABEL.get(p, p)}: {mname} − ANCF")
    if cc.refined is not None:
        rc = cc.refined.columns()
        k = min(n, len(rc["t"]))
        d = np.max([np.hypot(ac["x" + p][:k] - rc["x" + p][:k], ac["y" + p][:k] - rc["y" + p][:k])
                    for p in ("l", "m", "r")], axis=0)
        ax_e.semilogy(t[:k], np.maximum(d, tiny), ":", color="0.4", lw=1.2,
                      label=f"ANCF change on refinement ({cc.ancf.elements}→{cc.refined.elements} el)")
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel("distance [m]")
    ax_e.set_title("distance between the runs")
    for key, run, style in (("model", cc.model, "-"), ("ancf", cc.ancf, "--")):
        E, W = np.asarray(run.energy, float), np.asarray(run.work, float)
        H, I = np.asarray(run.angular_momentum, float), np.asarray(run.angular_impulse, float)
        if E.size == 0:
            continue
        tt = np.asarray(run.t, float)
        se = max(float(np.max(np.abs(E))), float(np.max(np.abs(W))), 1e-300)
        sh = max(float(np.max(np.abs(H))), float(np.max(np.abs(I))), 1e-300)
        lab = mname if key == "model" else "ANCF"
        ax_b.semilogy(tt, np.maximum(np.abs(E - E[0] - W) / se, 1e-17), style, color="C0",
                      lw=1.0, label=f"energy, {lab}")
        ax_b.semilogy(tt, np.maximum(np.abs(H - H[0] - I) / sh, 1e-17), style, color="C3",
                      lw=1.0, label=f"angular momentum, {lab}")
    ax_b.set_xlabel("t [s]")
    ax_b.set_ylabel("relative residual")
    ax_b.set_title("balance: |E − E0 − W|, |H − H0 − ∫M dt| (relative)")
    for ax in (ax_p, ax_d, ax_e, ax_b):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    fig.suptitle(f"crosscheck {cc.scene.name}: model {mname} vs ANCF ({cc.ancf.elements} elements)")
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())
    return path


# ============================================================================================
# files
# ============================================================================================
def write_crosscheck(cc, out_dir) -> dict:
    """Write model.csv, ancf.csv (+ .meta.json sidecars), ancf_refined.csv, report.md and
    overlay.png into ``out_dir`` (created if missing); returns {name: path}."""
    from flexbeam.io import atomic_write_text, write_result

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {str(out)!r} is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    files["model"] = write_result(cc.model, out / "model.csv").csv
    files["ancf"] = write_result(cc.ancf, out / "ancf.csv").csv
    if cc.refined is not None:
        files["refined"] = write_result(cc.refined, out / "ancf_refined.csv").csv
    files["plot"] = cc.plot(out / "overlay.png")
    report = cc.report()
    report += ("\n## Files\n\n" + "\n".join(
        f"- `{Path(p).name}`" for p in files.values()) + "\n- `report.md` (this file)\n")
    files["report"] = out / "report.md"
    atomic_write_text(files["report"], report)
    return files
