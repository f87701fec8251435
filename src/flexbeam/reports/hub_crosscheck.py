"""Hub scenes against the ANCF bus (issue 24): a bus with two arrays under closed-loop slews.

    python -m flexbeam.reports.hub_crosscheck [--out docs/data/hub_crosscheck.json] [--update-doc]
                                              [--from-data] [--figure]

Runs :func:`flexbeam.references.crosscheck.crosscheck` (model F, 6 clamped modes per array, no axial dofs)
on the scenes of :data:`CASES` — a bus with two 10 m arrays (Kane's beam) slewing 0.5 rad in 8 s under a
10 Hz PD, with a thruster across the array mounted at π; undamped, with Kelvin–Voigt damping β = 0.02 s,
with the PD's sensor a star tracker at an array's tip, and with its actuator a wheel on an array (the model
on the load-adapted basis) — each with the reference refined once (twice the elements, half the step), and
Kane's spin-up on the bus against the ground-clamped reference (flexbeam.references.ancf_hub). Writes the
distances, the refinement changes, the commands' difference and the CPU times to
``docs/data/hub_crosscheck.json``; :func:`render_markdown` turns it into the section of docs/crosscheck.md
between the markers, :func:`render_figure` draws docs/figures/hub_crosscheck.png from the slew's series
(tests/test_crosscheck_hub.py checks doc == data and recomputes the slews, slow).
Needs Exudyn (``pip install 'flexbeam[crosscheck]'``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

DATA = Path("docs/data/hub_crosscheck.json")
DOC = Path("docs/crosscheck.md")
FIGURE = Path("docs/figures/hub_crosscheck.png")
BEGIN = "<!-- hub-crosscheck:begin (python -m flexbeam.reports.hub_crosscheck --update-doc) -->"
END = "<!-- hub-crosscheck:end -->"
N_BENDING = 6
SERIES_STRIDE = 4


def slew_scene(beta: float = 0.0, t_end: float = 12.0, controller=None):
    """A bus (300 kg, 400 kg m², radius 1 m) with two 10 m arrays (Kane's beam) at 0 and π slews 0.5 rad in
    8 s under a 10 Hz PD on its angle (kp 600 N m/rad, kd 900 N m s/rad, the bus torque), while a thruster at
    the tip of the array mounted at π pushes across it (2 N peak, cosine in 4 s; its body frame is that array's
    mount frame). ``controller`` replaces the PD."""
    from flexbeam.scenes import AttitudeController, PointForce
    from flexbeam.scenes.hub import Appendage, Hub, HubScene, kane_beam
    from flexbeam.scenes.profiles import CosineTorque, Slew

    arm = dataclasses.replace(kane_beam(), damping=beta)
    pd = controller or AttitudeController(Slew(0.5, 0.0, 8.0), kp=600.0, kd=900.0, sample_rate=10.0, label="slew")
    return HubScene("bus-slew", "a bus with two arrays slews 0.5 rad in 8 s (PD, 10 Hz), a thruster on one array",
                    Hub(1.0, 300.0, 400.0), (Appendage(arm, 0.0, "north"), Appendage(arm, math.pi, "south")),
                    t_end=t_end, dt_out=0.05,
                    point_forces=(PointForce(10.0, "body", fy=CosineTorque(2.0, 4.0), member=1),), controllers=(pd,))


def controller_variants() -> dict:
    """name -> (controller, model basis): the PD's sensor a star tracker 2 m out on 'south' (the tangent angle
    there; at the tip, non-collocated with the bus torque, the same PD destabilises the arrays' first mode — in
    the model and in the reference), or its actuator a wheel at 3 m on 'south' (a point moment; the model on the
    load-adapted basis)."""
    from flexbeam.scenes import AttitudeController
    from flexbeam.scenes.profiles import Slew

    ref = Slew(0.5, 0.0, 8.0)
    return {
        "star tracker on an array, bus torque": (AttitudeController(
            ref, kp=600.0, kd=900.0, sample_rate=10.0, sensor="tangent", sensor_x=2.0, sensor_appendage="south",
            label="slew"), None),
        "bus angle, wheel on an array (load-adapted basis)": (AttitudeController(
            ref, kp=600.0, kd=900.0, sample_rate=10.0, actuator="point_moment", actuator_x=3.0,
            actuator_appendage="south", label="slew"), "load-adapted"),
    }


def cases() -> list:
    """(name, scene, basis) of the report."""
    out = [("slew, undamped", slew_scene(0.0), None), ("slew, damped (β = 0.02 s)", slew_scene(0.02), None)]
    for name, (ct, basis) in controller_variants().items():
        out.append((f"slew, {name}", slew_scene(0.0, controller=ct), basis))
    return out


def _g(x, d=2):
    return f"{x:.{d}e}"


def run_case(name, scene, basis, log=print) -> dict:
    from flexbeam.references.crosscheck import crosscheck

    cc = crosscheck(scene, "F", n_bending=N_BENDING, n_axial=0, rtol=1e-9, atol=1e-11, basis=basis)
    u_a = cc.ancf.control["slew"]["command"]
    u_m = cc.model.result.control.signals["slew"]["command"]
    tips = {}
    for tip, d in cc.distance["tips"].items():
        c = cc.convergence["tips"][tip]
        tips[tip] = {"position": d["position"]["max"], "deflection": d["deflection"]["max"],
                     "peak_deflection": d["peak_deflection"], "refined_position": c["position"]["max"],
                     "refined_deflection": c["deflection"]["max"]}
    travel = float(np.max(np.hypot(*(cc.ancf.tips[:, 0] - cc.ancf.tips[0, 0]).T)))
    out = {"name": name, "basis": basis or "clamped modes", "model": cc.model.name, "n_bending": N_BENDING,
           "elements": cc.ancf.elements, "step": cc.ancf.step, "refined_elements": cc.refined.elements,
           "refined_step": cc.refined.step, "status": [cc.model.status, cc.ancf.status, cc.refined.status],
           "tips": tips, "theta": cc.distance["theta"]["max"], "refined_theta": cc.convergence["theta"]["max"],
           "travel": travel, "command_difference": float(np.max(np.abs(u_a - u_m))),
           "command_peak": float(np.max(np.abs(u_m))), "cpu": {"model": cc.model.cpu_time, "ancf": cc.ancf.cpu_time,
                                                              "refined": cc.refined.cpu_time}}
    if name == "slew, undamped":
        s = slice(None, None, SERIES_STRIDE)
        mc, ac, rc = cc.model.columns(), cc.ancf.columns(), cc.refined.columns()
        out["series"] = {"t": [round(float(x), 6) for x in ac["t"][s]]}
        for key, cols in (("model", mc), ("ancf", ac), ("refined", rc)):
            out["series"][key] = {k: [float(f"{x:.6g}") for x in cols[k][s]] for k in ("tip_v", "tip_v_2", "theta")}
    log(f"{name}: " + ", ".join(f"{t}: {_g(v['deflection'])} of {_g(v['peak_deflection'])}" for t, v in tips.items()))
    return out


def kane_case(log=print) -> dict:
    """Kane's spin-up (Ω_s = 6 rad/s, 5 s) on the driven bus against the ground-clamped reference."""
    from flexbeam.references.ancf_bus import simulate_ancf_hub
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub
    from flexbeam.scenes.hub import kane_scene

    ks = kane_scene(6.0, t_s=15.0, t_end=5.0, dt_out=0.05)
    b = simulate_ancf_hub(ks, 16, 1e-3)
    g = simulate_hub(kane_profile(6.0, 15.0), ks.appendages[0].beam, radius=ks.hub.radius, elements=16, step=1e-3,
                     t_end=5.0, dt_out=0.05)
    out = {"tip_v": float(np.max(np.abs(b.tips_local[:, 0, 1] - g.tip_v))), "peak": float(np.max(np.abs(g.tip_v))),
           "tip_u": float(np.max(np.abs(b.tips_local[:, 0, 0] - g.tip_u))), "elements": 16, "step": 1e-3,
           "cpu": {"bus": b.cpu_time, "ground": g.cpu_time}}
    log(f"kane on the bus vs ground clamp: {_g(out['tip_v'])} m of {_g(out['peak'])} m")
    return out


