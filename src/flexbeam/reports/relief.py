"""Inertial relief (issue 22): the towed, pushed and spun-up beam against the ANCF reference.

    python -m flexbeam.reports.relief [--out docs/data/relief.json] [--update-doc] [--from-data]

Runs the paper beam towed by a constant force along its axis at one end (the built-in scene
``towed``: 2 kN and 10 kN dead forces, 2 kN as a body-frame force, 2 kN pushing from behind;
0.5 m mode-1 perturbation, 40 s) and the spin-ups (fac 0.8 and 1.2) with the paper's first-order
model F (mean of w_c neglected) and FR (F + ``relief``), and with the Exudyn ANCF beam
(:func:`flexbeam.references.crosscheck.simulate_ancf`, 32 elements). Measures

* the midpoint's offset from the chord through the two ends (:func:`chord_offset`, a pure
  bending measure, blind to the rigid motion): its largest difference from ANCF's over the run,
  relative to ANCF's peak, and its oscillation frequency (:func:`frequency`);
* the along-axis offset of the points from ANCF's (:func:`axial_offset`): the mean over the
  ends and the midpoint of the position difference along the reference's mean axis.

Writes ``docs/data/relief.json``; :func:`render_markdown` turns it into the section of
docs/crosscheck.md between the markers (tests/test_relief.py checks doc == data).
Needs Exudyn (``pip install 'flexbeam[crosscheck]'``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

DATA = Path("docs/data/relief.json")
DOC = Path("docs/crosscheck.md")
#: the figure of the relief section, drawn from DATA by ``--figure``
FIGURE = Path("docs/figures/relief_errors.png")
#: the time series of the towed and pushed cases (the midpoint chord offset of ANCF, F and FR)
SERIES_FIGURE = Path("docs/figures/relief_series.png")
#: samples of the stored time series (every SERIES_STRIDE-th output sample, 5 significant digits)
SERIES_STRIDE = 2
BEGIN, END = "<!-- relief:begin (python -m flexbeam.reports.relief --update-doc) -->", "<!-- relief:end -->"
ELEMENTS = 32
MODELS = ("F", "FR")
#: (case name, towed-scene parameters, bending-mode counts of the model runs)
TOWED = (
    ("towed 2 kN", {"force": 2000.0}, (4, 8)),
    ("towed 10 kN", {"force": 10000.0}, (4, 8)),
    ("towed 2 kN, body-frame force", {"force": 2000.0, "body": 1.0}, (8,)),
    ("pushed 2 kN from behind", {"force": 2000.0, "push": 1.0}, (8,)),
)
SPINUP_T_END = 30.0
SPINUP = (("spinup 0.8", 0.8), ("spinup 1.2", 1.2))
SPINUP_BENDING = (12,)


def chord_offset(cols) -> np.ndarray:
    """Signed distance of the midpoint m from the chord through the ends l, r [m]."""
    l = np.column_stack([cols["xl"], cols["yl"]])
    m = np.column_stack([cols["xm"], cols["ym"]])
    r = np.column_stack([cols["xr"], cols["yr"]])
    c = r - l
    n = np.hypot(c[:, 0], c[:, 1])
    return (c[:, 0] * (m[:, 1] - l[:, 1]) - c[:, 1] * (m[:, 0] - l[:, 0])) / n


def frequency(t, d) -> float:
    """Angular frequency [rad/s] of an oscillation d(t) from its upward mean crossings (linear
    interpolation between samples; the mean period over all full cycles). NaN with < 2 crossings."""
    t, d = np.asarray(t, float), np.asarray(d, float)
    d = d - np.mean(d)
    k = np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))[0]
    if k.size < 2:
        return math.nan
    tc = t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])
    return 2.0 * math.pi * (k.size - 1) / (tc[-1] - tc[0])


def axial_offset(a, ref) -> np.ndarray:
    """Along-axis offset of run ``a``'s points from ``ref``'s [m]: the mean over l, m, r of the
    position difference projected on the reference's mean axis (its theta column)."""
    n = min(len(a["t"]), len(ref["t"]))
    th = np.asarray(ref["theta"][:n], float)
    ex, ey = np.cos(th), np.sin(th)
    s = np.zeros(n)
    for p in ("l", "m", "r"):
        s += (np.asarray(a["x" + p][:n]) - ref["x" + p][:n]) * ex + (np.asarray(a["y" + p][:n]) - ref["y" + p][:n]) * ey
    return s / 3.0


def _columns(run) -> dict:
    return {k: np.asarray(v) for k, v in run.columns().items()}


