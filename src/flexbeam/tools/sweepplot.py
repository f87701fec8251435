"""Figures of a sweep (``flexbeam plot-sweep DIR``): a metric over the grid, per model.

* 2-D grid (e.g. the fidelity map, spin rate × spin-up time): top row one map per model of the
  metric (log colour scale shared by the maps, contours at the decades), bottom row the CPU time
  of each run (log scale); runs that did not succeed are crossed out, the sweep file's ``marks``
  (e.g. the paper's two cases) are drawn as labelled circles.
* 1-D grid: the metric and the CPU time against the grid value, one curve per model.

Models whose every value of a ``ref_*`` metric is 0 (the reference itself) get no metric panel.
Several mode counts or tolerances give one panel per combination.  The PNG is written atomically.
"""

from __future__ import annotations

import io as _io
import json
import math
import os
from pathlib import Path

import numpy as np

from flexbeam.errors import OptionError
from flexbeam.tools.sweep import METRICS, read_results

__all__ = ["plot_sweep", "summary_table"]


def _variants(rows, cols):
    keys = []
    multi = {c: len({r.get(c) for r in rows}) > 1 for c in ("n_axial", "n_bending", "rtol")}
    for r in rows:
        k = (r["model"], r.get("n_axial"), r.get("n_bending"), r.get("rtol"))
        if k not in keys:
            keys.append(k)

    def label(k):
        m, na, nb, rt = k
        extra = []
        if multi["n_axial"] and na:
            extra.append(f"n_a={na:g}")
        if multi["n_bending"]:
            extra.append(f"n_b={nb:g}")
        if multi["rtol"] and rt is not None:
            extra.append(f"rtol={rt:g}")
        return m + (f" ({', '.join(extra)})" if extra else "")

    return keys, label


def _fmt_key(key: str) -> str:
    return {"fac": "spin rate / ω₁ (fac)", "T_e": "spin-up time T_e [s]"}.get(key, key)