def measure(log=print) -> dict:
    from flexbeam.references.ancf import exudyn_version

    return {"generated_by": "python -m flexbeam.reports.hub_crosscheck", "exudyn": exudyn_version(),
            "cases": [run_case(n, s, b, log) for n, s, b in cases()], "kane": kane_case(log)}


def render_markdown(data: dict) -> str:
    lines = [BEGIN, "",
             f"Measured by `{data['generated_by']}` (Exudyn {data['exudyn']}); model F with {N_BENDING} clamped modes "
             "per array, no axial dofs; reference 16 elements per array, refined once (32 elements, half the step). "
             "Maximum over the run [m]: the tips' transverse deflection in their mount frame (model − reference, "
             "and the reference's own change on refinement), against the peak deflection; the tips' inertial "
             "distance against their travel; the controllers' commands.", "",
             "| case | tip | Δ deflection | refinement changes it by | peak deflection | Δ position | travel "
             "| Δ command / peak command | CPU model / ANCF / refined [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in data["cases"]:
        for j, (tip, v) in enumerate(c["tips"].items()):
            head = c["name"] if j == 0 else ""
            cmd = f"{c['command_difference'] / c['command_peak']:.1e}" if j == 0 else ""
            cpu = " / ".join(f"{c['cpu'][k]:.0f}" for k in ("model", "ancf", "refined")) if j == 0 else ""
            lines.append(f"| {head} | {tip} | {_g(v['deflection'])} | {_g(v['refined_deflection'])} | "
                         f"{v['peak_deflection']:.3f} | {_g(v['position'])} | {c['travel']:.2f} | {cmd} | {cpu} |")
    ratios = [v["deflection"] / v["refined_deflection"] for c in data["cases"] for v in c["tips"].values()]
    lines += ["", f"The model's distance is {min(ratios):.1f}–{max(ratios):.1f}× the reference's own change on refinement: "
              "at this mesh F is as close to the reference as the reference's resolution can tell, except where the "
              "model truncates a load (the figure: the thruster's array while it fires, 0–4 s, where 6 clamped modes "
              "leave the static deflection of the higher ones)."]
    k = data["kane"]
    lines += ["", f"Kane's spin-up (Ω_s = 6 rad/s, 5 s, {k['elements']} elements, h = {k['step']:g} s) on the driven "
              f"bus equals the ground-clamped reference of docs/hub.md to {_g(k['tip_v'])} m in the tip deflection "
              f"(peak {k['peak']:.3f} m) and {_g(k['tip_u'])} m along the arm.", "",
              "![the slew: tip deflections of F and ANCF, and their distance](figures/hub_crosscheck.png)", "", END]
    return "\n".join(lines)


def render_figure(data: dict, path: Path = FIGURE) -> Path:
    import io as _io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flexbeam.io import atomic_write_bytes

    s = next(c for c in data["cases"] if "series" in c)["series"]
    t = np.asarray(s["t"])
    fig = Figure(figsize=(12, 4.5), layout="constrained")
    ax, ax_e = fig.subplots(1, 2)
    for k, (col, lab) in enumerate((("tip_v", "north"), ("tip_v_2", "south (thruster)"))):
        ax.plot(t, s["model"][col], "-", color=f"C{k}", lw=1.2, label=f"{lab}, F")
        ax.plot(t, s["ancf"][col], "--", color="k", lw=0.8)
        d = np.abs(np.asarray(s["model"][col]) - np.asarray(s["ancf"][col]))
        r = np.abs(np.asarray(s["refined"][col]) - np.asarray(s["ancf"][col]))
        ax_e.semilogy(t, np.maximum(d, 1e-12), "-", color=f"C{k}", lw=1.0, label=f"{lab}: F − ANCF")
        ax_e.semilogy(t, np.maximum(r, 1e-12), ":", color=f"C{k}", lw=1.2, label=f"{lab}: ANCF refined − ANCF")
    ax.plot([], [], "--", color="k", lw=0.8, label="ANCF")
    ax.set_title("tip deflection in the mount frame, closed-loop slew")
    ax.set_ylabel("tip_v [m]")
    ax_e.set_title("difference of the tip deflections")
    ax_e.set_ylabel("[m]")
    for a in (ax, ax_e):
        a.set_xlabel("t [s]")
        a.grid(True, alpha=0.3)
        a.legend(fontsize="x-small")
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue())
    return path


def doc_section(text: str) -> str:
    i, j = text.index(BEGIN), text.index(END)
    return text[i:j + len(END)]


def update_doc(data: dict, doc: Path = DOC) -> None:
    from flexbeam.io import atomic_write_text

    text = doc.read_text()
    atomic_write_text(doc, text.replace(doc_section(text), render_markdown(data)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.hub_crosscheck", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DATA)
    ap.add_argument("--update-doc", action="store_true", help=f"rewrite the section of {DOC} from the data")
    ap.add_argument("--from-data", action="store_true", help="do not measure: render the existing --out file")
    ap.add_argument("--figure", type=Path, nargs="?", const=FIGURE, default=None, help=f"draw {FIGURE} from the data")
    args = ap.parse_args(argv)
    if args.from_data:
        data = json.loads(args.out.read_text())
    else:
        from flexbeam.io import atomic_write_text

        data = measure()
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
    if args.update_doc:
        update_doc(data)
    if args.figure is not None:
        render_figure(data, args.figure)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