def _model(scene, model, **kw):
    from flexbeam.references.crosscheck import run_model

    t0 = time.process_time()
    run = run_model(scene, model, method="DOP853", **kw)
    return _columns(run), time.process_time() - t0


def _ancf(scene):
    from flexbeam.references.crosscheck import simulate_ancf

    t0 = time.process_time()
    a = simulate_ancf(scene, ELEMENTS)
    return _columns(a), time.process_time() - t0


def towed_case(params: dict, bending=(4, 8), log=print) -> dict:
    from flexbeam.scenes import builtin_scene

    scene = builtin_scene("towed", **params)
    ref, cpu = _ancf(scene)
    d_ref = chord_offset(ref)
    peak = float(np.max(np.abs(d_ref)))
    w_ref = frequency(ref["t"], d_ref)
    out = {"params": params, "description": scene.description, "ancf": {"peak": peak, "omega": w_ref, "cpu": cpu},
           "models": {}}
    series = {"t": _short(ref["t"][::SERIES_STRIDE]), "ANCF": _short(d_ref[::SERIES_STRIDE])}
    for nb in bending:
        for m in MODELS:
            cols, mcpu = _model(scene, m, n_bending=nb)
            n = min(len(cols["t"]), len(ref["t"]))
            d = chord_offset(cols)[:n]
            w = frequency(cols["t"][:n], d)
            key = f"{m}, n_bending = {nb}"
            out["models"][key] = {
                "model": m, "n_bending": nb,
                "offset_error": float(np.max(np.abs(d - d_ref[:n]))) / peak,
                "omega": w, "omega_error": abs(w / w_ref - 1.0), "peak": float(np.max(np.abs(d))),
                "axial_offset": float(np.max(np.abs(axial_offset(cols, ref)))), "cpu": mcpu,
            }
            log(f"[relief] {scene.description}: {key} offset error {out['models'][key]['offset_error']:.3g} of the "
                f"peak {peak:.3g} m, omega {w:.5g} vs ANCF {w_ref:.5g} rad/s")
            if nb == max(bending):
                series[key] = _short(d[::SERIES_STRIDE])
    out["series"] = series
    return out


def _short(a) -> list:
    """A time series for the data file: 5 significant digits (a figure's resolution)."""
    return [float(f"{v:.5g}") for v in np.asarray(a, dtype=float)]


def spinup_case(fac: float, log=print) -> dict:
    from flexbeam.scenes import builtin_scene

    scene = builtin_scene("spinup", fac=fac, t_end=SPINUP_T_END)
    ref, cpu = _ancf(scene)
    out = {"fac": fac, "t_end": SPINUP_T_END, "ancf_cpu": cpu, "models": {}}
    for m in MODELS:
        for nb in SPINUP_BENDING:
            cols, _ = _model(scene, m, n_bending=nb)
            off = float(np.max(np.abs(axial_offset(cols, ref))))
            out["models"][f"{m}, n_bending = {nb}"] = {"axial_offset": off}
            log(f"[relief] spinup {fac}: {m} n_bending={nb} along-axis offset {off:.3g} m")
    return out


def measure(log=print) -> dict:
    return {"elements": ELEMENTS,
            "towed": {name: towed_case(p, nb, log) for name, p, nb in TOWED},
            "spinup": {name: spinup_case(fac, log) for name, fac in SPINUP}}


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def render_markdown(data: dict) -> str:
    lines = [BEGIN,
             f"Paper beam, 0.5 m mode-1 perturbation, 40 s; ANCF {data['elements']} elements; models with n_axial = 2 "
             "and the n_bending given. *Offset error*: the largest difference of the midpoint's offset from the chord "
             "through the ends (a pure bending measure) from ANCF's over the whole run, relative to ANCF's peak; "
             "ω: its frequency (upward mean crossings), with its error against ANCF's. F: the paper's equations (mean "
             "of w_c neglected); FR: F + `relief`.",
             "",
             "| case | ANCF peak [m] | ANCF ω [rad/s] | model | offset error | ω [rad/s] | along-axis offset [m] |",
             "|---|---|---|---|---|---|---|"]
    for name, c in data["towed"].items():
        a = c["ancf"]
        for k, (key, r) in enumerate(c["models"].items()):
            head = f"| {name} | {a['peak']:.3g} | {a['omega']:.4f} |" if k == 0 else "| | | |"
            lines.append(f"{head} {key} | {_pct(r['offset_error'])} | {r['omega']:.4f} ({_pct(r['omega_error'])}) | "
                         f"{r['axial_offset']:.2g} |")
    first = next(iter(data["spinup"].values()))
    lines += ["", "Along-axis offset of the points from ANCF on the spin-ups (mean of l, m, r along ANCF's mean axis, "
              "largest over the run) [m]:", "",
              "| case | " + " | ".join(first["models"]) + " |",
              "|---|" + "---|" * len(first["models"])]
    for name, c in data["spinup"].items():
        lines.append(f"| {name}, {c['t_end']:g} s | " + " | ".join(f"{v['axial_offset']:.2g}" for v in c["models"].values()) + " |")
    lines.append(END)
    return "\n".join(lines)


