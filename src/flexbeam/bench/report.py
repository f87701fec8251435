"""Figures (PNG) and ``REPORT.md`` from the collected results (all files written atomically)."""

from __future__ import annotations

import math
from pathlib import Path

from flexbeam.bench.common import MODEL_HELP, backend_name, fmt_m, fmt_s, save_figure, write_csv
from flexbeam.bench.workprecision import cheapest

COLORS = {"Un": "tab:gray", "Z": "tab:orange", "Sz": "tab:green", "F": "tab:blue", "F-ax": "tab:purple",
          "F-qs": "tab:cyan", "F-red": "tab:red"}
MARKERS = {"Un": "s", "Z": "D", "Sz": "^", "F": "o", "F-ax": "v", "F-qs": "P", "F-red": "X"}
THRESHOLDS = (10.0, 1.0, 0.1, 0.01)
ERR_CAP = 1e4  # runs with an infinite error are drawn here


def _mpl():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _f(x, spec=".3g"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, spec)


def _exp(r):
    e = math.log10(r)
    return f"{e:.0f}" if abs(e - round(e)) < 1e-9 else f"{e:.1f}"


def _setting(r):
    s = f"n_b={r['n_b']}"
    if r["model"] in ("Un", "Z", "F", "F-qs", "F-red"):
        s += f", n_a={r['n_a']}"
    return s + f", rtol={r['rtol']:.0e}"


def _excluded(backend) -> str:
    """What result.cpu_time leaves out on `backend` (reported as compile_s / compile_time)."""
    return {"c": "the build (or cached load) of the model's C library",
            "numba": "numba's compile (or cached load)"}.get(backend, "nothing compiled")


def wp_backends(wp) -> tuple:
    """(backend of most sweep runs, {model: backend} of the models run on another backend).

    Rows without a backend (none so far) count as numba, the backend of the reports before C."""
    rows = (wp or {}).get("rows", [])
    count = {}
    for r in rows:
        count[r.get("backend", "numba")] = count.get(r.get("backend", "numba"), 0) + 1
    if not count:
        return None, {}
    main = max(count, key=count.get)
    other = {}
    for r in rows:
        b = r.get("backend", "numba")
        if b != main:
            other.setdefault(r["model"], b)
    return main, other


def ours_backend(results) -> str:
    """The backend measured as "ours": the targets' run, else the configuration (numba before C)."""
    t1 = ((results.get("baselines") or {}).get("target_transport")) or {}
    return t1.get("ours_backend") or results.get("config", {}).get("backend") or "numba"


def _rhs_label(d) -> str:
    """'method (backend)' of a default-method row, saying when SciPy's solver calls the NumPy rhs on 'c'."""
    b = d.get("backend", "")
    if b == "c" and d.get("method") != "DOP853":
        return f"{d['method']} (c: NumPy rhs, SciPy has no C rhs)"
    return f"{d['method']} ({b})"


