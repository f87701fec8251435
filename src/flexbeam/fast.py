"""Optional compiled backend: the generated kernels and a DOP853 integrator compiled with numba.

The pure NumPy path (:mod:`flexbeam.simulate` with SciPy's solvers) is always available; this
backend is used when numba is installed and the run uses the explicit DOP853 method. It
integrates exactly the same generated equations -- the loop kernels ``_rhs_into`` and
``_load_projection_body_into`` of the generated module (the NumPy kernels' expressions lowered
to scalar loops by ``derive/loops.py``), compiled as they are -- with the same DOP853 tableau,
error norm and step-size control as SciPy's ``DOP853``, including its 7th-order dense output for
the samples. The whole step loop runs in compiled code and allocates nothing (work arrays are
made once per run), which removes the Python overhead per right-hand-side call (tens of µs) and
the per-operation allocations that dominate these small systems. The Jacobian for SciPy's
implicit methods uses the array-form kernels (``_residual_jacobians``, ``_load_jacobian_body``).

For each generated module a small driver module is written from a template into the cache
folder (``$FLEXBEAM_CACHE`` or ``~/.cache/flexbeam``) so that numba can cache the compiled
code on disk; the first run of a model compiles it (seconds), later runs load it.

Loads are compiled too: every scene profile is flattened into a table of terms
(constant, pulse, smoothed ramp, cosine torque, linear table), evaluated in compiled code.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
from pathlib import Path

import numpy as np

from . import profiles as pr

try:  # pragma: no cover - exercised when numba is installed
    import numba  # noqa: F401

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False


class NotCompilable(Exception):
    """A scene element that the compiled backend cannot represent (the NumPy path is used)."""


# -- loads as data ----------------------------------------------------------------------------------
K_CONST, K_PULSE, K_RAMP, K_COS, K_TABLE = range(5)


def _flatten(p, coef, terms, tab_t, tab_v):
    if isinstance(p, pr.Constant):
        if p.value != 0.0:
            terms.append((K_CONST, coef * p.value, 0.0, 0.0, 0.0))
    elif isinstance(p, pr.Pulse):
        terms.append((K_PULSE, coef * p.value, p.t0, p.t1, 0.0))
    elif isinstance(p, pr.SmoothedRampAcceleration):
        terms.append((K_RAMP, coef, p.V, p.tau, p.T_e))
    elif isinstance(p, pr.CosineTorque):
        terms.append((K_COS, coef * p.amplitude, p.T_e, 0.0, 0.0))
    elif isinstance(p, pr.Table):
        off = len(tab_t)
        tab_t.extend(p.times)
        tab_v.extend(p.values)
        terms.append((K_TABLE, coef, float(off), float(len(p.times)), 0.0))
    elif isinstance(p, pr.Scaled):
        _flatten(p.profile, coef * p.factor, terms, tab_t, tab_v)
    elif isinstance(p, pr.Sum):
        for q in p.terms:
            _flatten(q, coef, terms, tab_t, tab_v)
    else:
        raise NotCompilable(f"profile {type(p).__name__} has no compiled form")


def compile_loads(scene, model):
    """Arrays describing the scene's loads for the compiled right-hand side."""
    pf = list(scene.point_forces)
    channels = []  # (profile, kind, index): kind 0 body fx/fy, 1 inertial, 2 generalized dof
    for i, f in enumerate(pf):
        channels.append((f.fx, i, 0))
        channels.append((f.fy, i, 1))
    gen_dof = []
    for g in scene.generalized:
        gen_dof.append(model.dof_index(g.dof))
        channels.append((g.profile, len(gen_dof) - 1, 2))
    terms, tab_t, tab_v, start = [], [], [], [0]
    for prof, _, _ in channels:
        _flatten(prof, 1.0, terms, tab_t, tab_v)
        start.append(len(terms))
    # forces at the same material point are summed before the projection (one point each)
    xs = sorted({f.x for f in pf})
    P = model.points(xs) if pf else model.points([0.0])
    return dict(
        n_forces=len(pf),
        point_of=np.array([xs.index(f.x) for f in pf] or [0], dtype=np.int64),
        n_points=len(xs),
        is_body=np.array([f.frame == "body" for f in pf] or [False], dtype=np.bool_),
        gen_dof=np.array(gen_dof or [0], dtype=np.int64),
        n_gen=len(gen_dof),
        ch_start=np.array(start, dtype=np.int64),
        term_kind=np.array([t[0] for t in terms] or [0], dtype=np.int64),
        term_par=np.array([t[1:] for t in terms] or [(0.0, 0.0, 0.0, 0.0)], dtype=np.float64).reshape(-1, 4),
        tab_t=np.array(tab_t or [0.0], dtype=np.float64),
        tab_v=np.array(tab_v or [0.0], dtype=np.float64),
        xP=np.array(P.x, dtype=np.float64, order="C"),
        psiP=np.array(P.psi, dtype=np.float64, order="C"),
        phiP=np.array(P.phi, dtype=np.float64, order="C"),
        CP=np.array(P.C, dtype=np.float64, order="C"),
    )


