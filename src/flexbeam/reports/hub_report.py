"""Kane's spin-up on the hub models, against the Exudyn reference: data, figure and docs/hub.md tables.

    python -m flexbeam.reports.hub_report            # writes docs/data/hub_kane.json, docs/figures/kane_tip_v.png,
                                             # and the generated blocks of docs/hub.md

Runs the hub scene ``kane`` for Ω_s = 4, 6, 10 rad/s with the first-order model F and the zero-order
model Z (clamped-free modes), compares F with the ANCF reference of docs/data/kane_ancf.json
(``python -m flexbeam.references.ancf_hub``), states F's convergence in the number of bending modes, and the
cost of the integrators. Numbers in docs/hub.md come only from here (tests/test_hub.py checks the
blocks against the data).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from flexbeam.scenes.hub import kane_scene
from flexbeam.runtime.simulate import simulate
from flexbeam.io import atomic_write_text

ROOT = Path(__file__).resolve().parents[3]
DATA = ROOT / "docs" / "data" / "hub_kane.json"
ANCF = ROOT / "docs" / "data" / "kane_ancf.json"
FIGURE = ROOT / "docs" / "figures" / "kane_tip_v.png"
DOC = ROOT / "docs" / "hub.md"
RATES = (4.0, 6.0, 10.0)
N_AXIAL, N_BENDING = 2, 6
CONVERGENCE = (2, 3, 4, 6, 8)
CONVERGED = 10


def _run(omega_s, model, **kw):
    sc = kane_scene(omega_s, t_end=20.0, dt_out=0.05)
    c0 = time.process_time()
    r = simulate(sc, model, **kw)
    cpu = time.process_time() - c0
    c = r.columns()
    return r, c, cpu


def measure(progress=print) -> dict:
    ancf = json.loads(ANCF.read_text())
    ref = {float(cv["omega_s"]): cv for cv in ancf["curves"]}
    out = {"generated_by": "python -m flexbeam.reports.hub_report", "n_axial": N_AXIAL, "n_bending": N_BENDING,
           "ancf": {"elements": ancf["elements"], "step": ancf["step"], "source": "docs/data/kane_ancf.json"},
           "curves": []}
    for w in RATES:
        progress(f"[hub_report] kane omega_s = {w:g}: F and Z")
        rF, cF, cpuF = _run(w, "F", n_axial=N_AXIAL, n_bending=N_BENDING)
        rZ, cZ, cpuZ = _run(w, "Z", n_axial=N_AXIAL, n_bending=N_BENDING)
        a = ref[w]
        ta, va = np.asarray(a["t"]), np.asarray(a["tip_v"])
        vF = np.interp(ta, cF["t"], cF["tip_v"])
        peak = float(np.abs(va).max())
        out["curves"].append({
            "omega_s": w,
            "F": {"status": rF.status, "t": cF["t"].tolist(), "tip_v": cF["tip_v"].tolist(), "tip_u": cF["tip_u"].tolist(),
                  "tip_v_min": float(cF["tip_v"].min()), "t_at_min": float(cF["t"][cF["tip_v"].argmin()]), "cpu": cpuF,
                  "method": rF.method},
            "Z": {"status": rZ.status, "message": rZ.message, "t": cZ["t"].tolist(), "tip_v": cZ["tip_v"].tolist(),
                  "t_reached": float(cZ["t"][-1]), "cpu": cpuZ},
            "ancf_tip_v_min": float(va.min()),
            "F_vs_ancf_max": float(np.abs(vF - va).max()),
            "F_vs_ancf_rel": float(np.abs(vF - va).max() / peak),
        })
    progress(f"[hub_report] mode convergence at omega_s = 6 (n_bending {CONVERGENCE} against {CONVERGED})")
    _, cref, _ = _run(6.0, "F", n_axial=N_AXIAL, n_bending=CONVERGED)
    conv = []
    for nb in CONVERGENCE:
        _, c, cpu = _run(6.0, "F", n_axial=N_AXIAL, n_bending=nb)
        d = float(np.abs(np.interp(cref["t"], c["t"], c["tip_v"]) - cref["tip_v"]).max())
        conv.append({"n_bending": nb, "tip_v_min": float(c["tip_v"].min()), "max_diff": d, "cpu": cpu})
    out["convergence"] = {"omega_s": 6.0, "reference_n_bending": CONVERGED, "reference_tip_v_min": float(cref["tip_v"].min()),
                          "rows": conv}
    progress("[hub_report] integrator cost at omega_s = 6")
    cost = {}
    runs = (("F, Radau (the default with axial dofs)", "F", dict(n_axial=N_AXIAL, method="Radau")),
            ("F, DOP853", "F", dict(n_axial=N_AXIAL, method="DOP853")),
            ("F without axial dofs, DOP853", None,
             dict(effects={"inertial", "centrifugal", "coriolis", "foreshortening", "rotary"})))
    for label, model, kw in runs:
        r, c, cpu = _run(6.0, model, n_bending=N_BENDING, **kw)
        cost[label] = {"cpu": cpu, "nfev": r.nfev, "tip_v_min": float(c["tip_v"].min())}
    out["cost"] = cost
    return out


# -- rendering ------------------------------------------------------------------------------------------
def table(data: dict) -> str:
    lines = ["| Ω_s [rad/s] | F: min tip_v [m] (at t [s]) | ANCF: min tip_v [m] | F − ANCF, largest [m] (of the peak) | Z |",
             "|---|---|---|---|---|"]
    for cv in data["curves"]:
        F, Z = cv["F"], cv["Z"]
        z = f"diverges (tip_v beyond 10 m at t = {Z['t_reached']:.2f} s)" if Z["status"] == "diverged" else Z["status"]
        lines.append(f"| {cv['omega_s']:g} | {F['tip_v_min']:.4f} ({F['t_at_min']:.2f}) | {cv['ancf_tip_v_min']:.4f} | "
                     f"{cv['F_vs_ancf_max']:.2e} ({100 * cv['F_vs_ancf_rel']:.2f} %) | {z} |")
    return "\n".join(lines)


def convergence_table(data: dict) -> str:
    c = data["convergence"]
    lines = [f"| n_bending | min tip_v [m] | largest difference from n_bending = {c['reference_n_bending']} [m] |",
             "|---|---|---|"]
    for r in c["rows"]:
        lines.append(f"| {r['n_bending']} | {r['tip_v_min']:.5f} | {r['max_diff']:.2e} |")
    lines.append(f"| {c['reference_n_bending']} | {c['reference_tip_v_min']:.5f} | — |")
    return "\n".join(lines)


def cost_table(data: dict) -> str:
    lines = ["| run (Ω_s = 6, n_bending = 6) | CPU [s] | evaluations | min tip_v [m] |", "|---|---|---|---|"]
    for k, v in data["cost"].items():
        lines.append(f"| {k} | {v['cpu']:.2f} | {v['nfev']} | {v['tip_v_min']:.5f} |")
    return "\n".join(lines)


BLOCKS = {"kane": table, "convergence": convergence_table, "cost": cost_table}


def render_doc(text: str, data: dict) -> str:
    for name, fn in BLOCKS.items():
        b, e = f"<!-- hub:{name}:begin -->", f"<!-- hub:{name}:end -->"
        i, j = text.index(b) + len(b), text.index(e)
        text = text[:i] + "\n" + fn(data) + "\n" + text[j:]
    return text


def figure(data: dict, path: Path = FIGURE) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ancf = {float(c["omega_s"]): c for c in json.loads(ANCF.read_text())["curves"]}
    fig, axes = plt.subplots(1, len(data["curves"]), figsize=(12, 3.6), sharey=True)
    for ax, cv in zip(axes, data["curves"]):
        a = ancf[cv["omega_s"]]
        ax.plot(a["t"][::4], a["tip_v"][::4], "o", ms=3, color="0.5", label="ANCF (Exudyn)")
        ax.plot(cv["F"]["t"], cv["F"]["tip_v"], "-", color="C0", label="F (first order)")
        ax.plot(cv["Z"]["t"], cv["Z"]["tip_v"], "--", color="C3", label="Z (zero order)")
        ax.set_title(f"Ω_s = {cv['omega_s']:g} rad/s")
        ax.set_xlabel("t [s]")
        ax.set_ylim(-1.5, 0.5)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("tip_v [m] (hub frame)")
    axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle("Kane's spin-up: cantilever on a hub, prescribed θ(t); Z leaves the plot and diverges")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.hub_report", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--render-only", action="store_true", help="re-render docs/hub.md and the figure from the data")
    args = ap.parse_args(argv)
    if args.render_only:
        data = json.loads(DATA.read_text())
    else:
        data = measure(lambda m: print(m, file=sys.stderr, flush=True))
        atomic_write_text(DATA, json.dumps(data, indent=1) + "\n")
    figure(data)
    atomic_write_text(DOC, render_doc(DOC.read_text(), data))
    print(f"[hub_report] wrote {DATA.relative_to(ROOT)}, {FIGURE.relative_to(ROOT)}, {DOC.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