# ---------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------
def fig_workprecision(wp, scene, label, path: Path, ref_floor=None):
    plt = _mpl()
    rows = [r for r in wp["rows"] if r["scene"] == scene]
    main_backend = wp_backends(wp)[0]
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.2), sharey=True)
    panels = [("nb", "n_b sweep (rtol fixed, labels: n_b)"), ("rtol", "rtol sweep (n_b = 4, labels: log10 rtol)"),
              ("na", "F: n_a sweep (labels: n_a); defaults")]
    for ax, (sweep, title) in zip(axes, panels):
        sub = [r for r in rows if r["sweep"] == sweep]
        models = []
        for r in sub:
            if r["model"] not in models:
                models.append(r["model"])
        for m in models:
            pts = [r for r in sub if r["model"] == m]
            key = {"nb": "n_b", "rtol": "rtol", "na": "n_a"}[sweep]
            pts.sort(key=lambda r: r[key])
            xs = [r["cpu_s"] for r in pts]
            ys = [min(r["error_m"], ERR_CAP) if math.isfinite(r["error_m"]) else ERR_CAP for r in pts]
            c = COLORS.get(m, "k")
            ax.plot(xs, ys, "-", color=c, lw=1.2, alpha=0.8, label=m if sweep != "na" else "F, n_b=4 (n_a sweep)")
            for r, x, y in zip(pts, xs, ys):
                ok = r["status"] == "success"
                ax.plot([x], [y], MARKERS.get(m, "o"), color=c, mfc=c if ok else "none", ms=6)
                txt = {"nb": str(r["n_b"]), "rtol": _exp(r["rtol"]), "na": str(r["n_a"])}[sweep]
                if not ok:
                    txt += " (" + r["status"][:4] + ")"
                ax.annotate(txt, (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7, color=c)
        if sweep == "na":
            ds = [d for d in wp.get("default_method", []) if d["scene"] == scene]
            for d, col in zip(ds, ("tab:red", "tab:orange", "tab:pink")):
                tag = "default " if d.get("is_default", True) else ""
                ax.plot([d["cpu_s"]], [d["error_m"]], "*", color=col, ms=12,
                        label=f"{tag}{d['method']} ({d.get('backend', '')}), n_a={d['n_a']}, rtol 1e-8")
            if ds:
                d = ds[0]
                ax.plot([d["dop853_cpu_s"]], [d["dop853_error_m"]], "*", color="tab:blue", ms=12,
                        label=f"DOP853 {backend_name(d.get('dop853_backend', 'numba'))}, same setting")
        if ref_floor and math.isfinite(ref_floor) and ref_floor > 0:
            ax.axhline(ref_floor, color="k", ls=":", lw=0.8)
            ax.annotate("reference vs finer reference", (ax.get_xlim()[0], ref_floor), fontsize=7,
                        xytext=(2, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log_ticks(ax)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("CPU time [s] (median" + {"c": "; C library build excluded", "numba": "; numba compile excluded"}.get(
            main_backend, "") + ")")
        ax.grid(True, which="both", alpha=0.25)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    axes[0].set_ylabel("max end-point error vs reference [m]")
    fig.suptitle(f"work-precision: {label} (hollow markers: run did not reach the end)", fontsize=11)
    save_figure(fig, path)
    plt.close(fig)


def _plain_log_ticks(ax):
    from matplotlib.ticker import LogLocator, NullFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(base=10, numticks=12))
        axis.set_minor_locator(LogLocator(base=10, subs=range(2, 10), numticks=12))
        axis.set_minor_formatter(NullFormatter())


def fig_percall(pc, path: Path):
    plt = _mpl()
    rows = pc["rows"]
    presets = []
    for r in rows:
        if r["model"] not in presets:
            presets.append(r["model"])
    funcs = [("ode_rhs", "ODE right-hand side (M, f, loads, solve)"), ("rhs", "rhs: (M, f)"),
             ("residual_jacobians", "residual Jacobians"), ("load_projection", "load projection (2 points)")]
    fig, axes = plt.subplots(1, len(funcs), figsize=(17, 4.6), sharey=True)
    for ax, (fn, title) in zip(axes, funcs):
        for m in presets:
            sub = sorted([r for r in rows if r["model"] == m], key=lambda r: r["n_b"])
            nb = [r["n_b"] for r in sub]
            c = COLORS.get(m, "k")
            ax.plot(nb, [r[f"numpy_{fn}_us"] for r in sub], "-" + MARKERS.get(m, "o"), color=c, label=f"{m} NumPy")
            if pc.get("numba") and f"numba_{fn}_us" in sub[0]:
                ax.plot(nb, [r[f"numba_{fn}_us"] for r in sub], "--" + MARKERS.get(m, "o"), color=c, mfc="none",
                        label=f"{m} numba (compiled loop)")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

        ax.xaxis.set_major_locator(FixedLocator(sorted({r["n_b"] for r in rows})))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("n_b (n_a = 2 for Un, Z, F)")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("µs per call (median)")
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=7)
    fig.suptitle("per-call cost of the generated functions", fontsize=11)
    save_figure(fig, path)
    plt.close(fig)


def fig_ops(dv, path: Path, naive_rows=None):
    plt = _mpl()
    ops = dv["ops"]
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    fig.subplots_adjust(wspace=0.3)
    ax = axes[0]
    for r in ops:
        c = COLORS.get(r["preset"], "0.6")
        ax.plot(r["n_effects"], r["ops_rhs"], "o", color=c, ms=7 if r["preset"] else 4)
        if r["preset"]:
            ax.annotate(r["preset"], (r["n_effects"], r["ops_rhs"]), xytext=(5, 0), textcoords="offset points",
                        fontsize=8, color=c)
    ax.set_xlabel("number of effects in the model")
    ax.set_ylabel("ops of rhs after CSE (generated code)")
    ax.set_title("generated code size per effect set (64 modules)", fontsize=10)
    ax.grid(alpha=0.3)
    ax = axes[1]
    for r in ops:
        c = COLORS.get(r["preset"], "0.6")
        ax.plot(r["n_terms"], r["total_ops"], "o", color=c, ms=7 if r["preset"] else 4)
        if r["preset"]:
            ax.annotate(r["preset"], (r["n_terms"], r["total_ops"]), xytext=(5, 0), textcoords="offset points",
                        fontsize=8, color=c)
    ax.set_xlabel("derived terms in the equations (inertia, strain, load)")
    ax.set_ylabel("total ops of the module")
    ax.set_title("ops grow with the number of terms, not with n_a or n_b", fontsize=10)
    ax.grid(alpha=0.3)
    ax = axes[2]
    nmax = max([4] + [r["n_b"] for r in (naive_rows or [])]) + 1
    nbs = list(range(1, nmax + 1))
    if dv.get("wall_median_s"):
        ax.plot(nbs, [dv["wall_median_s"]] * len(nbs), "-", color="tab:blue",
                label="ours: python -m derive (all 64 models, any n_b)")
    if naive_rows:
        done = [r for r in naive_rows if r.get("derive_s")]
        if done:
            ax.plot([r["n_b"] for r in done], [r["derive_s"] for r in done], "o-", color="tab:red",
                    label="naive SymPy route (Sz only, per n_b)")
        for r in naive_rows:
            if r.get("timed_out"):
                ax.plot([r["n_b"]], [r["wall_s"]], "x", color="tab:red", ms=10, label=f"naive: timeout at n_b={r['n_b']}")
    ax.set_xlabel("n_b")
    ax.set_ylabel("derivation wall time [s]")
    ax.set_yscale("log")
    from matplotlib.ticker import LogLocator, MaxNLocator, NullFormatter

    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    from matplotlib.ticker import FuncFormatter

    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("derivation cost vs mode count", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)


def fig_baselines(bl, path: Path):
    plt = _mpl()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4))
    t1, t2 = bl.get("target_transport"), bl.get("target_freespin")
    if t1:
        ax = axes[0]
        names = [f"ours ({backend_name(t1.get('ours_backend', 'numba'))})", "ours (NumPy backend)",
                 "(b) hand-written\nNumPy + solve_ivp"]
        vals = [t1["ours_cpu_s"], t1["ours_numpy_cpu_s"], t1["hand_cpu_s"]]
        ax.bar(names, vals, color=["tab:green", "tab:olive", "tab:gray"])
        for i, v in enumerate(vals):
            ax.annotate(fmt_s(v), (i, v), ha="center", va="bottom", fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("CPU time [s]")
        ax.set_title(f"target 1: {t1['scene_label']}, Sz, n_b=4, rtol 1e-8", fontsize=9)
    if t2:
        ax = axes[1]
        names = [f"ours DOP853\n({backend_name(t2.get('ours_backend', 'numba'))})", f"default\n{t2['default_method']}",
                 "(c) Radau + FD\nJacobian, NumPy"]
        vals = [t2["ours_cpu_s"], t2["default_cpu_s"], t2["c_cpu_s"]]
        ax.bar(names, vals, color=["tab:blue", "tab:cyan", "tab:gray"])
        for i, v in enumerate(vals):
            ax.annotate(fmt_s(v), (i, v), ha="center", va="bottom", fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("CPU time [s]")
        ax.set_title(f"target 2: {t2['scene_label']}, F, n_a=3, n_b=4, rtol 1e-8", fontsize=9)
    save_figure(fig, path)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------------------------
def _pf(ok):
    return "PASS" if ok else "FAIL"


def targets_rows(bl, fx=None):
    rows = []
    t1, t2 = (bl or {}).get("target_transport"), (bl or {}).get("target_freespin")
    fx = fx or {}
    if t1:
        rows.append(dict(target=f"1a: {t1['scene_label']}, Sz, n_b=4, rtol 1e-8 vs (b), integration only",
                         required=">= 30x", ours=fmt_s(t1["ours_cpu_s"]), baseline=fmt_s(t1["hand_cpu_s"]),
                         measured=f"{t1['ratio']:.1f}x", result=_pf(t1["pass_ratio"])))
        rows.append(dict(target="1b: same run, CPU time of ours", required="< 1 s", ours=fmt_s(t1["ours_cpu_s"]),
                         baseline="", measured=fmt_s(t1["ours_cpu_s"]), result=_pf(t1["pass_time"])))
    if fx:
        rows.append(dict(target="1c: the CLI run end to end vs (b) as a script, start-up subtracted on both sides",
                         required=">= 30x", ours=fmt_s(fx["cli_beyond_start_s"]), baseline=fmt_s(fx["hand_beyond_imports_s"]),
                         measured=f"{fx['ratio_e2e']:.1f}x", result=_pf(fx["pass_e2e"])))
        rows.append(dict(target="1d: the CLI run, CPU beyond `python -c \"import numpy, scipy.integrate\"`",
                         required="<= 0.15 s", ours=fmt_s(fx["cli_beyond_start_s"]), baseline="",
                         measured=fmt_s(fx["cli_beyond_start_s"]), result=_pf(fx["pass_fixed"])))
        rows.append(dict(target="1e: in one process, later runs of the scene: whole simulate() / integration",
                         required="<= 1.3x", ours="", baseline="", measured=f"{fx['inproc_ratio']:.2f}x",
                         result=_pf(fx["pass_inproc"])))
    if t1 and "ratio_bprime_per_eval" in t1:
        rows.append(dict(target="2c: (b') hand-written rhs compiled with numba vs ours on numba, both in the numba "
                                "DOP853: its time per evaluation / ours", required=">= 1x",
                         ours=f"{t1.get('bprime_ours_us_per_eval', t1['ours_us_per_eval']):.2f} µs",
                         baseline=f"{t1['bprime_us_per_eval']:.2f} µs",
                         measured=f"{t1['ratio_bprime_per_eval']:.2f}x", result=_pf(t1["pass_bprime"])))
    if t2:
        rows.append(dict(target=f"2a: {t2['scene_label']}, F, n_a=3, n_b=4, rtol 1e-8 vs (c) at the same "
                                f"integration error (rtol {t2.get('c_rtol', 1e-8):g})", required=">= 30x",
                         ours=fmt_s(t2["ours_cpu_s"]), baseline=fmt_s(t2["c_cpu_s"]), measured=f"{t2['ratio']:.1f}x",
                         result=_pf(t2["pass_ratio"])))
        if "c_rtol" in t2:
            rows.append(dict(target="2b: same runs, integration errors (vs F(3,4) at rtol 1e-12, itself converged "
                                    "to < 1/10 of both) agree within 3x, (c) not less accurate",
                             required="e_c <= e_ours <= 3 e_c", ours=fmt_m(t2["ours_integration_error_m"]),
                             baseline=fmt_m(t2["c_integration_error_m"]),
                             measured=f"{t2['ours_integration_error_m'] / t2['c_integration_error_m']:.2f}"
                             if t2["c_integration_error_m"] else "n/a", result=_pf(t2["pass_accuracy"])))
            rows.append(dict(target=f"2d: (c2) Radau, {_c2_rhs(t2)} rhs + generated Jacobian, same integration error "
                                    f"(rtol {t2['c2_rtol']:g})", required="(ratio reported)",
                             ours=fmt_s(t2["ours_cpu_s"]), baseline=fmt_s(t2["c2_cpu_s"]),
                             measured=f"{t2['ratio_c2']:.1f}x", result=_pf(t2["pass_accuracy_c2"]) + " (accuracy)"))
        else:
            rows.append(dict(target="2b: same runs, error vs reference", required="ours <= (c)",
                             ours=fmt_m(t2["ours_error_m"]), baseline=fmt_m(t2["c_error_m"]),
                             measured=f"{t2['ours_error_m'] / t2['c_error_m']:.4f}" if t2["c_error_m"] else "n/a",
                             result=_pf(t2["pass_accuracy"])))
    if t1 and "kernel_ops_per_eval" in t1:
        rows.append(dict(target=f"3: Sz, n_b=4: time per evaluation (everything in the compiled "
                                f"{backend_name(t1.get('ours_backend', 'numba'))} run)",
                         required="<= 0.5 µs", ours=f"{t1['ours_us_per_eval']:.2f} µs", baseline="",
                         measured=f"{t1['ours_us_per_eval']:.2f} µs ({t1['kernel_ops_per_eval']:.0f} flops)",
                         result=_pf(t1["pass_per_eval"])))
    return rows


def _c2_rhs(t2) -> str:
    """The right-hand side of (c2): compiled with numba, or NumPy's (SciPy's Radau has no C one)."""
    b = t2.get("c2_backend", "numba")
    return "compiled (numba)" if b == "numba" else "NumPy"


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(x) for x in r) + " |")
    return "\n".join(out)