# -- the compiled driver, one per generated module ----------------------------------------------------
_TEMPLATE = r'''
# Written by flexbeam.fast for flexbeam_generated.{module} (template + module hash {thash}). Do not edit.
import math
import numpy as np
import numba
from flexbeam_generated.{module} import _rhs as _rhs_py, _load_projection_body as _load_py
from flexbeam_generated.{module} import _residual_jacobians as _rjac_py, _load_jacobian_body as _ljac_py
from flexbeam_generated.{module} import _stiffness as _stiff_py
from flexbeam_generated.{module} import _rhs_into as _rhs_into_py, _load_projection_body_into as _load_into_py

_rhs = numba.njit(cache=True)(_rhs_py)
_load = numba.njit(cache=True)(_load_py)
_rjac = numba.njit(cache=True)(_rjac_py)
_ljac = numba.njit(cache=True)(_ljac_py)
_stiff = numba.njit(cache=True)(_stiff_py)
_rhs_into = numba.njit(cache=True, inline="always")(_rhs_into_py)
_load_into = numba.njit(cache=True, inline="always")(_load_into_py)


@numba.njit(cache=True, inline="always")
def profile_sum(t, a, b, kind, par, tab_t, tab_v):
    v = 0.0
    for k in range(a, b):
        kd = kind[k]
        c = par[k, 0]
        if kd == 0:
            v += c
        elif kd == 1:
            if par[k, 1] <= t and t < par[k, 2]:
                v += c
        elif kd == 2:
            V, tau, Te = par[k, 1], par[k, 2], par[k, 3]
            if 0.0 <= t and t < tau:
                v += c * (V / tau) * (1.0 - math.cos(2.0 * math.pi * t / tau))
            elif Te <= t and t < Te + tau:
                v -= c * (V / tau) * (1.0 - math.cos(2.0 * math.pi * (t - Te) / tau))
        elif kd == 3:
            Te = par[k, 1]
            if 0.0 <= t and t <= Te:
                v += c * (1.0 - math.cos(2.0 * math.pi * t / Te))
        else:
            off = int(par[k, 1])
            m = int(par[k, 2])
            if tab_t[off] <= t and t <= tab_t[off + m - 1]:
                j = off
                while j < off + m - 2 and tab_t[j + 1] <= t:
                    j += 1
                w = (t - tab_t[j]) / (tab_t[j + 1] - tab_t[j]) if tab_t[j + 1] > tab_t[j] else 0.0
                v += c * (tab_v[j] + (tab_v[j + 1] - tab_v[j]) * w)
    return v


@numba.njit(cache=True, inline="always")
def body_components_into(tl, nu, LD, bx, by, dbx, dby, with_d):
    """Body components (bx, by) of the point forces, summed per material point, written in place
    (no allocation); with_d: also d(bx, by)/dtheta of their dead (inertial) parts into dbx, dby
    (not touched otherwise)."""
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    c = math.cos(nu[2])
    s = math.sin(nu[2])
    for j in range(npts):
        bx[j] = 0.0
        by[j] = 0.0
        if with_d:
            dbx[j] = 0.0
            dby[j] = 0.0
    for i in range(nf):
        fx = profile_sum(tl, ch_start[2 * i], ch_start[2 * i + 1], kind, par, tab_t, tab_v)
        fy = profile_sum(tl, ch_start[2 * i + 1], ch_start[2 * i + 2], kind, par, tab_t, tab_v)
        j = point_of[i]
        if is_body[i]:
            bx[j] += fx
            by[j] += fy
        else:
            ux = c * fx + s * fy
            uy = -s * fx + c * fy
            bx[j] += ux
            by[j] += uy
            if with_d:
                dbx[j] += uy
                dby[j] -= ux


@numba.njit(cache=True)
def body_loads(tl, nu, LD):
    """Body components (bx, by) of the point forces and d(bx, by)/dtheta of their dead parts."""
    npts = LD[2]
    bx, by, dbx, dby = np.zeros(npts), np.zeros(npts), np.zeros(npts), np.zeros(npts)
    body_components_into(tl, nu, LD, bx, by, dbx, dby, True)
    return bx, by, dbx, dby


@numba.njit(cache=True)
def jacobian(t, y, n, I, LD, t_hi):
    """Analytic Jacobian of the first-order system from the generated residual and load Jacobians."""
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi) = I
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    nu = y[:n]
    nud = y[n:]
    M, f = _rhs(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi)
    tl = t if t < t_hi else t_hi
    JL = np.zeros((n, n))
    if nf > 0:
        bx, by, dbx, dby = body_loads(tl, nu, LD)
        f = f + _load(nu, xP, psiP, phiP, CP, bx, by)
        JL = _ljac(nu, xP, psiP, phiP, CP, bx, by)
        JL[:, 2] += _load(nu, xP, psiP, phiP, CP, dbx, dby)
    for g in range(ngen):
        k = 2 * nf + g
        f[gen_dof[g]] += profile_sum(tl, ch_start[k], ch_start[k + 1], kind, par, tab_t, tab_v)
    nudd = np.linalg.solve(M, f)
    Jp, Jv = _rjac(nu, nud, nudd, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi)
    J = np.zeros((2 * n, 2 * n))
    for i in range(n):
        J[i, n + i] = 1.0
    J[n:, :n] = -np.linalg.solve(M, Jp - JL)
    J[n:, n:] = -np.linalg.solve(M, Jv)
    return J


@numba.njit(cache=True)
def solve(M, f):
    """M x = f for the small dense mass matrix (M and f are overwritten)."""
    x = np.empty(f.shape[0])
    solve_into(M, f, x)
    return x


@numba.njit(cache=True, inline="always")
def solve_into(M, f, x):
    """M x = f into x: Gaussian elimination with partial pivoting in place (M and f are
    overwritten; no LAPACK call overhead for n <= 24; LAPACK beyond)."""
    n = f.shape[0]
    if n > 24:
        x[:] = np.linalg.solve(M, f)
        return
    for c in range(n):
        p = c
        big = abs(M[c, c])
        for r in range(c + 1, n):
            if abs(M[r, c]) > big:
                big = abs(M[r, c])
                p = r
        if big == 0.0:
            raise np.linalg.LinAlgError("singular mass matrix")
        if p != c:
            for j in range(c, n):
                tmp = M[c, j]
                M[c, j] = M[p, j]
                M[p, j] = tmp
            tmp = f[c]
            f[c] = f[p]
            f[p] = tmp
        for r in range(c + 1, n):
            w = M[r, c] / M[c, c]
            if w != 0.0:
                for j in range(c + 1, n):
                    M[r, j] -= w * M[c, j]
                f[r] -= w * f[c]
    for r in range(n - 1, -1, -1):
        acc = f[r]
        for j in range(r + 1, n):
            acc -= M[r, j] * x[j]
        x[r] = acc / M[r, r]


@numba.njit(cache=True)
def workspace(n, npts):
    """Work arrays of full_force_into: (M, f, F, bx, by)."""
    return np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(max(npts, 1)), np.zeros(max(npts, 1))


@numba.njit(cache=True, inline="always")
def full_force_into(t, nu, nud, n, I, LD, t_hi, W):
    """(M, f + F_ext) of the full model at (nu, nud), written into the work arrays W (the
    generated loop kernels: no allocation)."""
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi) = I
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    M, f, F, bx, by = W
    _rhs_into(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, M, f)
    tl = t if t < t_hi else t_hi
    if nf > 0:
        body_components_into(tl, nu, LD, bx, by, bx, by, False)
        _load_into(nu, xP, psiP, phiP, CP, bx, by, F)
        for i in range(n):
            f[i] += F[i]
    for g in range(ngen):
        k = 2 * nf + g
        f[gen_dof[g]] += profile_sum(tl, ch_start[k], ch_start[k + 1], kind, par, tab_t, tab_v)


@numba.njit(cache=True)
def full_force(t, nu, nud, n, I, LD, t_hi):
    """(M, f + F_ext) of the full model at (nu, nud), in new arrays."""
    W = workspace(n, LD[2])
    full_force_into(t, nu, nud, n, I, LD, t_hi, W)
    return W[0], W[1]


@numba.njit(cache=True, inline="always")
def deriv_into(t, y, out, n, I, LD, t_hi, W):
    """(ν̇, ν̈) with M ν̈ = f + F_ext, written into out (no allocation)."""
    full_force_into(t, y[:n], y[n:], n, I, LD, t_hi, W)
    for i in range(n):
        out[i] = y[n + i]
    solve_into(W[0], W[1], out[n:])


@numba.njit(cache=True)
def deriv(t, y, n, I, LD, t_hi):
    """(ν̇, ν̈) with M ν̈ = f + F_ext."""
    out = np.empty(2 * n)
    deriv_into(t, y, out, n, I, LD, t_hi, workspace(n, LD[2]))
    return out


@numba.njit(cache=True)
def condense(t, yr, n, na, I, LD, t_hi):
    """Quasi-static axial dofs: q from K44(θ̇) q = Q_q + F_q − M_qr ν̈_r with q̈ = q̇ = 0.

    yr = (ν_r, ν̇_r) without the q dofs. Returns (nu, nud, nudd_r) of the full model; the
    coupling of q back into M and f is resolved by fixed-point iteration (q is small).
    """
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi) = I
    nr = n - na
    nu = np.zeros(n)
    nud = np.zeros(n)
    nu[:3] = yr[:3]
    nu[3 + na:] = yr[3:nr]
    nud[:3] = yr[nr:nr + 3]
    nud[3 + na:] = yr[nr + 3:]
    K = _stiff(nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi)
    K44 = np.ascontiguousarray(K[3:3 + na, 3:3 + na])
    r = np.empty(nr, dtype=np.int64)
    r[:3] = np.arange(3)
    r[3:] = np.arange(3 + na, n)
    nudd_r = np.zeros(nr)
    for it in range(3):
        M, f = full_force(t, nu, nud, n, I, LD, t_hi)
        Mrr = np.empty((nr, nr))
        fr = np.empty(nr)
        for i in range(nr):
            fr[i] = f[r[i]]
            for j in range(nr):
                Mrr[i, j] = M[r[i], r[j]]
        nudd_r = np.linalg.solve(Mrr, fr)
        rhs_q = f[3:3 + na] + K44 @ nu[3:3 + na]
        for i in range(na):
            for j in range(nr):
                rhs_q[i] -= M[3 + i, r[j]] * nudd_r[j]
        nu[3:3 + na] = np.linalg.solve(K44, rhs_q)
    return nu, nud, nudd_r


@numba.njit(cache=True)
def deriv_qs(t, y, n, na, I, LD, t_hi):
    nr = n - na
    nu, nud, nudd_r = condense(t, y, n, na, I, LD, t_hi)
    out = np.empty(2 * nr)
    out[:nr] = y[nr:]
    out[nr:] = nudd_r
    return out


@numba.njit(cache=True)
def deriv_dyn(t, y, n, na_qs, I, LD, t_hi):
    return deriv(t, y, n, I, LD, t_hi)


@numba.njit(cache=True)
def deriv_dyn_into(t, y, out, n, na_qs, I, LD, t_hi, W):
    deriv_into(t, y, out, n, I, LD, t_hi, W)


@numba.njit(cache=True)
def deriv_qs_into(t, y, out, n, na, I, LD, t_hi, W):
    out[:] = deriv_qs(t, y, n, na, I, LD, t_hi)


{RUNS}'''

