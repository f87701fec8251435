"""Reproduce the paper's two comparisons (Zhao & Wu 2014, §3) and write data, figures and tables.

    python -m flexbeam.reports.reproduce [--quick] [--out docs]

* case 1 (``transport``, SPEC §6): models Un, Sz, F, full 230 s run, window 195–230 s
  (the paper's Figs. 2–3: X(t) of both ends and their X–Y paths);
* case 2 (``spinup`` at fac = 0.8 and 1.2, 60 s): models Sz, Z, F (Figs. 4–9: X–Y paths of the
  left end, the midpoint and the right end after the spin-up, 20–60 s).

Everything goes through the public Python API (:func:`flexbeam.simulate`, :func:`flexbeam.io.
write_result`, :func:`flexbeam.reports.plot.plot_runs`).  Output under ``--out`` (default ``docs``):

* ``data/<case>_<model>.csv`` (+ ``.meta.json``; a diverged run as ``.partial.csv``),
* ``figures/*.png``,
* ``data/reproduce_summary.md`` (the tables) and ``data/reproduce_summary.json`` (the numbers).

``--quick``: 2 bending and 1 axial mode, rtol 1e-6, output to ``out/reproduce-quick`` unless
``--out`` is given -- a smoke test of the pipeline, not the documented numbers.
The full run takes about two minutes of CPU (F with 2 axial modes on the transport is the bulk).
"""

from __future__ import annotations

import argparse
import io as _io
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["main", "run_all", "PAPER_CASE1"]

#: The paper's case-1 numbers (end x in the window 195–230 s and the residual vibration range).
PAPER_CASE1 = {
    "Un": {"x_range": (199.0, 202.0), "vibration": "≈ 2–3 m"},
    "Sz": {"x_range": (197.0, 203.0), "vibration": "≈ 5–6 m"},
    "F": {"x_range": (197.0, 203.0), "vibration": "≈ 5–6 m"},
}
CASE1_MODELS = ("Un", "Sz", "F")
CASE2_MODELS = ("Sz", "Z", "F")
CASE2_FACS = (0.8, 1.2)
WINDOW1 = (195.0, 230.0)
WINDOW2 = (20.0, 60.0)


@dataclass(frozen=True)
class Settings:
    n_bending: int = 4
    n_axial: int = 2
    rtol: float | None = None  # the runtime's default (1e-8)
    quick: bool = False


def _log(msg: str) -> None:
    print(f"[reproduce] {msg}", file=sys.stderr, flush=True)


def _run(scene, model: str, st: Settings, **kw):
    import flexbeam

    na = None if model == "Sz" else st.n_axial
    t0 = time.perf_counter()
    res = flexbeam.simulate(scene, model, n_axial=na, n_bending=st.n_bending, rtol=st.rtol, **kw)
    _log(f"{scene.name} {dict(scene.params).get('fac', '')} {model}: {res.status} "
         f"({res.method}, nfev {res.nfev}, {time.perf_counter() - t0:.1f} s wall)")
    return res


def _write(res, path: Path) -> Path:
    from flexbeam.io import write_result

    return write_result(res, path).csv


def _end_deflections(res) -> np.ndarray:
    """u2 at the left and right ends over the run, shape (nt, 2) [m]."""
    mdl = res.model
    L = mdl.beam.length
    phi = mdl.points([-0.5 * L, 0.5 * L]).phi
    return res.nu[:, 3 + mdl.n_axial:] @ phi.T


def _window(res, w) -> np.ndarray:
    return (res.t >= w[0] - 1e-9) & (res.t <= w[1] + 1e-9)