class FullReportProtected(Exception):
    """A non-full benchmark would overwrite the committed full report."""


def full_report_in(out: Path) -> bool:
    """True when `out` holds the report of a full run (``make bench``)."""
    p = Path(out) / "data" / "results.json"
    if not p.exists():
        return False
    try:
        from flexbeam.bench.common import read_json

        return read_json(p).get("config", {}).get("mode") == "full"
    except (OSError, ValueError):
        return False


def check_overwrite(out: Path, mode: str, allow: bool = False) -> None:
    """Refuse to write a report of `mode` other than 'full' over a full report in `out` (unless `allow`)."""
    if mode != "full" and not allow and full_report_in(out):
        raise FullReportProtected(
            f"{out} holds the full benchmark report (make bench); a {mode} run would overwrite it with "
            f"{mode}-mode numbers. Write it elsewhere (--out DIR; make bench-quick uses bench/quick/) or pass "
            "--overwrite-full to replace it on purpose")


def write_all(out: Path, results: dict, log=None, allow_overwrite_full: bool = False) -> list[Path]:
    """Write data CSVs, figures and REPORT.md into `out` from `results` (any subset of sections).

    Refuses (FullReportProtected) to write a non-full report where a full one is, unless
    allow_overwrite_full."""
    out = Path(out)
    check_overwrite(out, results.get("config", {}).get("mode", "?"), allow_overwrite_full)
    figs, data = out / "figures", out / "data"
    written = []
    wp, pc, dv, bl = (results.get(k) for k in ("workprecision", "percall", "derivation", "baselines"))
    cfgd = results.get("config", {})
    # ---- data
    if wp:
        write_csv(data / "workprecision.csv", wp["rows"])
        write_csv(data / "references.csv", wp["references"])
        if wp.get("default_method"):
            write_csv(data / "default_method.csv", wp["default_method"])
    if pc:
        write_csv(data / "percall.csv", pc["rows"])
    if dv:
        write_csv(data / "ops.csv", dv["ops"])
        if dv["runs"]:
            write_csv(data / "derive_runs.csv", dv["runs"])
    if bl:
        write_csv(data / "targets.csv", targets_rows(bl, results.get("fixed")))
        for k in ("target_transport", "target_freespin"):
            if bl.get(k):
                write_csv(data / f"{k}.csv", [bl[k]])
        if bl.get("naive"):
            write_csv(data / "naive_sympy.csv", bl["naive"]["rows"])
    fx = results.get("fixed")
    if fx:
        write_csv(data / "fixed_cost.csv", [{k: v for k, v in fx.items() if k not in ("inproc", "phases")}])
        write_csv(data / "fixed_inprocess.csv", fx["inproc"])
        write_csv(data / "fixed_phases.csv", [dict(phase=k, cpu_s=v) for k, v in (fx.get("phases") or {}).items()])
    # ---- figures
    if wp:
        refs = {r["scene"]: r for r in wp["references"]}
        for s in cfgd.get("scenes", []):
            p = figs / f"wp_{s['key']}.png"
            fig_workprecision(wp, s["key"], s["label"], p, refs.get(s["key"], {}).get("ref_vs_ref2_m"))
            written.append(p)
    if pc:
        p = figs / "percall.png"
        fig_percall(pc, p)
        written.append(p)
    if dv:
        p = figs / "derivation.png"
        fig_ops(dv, p, (bl or {}).get("naive", {}).get("rows"))
        written.append(p)
    if bl:
        p = figs / "baselines.png"
        fig_baselines(bl, p)
        written.append(p)
    # ---- report
    text = render(results)
    from flexbeam.io import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "REPORT.md", text)
    written.append(out / "REPORT.md")
    return written