_RUN_TEMPLATE = r'''
@numba.njit(cache=True)
def {RUN}(y0, t, t_end, h_abs, ts, k, Ys, rtol, atol, max_step, n, na_qs, I, LD, tipphi, ie, defl_div, defl_valid,
        stop_valid, max_steps, A, B, C, E3, E5, D, AX, CX):
    """DOP853 from t to t_end (as scipy.integrate.DOP853). Returns
    (t, y, h_abs, k, status, nfev, nsteps, nrej, t_invalid): status 0 reached, 1 diverged
    (deflection), 2 non-finite, 3 step too small, 4 invalid (stop_valid), 5 max_steps.
    All work arrays are allocated once here; with dynamic axial dofs the step loop allocates
    nothing (the quasi-static condensation, run_qs, still allocates in each evaluation)."""
    m = y0.shape[0]
    K = np.empty((16, m))
    ytmp = np.empty(m)
    y = y0.copy()
    y_new = np.empty(m)
    f = np.empty(m)
    Fd = np.empty((7, m))
    W = workspace(n, LD[2])
    t_hi = np.nextafter(t_end, -np.inf)
    {DERIV}(t, y, f, n, na_qs, I, LD, t_hi, W)
    nfev = 1
    nsteps = 0
    nrej = 0
    t_invalid = -1.0
    status = 0
    if h_abs <= 0.0:  # initial step as scipy's select_initial_step (order 7)
        scale = atol + np.abs(y) * rtol
        d0 = math.sqrt(np.sum((y / scale) ** 2) / m)
        d1 = math.sqrt(np.sum((f / scale) ** 2) / m)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, t_end - t)
        f1 = np.empty(m)
        {DERIV}(t + h0, y + h0 * f, f1, n, na_qs, I, LD, t_hi, W)
        nfev += 1
        d2 = math.sqrt(np.sum(((f1 - f) / scale) ** 2) / m) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
        h_abs = min(100 * h0, h1, t_end - t, max_step)
    while t < t_end:
        if nsteps >= max_steps:
            status = 5
            break
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        h_abs = min(h_abs, max_step)
        if h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        while not accepted:
            if h_abs < min_step:
                status = 3
                break
            h = h_abs
            t_new = t + h
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            for i in range(m):
                K[0, i] = f[i]
            for s in range(1, 12):  # stages, without temporaries
                for i in range(m):
                    acc = 0.0
                    for j in range(s):
                        acc += A[s, j] * K[j, i]
                    ytmp[i] = y[i] + h * acc
                {DERIV}(t + C[s] * h, ytmp, K[s], n, na_qs, I, LD, t_hi, W)
            for i in range(m):
                acc = 0.0
                for j in range(12):
                    acc += B[j] * K[j, i]
                y_new[i] = y[i] + h * acc
            {DERIV}(t + h, y_new, K[12], n, na_qs, I, LD, t_hi, W)
            nfev += 12
            n5 = 0.0
            n3 = 0.0
            for i in range(m):
                sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                a5 = 0.0
                a3 = 0.0
                for j in range(13):
                    a5 += E5[j] * K[j, i]
                    a3 += E3[j] * K[j, i]
                a5 /= sc
                a3 /= sc
                n5 += a5 * a5
                n3 += a3 * a3
            if n5 == 0.0 and n3 == 0.0:
                err = 0.0
            else:
                err = abs(h) * n5 / math.sqrt((n5 + 0.01 * n3) * m)
            if not math.isfinite(err):
                err = 1e10
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** (-1.0 / 8.0))
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= max(0.2, 0.9 * err ** (-1.0 / 8.0))
                rejected = True
                nrej += 1
        if status != 0:
            break
        nsteps += 1
        finite = True
        for i in range(m):
            if not math.isfinite(y_new[i]):
                finite = False
        if not finite:
            status = 2
            break
        # samples in (t, t_new] from the 7th-order dense output
        if k < ts.shape[0] and ts[k] <= t_new:
            for s in range(13, 16):
                for i in range(m):
                    acc = 0.0
                    for j in range(s):
                        acc += AX[s - 13, j] * K[j, i]
                    ytmp[i] = y[i] + h * acc
                {DERIV}(t + CX[s - 13] * h, ytmp, K[s], n, na_qs, I, LD, t_hi, W)
            nfev += 3
            for i in range(m):
                dlt = y_new[i] - y[i]
                Fd[0, i] = dlt
                Fd[1, i] = h * f[i] - dlt
                Fd[2, i] = 2 * dlt - h * (K[12, i] + f[i])
                for r in range(4):
                    acc = 0.0
                    for j in range(16):
                        acc += D[r, j] * K[j, i]
                    Fd[3 + r, i] = h * acc
            while k < ts.shape[0] and ts[k] <= t_new:
                if ts[k] >= t_new:
                    for i in range(m):
                        Ys[k, i] = y_new[i]
                else:
                    x = (ts[k] - t) / h
                    for i in range(m):
                        yy = 0.0
                        for r in range(7):
                            yy += Fd[6 - r, i]
                            if r % 2 == 0:
                                yy *= x
                            else:
                                yy *= 1.0 - x
                        Ys[k, i] = yy + y[i]
                k += 1
        t = t_new
        for i in range(m):
            y[i] = y_new[i]
            f[i] = K[12, i]
        # deflection of the tracked points relative to the frame
        dmax = 0.0
        for p in range(tipphi.shape[0]):
            d = 0.0
            for j in range(tipphi.shape[1]):
                d += tipphi[p, j] * y[ie + j]
            dmax = max(dmax, abs(d))
        if dmax > defl_div:
            status = 1
            break
        if dmax > defl_valid and t_invalid < 0.0:
            t_invalid = t
            if stop_valid:
                status = 4
                break
    return t, y, h_abs, k, status, nfev, nsteps, nrej, t_invalid
'''
_TEMPLATE = _TEMPLATE.replace("{RUNS}", _RUN_TEMPLATE.replace("{RUN}", "run").replace("{DERIV}", "deriv_dyn_into")
                              + "\n\n" + _RUN_TEMPLATE.replace("{RUN}", "run_qs").replace("{DERIV}", "deriv_qs_into"))
