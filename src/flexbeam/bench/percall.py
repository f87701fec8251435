"""Per-call cost of the generated functions (µs, median of many calls with timeit).

For each preset and n_b in ``cfg.percall_nb`` (n_a = 2 for axial models), at a random state:

* NumPy path: the model methods the runtime calls (``mass_matrix``, ``rhs`` = (M, f),
  ``residual_jacobians``, ``load_projection`` of two end forces) and the whole ODE right-hand
  side as the NumPy engine evaluates it (rhs + load projection + solve);
* numba, called from Python: the compiled kernels of :func:`flexbeam.runtime.fast.driver`
  (``_rhs``, ``_rjac``, ``_load``, ``deriv``; ``_mass_matrix`` is compiled here) -- this includes
  numba's dispatch overhead (boxing of ~12 array arguments, a few µs);
* numba, inside compiled code: the kernels called N times from a compiled loop -- the cost the
  compiled integrator actually pays per call. For ``rhs``, ``load_projection`` and ``ode_rhs``
  these are the generated *loop* kernels (``_rhs_into``, ``_load_projection_body_into``) writing
  into work arrays, as in the compiled DOP853 loop; the array-form kernels (``_rhs``, ``_load``:
  every NumPy operation allocates) are timed too (``*_array``) to show what the lowering to loops
  buys;
* ``solve``: the linear solve inside every ODE right-hand side (NumPy: ``np.linalg.solve``;
  compiled: the in-place elimination of :func:`flexbeam.runtime.fast.solve_into`, including the copy of
  M and f it overwrites).
"""

from __future__ import annotations

import math
import statistics
import time
import timeit
import warnings

import numpy as np

from flexbeam.bench.context import Context

FUNCS = ("mass_matrix", "rhs", "rhs_array", "residual_jacobians", "load_projection", "load_projection_array", "ode_rhs",
         "solve")


def _timeit(fn, budget):
    """Median seconds per call: timeit with `number` chosen for ~budget/5 s per repeat, 5 repeats."""
    t = timeit.Timer(fn)
    number = 1
    while True:
        dt = t.timeit(number)
        if dt >= budget / 5 or number >= 10**7:
            break
        number = max(number * 2, int(number * (budget / 5) / max(dt, 1e-9) * 1.1))
    reps = t.repeat(repeat=5, number=number)
    return statistics.median(reps) / number, number * 5


def _state(model, rng):
    n = model.n
    nu = np.zeros(n)
    nud = np.zeros(n)
    nu[:3] = rng.normal(size=3)
    nud[:3] = rng.normal(size=3) * 0.1
    nu[3:] = rng.normal(size=n - 3) * 0.1  # modal coordinates [m sqrt(kg)]: end deflections ~ 0.01 m
    nud[3:] = rng.normal(size=n - 3) * 0.01
    return nu, nud


_LOOPS = {}