def render(results: dict) -> str:
    wp, pc, dv, bl = (results.get(k) for k in ("workprecision", "percall", "derivation", "baselines"))
    cfg = results.get("config", {})
    info = results.get("machine", {})
    L = []
    a = L.append
    a("# flexbeam benchmark: what accuracy costs in time\n")
    a(f"Generated by `python -m flexbeam.bench --{cfg.get('mode', '?')}` "
      f"({'`make bench`' if cfg.get('mode') == 'full' else '`make bench-quick`' if cfg.get('mode') == 'quick' else 'test'}); "
      f"total wall time {fmt_s(results.get('elapsed_s', math.nan))}. Raw data in `data/`, figures in `figures/`.\n")
    a(f"Machine: {info.get('cpu', '?')}, {info.get('cpus', '?')} CPUs, Python {info.get('python')}, NumPy "
      f"{info.get('numpy')}, SciPy {info.get('scipy')}, numba {info.get('numba')}"
      + (f", C compiler {info['c_compiler']}" if info.get("c_compiler") else "") + ". "
      + f"Ours: flexbeam on the {backend_name(ours_backend(results))} backend"
      + (" (generated C kernels and the C DOP853, `src/flexbeam/runtime/csrc/dop853.c`)"
         if ours_backend(results) == "c" else "") + ". Load average at start "
      f"{_loadavg(info.get('loadavg_start'))}, at end {_loadavg(results.get('loadavg_end'))}. "
      "The machine is shared: CPU times are medians and every ratio below is measured in the same run "
      "(interleaved runs for the targets). The number of right-hand-side evaluations (nfev) is given as a "
      "machine-independent measure of work.\n")
    if cfg.get("mode") == "quick":
        a("**Quick mode**: shortened horizons and a small grid; target 2 runs on a shortened free spin, so its ratio "
          "is indicative only. Run `make bench` for the full grid.\n")
    if cfg.get("notes"):
        for n in cfg["notes"]:
            a(f"*Note:* {n}\n")

    # ---- targets
    if bl:
        a("## Targets\n")
        rows = targets_rows(bl, results.get("fixed"))
        a(_table(["target", "required", "ours", "baseline", "measured", "result"],
                 [[r["target"], r["required"], r["ours"], r["baseline"], r["measured"], r["result"]] for r in rows]))
        a("")
        a(_target_notes(bl, pc))
        a("\n![baselines](figures/baselines.png)\n")

    # ---- work-precision
    if wp:
        wp_main, wp_other = wp_backends(wp)
        a("## Work-precision\n")
        a("Error: the largest distance over the output samples (0.1 s) of the left and right beam ends from "
          "those of the reference, in metres. Reference: F with n_b = {0}, n_a = {1}, rtol = {2:g} (DOP853, "
          "{11} backend). CPU time: `result.cpu_time`, median of up to {3} runs (runs longer than {4:g} s are run "
          "once); {12} is excluded (reported as `compile_s` in the data). All sweep runs use DOP853 on "
          "the {11} backend with atol = rtol{13}. Sweeps: n_b = {5} at rtol = {6:g} (n_a = {7} for models with axial "
          "dofs); rtol = {8} at n_b = {9}; for F, n_a = {10} at n_b = {9}, rtol = {6:g}.\n".format(
              *cfg.get("ref", ("?", "?", math.nan)), cfg.get("repeats"), cfg.get("long_run", math.nan),
              cfg.get("nb_values"), cfg.get("rtol_tight", math.nan), cfg.get("na_fixed"),
              [f"{x:.0e}" for x in cfg.get("rtol_values", [])], cfg.get("nb_fixed"), cfg.get("na_values"),
              backend_name(wp_main), _excluded(wp_main),
              "".join(f", except {m} on the {backend_name(b)} backend"
                      + (" (quasi-static axial dofs have no C form)" if wp_main == "c" and m == "F-qs" else "")
                      for m, b in wp_other.items())))
        a("Models: " + "; ".join(f"**{m}** {MODEL_HELP.get(m, '')}" for m in cfg.get("models", [])) + ".\n")
        if "F-qs" in cfg.get("models", []):
            a("F-qs keeps its axial dofs at their quasi-static equilibrium at all times, so in `freespin` it starts "
              "pre-stretched, with a larger moment of inertia and angular momentum than the scene's unstretched start "
              "that every other model (and the reference) integrates: there its error includes this different initial "
              "state. The spin-ups start from rest, where the two agree.\n")
        a("### How converged is the reference\n")
        a(_table(["scene", "reference", "CPU", "second reference", "CPU", "distance between them"],
                 [[r["label"], f"F n_b={r.get('ref_n_b')}, n_a={r.get('ref_n_a')}, rtol={r.get('ref_rtol', math.nan):g}",
                   fmt_s(r.get("ref_cpu")),
                   f"F n_b={r.get('ref2_n_b')}, n_a={r.get('ref2_n_a')}, rtol={r.get('ref2_rtol', math.nan):g}",
                   fmt_s(r.get("ref2_cpu")), fmt_m(r.get("ref_vs_ref2_m"))] for r in wp["references"]]))
        a("\nErrors below the last column are not resolved by the reference (the dotted line in the figures).\n")
        for s in cfg.get("scenes", []):
            a(f"### {s['label']}\n")
            a(f"![work-precision {s['key']}](figures/wp_{s['key']}.png)\n")
            rows = []
            for X, best in cheapest(wp["rows"], s["key"], THRESHOLDS):
                if best is None:
                    rows.append([f"< {X:g} m", "none of the runs", "", "", ""])
                else:
                    rows.append([f"< {X:g} m", best["model"], _setting(best), fmt_m(best["error_m"]),
                                 f"{fmt_s(best['cpu_s'])} (nfev {best['nfev']})"])
            a("Cheapest model and setting whose error is below X:\n")
            a(_table(["X", "model", "setting", "error", "CPU"], rows))
            a("")
            a(_scene_notes(wp, s["key"]))
        if wp.get("qs_check"):
            a("### Quasi-static axial dofs: angular-momentum check (spin-ups)\n")
            a("F and F-qs start from rest (axial equilibrium = unstretched) and receive the same end couple; after it "
              "the angular momentum H about the centroid is conserved. (H differs slightly from the nominal torque "
              "impulse because the couple acts at the deformed ends, with the moment arm of each model's own "
              "kinematics; F and F-qs deform alike, see the q1 column.) n_b = 4, n_a = 2, DOP853.\n")
            a(_table(["scene", "torque impulse [N m s]", "H_end F", "H_end F-qs", "ω_end F", "ω_end F-qs",
                      "θ_end F-qs − F", "max |q1 F-qs − q1 F| / max |q1|", "end points differ by"],
                     [[c["scene"], f"{c['torque_impulse']:.7g}", f"{c['H_end_F']:.7g}", f"{c['H_end_Fqs']:.7g}",
                       f"{c['omega_end_F']:.6f}", f"{c['omega_end_Fqs']:.6f}", f"{c['theta_end_diff']:.3g} rad",
                       f"{c['q1_max_diff'] / c['q1_max']:.2g}" if c["q1_max"] else "n/a", fmt_m(c["end_diff_m"])]
                      for c in wp["qs_check"]]))
            worst = max(abs(c["H_end_Fqs"] - c["H_end_F"]) / abs(c["H_end_F"]) for c in wp["qs_check"])
            if worst < 1e-6:
                a(f"\nF-qs and F end with the same angular momentum (relative difference ≤ {worst:.1g}).\n")
            else:
                a(f"\nRelative difference of H_end up to {worst:.2g}. "
                "The quasi-static q itself matches the dynamic one closely, yet F-qs ends with a different angular "
                "momentum: the condensed right-hand side evaluates the equations with q̇ = 0, so the Coriolis terms "
                "−2θ̇(Sxψ + qᵀMψψ) q̇ of Q_θ (the rate of change of the moment of inertia as the beam stretches) are "
                "dropped while the stretch grows during the spin-up, and the phase error accumulates afterwards.\n")
        if wp.get("default_method"):
            a("### Default method vs DOP853 (F, n_b = {0}, n_a = {1}, rtol 1e-8)\n".format(cfg.get("nb_fixed"), cfg.get("na_fixed")))
            dms = wp["default_method"]
            radau = sorted({d.get("backend", "numba") for d in dms if not d.get("is_default", True)})
            radau_txt = ("compiled right-hand side" if radau == ["numba"] and dms[0].get("backend", "numba") == "numba"
                         else "right-hand side " + " / ".join(
                             {"numba": "compiled with numba", "numpy": "NumPy", "c": "NumPy"}.get(b, b) for b in radau)
                         + " (SciPy's Radau has no C right-hand side)")
            a("The runtime's defaults for F (`method=None`, `axial='auto'`, backend 'auto'): the axial dofs are reduced "
              "to the slow manifold where `simulate.axial_reduction_check` says the error bound holds (then DOP853 "
              "has no stiff modes left; the column 'axial' says which), else integrated with `simulate.default_method`: "
              "DOP853 when the initial spin excites the axial dofs; when they start at rest, DOP853 on a compiled "
              "backend (C or numba; up to a ratio of 100 between the highest axial and bending frequencies) and Radau "
              "with the generated analytic Jacobian on the NumPy backend."
              + (" Where the default is not Radau, a Radau "
                 f"run (generated Jacobian, {radau_txt}) is added for comparison: the previous default, "
                 "and the reason for the present one." if radau else "") + "\n")
            dop_b = backend_name(dms[0].get("dop853_backend", "numba")) if dms else "?"
            a(_table(["scene", "axial", "method (backend)", "default?", "CPU", "nfev / njev / steps", "error",
                      f"DOP853 ({dop_b}) CPU", "nfev", "error"],
                     [[d["scene"], d.get("axial", "dynamic"), _rhs_label(d),
                       "yes" if d.get("is_default", True) else "no",
                       fmt_s(d["cpu_s"]), f"{d['nfev']} / {d['njev']} / {d['nsteps']}", fmt_m(d["error_m"]),
                       fmt_s(d["dop853_cpu_s"]), d["dop853_nfev"], fmt_m(d["dop853_error_m"])]
                      for d in wp["default_method"]]))
            a("")
        na_rows = [r for r in wp["rows"] if r["sweep"] == "na"]
        if na_rows:
            a("### F: cost of the axial dofs (n_b = {0}, rtol = {1:g}, DOP853)\n".format(
                cfg.get("nb_fixed"), cfg.get("rtol_tight", math.nan)))
            scenes = [s["key"] for s in cfg.get("scenes", [])]
            nas = sorted({r["n_a"] for r in na_rows})
            tab = []
            for na in nas:
                line = [str(na)]
                for sk in scenes:
                    r = next((x for x in na_rows if x["scene"] == sk and x["n_a"] == na), None)
                    line.append(f"{fmt_s(r['cpu_s'])}, {fmt_m(r['error_m'])}" if r else "")
                tab.append(line)
            a(_table(["n_a"] + scenes, tab))
            a("\nThe axial modes (122 rad/s and up, n·122 rad/s for n_a = n) bound the step of the explicit method: "
              "the cost grows about linearly with n_a, for little change in the end-point error.\n")

    # ---- per call
    if pc:
        a("## Per-call costs (µs, median of many calls)\n")
        a("NumPy: the model methods as the NumPy engine calls them (shape-checking wrapper + kernel)."
          + (" numba: the "
             "compiled kernels called N times from compiled code (what the numba integrator pays); in brackets "
             "the same kernel called from Python (includes numba's argument boxing). For `rhs`, `load projection` "
             "and `ODE rhs` the numba integrator uses the generated loop kernels (`_rhs_into`, "
             "`_load_projection_body_into`: explicit loops writing into work arrays allocated once per run); the "
             "`array form` columns are the NumPy-form kernels compiled as they are (every operation allocates a "
             "temporary)." if pc.get("numba") else "")
          + " `ODE rhs` is the whole right-hand side (M, f, two end-point loads, solve); `solve` is the "
          "linear solve alone (NumPy: `np.linalg.solve`"
          + ("; numba: in-place elimination, with the copy of M, f" if pc.get("numba") else "") + ")."
          + (" Ours runs on the C backend, whose kernels are not timed call by call here: their cost per "
             "evaluation inside the C step loop is under Targets and in the C backend section."
             if ours_backend(results) == "c" else "") + "\n")
        hdr = ["model", "n_b", "n_a", "n"]
        funcs = [("mass_matrix", "M"), ("rhs", "rhs (M, f)"), ("rhs_array", "rhs array form"),
                 ("residual_jacobians", "residual Jacobian"), ("load_projection", "load projection"),
                 ("load_projection_array", "load projection array form"), ("ode_rhs", "ODE rhs"), ("solve", "solve")]
        numba_only = {"rhs_array", "load_projection_array"}
        if not pc.get("numba"):
            funcs = [x for x in funcs if x[0] not in numba_only]
        for fn, nm in funcs:
            if fn not in numba_only:
                hdr.append(f"{nm} NumPy")
            if pc.get("numba"):
                hdr.append(f"{nm} numba")
        rows = []
        for r in pc["rows"]:
            line = [r["model"], r["n_b"], r["n_a"], r["n"]]
            for fn, _ in funcs:
                if fn not in numba_only:
                    line.append(_f(r.get(f"numpy_{fn}_us"), ".1f"))
                if pc.get("numba"):
                    v, vp = r.get(f"numba_{fn}_us"), r.get(f"numba_py_{fn}_us")
                    line.append(_f(v, ".2f") + (f" ({vp:.1f})" if vp is not None else ""))
            rows.append(line)
        a(_table(hdr, rows))
        a("\n![per-call](figures/percall.png)\n")
        a(_percall_notes(pc))

    # ---- derivation
    if dv:
        a("## Derivation cost\n")
        if dv["runs"]:
            runs = dv["runs"]
            a(f"`python -m derive --out <tmpdir> --quiet` (derivation by virtual work + code generation of all 64 "
              f"effect-set modules): wall time {', '.join(fmt_s(r['wall_s']) for r in runs)} "
              f"(median {fmt_s(dv['wall_median_s'])}), CPU of the child process median {fmt_s(dv['cpu_median_s'])}; "
              f"output identical to `generated/`: {', '.join(str(r['identical']) for r in runs)}.\n")
        else:
            a("Derivation timing skipped in this mode.\n")
        a("The derivation works on the modal matrices as symbols (Mφφ, G, Kφ, …) and the generated code is "
          "matrix–vector NumPy over them (and, for the compiled backends, C and numba, loops bounded by n_a, n_b), so **neither the derivation time nor the generated code depends on "
          "n_a or n_b**: one derivation serves every mode count. The size of the code grows with the number of "
          "derived terms, i.e. with the effect set (table and figure below); the per-call time grows with n through "
          "the matrix–vector products only (per-call table above).\n")
        pres = [r for r in dv["ops"] if r["preset"]]
        a(_table(["model", "module", "effects", "terms", "M", "rhs", "residual Jacobian", "load projection", "all functions"],
                 [[r["preset"], r["module"], r["n_effects"], r["n_terms"], r["ops_mass_matrix"], r["ops_rhs"],
                   r["ops_residual_jacobians"], r["ops_load_projection_body"], r["total_ops"]] for r in pres]))
        a("")
        by = {}
        for r in dv["ops"]:
            by.setdefault(r["n_effects"], []).append(r)
        a("Ops (after CSE) of `rhs` by number of effects over all 64 modules:\n")
        a(_table(["effects", "modules", "rhs ops min / median / max", "terms min / max"],
                 [[k, len(v), f"{min(x['ops_rhs'] for x in v)} / {sorted(x['ops_rhs'] for x in v)[len(v) // 2]} / "
                   f"{max(x['ops_rhs'] for x in v)}", f"{min(x['n_terms'] for x in v)} / {max(x['n_terms'] for x in v)}"]
                  for k, v in sorted(by.items())]))
        a("\n![derivation](figures/derivation.png)\n")

    # ---- baselines
    if bl:
        a("## Baselines\n")
        nv = bl.get("naive")
        if nv:
            nv_b = backend_name(next((r["ours_sim_backend"] for r in nv["rows"] if r.get("ours_sim_backend")), "numba"))
            a(f"### (a) the naive SymPy route (Sz, {nv['scene']})\n")
            a("A fully symbolic EOM as a typical `sympy.physics.mechanics` user writes it: frames and points, "
              "the printed mode shapes (21) with numerical β_i, T = ½∫∫γ v·v dA dx and U = ½∫EI w''² dx by "
              "`sympy.integrate`, `LagrangesMethod`, `lambdify` of `mass_matrix_full`/`forcing_full`, then "
              "`solve_ivp(DOP853, rtol 1e-8)`; one child process per n_b with a timeout of "
              f"{nv['timeout_s']:g} s (`flexbeam/bench/naive_sympy.py`). Ours: the derivation once for all models "
              "and mode counts; rhs = the NumPy path (M, f, solve); simulation = flexbeam Sz with the same n_b, "
              f"DOP853 {nv_b} (NumPy backend in brackets).\n")
            rows = []
            for r in nv["rows"]:
                if r.get("timed_out"):
                    state = f"did not finish in {nv['timeout_s']:g} s (phase: {r['phase']})"
                elif r.get("derive_s") is not None:
                    state = fmt_s(r["derive_s"])
                else:
                    state = f"failed ({r.get('phase')})"
                ours_d = r.get("ours_derive_s")
                rows.append([r["n_b"], state,
                             f"{fmt_s(ours_d)} ({r['derive_s'] / ours_d:.2g}x)" if ours_d and r.get("derive_s") else fmt_s(ours_d),
                             (r.get("ops") or {}).get("forcing_full", ""),
                             _f(r.get("rhs_us"), ".0f"), f"{r['ours_rhs_us']:.0f}" + (
                                 f" ({r['rhs_us'] / r['ours_rhs_us']:.2g}x)" if r.get("rhs_us") else ""),
                             fmt_s(r.get("sim_cpu_s")),
                             f"{fmt_s(r['ours_sim_cpu_s'])} [{fmt_s(r['ours_numpy_sim_cpu_s'])}]" + (
                                 f" ({r['sim_cpu_s'] / r['ours_sim_cpu_s']:.2g}x)" if r.get("sim_cpu_s") else ""),
                             fmt_m(r.get("naive_vs_ours_m"))])
            a(_table(["n_b", "naive derivation (wall)", "ours: python -m derive (naive/ours)", "naive forcing_full ops",
                      "naive rhs µs", "ours rhs µs, NumPy (naive/ours)", "naive simulation CPU",
                      f"ours {nv_b} [NumPy] (naive/ours {nv_b})", "naive vs ours end points"], rows))
            a("\n" + _naive_notes(nv) + "\n")
        t1 = bl.get("target_transport")
        if t1:
            a("### (b) hand-written NumPy + solve_ivp (target 1)\n")
            a("`flexbeam/bench/handwritten.py`: the printed modes, modal integrals by Gauss quadrature, a right-hand "
              "side that builds M, K, Q with NumPy at every call, loads from the scene's Python profiles, "
              "`solve_ivp(DOP853, rtol = atol = 1e-8)` over the whole horizon.\n")
            a(_table(["", "CPU (median)", "runs", "nfev", "µs per evaluation"],
                     [["ours, DOP853 " + backend_name(t1["ours_backend"]), fmt_s(t1["ours_cpu_s"]),
                       ", ".join(f"{x:.3f}" for x in t1["ours_runs"]), t1["ours_nfev"],
                       f"{t1['ours_cpu_s'] / t1['ours_nfev'] * 1e6:.2f}"],
                      ["ours, NumPy backend", fmt_s(t1["ours_numpy_cpu_s"]), "1", t1["ours_numpy_nfev"],
                       f"{t1['ours_numpy_cpu_s'] / t1['ours_numpy_nfev'] * 1e6:.1f}"],
                      ["(b) hand-written", fmt_s(t1["hand_cpu_s"]), ", ".join(f"{x:.2f}" for x in t1["hand_runs"]),
                       t1["hand_nfev"], f"{t1['hand_cpu_s'] / t1['hand_nfev'] * 1e6:.1f}"]]
                     + ([["ours, DOP853 numba (the other side of (b'))", fmt_s(t1["bprime_ours_cpu_s"]),
                          ", ".join(f"{x:.3f}" for x in t1["bprime_ours_runs"]), t1["bprime_ours_nfev"],
                          f"{t1['bprime_ours_us_per_eval']:.2f}"]]
                        if "bprime_ours_cpu_s" in t1 and t1["ours_backend"] != "numba" else [])
                     + ([["(b') hand-written rhs, numba, in the numba DOP853", fmt_s(t1["bprime_cpu_s"]),
                          ", ".join(f"{x:.3f}" for x in t1["bprime_runs"]), t1["bprime_nfev"],
                          f"{t1['bprime_us_per_eval']:.2f}"]] if "bprime_cpu_s" in t1 else [])))
            if "bprime_cpu_s" in t1:
                on_c = t1["ours_backend"] != "numba"
                a("\n(b') is the right-hand side of (b) (Sz part and point loads, NumPy array operations as a user "
                  "writes them, its own modal data and mode shapes) compiled with numba and run by the numba "
                  "DOP853 step loop (the generated numba driver with the two kernels swapped, "
                  "`flexbeam/bench/handwritten_numba.py`)"
                  + (f", against ours on the numba backend in that same step loop, run for this comparison only "
                     f"(interleaved with (b'); ours proper is on the {backend_name(t1['ours_backend'])} backend)"
                     if on_c else ", the step loop of ours")
                  + f"; it agrees with ours to {fmt_m(t1['bprime_vs_ours_m'])}. Per evaluation it costs "
                  f"{t1['bprime_us_per_eval']:.2f} µs against "
                  f"{t1.get('bprime_ours_us_per_eval', t1['ours_us_per_eval']):.2f} µs"
                  + (" (ours on numba)" if on_c else "")
                  + ": what the generation (allocation-free scalar loops of the derived "
                  f"terms) buys beyond compilation is {t1['ratio_bprime_per_eval']:.2f}x.\n")
            elif t1.get("bprime_note"):
                a(f"\n*Note:* {t1['bprime_note']} (target 2c omitted).\n")
            a(f"\nThe two implementations of Sz agree to {fmt_m(t1['hand_vs_ours_m'])} on the end points"
              + (f"; errors vs the reference: ours {fmt_m(t1['ours_error_m'])}, (b) {fmt_m(t1['hand_error_m'])}"
                 if "ours_error_m" in t1 else "") + ".\n")
        t2 = bl.get("target_freespin")
        if t2:
            a("### (c) Radau with a finite-difference Jacobian (target 2)\n")
            if "c_rtol" in t2:
                a("`flexbeam.simulate(scene, 'F', n_axial=3, n_bending=4, method='Radau', jacobian='fd', backend='numpy')` "
                  "at the loosest rtol of a half-decade grid whose **integration error** (against the same model at "
                  "rtol 1e-12) is at most ours, so that it is neither over- nor under-resolved; (c2) the same with the "
                  + ("compiled right-hand side" if t2.get("c2_backend", "numba") == "numba" and
                     t2.get("ours_backend", "numba") == "numba" else
                     ("right-hand side compiled with numba" if t2.get("c2_backend", "numba") == "numba" else
                      "NumPy right-hand side (numba is not installed)")
                     + " (SciPy's Radau has no C right-hand side: on the C backend it calls the NumPy one)")
                  + " and the generated analytic Jacobian. The same-model reference is checked "
                  f"against a run at rtol 1e-11: they differ by {fmt_m(t2['reference_self_error_m'])}, "
                  + ("less than a tenth of both errors compared." if t2["reference_converged"] else
                     "**not** less than a tenth of the errors compared: the accuracy check fails.") + "\n")
                a(_table(["", "rtol", "CPU (median)", "nfev", "steps", "error vs reference", "integration error"],
                         [[f"ours {t2['ours_method']} ({t2.get('ours_backend', 'numba')})", "1e-08", fmt_s(t2["ours_cpu_s"]), t2["ours_nfev"], t2["ours_nsteps"],
                           fmt_m(t2["ours_error_m"]), fmt_m(t2["ours_integration_error_m"])],
                          [f"default {t2['default_method']}" + (f" ({t2['default_backend']})" if t2.get("default_backend")
                                                                else ""), "1e-08", fmt_s(t2["default_cpu_s"]), t2["default_nfev"],
                           t2["default_nsteps"], fmt_m(t2["default_error_m"]), fmt_m(t2["default_integration_error_m"])],
                          ["(c) Radau, FD Jacobian, NumPy", f"{t2['c_rtol']:g}", fmt_s(t2["c_cpu_s"]), t2["c_nfev"],
                           t2["c_nsteps"], fmt_m(t2["c_error_m"]), fmt_m(t2["c_integration_error_m"])],
                          [f"(c2) Radau, {_c2_rhs(t2)} rhs, generated Jacobian", f"{t2['c2_rtol']:g}", fmt_s(t2["c2_cpu_s"]),
                           t2["c2_nfev"], t2["c2_nsteps"], "", fmt_m(t2["c2_integration_error_m"])]]))
                a("\nThe tolerance search (each run once):\n")
                a(_table(["baseline", "rtol", "CPU", "integration error", "steps", "status"],
                         [[lab, f"{r['rtol']:g}", fmt_s(r["cpu_s"]), fmt_m(r["integration_error_m"]), r["nsteps"], r["status"]]
                          for lab, key in (("(c)", "c_tried"), ("(c2)", "c2_tried")) for r in t2.get(key, [])]))
            else:
                a(_table(["", "CPU (median)", "nfev", "steps", "error vs reference", "integration error (vs F(3,4) at rtol 1e-12)"],
                         [["ours " + t2["ours_method"], fmt_s(t2["ours_cpu_s"]), t2["ours_nfev"], t2["ours_nsteps"],
                           fmt_m(t2["ours_error_m"]), fmt_m(t2["ours_integration_error_m"])],
                          ["(c) Radau, FD Jacobian, NumPy", fmt_s(t2["c_cpu_s"]), t2["c_nfev"], t2["c_nsteps"],
                           fmt_m(t2["c_error_m"]), fmt_m(t2["c_integration_error_m"])]]))
            a("")
        if t1 and "kernel_ops_per_eval" in t1:
            a("### Per evaluation: arithmetic and time (Sz, n_b = 4, transport)\n")
            ob = t1.get("ours_backend", "numba")
            a("Floating-point operations executed per evaluation, counted by running the generated loop kernels and "
              "the driver's solve on counting numbers (`flexbeam/bench/kernelops.py`"
              + ("; the C kernels have the same CSE'd terms and loops, and csrc/dop853.c the same solve" if ob == "c"
                 else "") + "), plus the DOP853 step's own "
              f"arithmetic per evaluation; time = the {backend_name(ob)} run's CPU time / nfev.\n")
            rate = t1.get("ops_per_cycle")
            a(_table(["generated (M, f)", "load projection", "solve (n = %d)" % t1["kernel_n"], "DOP853 per evaluation",
                      "total", "time per evaluation", "rate"],
                     [[t1["kernel_ops_rhs"], t1["kernel_ops_load"], t1["kernel_ops_solve"],
                       f"{t1['kernel_ops_dop853_per_eval']:.0f}", f"{t1['kernel_ops_per_eval']:.0f}",
                       f"{t1['ours_us_per_eval']:.2f} µs",
                       f"{t1['ops_per_us'] / 1e3:.2f} Gflop/s" + (f" = {rate:.2f} flop/cycle at {t1['cpu_mhz']:.0f} MHz"
                                                                  if rate else "")]]))
            a("\nA core of this machine can retire 2 fused multiply-adds per cycle (4 flop/cycle, scalar; 16 with "
              "AVX2), so the run is far from the arithmetic limit: what bounds it is latency, not arithmetic — each "
              "generated sum is one serial accumulator (`acc += ...`, about 4 cycles per addition), the elimination of "
              f"the solve is a chain of dependent divisions and updates on a {t1['kernel_n']}×{t1['kernel_n']} matrix "
              f"with pivot search, and the stage loops of DOP853 are short (m = {2 * t1['kernel_n']} components) with "
              "loop overhead and branches per stage. "
              + (f"0.5 µs per evaluation would need {t1['ours_us_per_eval'] / 0.5:.1f} times the current rate.\n"
                 if t1["ours_us_per_eval"] > 0.5 else "0.5 µs per evaluation is met.\n"))
    fx = results.get("fixed")
    if fx:
        a("## What a run costs end to end\n")
        fxb = fx.get("backend", "numba")  # reports before C: the CLI's 'auto' was numba
        a(f"`{fx['cli']}`" + (f" on the {backend_name(fxb)} backend (`FLEXBEAM_BACKEND={fxb}`)" if "backend" in fx else "")
          + " in a fresh process (warm caches: "
          + {"c": "the model's C library built and cached", "numba": "compiled drivers on disk"}.get(fxb, "nothing compiled")
          + ", `.pyc` files), CPU time of the "
          "child (user + system), against `python -c \"import numpy, scipy.integrate\"` (the start-up any SciPy user "
          "pays); the hand-written baseline (b) as a script (`flexbeam/bench/fixedcost.py`) against its own imports. "
          "Interleaved, medians.\n")
        a(_table(["", "CPU (median)", "runs", "beyond start-up"],
                 [["python -c \"import numpy, scipy.integrate\"", fmt_s(fx["base_cpu_s"]),
                   ", ".join(f"{x:.2f}" for x in fx["base_runs"]), ""],
                  ["the CLI run", fmt_s(fx["cli_cpu_s"]), ", ".join(f"{x:.2f}" for x in fx["cli_runs"]),
                   fmt_s(fx["cli_beyond_start_s"])],
                  ["(b) imports only", fmt_s(fx["hand_imports_cpu_s"]), ", ".join(f"{x:.2f}" for x in fx["hand_imports_runs"]), ""],
                  ["(b) as a script", fmt_s(fx["hand_cpu_s"]), ", ".join(f"{x:.2f}" for x in fx["hand_runs"]),
                   fmt_s(fx["hand_beyond_imports_s"])]]))
        a(f"\nEnd to end, start-up subtracted on both sides: **{fx['ratio_e2e']:.1f}x** (target >= 30x: "
          f"{_pf(fx['pass_e2e'])}); the CLI run's CPU beyond the start-up {fmt_s(fx['cli_beyond_start_s'])} "
          f"(target <= 0.15 s: {_pf(fx['pass_fixed'])}).\n")
        ph = {k: v for k, v in (fx.get("phases") or {}).items() if k != "error"}
        if ph:
            a("Where the CPU time of such a run goes (one child process, phase by phase):\n")
            a(_table(["phase", "CPU"], [[k, fmt_s(v)] for k, v in ph.items()]))
            nb_fixed = sum(v for k, v in ph.items() if k.startswith("import numba") or k.startswith("numba:"))
            c_load = sum(v for k, v in ph.items() if k.startswith("C:"))
            if c_load:
                a(f"\nThe C backend's own fixed cost is the load of the model's cached library with ctypes: "
                  f"{fmt_s(c_load)}.\n")
            if nb_fixed:
                a(f"\nnumba's import and its first loads of cached code (the first builds numba's typing and target "
                  f"context, whatever the function) cost {fmt_s(nb_fixed)} once per process"
                  + ("; that alone exceeds 0.15 s, so the target is out of reach for numba-cached code and would "
                     "need ahead-of-time compiled drivers (an extension module per model)." if nb_fixed > 0.15 else ".")
                  + "\n")
        a(f"In one process, the same scene and model run again (`flexbeam.simulate(transport, 'Sz', n_bending=4, "
          f"backend='{fxb}')`), "
          "whole call against its integration time:\n")
        a(_table(["run", "whole simulate()", "integration", "ratio"],
                 [[r["run"], fmt_s(r["total_s"]), fmt_s(r["integration_s"]), f"{r['ratio']:.2f}x"] for r in fx["inproc"]]))
        a(f"\nLater runs: median **{fx['inproc_ratio']:.2f}x** their integration (target <= 1.3x: "
          f"{_pf(fx['pass_inproc'])}). The first run of a process pays the fixed cost above.\n")
    ar = results.get("axial_reduced")
    if ar and ar.get("rows"):
        from flexbeam.bench.axialred import section as _axred_section

        a("## Reduced axial dofs (issue 14)\n")
        a("F with its axial dofs reduced to the slow manifold (the stretch and its rate, `axial='reduced'`, "
          "docs/axial.md) against F with the same axial dofs integrated, and F without axial dofs; interleaved runs "
          "of `flexbeam.bench.axialred`.\n")
        a("\n".join(_axred_section(ar)) + "\n")
    cb = results.get("cbackend")
    if cb:
        from flexbeam.bench.cstart import section as _c_section

        a("## The C backend (issue 23)\n")
        a("Generated C kernels and the one C integrator (`src/flexbeam/runtime/csrc/dop853.c`), built by the system "
          "compiler on first use and cached by content hash (`flexbeam.bench.cstart`; "
          + (f"measured {cb['measured']}" if cb.get("measured") else "measured in this run")
          + "; same-run medians).\n")
        a("\n".join(_c_section(cb)) + "\n")
    a("\n## Sweeps (Dask)\n")
    a("Throughput of `flexbeam sweep` (runs/s) for 1 and 2 workers, one process reusing a model, and the CLI once per "
      "point: [SWEEP.md](SWEEP.md), written by `python -m flexbeam.bench.sweep_throughput`.\n")
    return "\n".join(L) + "\n"