# --------------------------------------------------------------------------------------------
# case 1
# --------------------------------------------------------------------------------------------
def case1_metrics(res) -> dict:
    """End motion near the target: the paper's window 195–230 s, and 205–230 s (all loads off:
    the residual vibration), split into the frame part and the elastic part."""
    L = res.model.beam.length
    out: dict = {"model": res.model.name, "status": res.status, "cpu_time": res.cpu_time,
                 "wall_time": res.wall_time,
                 "nfev": res.nfev, "method": res.method, "axial": res.axial,
                 "n_axial": res.model.n_axial, "n_bending": res.model.n_bending}
    t_off = res.scene.params["T_e"] + res.scene.params["tau"]
    for wname, w in (("window", WINDOW1), ("residual", (t_off, WINDOW1[1]))):
        m = _window(res, w)
        th = res.nu[m, 2]
        c, s = np.cos(th), np.sin(th)
        part: dict = {"t0": w[0], "t1": w[1]}
        for key, sign in (("l", -1.0), ("r", 1.0)):
            xy = res.points[key][m]
            frame = res.nu[m, :2] + sign * 0.5 * L * np.c_[c, s]  # end of the undeformed frame
            elastic = xy - frame
            part[key] = {
                "x_min": float(xy[:, 0].min()), "x_max": float(xy[:, 0].max()),
                "x_range": float(np.ptp(xy[:, 0])), "x_mean": float(xy[:, 0].mean()),
                "y_min": float(xy[:, 1].min()), "y_max": float(xy[:, 1].max()),
                "y_range": float(np.ptp(xy[:, 1])),
                "frame_x_mean": float(frame[:, 0].mean()),
                "frame_x_range": float(np.ptp(frame[:, 0])),
                "elastic_x_range": float(np.ptp(elastic[:, 0])),
                "elastic_x_mean": float(elastic[:, 0].mean()),
            }
        part["theta_offset_mean"] = float(th.mean() - math.pi / 2)
        part["theta_range"] = float(np.ptp(th))
        d = _end_deflections(res)[m]
        part["max_end_deflection"] = float(np.abs(d).max())
        out[wname] = part
    after = res.t >= t_off - 1e-9
    out["theta_rate_after_loads"] = float(np.polyfit(res.t[after], res.nu[after, 2], 1)[0])
    out["angular_momentum_after_loads"] = float(res.angular_momentum[after].mean())
    pr = res.scene.params
    mid = int(np.argmin(np.abs(res.t - 0.5 * pr["T_e"])))
    out["angular_momentum_cruise"] = float(res.angular_momentum[mid])
    out["angular_momentum_rigid_cruise"] = float(res.model.beam.J_s * pr["theta_m"] / pr["T_e"])
    out["omega_cruise"] = float(res.nud[mid, 2])
    out["theta_offset_final"] = float(res.nu[-1, 2] - math.pi / 2)
    out["centroid_final"] = [float(res.nu[-1, 0]), float(res.nu[-1, 1])]
    out["left_final"] = [float(v) for v in res.points["l"][-1]]
    out["right_final"] = [float(v) for v in res.points["r"][-1]]
    out["max_end_deflection"] = float(np.abs(_end_deflections(res)).max())
    return out