def _loops():
    """Compiled loops that call a kernel N times (built on first use: numba compile)."""
    if _LOOPS:
        return _LOOPS
    import numba

    @numba.njit
    def loop_mass(f, nu, I, N):
        acc = 0.0
        for _ in range(N):
            M = f(nu, I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8], I[9], I[10],
                  I[11], I[12], I[13], I[14])
            acc += M[2, 2]
        return acc

    @numba.njit
    def loop_rhs(f, nu, nud, I, N):
        acc = 0.0
        for _ in range(N):
            M, g = f(nu, nud, I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8], I[9], I[10],
                  I[11], I[12], I[13], I[14])
            acc += M[2, 2] + g[2]
        return acc

    @numba.njit
    def loop_rjac(f, nu, nud, nudd, I, N):
        acc = 0.0
        for _ in range(N):
            Jp, Jv = f(nu, nud, nudd, I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8], I[9], I[10],
                  I[11], I[12], I[13], I[14])
            acc += Jp[2, 2] + Jv[2, 2]
        return acc

    @numba.njit
    def loop_load(f, nu, xP, psiP, phiP, CP, bx, by, N):
        acc = 0.0
        for _ in range(N):
            F = f(nu, xP, psiP, phiP, CP, bx, by)
            acc += F[2]
        return acc

    @numba.njit
    def loop_deriv(f, y, n, I, LD, N):
        acc = 0.0
        for k in range(N):
            out = f(1.0, y, n, 0, I, LD, 1e300)
            acc += out[-1]
        return acc

    @numba.njit
    def loop_rhs_into(f, nu, nud, I, M, g, N):
        acc = 0.0
        for _ in range(N):
            f(nu, nud, I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8], I[9], I[10],
                  I[11], I[12], I[13], I[14], M, g)
            acc += M[2, 2] + g[2]
        return acc

    @numba.njit
    def loop_load_into(f, nu, xP, psiP, phiP, CP, bx, by, F, N):
        acc = 0.0
        for _ in range(N):
            f(nu, xP, psiP, phiP, CP, bx, by, F)
            acc += F[2]
        return acc

    @numba.njit
    def loop_deriv_into(f, work, y, n, I, LD, N):
        acc = 0.0
        W = work(n, LD[2])
        out = np.empty(2 * n)
        for k in range(N):
            f(1.0, y, out, n, 0, I, LD, 1e300, W)
            acc += out[-1]
        return acc

    @numba.njit
    def loop_solve(solve, M, f, N):
        acc = 0.0
        A = np.empty_like(M)
        b = np.empty_like(f)
        x = np.empty_like(f)
        for _ in range(N):
            A[:, :] = M
            b[:] = f
            solve(A, b, x)
            acc += x[2]
        return acc

    _LOOPS.update(mass=loop_mass, rhs=loop_rhs, rjac=loop_rjac, load=loop_load, deriv=loop_deriv, solve=loop_solve,
                  rhs_into=loop_rhs_into, load_into=loop_load_into, deriv_into=loop_deriv_into)
    return _LOOPS


def _loop_time(call, budget):
    """Median seconds per call of a compiled loop `call(N)` (N calls inside compiled code)."""
    call(10)  # compile
    N = 16
    while True:
        t0 = time.perf_counter()
        call(N)
        dt = time.perf_counter() - t0
        if dt >= budget / 5 or N >= 10**8:
            break
        N = max(N * 2, int(N * (budget / 5) / max(dt, 1e-9) * 1.1))
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        call(N)
        reps.append((time.perf_counter() - t0) / N)
    return statistics.median(reps), N * 5


