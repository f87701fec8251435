"""Baseline (a): the naive SymPy route, as a typical ``sympy.physics.mechanics`` user writes it.

Run in a child process by the benchmark (``python -m flexbeam.bench.naive_sympy --nb N
--t-end T --out FILE.json``) so that a timeout can stop it; this is the only bench module that
imports SymPy, and nothing in the runtime imports it.

The model is Sz (inertial coupling, centrifugal, Coriolis, rotary inertia; no axial dofs, no
foreshortening) with n_b free-free bending modes written symbolically in the printed form (21)
(numerical β_i and λ_i, not normalised). Kinematics with mechanics frames and points,
kinetic energy T = ½∫∫γ v·v dA dx and strain energy U = ½∫EI w''² dx integrated symbolically
with ``sympy.integrate`` over the section and the beam, Lagrange's equations with
``LagrangesMethod``, ``mass_matrix_full``/``forcing_full`` lambdified with NumPy, then the
right-hand side M⁻¹F timed per call and a short free-spin simulation with ``solve_ivp``.

The JSON output is rewritten (atomically) after every phase, so a parent that kills the child
on a timeout still learns which phase it was in and how long the finished ones took.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
import timeit


def _write(path, data):
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".naive.", suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh)
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flexbeam.bench.naive_sympy")
    ap.add_argument("--nb", type=int, required=True)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--fac", type=float, default=0.8)
    ap.add_argument("--perturbation", type=float, default=0.1)
    ap.add_argument("--dt-out", type=float, default=0.1)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)

    out = {"nb": args.nb, "phases": {}, "phase": "import", "done": False}
    _write(args.out, out)
    cpu0 = time.process_time()
    t_start = time.perf_counter()

    def phase(name):
        out["phase"] = name
        _write(args.out, out)

    def finished(name, t0):
        out["phases"][name] = time.perf_counter() - t0
        _write(args.out, out)

    t0 = time.perf_counter()
    import sympy as sp
    from sympy.physics.mechanics import LagrangesMethod, Point, ReferenceFrame, dynamicsymbols

    finished("import sympy", t0)

    # -- the paper's beam (SPEC §6), typed in --------------------------------------------------
    L, E, Fa, Iz, Mb = 200, 181.72e6, 1.0, 1.0 / 12.0, 600.0
    gamma = Mb / (L * Fa)
    h = 1.0  # section height (1 m x 1 m)

    def beta(i):  # roots of cos b cosh b = 1 (typed-in start values, refined with Newton)
        b = (i + 0.5) * math.pi
        for _ in range(50):
            f = math.cos(b) * math.cosh(b) - 1.0
            df = -math.sin(b) * math.cosh(b) + math.cos(b) * math.sinh(b)
            b -= f / df
        return b

    phase("kinematics")
    t0 = time.perf_counter()
    t = dynamicsymbols._t
    x, y = sp.symbols("x y", real=True)
    xb, yb, th = dynamicsymbols("x_b y_b theta")
    etas = list(dynamicsymbols(f"eta1:{args.nb + 1}"))
    xbar = x + sp.Float(L / 2)
    phis = []
    for i in range(1, args.nb + 1):
        b = beta(i)
        k = sp.Float(b / L)
        lam = sp.Float(-(math.cosh(b) - math.cos(b)) / (math.sinh(b) - math.sin(b)))
        phis.append(sp.Rational(1, 2) * (sp.cosh(k * xbar) + sp.cos(k * xbar))
                    + lam / 2 * (sp.sinh(k * xbar) + sp.sin(k * xbar)))
    w = sum(p * e for p, e in zip(phis, etas))
    wp = sp.diff(w, x)
    N = ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (th, N.z))
    O = Point("O")
    O.set_vel(N, xb.diff(t) * N.x + yb.diff(t) * N.y)
    P = O.locatenew("P", (x - y * wp) * B.x + w * B.y)  # u1 = -y w2', u2 = w2 (Sz: w1 = 0, no w_c)
    P.set_vel(B, P.pos_from(O).dt(B))
    v = P.v1pt_theory(O, N, B)
    dens = sp.expand(v.dot(v))
    finished("kinematics", t0)

    phase("integrate T")
    t0 = time.perf_counter()
    Ty = sp.integrate(dens, (y, -h / 2, h / 2))  # section of width 1 m
    T = sp.Float(gamma / Fa / 2) * sp.integrate(sp.expand(Ty), (x, -L / 2, L / 2))
    finished("integrate T", t0)

    phase("integrate U")
    t0 = time.perf_counter()
    U = sp.Float(E * Iz / 2) * sp.integrate(sp.expand(sp.diff(w, x, 2) ** 2), (x, -L / 2, L / 2))
    finished("integrate U", t0)

    phase("Lagrange")
    t0 = time.perf_counter()
    qs = [xb, yb, th] + etas
    LM = LagrangesMethod(T - U, qs, frame=N)
    LM.form_lagranges_equations()
    Mf = LM.mass_matrix_full
    Ff = LM.forcing_full
    finished("Lagrange", t0)
    out["ops"] = {"mass_matrix_full": int(sp.count_ops(Mf)), "forcing_full": int(sp.count_ops(Ff)),
                  "T": int(sp.count_ops(T)), "U": int(sp.count_ops(U))}

    phase("lambdify")
    t0 = time.perf_counter()
    us = [q.diff(t) for q in qs]
    states = qs + us
    M_func = sp.lambdify(states, Mf, modules="numpy")
    F_func = sp.lambdify(states, Ff, modules="numpy")
    phi_end = sp.lambdify(x, sp.Matrix(phis), modules="numpy")
    finished("lambdify", t0)
    out["derive_s"] = sum(v for k, v in out["phases"].items() if k != "import sympy")
    out["derive_cpu_s"] = time.process_time() - cpu0
    _write(args.out, out)

    # -- per-call cost and a short simulation (the same scene as flexbeam's freespin) ----------
    import numpy as np
    from scipy.integrate import solve_ivp

    from flexbeam.structure.modes import Beam, first_bending_frequency

    n = len(qs)

    def rhs(_t, s):
        M = np.array(M_func(*s), dtype=float)
        F = np.array(F_func(*s), dtype=float).ravel()
        return np.linalg.solve(M, F)

    phase("per-call")
    wr, wl = np.array(phi_end(L / 2), float).ravel(), np.array(phi_end(-L / 2), float).ravel()
    s0 = np.zeros(2 * n)
    s0[n + 2] = args.fac * first_bending_frequency(Beam.paper())
    s0[3] = args.perturbation / wr[0]
    timer = timeit.Timer(lambda: rhs(0.0, s0))
    number = max(1, int(0.05 / max(timer.timeit(3) / 3, 1e-7)))
    reps = timer.repeat(5, number)
    out["rhs_us"] = statistics.median(reps) / number * 1e6
    _write(args.out, out)

    phase("simulate")
    ts = np.arange(0.0, args.t_end * (1 + 1e-12) + 1e-12, args.dt_out)
    ts = ts[ts <= args.t_end * (1 + 1e-12)]
    c0 = time.process_time()
    sol = solve_ivp(rhs, (0.0, float(ts[-1])), s0, method="DOP853", rtol=args.rtol, atol=args.rtol, t_eval=ts)
    out["sim_cpu_s"] = time.process_time() - c0
    out["sim_nfev"] = int(sol.nfev)
    out["sim_status"] = int(sol.status)
    Y = sol.y.T
    eta = Y[:, 3:n]
    c, s = np.cos(Y[:, 2]), np.sin(Y[:, 2])
    ends = {}
    for name, xe, ph in (("l", -L / 2, wl), ("r", L / 2, wr)):
        u2 = eta @ ph
        ends[name] = np.stack([Y[:, 0] + c * xe - s * u2, Y[:, 1] + s * xe + c * u2], axis=1).tolist()
    out["t"] = sol.t.tolist()
    out["ends"] = ends
    out["total_s"] = time.perf_counter() - t_start
    out["phase"] = "done"
    out["done"] = True
    _write(args.out, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