def _loadavg(v):
    if not v:
        return "?"
    return ", ".join(f"{x:.1f}" for x in v)


def _target_notes(bl, pc):
    out = []
    t1, t2 = bl.get("target_transport"), bl.get("target_freespin")
    if t1:
        per_o = t1["ours_cpu_s"] / max(t1["ours_nfev"], 1) * 1e6
        per_b = t1["hand_cpu_s"] / max(t1["hand_nfev"], 1) * 1e6
        s = (f"Target 1: both integrate Sz with DOP853 at the same tolerance and need about the same number of "
             f"right-hand-side evaluations (ours {t1['ours_nfev']}, (b) {t1['hand_nfev']}), so the ratio is the ratio "
             f"of the cost per evaluation: {per_o:.2f} µs (ours, {t1['ours_method']} {backend_name(t1['ours_backend'])}, everything in the run "
             f"included) vs {per_b:.1f} µs (NumPy building M, K, Q + solve_ivp's Python step loop).")
        pairs = [h / o for h, o in zip(t1["hand_runs"], t1["ours_runs"]) if o > 0]
        if pairs:
            s += " Ratio of each interleaved pair: " + ", ".join(f"{x:.1f}x" for x in pairs) + "."
        row = next((r for r in (pc or {}).get("rows", []) if r["model"] == "Sz" and r["n_b"] == 4), None)
        if not t1["pass_ratio"]:
            s += (f" **Missed by a factor {30 / t1['ratio']:.2g}**: 30x would need ≤ {per_b / 30:.2f} µs per evaluation "
                  f"for everything (right-hand side, DOP853 stages, step control, dense output, checks).")
        else:
            s += (f" 30x needs ≤ {per_b / 30:.2f} µs per evaluation for everything (right-hand side, DOP853 stages, "
                  f"step control, dense output, checks); ours is {per_o:.2f} µs.")
        if row and row.get("numba_ode_rhs_us") is not None and t1.get("ours_backend", "numba") == "numba":
            parts = {"generated (M, f)": row.get("numba_rhs_us"), "load projection": row.get("numba_load_projection_us"),
                     "solve": row.get("numba_solve_us")}
            known = sum(v for v in parts.values() if v is not None and math.isfinite(v))
            rest = row["numba_ode_rhs_us"] - known
            s += (f" Where the time goes (per-call table, Sz n_b = 4, compiled): one ODE right-hand side costs "
                  f"{row['numba_ode_rhs_us']:.2f} µs = " + " + ".join(f"{k} {v:.2f}" for k, v in parts.items() if v is not None)
                  + f" + {max(rest, 0.0):.2f} µs for the load profiles, their rotation "
                  "into the body frame, the copies and (in this timing loop, which calls the driver's right-hand "
                  "side through a function pointer) the call overhead; inside the step loop the whole evaluation, "
                  f"DOP853 stage sums, error norm, dense output and deflection check included, costs {per_o:.2f} µs.")
            ra, la = row.get("numba_rhs_array_us"), row.get("numba_load_projection_array_us")
            if ra is not None and la is not None and row.get("numba_rhs_us") and row.get("numba_load_projection_us"):
                s += (f" The generated loop kernels are what makes the difference: compiled as NumPy array code "
                      f"(each operation allocating a temporary) the same (M, f) costs {ra:.2f} µs instead of "
                      f"{row['numba_rhs_us']:.2f} µs ({ra / row['numba_rhs_us']:.1f}x) and the load projection "
                      f"{la:.2f} µs instead of {row['numba_load_projection_us']:.2f} µs.")
        elif row and row.get("numba_rhs_array_us") is not None and row.get("numba_rhs_us"):
            ra, la = row.get("numba_rhs_array_us"), row.get("numba_load_projection_array_us")
            s += (f" The generated loop kernels are what makes the difference (per-call table, kernels compiled with "
                  f"numba): compiled as NumPy array code (each operation allocating a temporary) the same (M, f) costs "
                  f"{ra:.2f} µs instead of {row['numba_rhs_us']:.2f} µs ({ra / row['numba_rhs_us']:.1f}x)"
                  + (f" and the load projection {la:.2f} µs instead of {row['numba_load_projection_us']:.2f} µs"
                     if la is not None and row.get("numba_load_projection_us") else "")
                  + "; the C backend runs the C twins of the loop kernels.")
        per_np = t1["ours_numpy_cpu_s"] / max(t1["ours_numpy_nfev"], 1) * 1e6
        s += (f" (b) is not a straw man: per evaluation it costs {per_b:.0f} µs against {per_np:.0f} µs for the "
              "runtime's own NumPy backend on the same run (table under Baselines).")
        out.append(s)
    if t2:
        s = (f"Target 2: (c) needs {t2['c_nsteps']} Radau steps and {t2['c_nfev']} evaluations ({t2['c_njev']} "
             f"Jacobians) at rtol {t2.get('c_rtol', 1e-8):g}: the axial vibration excited by the spin is undamped and has to "
             f"be resolved, "
             f"so the implicit method gains nothing from its stability and pays Newton iterations at every step. "
             f"Ours takes {t2['ours_nsteps']} DOP853 steps ({t2['ours_nfev']} evaluations) in compiled code"
             + (f" ({backend_name(t2['ours_backend'])})" if t2.get("ours_backend") else "") + ". "
             f"Both carry the same truncation error of F(3, 4) against the reference "
             f"(ours {fmt_m(t2['ours_error_m'])}, (c) {fmt_m(t2['c_error_m'])}); their integration errors proper are "
             f"{fmt_m(t2['ours_integration_error_m'])} and {fmt_m(t2['c_integration_error_m'])}"
             + (f" ((c) at rtol {t2['c_rtol']:g}, the loosest tolerance of the grid that is at least as accurate as ours)."
                if "c_rtol" in t2 else "."))
        pairs = [c / o for c, o in zip(t2["c_runs"], t2["ours_runs"]) if o > 0]
        if pairs:
            s += " Ratio of (c) to the ours run just before it: " + ", ".join(f"{x:.0f}x" for x in pairs) + "."
        if not t2["pass_ratio"]:
            s += f" **Ratio missed by a factor {30 / t2['ratio']:.2g}.**"
        out.append(s)
    return "\n\n".join(out)