def _case1_tables(metrics: list[dict]) -> str:
    rows = [
        "| model | left end X, 195–230 s [m] | right end X, 195–230 s [m] | left end X after "
        "the loads, 205–230 s [m] (range) | right end X, 205–230 s [m] (range) | paper: end X "
        "| paper: residual range |",
        "|---|---|---|---|---|---|---|",
    ]
    for mt in metrics:
        w, r = mt["window"], mt["residual"]
        paper = PAPER_CASE1.get(mt["model"], {})
        pr = paper.get("x_range")
        rows.append(
            f"| {mt['model']} | {w['l']['x_min']:.2f}–{w['l']['x_max']:.2f} | "
            f"{w['r']['x_min']:.2f}–{w['r']['x_max']:.2f} | "
            f"{r['l']['x_min']:.2f}–{r['l']['x_max']:.2f} ({r['l']['x_range']:.2f}) | "
            f"{r['r']['x_min']:.2f}–{r['r']['x_max']:.2f} ({r['r']['x_range']:.2f}) | "
            + (f"{pr[0]:g}–{pr[1]:g} | {paper['vibration']} |" if pr else "– | – |"))
    rows += [
        "",
        "Decomposition after the loads (205–230 s): X of an end = X of the undeformed frame's end "
        "r0 + A(θ)(±L/2, 0) (offset by (L/2)·sin(θ − π/2) ≈ ±100 (θ − π/2) for the left/right "
        "end) + the elastic part (the bending deflection u2 seen along X).",
        "",
        "| model | θ − π/2, mean [rad] | θ range [rad] | mean X − 200, left / right [m] | "
        "elastic X range, left / right [m] | max end deflection \\|u2\\| [m] | θ(230 s) − π/2 "
        "[rad] | θ̇ after 205 s [rad/s] | wall time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for mt in metrics:
        r = mt["residual"]
        rows.append(
            f"| {mt['model']} | {r['theta_offset_mean']:+.4f} | {r['theta_range']:.2e} | "
            f"{r['l']['x_mean'] - 200:+.2f} / {r['r']['x_mean'] - 200:+.2f} | "
            f"{r['l']['elastic_x_range']:.2f} / {r['r']['elastic_x_range']:.2f} | "
            f"{r['max_end_deflection']:.2f} | {mt['theta_offset_final']:+.4f} | "
            f"{mt['theta_rate_after_loads']:+.1e} | {mt['wall_time']:.1f} |")
    rows += ["", "Angular momentum about the centroid in the cruise (t = T_e/2; loads off) against "
             "the rigid body's J_s θ_m/T_e, and after all loads:", ""]
    for mt in metrics:
        h, h0 = mt["angular_momentum_cruise"], mt["angular_momentum_rigid_cruise"]
        rows.append(f"- {mt['model']}: H = {h:.1f} kg m²/s vs {h0:.1f} ({(h - h0) / h0:+.2%}); "
                    f"θ̇ = {mt['omega_cruise']:.5e} rad/s; after the loads H = "
                    f"{mt['angular_momentum_after_loads']:.1f} kg m²/s")
    rows += ["", "End points at 230 s (target (200, 100) and (200, 300)), centroid:", ""]
    for mt in metrics:
        lf, rf, cf = mt["left_final"], mt["right_final"], mt["centroid_final"]
        rows.append(f"- {mt['model']}: left ({lf[0]:.2f}, {lf[1]:.2f}), right ({rf[0]:.2f}, "
                    f"{rf[1]:.2f}), centroid ({cf[0]:.6f}, {cf[1]:.6f})")
    return "\n".join(rows)


def parasitic_torque(model: str = "Sz", n_bending: int = 4, t_end: float = 10.0) -> dict:
    """The start of the transport: ∫ (Q_θ of the loads − their moment on the undeformed arms) dt
    against the angular-momentum deficit H(t_end) − J_s θ̇_d of the coupled model."""
    import flexbeam
    from flexbeam.scenes import builtin_scene

    sc = builtin_scene("transport", t_end=t_end, dt_out=0.01)
    r = flexbeam.simulate(sc, model, n_bending=n_bending)
    m = r.model
    pf = sc.point_forces
    P = m.points([p.x for p in pf])
    par = np.empty(len(r.t))
    for k, (t, nu) in enumerate(zip(r.t, r.nu)):
        fb = np.zeros((len(pf), 2))
        fi = np.zeros((len(pf), 2))
        for i, p in enumerate(pf):
            (fb if p.frame == "body" else fi)[i] = (p.fx(t), p.fy(t))
        c, s = math.cos(nu[2]), math.sin(nu[2])
        rigid = 0.0
        for i, p in enumerate(pf):
            f = fi[i] + np.array([c * fb[i, 0] - s * fb[i, 1], s * fb[i, 0] + c * fb[i, 1]])
            rigid += p.x * (c * f[1] - s * f[0])  # (A (x, 0)) × f
        par[k] = m.load_projection(nu, P, fb, fi)[2] - rigid
    integral = float(np.sum(0.5 * (par[1:] + par[:-1]) * np.diff(r.t)))
    deficit = float(r.angular_momentum[-1] - m.beam.J_s * sc.params["theta_m"] / sc.params["T_e"])
    return {"model": model, "t_end": t_end, "integral": integral, "deficit": deficit,
            "peak": float(par[np.argmax(np.abs(par))])}


def tau_sensitivity(taus=(2.5, 5.0, 10.0), n_bending: int = 4) -> list[dict]:
    """Residual X range of the ends after the loads and frame-angle offset vs the smoothing τ
    (Un without axial dofs -- they do not move X at θ = π/2 -- and Sz; both cheap)."""
    import flexbeam
    from flexbeam.scenes import builtin_scene

    rows = []
    for tau in taus:
        sc = builtin_scene("transport", tau=tau)
        for model, kw in (("Un", {"n_axial": 0}), ("Sz", {})):
            r = flexbeam.simulate(sc, model, n_bending=n_bending, **kw)
            w = r.t >= sc.params["T_e"] + tau - 1e-9
            xl, xr = r.points["l"][w, 0], r.points["r"][w, 0]
            rows.append({"tau": tau, "model": model, "status": r.status,
                         "left": [float(xl.min()), float(xl.max())],
                         "right": [float(xr.min()), float(xr.max())],
                         "range": float(max(np.ptp(xl), np.ptp(xr))),
                         "theta_offset": float(r.nu[w, 2].mean() - math.pi / 2)})
    return rows


# --------------------------------------------------------------------------------------------
# case 2
# --------------------------------------------------------------------------------------------
def case2_metrics(res, fac: float) -> dict:
    m = _window(res, WINDOW2)
    out: dict = {"model": res.model.name, "fac": fac, "status": res.status,
                 "message": res.message, "t_reached": float(res.t[-1]) if len(res.t) else 0.0,
                 "cpu_time": res.cpu_time, "nfev": res.nfev, "method": res.method, "axial": res.axial,
                 "warnings": [{"t": t, "message": w} for t, w in res.warnings]}
    d = _end_deflections(res)
    out["max_end_deflection"] = float(np.abs(d).max())
    # first time the end deflection exceeds 5 % of L (the small-deformation limit)
    big = np.flatnonzero(np.abs(d).max(axis=1) > 0.05 * res.model.beam.length)
    out["t_deflection_5pct"] = float(res.t[big[0]]) if big.size else None
    # exponential growth of the first rise (2 m < deflection < 20 m) against the linearised
    # rate sqrt(θ̇² − ω_1²/(1 + R11)) of mode 1 of the zero-order models (SPEC §4)
    dm = np.abs(d).max(axis=1)
    first20 = np.flatnonzero(dm > 20.0)
    if first20.size:
        j = int(first20[0])
        i = j
        while i > 0 and dm[i - 1] > 2.0:
            i -= 1
        sel = slice(i, j)
        if j - i >= 5:
            rate = float(np.polyfit(res.t[sel], np.log(dm[sel]), 1)[0])
            I = res.model.integrals
            w1sq = float(I.Kphi[0, 0] / (1.0 + I.Rphiphi[0, 0]))
            om = float(res.nud[sel, 2].mean())
            out["growth_rate_fit"] = rate
            out["growth_fit_interval"] = [float(res.t[sel][0]), float(res.t[sel][-1])]
            out["growth_rate_linearised"] = math.sqrt(max(om**2 - w1sq, 0.0))
            out["growth_omega_mean"] = om
    if m.any():
        rl = np.hypot(*(res.points["l"][m] - res.points["m"][m]).T)
        rr = np.hypot(*(res.points["r"][m] - res.points["m"][m]).T)
        r0l = np.hypot(*res.points["l"][m].T)
        r0r = np.hypot(*res.points["r"][m].T)
        out["radius_left_from_mid"] = [float(rl.min()), float(rl.max())]
        out["radius_right_from_mid"] = [float(rr.min()), float(rr.max())]
        out["radius_ends_from_origin"] = [float(min(r0l.min(), r0r.min())),
                                          float(max(r0l.max(), r0r.max()))]
        out["midpoint_max_distance"] = float(np.hypot(*res.points["m"][m].T).max())
        out["max_end_deflection_window"] = float(np.abs(d[m]).max())
        out["omega_window"] = [float(res.nud[m, 2].min()), float(res.nud[m, 2].max())]
    return out


def _case2_table(metrics: list[dict], omega_c: float) -> str:
    rows = [
        "| fac | model | status | max end deflection [m] | t where deflection > 5 % L [s] | "
        "end distance from midpoint, 20–60 s [m] | midpoint max distance from (0,0) [m] | "
        "θ̇ in 20–60 s [rad/s] | growth rate of the first rise: fit / linearised [1/s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for mt in metrics:
        rad = mt.get("radius_left_from_mid"), mt.get("radius_right_from_mid")
        radius = (f"{min(rad[0][0], rad[1][0]):.2f}–{max(rad[0][1], rad[1][1]):.2f}"
                  if rad[0] else "–")
        om = mt.get("omega_window")
        t5 = mt["t_deflection_5pct"]
        rows.append(
            f"| {mt['fac']:g} | {mt['model']} | {mt['status']} | {mt['max_end_deflection']:.3g} | "
            f"{'–' if t5 is None else f'{t5:.1f}'} | {radius} | "
            f"{mt.get('midpoint_max_distance', math.nan):.3g} | "
            + (f"{om[0]:.4f}–{om[1]:.4f} | " if om else "– | ")
            + (f"{mt['growth_rate_fit']:.3f} / {mt['growth_rate_linearised']:.3f} "
               f"({mt['growth_fit_interval'][0]:.1f}–{mt['growth_fit_interval'][1]:.1f} s) |"
               if "growth_rate_fit" in mt else "– |"))
    rows.append("")
    rows.append(f"ω_c = {omega_c:.5f} rad/s (first free-free bending frequency); the spin-up "
                "torque brings a rigid body to fac·ω_c.")
    return "\n".join(rows)


def _agreement(results: dict, fac: float) -> dict:
    """Largest distance between the end/midpoint positions of Sz or Z and F in 20–60 s."""
    ref = results[(fac, "F")]
    out = {}
    for model in ("Sz", "Z"):
        r = results.get((fac, model))
        if r is None:
            continue
        n = min(len(r.t), len(ref.t))
        m = _window(ref, WINDOW2)[:n]
        d = max(float(np.hypot(*(r.points[k][:n][m] - ref.points[k][:n][m]).T).max())
                if m.any() else math.nan for k in ("l", "m", "r"))
        out[model] = d
    return out


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------
def _theta_figure(results1: dict, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flexbeam.io import atomic_write_bytes
    from flexbeam.scenes.profiles import SmoothedRampAcceleration

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    styles = ("-", "--", "-.")
    for k, (name, r) in enumerate(results1.items()):
        pr = r.scene.params
        rigid = SmoothedRampAcceleration(pr["theta_m"] / pr["T_e"], pr["tau"], pr["T_e"])
        th_rigid = np.array([rigid.displacement(t) for t in r.t])
        ax1.plot(r.t, r.nu[:, 2] - th_rigid, styles[k % 3], label=name, lw=1.2)
        d = _end_deflections(r)
        ax2.plot(r.t, d[:, 1], styles[k % 3], label=name, lw=1.0)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("θ(t) − θ_rigid(t) [rad]")
    ax1.set_title("frame angle minus the rigid-body motion of the loads")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("u2 at the right end [m]")
    ax2.set_title("bending deflection of the right end (body frame)")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("transport (case 1): frame angle and deflection")
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(path, buf.getvalue())


def _deflection_figure(results2: dict, path: Path, omega_c: float) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flexbeam.io import atomic_write_bytes

    fig = Figure(figsize=(12, 8), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    styles = {"Sz": "-", "Z": "--", "F": "-."}
    for col, fac in enumerate(CASE2_FACS):
        ax, axr = axes[0, col], axes[1, col]
        for model in CASE2_MODELS:
            r = results2.get((fac, model))
            if r is None:
                continue
            d = np.abs(_end_deflections(r)).max(axis=1)
            lab = model + ("" if r.ok else f" [{r.status} at {r.t[-1]:.1f} s]")
            ax.semilogy(r.t, np.maximum(d, 1e-6), styles[model], label=lab, lw=1.2)
            rad = np.hypot(*r.points["r"].T) - 0.5 * r.model.beam.length
            axr.plot(r.t, rad, styles[model], label=lab, lw=1.0)
        L = 200.0
        ax.axhline(0.05 * L, color="0.5", lw=0.8, ls=":")
        ax.text(0.5, 0.05 * L * 1.2, "5 % of L (small-deformation limit)", fontsize="small",
                color="0.35")
        ax.axhline(L, color="0.3", lw=0.8, ls=":")
        ax.text(0.5, L * 1.2, "L (the runtime stops: status 'diverged')", fontsize="small",
                color="0.3")
        ax.set_ylim(1e-2, 3e3)
        ax.set_title(f"spin-up to fac = {fac:g}: θ̇ → {fac * omega_c:.3f} rad/s (ω_c = "
                     f"{omega_c:.4f})")
        ax.set_ylabel("max |u2| of the two ends [m]")
        axr.set_ylabel("distance of the right end from (0, 0) − L/2 [m]")
        axr.set_xlabel("t [s]")
        for a_ in (ax, axr):
            a_.grid(True, which="both", alpha=0.3)
            a_.legend(fontsize="small", loc="upper right", ncol=3)
    fig.suptitle("spinup (case 2): bending deflection of the ends and departure from the "
                 "circle of radius L/2")
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(path, buf.getvalue())


def reduced_vs_integrated(runs, st: Settings) -> list[dict]:
    """Every run whose axial dofs the default reduced, rerun with them integrated
    (axial='dynamic'): the largest distance of the ends and the midpoint over the whole run."""
    from flexbeam.tools.advisor_check import tracked_error

    rows = []
    for label, res in runs:
        if res.axial != "reduced":
            continue
        ref = _run(res.scene, res.model.name, st, axial="dynamic")
        rows.append({"case": label, "model": res.model.name, "status": [res.status, ref.status],
                     "distance_m": tracked_error(res, ref), "cpu_reduced_s": res.cpu_time,
                     "cpu_integrated_s": ref.cpu_time})
    return rows


# --------------------------------------------------------------------------------------------
def run_all(out: Path, st: Settings) -> dict:
    from flexbeam.structure.modes import first_bending_frequency, Beam
    from flexbeam.reports.plot import plot_runs
    from flexbeam.scenes import builtin_scene

    data, figs = out / "data", out / "figures"
    data.mkdir(parents=True, exist_ok=True)
    figs.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    omega_c = first_bending_frequency(Beam.paper())

    # case 1 ------------------------------------------------------------------------------
    scene1 = builtin_scene("transport")
    results1, csv1 = {}, []
    for model in CASE1_MODELS:
        r = _run(scene1, model, st)
        results1[model] = r
        csv1.append(_write(r, data / f"transport_{model}.csv"))
    plot_runs(csv1, figs / "case1_transport_ends.png", kind="transport", window=WINDOW1,
              title="case 1, transport: ends near the target (paper Figs. 2–3)")
    plot_runs(csv1, figs / "case1_transport_paths.png", kind="paths", window=WINDOW1,
              title="case 1, transport: X–Y paths of the ends and the midpoint")
    _theta_figure(results1, figs / "case1_transport_theta.png")
    m1 = [case1_metrics(results1[m]) for m in CASE1_MODELS]
    par = [parasitic_torque(m, n_bending=st.n_bending) for m in ("Sz",)]
    sens = tau_sensitivity(n_bending=st.n_bending)
    _log("case 1 diagnostics done (parasitic torque, tau sensitivity)")

    # case 2 ------------------------------------------------------------------------------
    results2, m2, agree = {}, [], {}
    for fac in CASE2_FACS:
        scene2 = builtin_scene("spinup", fac=fac)
        csvs = []
        for model in CASE2_MODELS:
            r = _run(scene2, model, st)
            results2[(fac, model)] = r
            csvs.append(_write(r, data / f"spinup_fac{fac:g}_{model}.csv"))
            m2.append(case2_metrics(r, fac))
        figs_no = "4–6" if fac == CASE2_FACS[0] else "7–9"
        plot_runs(csvs, figs / f"case2_spinup_fac{fac:g}_paths.png", kind="paths",
                  window=WINDOW2,
                  title=f"case 2, spin-up to fac = {fac:g}: X–Y paths after the spin-up "
                  f"(paper Figs. {figs_no})")
        agree[fac] = _agreement(results2, fac)
    _deflection_figure(results2, figs / "case2_spinup_deflection.png", omega_c)

    labelled = ([("case 1", r) for r in results1.values()]
                + [(f"case 2 fac {f:g}", r) for (f, _), r in results2.items()])
    red = reduced_vs_integrated(labelled, st)
    _log("reduced against integrated axial dofs done")

    # tables -------------------------------------------------------------------------------
    elapsed = time.perf_counter() - t_start
    head = ("# Reproduction of the paper's comparisons: numbers\n\n"
            "Written by `python -m flexbeam.reports.reproduce"
            + (" --quick" if st.quick else "") + "`"
            f" (n_bending = {st.n_bending}, n_axial = {st.n_axial} for the models with axial "
            f"dofs, rtol = {st.rtol or 1e-8:g}; {elapsed:.0f} s wall).\n\n"
            "Axial dofs as `simulate()`'s default `axial='auto'` treated them (docs/axial.md): "
            + "; ".join(f"{lab}: " + ", ".join(f"{r.model.name} {r.axial}" for lb, r in labelled
                                               if lb == lab and r.model.n_axial)
                        for lab in dict.fromkeys(lb for lb, _ in labelled))
            + ".\n")
    md = [head, "## Case 1: transport, ends near the target\n", _case1_tables(m1)]
    md += ["", "Parasitic torque of the dead thruster forces on the deflected arms over the start "
           "of the transport (0–10 s):", ""]
    for p in par:
        md.append(f"- {p['model']}: ∫ (Q_θ − moment on the undeformed arms) dt = "
                  f"{p['integral']:.2f} N m s; H(10 s) − J_s θ_m/T_e = {p['deficit']:.2f} kg m²/s; "
                  f"peak {p['peak']:.1f} N m")
    md += ["", "Sensitivity to the smoothing time τ (not given by the paper): X of the ends after "
           "the loads (t ≥ T_e + τ)", "",
           "| τ [s] | model | left end X [m] | right end X [m] | range [m] | θ − π/2 [rad] |",
           "|---|---|---|---|---|---|"]
    for r in sens:
        md.append(f"| {r['tau']:g} | {r['model']} | {r['left'][0]:.2f}–{r['left'][1]:.2f} | "
                  f"{r['right'][0]:.2f}–{r['right'][1]:.2f} | {r['range']:.2f} | "
                  f"{r['theta_offset']:+.4f} |")
    md += ["", "## Case 2: spin-up\n", _case2_table(m2, omega_c), "",
           "Largest distance between the positions (ends, midpoint) of Sz/Z and F in 20–60 s:", ""]
    for fac, a in agree.items():
        md.append(f"- fac = {fac:g}: " + ", ".join(f"{k}–F {v:.3g} m" for k, v in a.items()))
    md.append("")
    md += ["## Reduced against integrated axial dofs\n",
           "Each run above whose axial dofs the default reduced, rerun with them integrated "
           "(`axial='dynamic'`): largest distance of the ends and the midpoint over the whole run, "
           "and the CPU time of both.", "",
           "| case | model | distance [m] | CPU reduced [s] | CPU integrated [s] |", "|---|---|---|---|---|"]
    for r in red:
        md.append(f"| {r['case']} | {r['model']} | {r['distance_m']:.2g} | {r['cpu_reduced_s']:.3f} | "
                  f"{r['cpu_integrated_s']:.3f} |")
    md.append("")
    from flexbeam.io import atomic_write_text

    atomic_write_text(data / "reproduce_summary.md", "\n".join(md) + "\n")
    summary = {"settings": st.__dict__, "omega_c": omega_c, "case1": m1,
               "case1_parasitic_torque": par, "case1_tau_sensitivity": sens, "case2": m2,
               "case2_agreement": {f"{k:g}": v for k, v in agree.items()},
               "reduced_vs_integrated": red, "wall_time": elapsed}
    atomic_write_text(data / "reproduce_summary.json", json.dumps(summary, indent=2) + "\n")
    _log(f"done in {elapsed:.0f} s: {data / 'reproduce_summary.md'}")
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m flexbeam.reports.reproduce",
                                description="Reproduce the paper's case 1 (transport) and case 2 "
                                "(spin-up) comparisons: CSVs, figures and tables.")
    p.add_argument("--quick", action="store_true",
                   help="2 bending + 1 axial mode, rtol 1e-6 (a smoke test; default output "
                   "out/reproduce-quick)")
    p.add_argument("--out", default=None, help="output directory (default docs, or "
                   "out/reproduce-quick with --quick)")
    args = p.parse_args(argv)
    if args.quick:
        st = Settings(n_bending=2, n_axial=1, rtol=1e-6, quick=True)
        out = Path(args.out or "out/reproduce-quick")
    else:
        st = Settings()
        out = Path(args.out or "docs")
    summary = run_all(out, st)
    print((out / "data" / "reproduce_summary.md").read_text(encoding="utf-8"))
    bad = [m for m in summary["case1"] if m["status"] != "success"]
    return 1 if bad else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