def plot_sweep(directory: str | os.PathLike, out: str | os.PathLike, *, metric: str | None = None,
               title: str | None = None) -> Path:
    """Draw DIR/results.csv (see the module docstring); returns the PNG path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    from flexbeam.io import atomic_write_bytes

    d = Path(directory)
    cols, rows = read_results(d)
    try:
        info = json.loads((d / "sweep.json").read_text(encoding="utf-8"))
    except (FileNotFoundError, ValueError):
        raise OptionError(f"{str(d / 'sweep.json')!r} is missing or unreadable: give the output "
                          "directory of a flexbeam sweep") from None
    spec = info.get("spec", {})
    keys = [g["key"] for g in spec.get("grid", [])]
    if metric is None:
        metric = "ref_distance" if "ref_distance" in cols else "peak_deflection"
    if metric not in cols:
        avail = [c for c in cols if c in METRICS or c in ("cpu_s", "nfev")]
        raise OptionError(f"--metric {metric!r}: not a column of the results; available: "
                          f"{', '.join(avail)}")
    if len(keys) not in (1, 2):
        raise OptionError(f"plot-sweep draws 1-D and 2-D grids; this sweep has {len(keys)} grid "
                          f"keys ({', '.join(keys) or 'none'})")
    rows = [r for r in rows if r.get("role") == "run"]
    variants, label = _variants(rows, cols)
    ref_label = (spec.get("reference") or {}).get("model", {}).get("label")
    metric_variants = [v for v in variants
                       if not (metric.startswith("ref_") and v[0] == ref_label
                               and all((r.get(metric) or 0) == 0 for r in rows
                                       if (r["model"], r.get("n_axial"), r.get("n_bending"),
                                           r.get("rtol")) == v))]
    unit = "rad" if "theta" in metric else "m"

    def values(v, col):
        return [r for r in rows if (r["model"], r.get("n_axial"), r.get("n_bending"),
                                    r.get("rtol")) == v], col

    if len(keys) == 2:
        kx, ky = keys
        xs = sorted({r[kx] for r in rows})
        ys = sorted({r[ky] for r in rows})
        ncol = max(len(metric_variants), len(variants))
        fig, axes = plt.subplots(2, ncol, figsize=(3.3 * ncol + 1.2, 6.4), squeeze=False,
                                 constrained_layout=True)

        def grid_of(v, col):
            Z = np.full((len(ys), len(xs)), np.nan)
            bad = []
            for r in [r for r in rows if (r["model"], r.get("n_axial"), r.get("n_bending"),
                                          r.get("rtol")) == v]:
                i, j = ys.index(r[ky]), xs.index(r[kx])
                val = r.get(col)
                Z[i, j] = val if isinstance(val, float) and val > 0 else np.nan
                if r.get("status") != "success":
                    bad.append((r[kx], r[ky]))
            return Z, bad

        mats = [grid_of(v, metric) for v in metric_variants]
        finite = np.concatenate([m[np.isfinite(m)] for m, _ in mats]) if mats else np.array([])
        norm = LogNorm(vmin=max(finite.min(), finite.max() * 1e-9), vmax=finite.max()) \
            if finite.size else None
        marks = spec.get("marks") or []
        for c in range(ncol):
            ax = axes[0, c]
            if c >= len(metric_variants):
                ax.axis("off")
                continue
            Z, bad = mats[c]
            im = ax.pcolormesh(xs, ys, Z, shading="nearest", norm=norm, cmap="viridis")
            if norm is not None and np.isfinite(Z).sum() >= 4 and len(xs) > 1 and len(ys) > 1:
                levels = [10.0 ** k for k in range(math.floor(math.log10(norm.vmin)),
                                                   math.ceil(math.log10(norm.vmax)) + 1)]
                with np.errstate(invalid="ignore"):
                    cs = ax.contour(xs, ys, Z, levels=levels, colors="w", linewidths=0.7)
                ax.clabel(cs, fmt=lambda v: f"{v:g} {unit}", fontsize=6)
            for bx, by in bad:
                ax.plot(bx, by, "x", color="r", ms=5)
            for m in marks:
                if kx in m and ky in m:
                    ax.plot(m[kx], m[ky], "o", mfc="none", mec="w", ms=9, mew=1.5)
                    ax.annotate(m.get("label", ""), (m[kx], m[ky]), color="w", fontsize=6,
                                xytext=(-12, -12), textcoords="offset points")
            ax.set_title(f"{label(metric_variants[c])}: {metric}", fontsize=9)
            ax.set_xlabel(_fmt_key(kx), fontsize=8)
            ax.set_ylabel(_fmt_key(ky), fontsize=8)
        if norm is not None and metric_variants:
            fig.colorbar(im, ax=list(axes[0, :len(metric_variants)]), label=f"{metric} [{unit}]")
        cpus = [grid_of(v, "cpu_s") for v in variants]
        fin = np.concatenate([m[np.isfinite(m)] for m, _ in cpus]) if cpus else np.array([])
        cnorm = LogNorm(vmin=fin.min(), vmax=fin.max()) if fin.size else None
        for c in range(ncol):
            ax = axes[1, c]
            if c >= len(variants):
                ax.axis("off")
                continue
            Z, bad = cpus[c]
            im2 = ax.pcolormesh(xs, ys, Z, shading="nearest", norm=cnorm, cmap="magma")
            for bx, by in bad:
                ax.plot(bx, by, "x", color="c", ms=5)
            ax.set_title(f"{label(variants[c])}: CPU time", fontsize=9)
            ax.set_xlabel(_fmt_key(kx), fontsize=8)
            ax.set_ylabel(_fmt_key(ky), fontsize=8)
        if cnorm is not None:
            fig.colorbar(im2, ax=list(axes[1, :len(variants)]), label="CPU time of the run [s]")
    else:
        (kx,) = keys
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
        for v in variants:
            rs = sorted([r for r in rows if (r["model"], r.get("n_axial"), r.get("n_bending"),
                                             r.get("rtol")) == v], key=lambda r: r[kx])
            x = [r[kx] for r in rs]
            if v in metric_variants:
                a1.plot(x, [r.get(metric) if isinstance(r.get(metric), float) and r[metric] > 0
                            else np.nan for r in rs], "o-", label=label(v), ms=3)
            a2.plot(x, [r.get("cpu_s") if isinstance(r.get("cpu_s"), float) else np.nan
                        for r in rs], "o-", label=label(v), ms=3)
        for ax, yl in ((a1, f"{metric} [{unit}]"), (a2, "CPU time of the run [s]")):
            ax.set_yscale("log")
            ax.set_xlabel(_fmt_key(kx))
            ax.set_ylabel(yl)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle(title or spec.get("description") or f"sweep {d.name}", fontsize=10)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out, buf.getvalue())
    if len(keys) == 2:
        for table in sorted(d.glob("advisor*.csv")):
            plot_advisor(table, out.with_name(out.stem + "_" + table.stem + ".png"), keys,
                         spec.get("marks") or [])
    return out


_LETTERS = {"axial": "a", "inertial": "i", "centrifugal": "c", "coriolis": "k",
            "foreshortening": "f", "rotary": "r"}


def _short_advice(row) -> str:
    eff = str(row.get("effects") or "")
    code = "".join(_LETTERS[e] for e in _LETTERS if e in eff.split(";"))
    na, nb = row.get("n_axial"), row.get("n_bending")
    return f"{code or '-'}\n{na:g}/{nb:g}" if isinstance(na, float) and isinstance(nb, float) else code


def plot_advisor(table: Path, out: Path, keys, marks) -> Path:
    """DIR/advisor.csv as two maps: actual error / tolerance of the advised configuration (x: not
    within), and CPU time of the advised run / the reference's, labelled with the advice."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, TwoSlopeNorm

    from flexbeam.io import atomic_write_bytes

    _, rows = read_results(table)
    kx, ky = keys
    xs = sorted({r[kx] for r in rows})
    ys = sorted({r[ky] for r in rows})
    R = np.full((len(ys), len(xs)), np.nan)
    C = np.full_like(R, np.nan)
    for r in rows:
        i, j = ys.index(r[ky]), xs.index(r[kx])
        a, t = r.get("actual_error"), r.get("tolerance")
        if isinstance(a, float) and isinstance(t, float) and t > 0 and math.isfinite(a):
            R[i, j] = max(a / t, 1e-3)
        c = r.get("cpu_ratio")
        C[i, j] = c if isinstance(c, float) and c > 0 else np.nan
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 5.2), constrained_layout=True)
    fin = R[np.isfinite(R)]
    lo = min(fin.min(), 0.5) if fin.size else 0.01
    hi = max(fin.max(), 2.0) if fin.size else 10
    im = a1.pcolormesh(xs, ys, np.log10(R), shading="nearest", cmap="RdYlGn_r",
                       norm=TwoSlopeNorm(vmin=math.log10(lo), vcenter=0.0, vmax=math.log10(hi)))
    fig.colorbar(im, ax=a1, label="log10(actual error / tolerance)   (< 0: within)")
    for r in rows:
        if r.get("within") not in ("True", "true", True):
            a1.plot(r[kx], r[ky], "x", color="k", ms=7)
    im2 = a2.pcolormesh(xs, ys, C, shading="nearest", cmap="viridis",
                        norm=LogNorm(vmin=np.nanmin(C), vmax=np.nanmax(C)) if np.isfinite(C).any()
                        else None)
    fig.colorbar(im2, ax=a2, label="CPU of the advised run / CPU of the reference")
    for r in rows:
        a2.text(r[kx], r[ky], _short_advice(r), ha="center", va="center", fontsize=4.5, color="w")
    for ax in (a1, a2):
        for m in marks:
            if kx in m and ky in m:
                ax.plot(m[kx], m[ky], "o", mfc="none", mec="k", ms=11, mew=1.2)
        ax.set_xlabel(_fmt_key(kx))
        ax.set_ylabel(_fmt_key(ky))
    n_ok = sum(1 for r in rows if r.get("within") in ("True", "true", True))
    tol = [r for r in rows if isinstance(r.get("tolerance"), float)]
    a1.set_title(f"{table.name}: advised configuration vs F (converged modes): within the "
                 f"tolerance at {n_ok} of {len(rows)}", fontsize=8)
    a2.set_title("advice (effects a i c k f r, n_axial/n_bending) and its cost", fontsize=9)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
    return out


