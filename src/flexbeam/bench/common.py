"""Shared machinery of the benchmark: configuration, logging, timing, runs, errors, files.

Nothing here imports SymPy (only :mod:`flexbeam.bench.naive_sympy` does, in a child process).
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import math
import os
import statistics
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from flexbeam.io import atomic_write_bytes, atomic_write_text

# ---------------------------------------------------------------------------------------------
# models of the comparison
# ---------------------------------------------------------------------------------------------
F_NOAX = frozenset({"inertial", "centrifugal", "coriolis", "foreshortening", "rotary"})


@dataclass(frozen=True)
class ModelSpec:
    """One line of the work-precision diagrams: a preset or an effect set (plus runtime options)."""

    label: str
    model: Any  # preset name or frozenset of effects
    axial: bool  # has axial dofs (n_a is swept / fixed)
    extra: tuple = ()  # extra simulate keyword arguments as (key, value) pairs

    def kwargs(self, n_bending, n_axial):
        kw = dict(n_bending=n_bending)
        if self.axial:
            kw["n_axial"] = n_axial
            if simulate_supports("axial"):  # the integrated axial dofs unless the spec says otherwise
                kw["axial"] = "dynamic"  # (simulate's default 'auto' would reduce them on most scenes)
        kw.update(dict(self.extra))
        return kw


def simulate_supports(name: str) -> bool:
    """True when flexbeam.simulate accepts the keyword `name` (the runtime evolves in parallel)."""
    from flexbeam.runtime.simulate import simulate

    return name in inspect.signature(simulate).parameters


def model_specs(include_qs: bool = True) -> list[ModelSpec]:
    specs = [
        ModelSpec("Un", "Un", True),
        ModelSpec("Z", "Z", True),
        ModelSpec("Sz", "Sz", False),
        ModelSpec("F", "F", True),
        ModelSpec("F-ax", F_NOAX, False),
    ]
    if include_qs and simulate_supports("axial"):
        specs.append(ModelSpec("F-qs", "F", True, (("axial", "quasistatic"),)))
        if "reduced" in getattr(__import__("flexbeam.runtime.options", fromlist=["AXIAL_OPTIONS"]), "AXIAL_OPTIONS", ()):
            specs.append(ModelSpec("F-red", "F", True, (("axial", "reduced"),)))
    return specs


MODEL_HELP = {
    "Un": "uncoupled (axial, rotary)",
    "Z": "zero-order (axial, inertial, centrifugal, coriolis, rotary)",
    "Sz": "simplified zero-order (inertial, centrifugal, coriolis, rotary)",
    "F": "first-order (all six effects)",
    "F-ax": "F without axial dofs (inertial, centrifugal, coriolis, foreshortening, rotary)",
    "F-qs": "F with quasi-static (statically condensed) axial dofs, simulate(axial='quasistatic')",
    "F-red": "F with reduced axial dofs (stretch and its rate on the slow manifold), simulate(axial='reduced')",
}


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SceneSpec:
    key: str  # short id used in files (transport, spinup08, ...)
    name: str  # built-in scene
    params: tuple  # (key, value) overrides
    label: str

    def build(self):
        from flexbeam.scenes import builtin_scene

        return builtin_scene(self.name, **dict(self.params))


@dataclass
class Config:
    mode: str
    scenes: list
    models: list
    nb_values: list  # n_b sweep (at rtol_tight, n_a = na_fixed)
    rtol_tight: float
    rtol_values: list  # rtol sweep (at n_b = nb_fixed)
    nb_fixed: int = 4
    na_fixed: int = 2
    na_values: list = field(default_factory=lambda: [0, 1, 2, 3, 4])  # F only, n_b = nb_fixed, rtol_tight
    ref: tuple = (12, 4, 1e-11)  # (n_b, n_a, rtol) of the reference (F, DOP853 on `backend`)
    ref2: tuple = (14, 6, 1e-12)  # a second, finer reference (convergence check)
    repeats: int = 3
    long_run: float = 3.0  # s of CPU: runs longer than this are not repeated
    #: the backend measured as "ours": the runtime's default compiled backend, C (generated C kernels and
    #: csrc/dop853.c); "numba" (optional) and "numpy" (the tiny smoke test) are also accepted
    backend: str = "c"
    default_method_run: bool = True
    radau_always: bool = True  # also run Radau when the runtime's default for the scene is DOP853
    percall_presets: list = field(default_factory=lambda: ["Un", "Z", "Sz", "F"])
    percall_nb: list = field(default_factory=lambda: [2, 4, 8, 16])
    percall_numba: bool = True
    percall_inloop: tuple = ("mass_matrix", "rhs", "rhs_array", "residual_jacobians", "load_projection",
                             "load_projection_array", "ode_rhs", "solve")
    percall_budget: float = 0.2  # s per timeit repeat
    derive_runs: int = 3
    naive_nbs: list = field(default_factory=lambda: [1, 2, 3, 4, 5, 6])
    naive_timeout: float = 300.0
    naive_t_end: float = 60.0
    baseline_b_repeats: int = 3
    transport_target: tuple = ()  # scene overrides for target 1 (full transport by default)
    freespin_target_t_end: float = 60.0
    baseline_c_repeats: int = 1
    #: rtol grid (loose to tight) of the Radau baselines, searched for our integration error
    baseline_c_rtols: tuple = (1e-6, 3e-7, 1e-7, 3e-8, 1e-8)
    #: fixed-cost section: CLI runs (subprocesses) and in-process repeats
    fixed_cli_repeats: int = 5
    fixed_inproc_repeats: int = 5
    sections: tuple = ("wp", "percall", "derive", "baselines")


def scenes_full():
    return [
        SceneSpec("transport", "transport", (), "transport (paper case 1, 230 s)"),
        SceneSpec("spinup08", "spinup", (("fac", 0.8),), "spinup fac 0.8 (60 s)"),
        SceneSpec("spinup12", "spinup", (("fac", 1.2),), "spinup fac 1.2 (60 s, supercritical)"),
        SceneSpec("freespin08", "freespin", (("fac", 0.8), ("t_end", 60.0)), "freespin fac 0.8 (60 s)"),
    ]


def scenes_quick():
    return [
        SceneSpec("transport", "transport", (("T_e", 40.0), ("t_end", 50.0), ("X_m", 40.0), ("Y_m", 40.0),
                                             ("theta_m", math.pi / 10)),
                  "transport, shortened (T_e 40 s, X_m = Y_m = 40 m, theta_m = pi/10, 50 s)"),
        SceneSpec("spinup08", "spinup", (("fac", 0.8), ("t_end", 30.0)), "spinup fac 0.8 (30 s)"),
        SceneSpec("spinup12", "spinup", (("fac", 1.2), ("t_end", 30.0)), "spinup fac 1.2 (30 s, supercritical)"),
        SceneSpec("freespin08", "freespin", (("fac", 0.8), ("t_end", 20.0)), "freespin fac 0.8 (20 s)"),
    ]


def config(mode: str) -> Config:
    if mode == "full":
        return Config(
            mode="full", scenes=scenes_full(), models=model_specs(),
            nb_values=[1, 2, 3, 4, 5, 6, 7, 8], rtol_tight=1e-10,
            rtol_values=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10],
        )
    if mode == "quick":
        return Config(
            mode="quick", scenes=scenes_quick(), models=model_specs(),
            nb_values=[1, 2, 4, 6], rtol_tight=1e-9, rtol_values=[1e-4, 1e-6, 1e-8],
            na_values=[0, 1, 2, 4], ref=(10, 4, 1e-10), ref2=(12, 5, 1e-11), repeats=3, long_run=0.5,
            percall_nb=[2, 4, 8, 16], percall_budget=0.05, percall_inloop=("rhs", "load_projection", "ode_rhs", "solve"), derive_runs=1,
            naive_nbs=[1, 2], naive_timeout=240.0, naive_t_end=20.0, radau_always=False, baseline_b_repeats=3, freespin_target_t_end=5.0,
            baseline_c_repeats=1,
        )
    if mode == "tiny":  # the smoke test: seconds, NumPy backend (no C build, no numba compile)
        return Config(
            mode="tiny",
            scenes=[SceneSpec("freespin08", "freespin", (("fac", 0.8), ("t_end", 2.0), ("dt_out", 0.2)),
                              "freespin fac 0.8 (2 s)")],
            models=[ModelSpec("Sz", "Sz", False), ModelSpec("F-ax", F_NOAX, False)],
            nb_values=[1, 2], rtol_tight=1e-6, rtol_values=[1e-4, 1e-6], na_values=[], ref=(3, 1, 1e-8),
            ref2=(4, 1, 1e-9), repeats=1, backend="numpy", default_method_run=False, percall_presets=["Sz"],
            percall_nb=[2], percall_numba=False, percall_budget=0.005, derive_runs=0, naive_nbs=[],
            baseline_b_repeats=1, transport_target=(("T_e", 2.0), ("tau", 1.0), ("t_end", 2.0), ("X_m", 2.0),
                                                    ("Y_m", 2.0), ("theta_m", 0.1), ("dt_out", 0.2)),
            freespin_target_t_end=0.4, baseline_c_repeats=1, baseline_c_rtols=(1e-4, 1e-6, 1e-8),
            fixed_cli_repeats=1, fixed_inproc_repeats=2,
        )
    raise ValueError(f"unknown bench mode {mode!r}: quick, full or tiny")


# ---------------------------------------------------------------------------------------------
# logging / progress
# ---------------------------------------------------------------------------------------------
class Log:
    """Progress lines on stderr: ``[bench 03:12] section: message``."""

    def __init__(self, stream=None, quiet=False):
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self.quiet = quiet

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def __call__(self, section: str, msg: str) -> None:
        if self.quiet:
            return
        s = int(self.elapsed())
        try:
            self.stream.write(f"[bench {s // 60:02d}:{s % 60:02d}] {section}: {msg}\n")
            self.stream.flush()
        except (OSError, ValueError):
            pass


# ---------------------------------------------------------------------------------------------
# runs
# ---------------------------------------------------------------------------------------------
BACKEND_NAMES = {"c": "C", "numba": "numba", "numpy": "NumPy", "auto": "auto"}


def backend_name(backend) -> str:
    """How the report names a backend ("C", "numba", "NumPy")."""
    return BACKEND_NAMES.get(backend, str(backend))


def no_c_form_backend() -> str:
    """The backend of the runs that have no C form (static condensation, axial='quasistatic'), when
    "ours" is C: the compiled numba DOP853 where numba is installed, else NumPy + SciPy."""
    from flexbeam.runtime import fast

    return "numba" if fast.HAVE_NUMBA else "numpy"


def run_backend(spec: ModelSpec | None, backend: str, **kw) -> str:
    """The backend a run of `spec` uses when `backend` is asked: the C backend has no form of the
    quasi-static axial dofs (simulate raises), so those runs fall back to no_c_form_backend()."""
    axial = kw.get("axial", dict(spec.extra).get("axial") if spec is not None else None)
    if backend == "c" and axial == "quasistatic":
        return no_c_form_backend()
    return backend


def run_sim(scene, spec: ModelSpec, n_bending, n_axial, *, rtol, method="DOP853", backend="c", **kw):
    """One flexbeam.simulate run with the model warnings silenced (they are recorded in the result).

    backend 'c' on a run without a C form (F-qs) runs on run_backend()'s fallback (the result's
    `backend` says which)."""
    from flexbeam.runtime.simulate import simulate

    args = spec.kwargs(n_bending, n_axial)
    args.update(kw)
    backend = run_backend(spec, backend, **args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(scene, spec.model, method=method, rtol=rtol, backend=backend, **args)


def ends(result) -> dict:
    """The end-point trajectories of a run (what the error is measured on)."""
    return {"t": np.asarray(result.t, float), "l": np.asarray(result.points["l"], float),
            "r": np.asarray(result.points["r"], float)}


def end_error(run: dict, ref: dict) -> tuple[float, int]:
    """(max over the common output samples of the distance of the left and right ends [m],
    number of samples compared). Non-finite samples count as infinite error."""
    k = min(len(run["t"]), len(ref["t"]))
    if k == 0:
        return math.inf, 0
    if not np.allclose(run["t"][:k], ref["t"][:k], rtol=0, atol=1e-9):
        raise ValueError("run and reference have different output times")
    d = 0.0
    for e in ("l", "r"):
        dist = np.linalg.norm(run[e][:k] - ref[e][:k], axis=1)
        if not np.all(np.isfinite(dist)):
            return math.inf, k
        d = max(d, float(dist.max()))
    return d, k


def warm_env(env=None) -> dict:
    """The environment of a warm CLI process: the caller's, without PYTHONDONTWRITEBYTECODE. A warm
    process loads its modules' bytecode (an installed package has its .pyc files: pip compiles them
    at install, an editable one writes them on first import); with the variable set (as on some CI
    machines and sandboxes) every "warm" run would compile every module from source again."""
    env = dict(os.environ if env is None else env)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def median(values: Iterable[float]) -> float:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(statistics.median(v)) if v else math.nan


def timed_repeats(fn: Callable[[], Any], repeats: int, long_run: float, cpu_of=None):
    """Run fn() up to `repeats` times (once only if the first run takes more than `long_run` s CPU).

    Returns (first result, list of CPU times). cpu_of(result) gives the CPU time of a result
    (default: result.cpu_time)."""
    cpu_of = cpu_of or (lambda r: r.cpu_time)
    first = fn()
    cpus = [cpu_of(first)]
    if cpus[0] <= long_run:
        for _ in range(repeats - 1):
            cpus.append(cpu_of(fn()))
    return first, cpus


def fmt_s(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    if x < 1e-3:
        return f"{x * 1e6:.0f} µs"
    if x < 1:
        return f"{x * 1e3:.0f} ms"
    if x < 100:
        return f"{x:.2f} s"
    return f"{x:.0f} s"


def fmt_m(x: float) -> str:
    if x is None:
        return "n/a"
    if not math.isfinite(x):
        return "inf"
    return f"{x:.2g} m"


# ---------------------------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------------------------
def write_csv(path: Path, rows: list[dict], columns: list[str] | None = None) -> None:
    if columns is None:
        columns = []
        for r in rows:
            for k in r:
                if k not in columns:
                    columns.append(k)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _csv_value(r.get(k)) for k in columns})
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, buf.getvalue())


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple, set, frozenset)):
        return ";".join(str(x) for x in v)
    return v


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return sorted(_jsonable(v) for v in obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(_jsonable(data), indent=1, sort_keys=False) + "\n")


def read_json(path: Path):
    def fix(o):
        if isinstance(o, dict):
            return {k: fix(v) for k, v in o.items()}
        if isinstance(o, list):
            return [fix(v) for v in o]
        if o == "inf":
            return math.inf
        if o == "-inf":
            return -math.inf
        return o

    return fix(json.loads(Path(path).read_text()))


def save_figure(fig, path: Path, dpi=110) -> None:
    """Save a matplotlib figure atomically (PNG)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue())


def machine_info() -> dict:
    import platform

    import numpy
    import scipy

    info = {"python": platform.python_version(), "numpy": numpy.__version__, "scipy": scipy.__version__,
            "platform": platform.platform(), "cpus": os.cpu_count()}
    try:
        import numba

        info["numba"] = numba.__version__
    except ImportError:  # pragma: no cover
        info["numba"] = None
    try:
        from flexbeam.runtime import cbackend

        cc = cbackend.find_compiler()
        info["c_compiler"] = os.path.basename(cc) if cc else None
    except Exception:  # pragma: no cover
        info["c_compiler"] = None
    try:
        info["loadavg_start"] = os.getloadavg()
    except OSError:  # pragma: no cover
        pass
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:  # pragma: no cover
        pass
    return info