def run(ctx: Context) -> dict:
    from flexbeam.runtime import fast
    from flexbeam.runtime.model import load_model
    from flexbeam.scenes import builtin_scene

    cfg, log = ctx.cfg, ctx.log
    rows = []
    rng = np.random.default_rng(12345)
    budget = cfg.percall_budget
    use_numba = cfg.percall_numba and fast.HAVE_NUMBA
    scene = builtin_scene("transport")  # two end thrusters: the load projection of two points
    for preset in cfg.percall_presets:
        for nb in cfg.percall_nb:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = load_model(preset, n_bending=nb, n_axial=2 if preset in ("Un", "Z", "F") else None)
            nu, nud = _state(m, rng)
            P = m.points([-0.5 * m.beam.length, 0.5 * m.beam.length])
            fb = np.zeros((2, 2))
            fi = rng.normal(size=(2, 2)) * 100.0
            M, f = m.rhs(nu, nud)
            nudd = np.linalg.solve(M, f)

            def ode_rhs():
                M_, f_ = m.rhs(nu, nud)
                f_ = f_ + m.load_projection(nu, P, fb, fi)
                return np.linalg.solve(M_, f_)

            calls = {
                "solve": lambda: np.linalg.solve(M, f),
                "mass_matrix": lambda: m.mass_matrix(nu),
                "rhs": lambda: m.rhs(nu, nud),
                "residual_jacobians": lambda: m.residual_jacobians(nu, nud, nudd),
                "load_projection": lambda: m.load_projection(nu, P, fb, fi),
                "ode_rhs": ode_rhs,
            }
            row = dict(model=preset, n_b=nb, n_a=m.n_axial, n=m.n, module=m.module.__name__.rsplit(".", 1)[-1])
            for name, fn in calls.items():
                row[f"numpy_{name}_us"] = _timeit(fn, budget)[0] * 1e6
            if use_numba:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    drv = fast.driver(m.module.__name__)
                    fast.warm_up(m, scene) if _warm_up_takes_scene() else fast.warm_up(m)
                    mk = drv.mass_matrix
                    I = fast.integral_tuple(m.integrals)
                    LD = fast.loads(scene, m)
                    xP, psiP, phiP, CP = (np.ascontiguousarray(a) for a in (P.x, P.psi, P.phi, P.C))
                    c, s = math.cos(nu[2]), math.sin(nu[2])
                    bx = np.ascontiguousarray(c * fi[:, 0] + s * fi[:, 1])
                    by = np.ascontiguousarray(-s * fi[:, 0] + c * fi[:, 1])
                    y = np.concatenate([nu, nud])
                    n = m.n
                    rjac = drv.residual_jacobians
                    py = {
                        "mass_matrix": lambda: mk(nu, *I),
                        "rhs": lambda: drv.rhs_arrays(nu, nud, *I),
                        "residual_jacobians": lambda: rjac(nu, nud, nudd, *I),
                        "load_projection": lambda: drv.load_arrays(nu, xP, psiP, phiP, CP, bx, by),
                        "ode_rhs": lambda: drv.deriv(1.0, y, n, 0, I, LD, 1e300),
                    }
                    for name, fn in py.items():
                        fn()  # compile / load
                        row[f"numba_py_{name}_us"] = _timeit(fn, budget)[0] * 1e6
                    L = _loops()
                    Mw, fw, Fw = np.zeros((n, n)), np.zeros(n), np.zeros(n)
                    inloop = {
                        "mass_matrix": lambda N: L["mass"](mk, nu, I, N),
                        "rhs": lambda N: L["rhs_into"](drv.rhs_into, nu, nud, I, Mw, fw, N),
                        "rhs_array": lambda N: L["rhs"](drv.rhs_arrays, nu, nud, I, N),
                        "residual_jacobians": lambda N: L["rjac"](rjac, nu, nud, nudd, I, N),
                        "load_projection": lambda N: L["load_into"](drv.load_into, nu, xP, psiP, phiP, CP, bx, by, Fw, N),
                        "load_projection_array": lambda N: L["load"](drv.load_arrays, nu, xP, psiP, phiP, CP, bx, by, N),
                        "ode_rhs": lambda N: L["deriv_into"](drv.deriv_into, drv.workspace, y, n, I, LD, N),
                        "solve": lambda N: L["solve"](drv.solve_into, M, f, N),
                    }
                    for name, fn in inloop.items():
                        if name not in cfg.percall_inloop:
                            continue
                        row[f"numba_{name}_us"] = _loop_time(fn, budget)[0] * 1e6
            rows.append(row)
            log("per-call", f"{preset} n_b={nb} n_a={m.n_axial}: rhs numpy {row['numpy_rhs_us']:.1f} µs"
                            + (f", numba {row['numba_rhs_us']:.2f} µs (from Python {row['numba_py_rhs_us']:.2f} µs), "
                               f"ODE rhs numpy {row['numpy_ode_rhs_us']:.1f} / numba {row['numba_ode_rhs_us']:.2f} µs"
                               if use_numba else ""))
    return {"rows": rows, "numba": use_numba}


def _warm_up_takes_scene():
    import inspect

    from flexbeam.runtime import fast
    return "scene" in inspect.signature(fast.warm_up).parameters