def _scene_notes(wp, scene):
    rows = [r for r in wp["rows"] if r["scene"] == scene]
    notes = []
    bad = sorted({(r["model"], r["status"]) for r in rows if r["status"] != "success"})
    if bad:
        notes.append("Runs that did not reach the end time: " + ", ".join(f"{m} ({s})" for m, s in bad) +
                     " — their error is measured up to where they stopped (hollow markers). Z and Sz lose their "
                     "bending stiffness above the critical rate ω_c, so beyond it their 'error' is the physics "
                     "error of the model.")
    big = {}
    for r in rows:
        if r["sweep"] == "nb" and r["status"] == "success":
            big.setdefault(r["model"], []).append(r["error_m"])
    floor = {m: min(v) for m, v in big.items() if v}
    if floor:
        notes.append("Smallest error reached per model (n_b sweep): " +
                     ", ".join(f"{m} {fmt_m(v)}" for m, v in floor.items()) + ".")
    f4 = {r["model"]: r for r in rows if r["sweep"] == "rtol" and r["rtol"] == min(x["rtol"] for x in rows if x["sweep"] == "rtol")}
    if "F" in f4 and "F-qs" in f4 and "F-ax" in f4:
        notes.append(f"At n_b = {f4['F']['n_b']}, n_a = {f4['F']['n_a']}: F (dynamic axial dofs) {fmt_m(f4['F']['error_m'])}, "
                     f"F-qs (quasi-static axial dofs) {fmt_m(f4['F-qs']['error_m'])}, F-ax (no axial dofs) "
                     f"{fmt_m(f4['F-ax']['error_m'])}.")
    return ("\n".join(notes) + "\n") if notes else ""


