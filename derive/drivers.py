"""The compiled drivers: one numba module per generated model, emitted by ``python -m derive``.

Each driver ``generated/fast_<letters>.py`` wraps the kernels of ``generated/eom_<letters>.py`` with
``numba.njit`` and adds what the compiled backend (:mod:`flexbeam.runtime.fast`) runs: the loads as data
(a table of profile terms, evaluated in compiled code), the DOP853 step loop (SciPy's tableau, error
norm, step control and 7th-order dense output; one loop for dynamic and quasi-static axial dofs),
the right-hand side and analytic Jacobian for SciPy's implicit methods, the quasi-static
condensation and the per-sample outputs (point positions, energy, angular momentum).

The text is the same for every model except the module it wraps and the hash of that module's text
(stamped in the driver): numba's disk cache watches only the driver file, and the driver compiles
the generated kernels into itself, so any change of the generated module changes the driver too.
The runtime checks the stamp before it uses a driver.
"""

from __future__ import annotations

import hashlib

from . import axial as axred

#: functions of a driver that the runtime calls (compiled and cached on disk); the others are
#: inlined into them
ENTRY_POINTS = ("run", "deriv", "jacobian", "condense", "samples")


def module_hash(text: str) -> str:
    """Hash of a generated module's text as stamped into its driver."""
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def driver_name(module: str) -> str:
    """eom_<letters> -> fast_<letters>."""
    return "fast_" + module.split("_", 1)[1]


def driver_module(module: str, module_text: str, header: str) -> str:
    """Text of the driver of generated module `module` (e.g. 'eom_ickr') whose text is module_text."""
    base = (_TEMPLATE.replace("@MODULE@", module).replace("@HASH@", module_hash(module_text))
            .replace("@HEADER@", header).replace("@ENTRY@", repr(ENTRY_POINTS + axred.entry_points(module))))
    return base + axred.driver_text(module, base)  # issue 14: reduced axial dofs (derive/axial.py)