def render_figure(data: dict, path: Path = FIGURE) -> Path:
    """Bar chart of the towed/pushed cases of ``data`` (docs/data/relief.json): each model's midpoint
    chord-offset error and frequency error against ANCF (log scale); the time series are
    :func:`render_series`'s."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    cases = data["towed"]
    labels = list(dict.fromkeys(k for c in cases.values() for k in c["models"]))  # every model of any case
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    width = 0.8 / len(labels)
    x = np.arange(len(cases))
    for ax, key, title in ((axes[0], "offset_error", "midpoint chord-offset error / ANCF peak"),
                           (axes[1], "omega_error", "frequency error vs ANCF")):
        for j, lab in enumerate(labels):
            vals = [max(c["models"][lab][key], 1e-7) if lab in c["models"] else np.nan for c in cases.values()]
            ax.bar(x + (j - (len(labels) - 1) / 2) * width, vals, width, label=lab, color=f"C{j}")
        ax.axhline(0.02 if key == "offset_error" else 0.005, color="k", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_xticks(x, list(cases), rotation=15, fontsize=8)
        ax.set_title(title, fontsize=10)
    fig.suptitle(f"F vs FR (F + relief) against ANCF ({data['elements']} elements), {DATA}", fontsize=10)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="upper center", ncol=len(labels), fontsize=8,
               bbox_to_anchor=(0.5, 0.94))
    fig.tight_layout(rect=(0, 0, 1, 0.88))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def render_series(data: dict, path: Path = SERIES_FIGURE) -> Path:
    """The midpoint's offset from the chord through the ends against time, one panel per towed or
    pushed case of ``data``: ANCF, F and FR with the most bending modes of the case (the stored
    series). Cases of an older data file without series are left out."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    cases = {k: c for k, c in data["towed"].items() if "series" in c}
    if not cases:
        raise ValueError(f"{DATA} has no time series: rerun python -m flexbeam.reports.relief")
    ncol = 2
    nrow = (len(cases) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 3.2 * nrow), squeeze=False)
    styles = {"ANCF": dict(color="k", lw=2.2, alpha=0.45)}
    for ax, (name, c) in zip(axes.flat, cases.items()):
        sr = c["series"]
        t = np.asarray(sr["t"])
        for key, y in sr.items():
            if key == "t":
                continue
            st = styles.get(key, dict(lw=1.0, ls="--" if key.startswith("F,") else "-",
                                      color="C3" if key.startswith("F,") else "C0"))
            ax.plot(t[:len(y)], y, label=key, **st)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("midpoint offset from the chord [m]")
        ax.legend(fontsize=7, loc="upper right")
    for ax in list(axes.flat)[len(cases):]:
        ax.axis("off")
    fig.suptitle(f"The towed and pushed paper beam: F (mean of w_c neglected) and FR (F + relief) against ANCF "
                 f"({data['elements']} elements), {DATA}", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def doc_section(text: str) -> str:
    i, j = text.index(BEGIN), text.index(END)
    return text[i:j + len(END)]


def update_doc(data: dict, doc: Path = DOC) -> None:
    from flexbeam.io import atomic_write_text

    text = doc.read_text()
    atomic_write_text(doc, text.replace(doc_section(text), render_markdown(data)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.reports.relief", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DATA)
    ap.add_argument("--update-doc", action="store_true", help=f"rewrite the section of {DOC} from the data")
    ap.add_argument("--from-data", action="store_true", help="do not measure: render the existing --out file")
    ap.add_argument("--figure", type=Path, nargs="?", const=FIGURE, default=None,
                    help=f"draw the bar chart of the errors (default {FIGURE}) and the time series "
                    f"({SERIES_FIGURE.name} beside it) from the data")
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
        render_series(data, SERIES_FIGURE if args.figure == FIGURE else Path(args.figure).with_name("relief_series.png"))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