def _percall_notes(pc):
    rows = pc["rows"]
    if not rows:
        return ""
    s = []
    r = next((x for x in rows if x["model"] == "F" and x["n_b"] == 4), rows[0])
    s.append(f"For {r['model']} with n_b = {r['n_b']}: the NumPy ODE right-hand side costs "
             f"{r['numpy_ode_rhs_us']:.0f} µs per call, mostly Python and NumPy call overhead on tiny arrays "
             "(the generated code is a few dozen small matrix–vector products)" +
             (f"; compiled with numba {r['numba_ode_rhs_us']:.1f} µs (generated loop kernels, no allocation), of which "
              f"the linear solve is {r.get('numba_solve_us', math.nan):.1f} µs" if pc.get("numba") else "") + ".")
    return " ".join(s) + "\n"


def _naive_notes(nv):
    rows = nv["rows"]
    done = [r for r in rows if r.get("derive_s")]
    s = []
    if len(done) >= 2:
        g = [f"{b['derive_s'] / a_['derive_s']:.1f}x" for a_, b in zip(done[:-1], done[1:])]
        s.append("The naive derivation grows with every added mode (" + ", ".join(g) +
                 " per step in n_b): the symbolic integrals of products of cosh/cos/sinh/sin mode shapes and the "
                 "Lagrange derivatives multiply with n_b², and the whole derivation is repeated for every n_b and "
                 "every model.")
    if any(r.get("timed_out") for r in rows):
        r = next(r for r in rows if r.get("timed_out"))
        s.append(f"At n_b = {r['n_b']} it did not finish within {nv['timeout_s']:g} s (it was in the phase "
                 f"'{r['phase']}').")
    s.append("Ours is derived once, for all 64 effect sets and every n_a, n_b.")
    return " ".join(s)