_TEMPLATE = r'''"""Compiled driver (numba) of flexbeam_generated.@MODULE@: loads, DOP853, Jacobian, outputs.

@HEADER@
Wraps the generated module whose text has the hash MODULE_HASH (flexbeam.runtime.fast checks it).

Entry points (ENTRY_POINTS, compiled and cached on disk by numba on first use):
run (the DOP853 step loop), deriv and jacobian (for SciPy's solvers), condense (quasi-static axial
dofs), samples (point positions, energy and angular momentum of the output samples).
I is the tuple of modal arrays (flexbeam.runtime.fast.integral_tuple), LD the loads as data
(flexbeam.runtime.fast.load_tuple), qs the number of quasi-static (statically condensed) axial dofs.
"""
import math

import numba
import numpy as np

from .@MODULE@ import _kinetic_energy, _load_jacobian_body, _load_projection_body, _load_projection_body_into
from .@MODULE@ import _mass_matrix, _point_positions, _potential_energy, _residual_jacobians, _rhs, _rhs_into
from .@MODULE@ import _stiffness

MODULE = "@MODULE@"
MODULE_HASH = "@HASH@"
ENTRY_POINTS = @ENTRY@

_jit = numba.njit(cache=True)
_inline = numba.njit(inline="always")  # inlined in numba IR: small helpers and the loop kernels only
rhs_into = _inline(_rhs_into)
load_into = _inline(_load_projection_body_into)
rhs_arrays = numba.njit(_rhs)
load_arrays = numba.njit(_load_projection_body)
residual_jacobians = numba.njit(_residual_jacobians)
load_jacobian = numba.njit(_load_jacobian_body)
stiffness = numba.njit(_stiffness)
mass_matrix = numba.njit(_mass_matrix)
kinetic_energy = numba.njit(_kinetic_energy)
potential_energy = numba.njit(_potential_energy)
point_positions = numba.njit(_point_positions)


@_inline
def profile_sum(t, a, b, kind, par, tab_t, tab_v):
    """Sum of the profile terms a..b-1 at t: 0 constant, 1 pulse, 2 smoothed ramp, 3 cosine, 4 table."""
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


@_inline
def body_components_into(tl, nu, LD, bx, by, dbx, dby, with_d):
    """Body components (bx, by) of the point forces, summed per material point, written in place
    (no allocation); with_d: also d(bx, by)/dtheta of their dead (inertial) parts into dbx, dby."""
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


@_inline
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


@_inline
def workspace(n, npts):
    """Work arrays of full_force_into: (M, f, F, bx, by), and of reduced_into: (X, Kw)."""
    return (np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(max(npts, 1)), np.zeros(max(npts, 1)),
            np.zeros((8, n)), np.zeros((n, n)))


@_inline
def full_force_into(t, nu, nud, n, I, LD, t_hi, W):
    """(M, f + F_ext) of the full model at (nu, nud), written into the work arrays W (the
    generated loop kernels: no allocation)."""
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi) = I
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    M, f, F, bx, by = W[0], W[1], W[2], W[3], W[4]
    rhs_into(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi, M, f)
    tl = t if t < t_hi else t_hi
    if nf > 0:
        body_components_into(tl, nu, LD, bx, by, bx, by, False)
        load_into(nu, xP, psiP, phiP, CP, bx, by, F)
        for i in range(n):
            f[i] += F[i]
    for g in range(ngen):
        k = 2 * nf + g
        f[gen_dof[g]] += profile_sum(tl, ch_start[k], ch_start[k + 1], kind, par, tab_t, tab_v)


@_jit
def condense(t, yr, n, na, I, LD, t_hi):
    """Quasi-static axial dofs: q from K44(θ̇) q = Q_q + F_q − M_qr ν̈_r with q̈ = q̇ = 0.

    yr = (ν_r, ν̇_r) without the q dofs. Returns (nu, nud, nudd_r) of the full model; the
    coupling of q back into M and f is resolved by fixed-point iteration (q is small).
    """
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi) = I
    nr = n - na
    nu = np.zeros(n)
    nud = np.zeros(n)
    for i in range(3):
        nu[i] = yr[i]
        nud[i] = yr[nr + i]
    for i in range(3, nr):
        nu[na + i] = yr[i]
        nud[na + i] = yr[nr + i]
    K = stiffness(nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi)
    W = workspace(n, LD[2])
    Mrr = np.empty((nr, nr))
    fr = np.empty(nr)
    nudd_r = np.zeros(nr)
    Kw = np.empty((na, na))
    rq = np.empty(na)
    q = np.empty(na)
    for _ in range(3):
        full_force_into(t, nu, nud, n, I, LD, t_hi, W)
        M, f = W[0], W[1]
        for i in range(nr):
            ri = i if i < 3 else i + na
            fr[i] = f[ri]
            for j in range(nr):
                Mrr[i, j] = M[ri, j if j < 3 else j + na]
        solve_into(Mrr, fr, nudd_r)
        for i in range(na):
            acc = f[3 + i]
            for j in range(na):
                acc += K[3 + i, 3 + j] * nu[3 + j]
                Kw[i, j] = K[3 + i, 3 + j]
            for j in range(nr):
                acc -= M[3 + i, j if j < 3 else j + na] * nudd_r[j]
            rq[i] = acc
        solve_into(Kw, rq, q)
        for i in range(na):
            nu[3 + i] = q[i]
    return nu, nud, nudd_r


@numba.njit
def deriv_into(t, y, out, n, qs, I, LD, t_hi, W):
    """(ν̇, ν̈) into out: M ν̈ = f + F_ext (no allocation), or with qs quasi-static axial dofs
    the condensed system (allocates in condense)."""
    if qs == 0:
        full_force_into(t, y[:n], y[n:], n, I, LD, t_hi, W)
        for i in range(n):
            out[i] = y[n + i]
        solve_into(W[0], W[1], out[n:])
    else:
        nr = n - qs
        nudd_r = condense(t, y, n, qs, I, LD, t_hi)[2]
        for i in range(nr):
            out[i] = y[nr + i]
            out[nr + i] = nudd_r[i]


@_jit
def deriv(t, y, n, qs, I, LD, t_hi):
    """(ν̇, ν̈) of the integrated state y, in a new array."""
    out = np.empty(y.shape[0])
    deriv_into(t, y, out, n, qs, I, LD, t_hi, workspace(n, LD[2]))
    return out


@_jit
def jacobian(t, y, n, I, LD, t_hi):
    """Analytic Jacobian of the first-order system from the generated residual and load Jacobians."""
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi) = I
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    nu = y[:n]
    nud = y[n:]
    M, f = rhs_arrays(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi)
    tl = t if t < t_hi else t_hi
    JL = np.zeros((n, n))
    if nf > 0:
        bx, by, dbx, dby = np.zeros(npts), np.zeros(npts), np.zeros(npts), np.zeros(npts)
        body_components_into(tl, nu, LD, bx, by, dbx, dby, True)
        f = f + load_arrays(nu, xP, psiP, phiP, CP, bx, by)
        JL = load_jacobian(nu, xP, psiP, phiP, CP, bx, by)
        JL[:, 2] += load_arrays(nu, xP, psiP, phiP, CP, dbx, dby)
    for g in range(ngen):
        k = 2 * nf + g
        f[gen_dof[g]] += profile_sum(tl, ch_start[k], ch_start[k + 1], kind, par, tab_t, tab_v)
    nudd = np.linalg.solve(M, f)
    Jp, Jv = residual_jacobians(nu, nud, nudd, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi)
    J = np.zeros((2 * n, 2 * n))
    for i in range(n):
        J[i, n + i] = 1.0
    J[n:, :n] = -np.linalg.solve(M, Jp - JL)
    J[n:, n:] = -np.linalg.solve(M, Jv)
    return J


@_jit
def samples(Y, k, n, I, xP, psiP, phiP, CP):
    """Outputs of the first k full samples Y[i] = (ν, ν̇): positions (k, np, 2) of the points
    (xP, ...), energy T + U (k,) and angular momentum about the centroid (row θ of M times ν̇)."""
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi) = I
    pos = np.empty((k, xP.shape[0], 2))
    energy = np.empty(k)
    H = np.empty(k)
    for i in range(k):
        nu = np.ascontiguousarray(Y[i, :n])
        nud = np.ascontiguousarray(Y[i, n:])
        pos[i] = point_positions(nu, xP, psiP, phiP, CP)
        energy[i] = (kinetic_energy(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi)
                     + potential_energy(nu, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi))
        M = mass_matrix(nu, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi)
        h = 0.0
        for j in range(n):
            h += M[2, j] * nud[j]
        H[i] = h
    return pos, energy, H


@_jit
def run(y0, t, t_end, h_abs, ts, k, Ys, rtol, atol, max_step, n, qs, I, LD, tipphi, ie, defl_div, defl_valid,
        stop_valid, max_steps, A, B, C, E3, E5, D, AX, CX):
    """DOP853 from t to t_end (as scipy.integrate.DOP853). Returns
    (t, y, h_abs, k, status, nfev, nsteps, nrej, t_invalid): status 0 reached, 1 diverged
    (deflection), 2 non-finite, 3 step too small, 4 invalid (stop_valid), 5 max_steps.
    All work arrays are allocated once here; with dynamic axial dofs (qs = 0) the step loop
    allocates nothing (the quasi-static condensation still allocates in each evaluation)."""
    m = y0.shape[0]
    K = np.empty((16, m))
    ytmp = np.empty(m)
    y = y0.copy()
    y_new = np.empty(m)
    f = np.empty(m)
    Fd = np.empty((7, m))
    W = workspace(n, LD[2])
    t_hi = np.nextafter(t_end, -np.inf)
    deriv_into(t, y, f, n, qs, I, LD, t_hi, W)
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
        deriv_into(t + h0, y + h0 * f, f1, n, qs, I, LD, t_hi, W)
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
                deriv_into(t + C[s] * h, ytmp, K[s], n, qs, I, LD, t_hi, W)
            for i in range(m):
                acc = 0.0
                for j in range(12):
                    acc += B[j] * K[j, i]
                y_new[i] = y[i] + h * acc
            deriv_into(t + h, y_new, K[12], n, qs, I, LD, t_hi, W)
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
                deriv_into(t + CX[s - 13] * h, ytmp, K[s], n, qs, I, LD, t_hi, W)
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