_THASH = hashlib.sha256(_TEMPLATE.encode()).hexdigest()[:12]
_DRIVERS = {}


def cache_dir() -> Path:
    base = os.environ.get("FLEXBEAM_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "flexbeam")
    return Path(base) / "numba"


def driver_source(short: str, module_text: bytes) -> tuple[str, str]:
    """(file name, text) of the driver of generated module `short` whose source is module_text."""
    h = hashlib.sha256(_TEMPLATE.encode() + module_text).hexdigest()[:12]
    return f"fast_{short}_{h}.py", _TEMPLATE.format(module=short, thash=h)


def driver(module_name: str):
    """The compiled driver module for a generated module (written and imported on first use)."""
    if not HAVE_NUMBA:
        raise NotCompilable("numba is not installed: pip install 'flexbeam[fast]'")
    short = module_name.rsplit(".", 1)[-1]
    if short in _DRIVERS:
        return _DRIVERS[short]
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    # numba's disk cache checks only the driver file's own time stamp, but the compiled driver
    # contains the generated kernels (compiled into it): the file name carries a hash of the
    # generated module's text too, so a regenerated model (make derive) is never run stale.
    spec = importlib.util.find_spec(f"flexbeam_generated.{short}")
    if spec is None or spec.origin is None:
        raise NotCompilable(f"no generated module flexbeam_generated.{short}")
    name, text = driver_source(short, Path(spec.origin).read_bytes())
    path = d / name
    if not path.exists() or path.read_text() != text:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(f"flexbeam_fast_{short}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    _DRIVERS[short] = mod
    return mod


def coefficients():
    from scipy.integrate._ivp import dop853_coefficients as dc

    ns = dc.N_STAGES
    return (
        np.ascontiguousarray(dc.A[:ns, :ns]), np.ascontiguousarray(dc.B), np.ascontiguousarray(dc.C[:ns]),
        np.ascontiguousarray(dc.E3), np.ascontiguousarray(dc.E5), np.ascontiguousarray(dc.D),
        np.ascontiguousarray(dc.A[ns + 1:]), np.ascontiguousarray(dc.C[ns + 1:]),
    )


def integral_tuple(I):
    def c(a):  # writable C-contiguous copies: one numba type signature for every run
        return np.array(a, dtype=np.float64, order="C")

    return (float(I.Mb), float(I.J0), c(I.Sxpsi), c(I.Sxphi), c(I.Mpsipsi), c(I.Mpsiphi), c(I.Mphiphi),
            c(I.Rphiphi), c(I.G), c(I.Kpsi), c(I.Kphi))


def load_tuple(LD):
    return (LD["n_forces"], LD["point_of"], LD["n_points"], LD["is_body"], LD["gen_dof"], LD["n_gen"], LD["ch_start"], LD["term_kind"],
            LD["term_par"], LD["tab_t"], LD["tab_v"], LD["xP"], LD["psiP"], LD["phiP"], LD["CP"])


def warm_up(model, scene, qs=0, dop853=True) -> float:
    """Compile (or load from the cache) the driver of a model for this run's argument types.

    Returns the seconds it took. Numba's performance hints (matmul on transposed views of the
    modal matrices) are silenced: they are about speed, not correctness.
    """
    import time
    import warnings

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.core.errors.NumbaPerformanceWarning)
        drv = driver(model.module.__name__)
        n = model.n
        nr = n - qs
        I = integral_tuple(model.integrals)
        LD = load_tuple(compile_loads(scene, model))
        y = np.zeros(2 * nr)
        if dop853:
            tip = np.ascontiguousarray(model.points([0.0]).phi)
            (drv.run_qs if qs else drv.run)(y, 0.0, 1e-3, 0.0, np.zeros(1), 0, np.zeros((1, 2 * nr)), 1e-6, 1e-6,
                                             math.inf, n, qs, I, LD, tip, 3, 1e9, 1e9, False, 0, *coefficients())
        else:
            (drv.deriv_qs if qs else drv.deriv_dyn)(0.0, y, n, qs, I, LD, 1.0)
            if not qs:
                drv.jacobian(0.0, y, n, I, LD, 1.0)
        if qs:
            drv.condense(0.0, y, n, qs, I, LD, 1e300)
    return time.perf_counter() - t0