def summary_table(directory: str | os.PathLike, metric: str | None = None,
                  thresholds=(0.1, 1.0, 10.0)) -> str:
    """A Markdown table per model of DIR/results.csv: median and max of the metric, the share of
    grid points below each threshold, the median CPU time per run (``plot-sweep --summary``)."""
    cols, rows = read_results(directory)
    if metric is None:
        metric = "ref_distance" if "ref_distance" in cols else "peak_deflection"
    if metric not in cols:
        raise OptionError(f"--metric {metric!r}: not a column of the results")
    rows = [r for r in rows if r.get("role") == "run"]
    unit = "rad" if "theta" in metric else "m"
    head = (f"| model | median {metric} [{unit}] | max [{unit}] | "
            + " | ".join(f"< {t:g} {unit}" for t in thresholds) + " | median CPU per run [ms] | runs |")
    lines = [head, "|" + "---|" * (5 + len(thresholds))]
    labels = []
    for r in rows:
        if r["model"] not in labels:
            labels.append(r["model"])
    for m in labels:
        vals = [r.get(metric) for r in rows if r["model"] == m]
        vals = [v for v in vals if isinstance(v, float)]
        cpu = [r["cpu_s"] for r in rows if r["model"] == m and isinstance(r.get("cpu_s"), float)]
        n = len(vals)
        if not n:
            lines.append(f"| {m} | – | – | " + " | ".join("–" for _ in thresholds)
                         + f" | – | {len([r for r in rows if r['model'] == m])} |")
            continue
        share = " | ".join(f"{sum(v < t for v in vals) / n:.0%}" for t in thresholds)
        lines.append(f"| {m} | {np.median(vals):.3g} | {max(vals):.3g} | {share} | "
                     f"{np.median(cpu) * 1e3:.0f} | {n} |")
    return "\n".join(lines) + "\n"
