"""Reduced axial dofs (issue 14): the quasi-static stretch and its rate, condensed symbolically.

The q rows of a model with axial dofs are (derived by :mod:`derive.virtual_work`, blocks of
:func:`derive.codegen.equation_blocks`)

    R_q = M_qq q̈ + Σ_c M_qc ν̈_c + K_qq(θ̇) q − Q_q(ν, ν̇) = F_q.

The axial frequencies ω_a are far above the motion's frequencies ω (spin rate, bending). With
ε = ω/ω_a, q̈ ~ ε² K_qq q: dropping M_qq q̈ is the leading order of a singular perturbation (the
slow manifold of the axial block). On it the stretch is the solution of the linear system

    K_qq(θ̇) q = Q_q − Σ_{c≠q} M_qc ν̈_c + F_q                            (stretch)

and its rate follows by differentiating R_q along the motion (not q̇ = 0 as the static
condensation has it):

    K_qq q̇ + Σ_c P_c ν̈_c + p0 = Ḟ_q,   P_c = ∂Ṙ_q/∂ν̈_c,                (rate)

with the third derivatives ν⃛ dropped (they multiply M_qc, which is O(η) in every effect set).
The rows of the other dofs keep the Coriolis and angular-momentum terms of q̇: with q̈ dropped
(O(ε²)) they are linear in q̇, so the accelerations ν̈_r and the rate q̇ are the solution of ONE
linear system of the size of the full model, in the full ordering of the unknowns
z = (ẍ_b, ÿ_b, θ̈, q̇, η̈):

    rows r:  Σ_c M_rc ν̈_c − (∂Q_r/∂q̇) q̇ = Q_r|_{q̇=0} − K_r ν + F_r
    rows q:  Σ_c P_c ν̈_c + K_qq q̇      = −p0 + Ḟ_q

Error: q and q̇ are exact to O(ε²) relative (the next term of the expansion is −K_qq⁻¹ M_qq q̈_s).
This module emits, per axial effect set, a NumPy kernel and an allocation-free loop kernel of
each system (``reduced_system``: the matrix in M and the right-hand side in f; ``stretch``: K_qq
in the q block of M and the right-hand side of (stretch) in f[iq]). The compiled driver solves them
(derive/drivers.py, REDUCED) and the runtime (flexbeam.simulate, axial='reduced') integrates
(ν_r, ν̇_r) only. The derivation checks the structure it relies on (R_q affine in q and free of
q̇; the other rows affine in q̇) and raises otherwise.
"""

from __future__ import annotations

import sympy as sp

from . import loops, modal

_S = {n: sp.Symbol(n, real=True) for n in ("x_b", "y_b", "theta", "x_b_t", "y_b_t", "theta_t", "x_b_tt", "y_b_tt", "theta_tt")}
POS = {"x": _S["x_b"], "y": _S["y_b"], "theta": _S["theta"], "q": modal.q, "eta": modal.eta}
VEL = {"x": _S["x_b_t"], "y": _S["y_b_t"], "theta": _S["theta_t"], "q": modal.qd, "eta": modal.etad}
ACC = {"x": _S["x_b_tt"], "y": _S["y_b_tt"], "theta": _S["theta_tt"], "q": modal.qdd, "eta": modal.etadd}
R_ROWS = ("x", "y", "theta", "eta")


class ReductionError(ValueError):
    """The q rows do not have the structure the closed-form reduction needs."""


def _zero(e):
    from .emit import _is_zero

    return _is_zero(e)


def _has(e, s):
    return hasattr(e, "has") and e.has(s)


def _drop(e, var):
    """e with the (vector or scalar) variable var set to zero."""
    if _zero(e):
        return 0
    z = sp.ZeroMatrix(*var.shape) if isinstance(var, sp.MatrixSymbol) else 0
    r = e.xreplace({var: z}).doit()
    return 0 if _zero(r) else r


def _col(e, var):
    """The coefficient of var in e (e linear in var), in Jacobian layout."""
    from .emit import jac

    d = jac(e, var)
    if _zero(d):
        return 0
    from .emit import jac as _j

    if not _zero(_j(d, var)):
        raise ReductionError(f"{e} is not linear in {var}")
    return d


def reduced_blocks(B):
    """(system blocks, stretch blocks): lists of (array, row, col, expr) for loops.loop_kernel."""
    from .emit import add, jac

    Rq = B.R.get("q", 0)
    if _zero(Rq):
        raise ReductionError("no q rows")
    Rq0 = _drop(Rq, modal.qdd)  # q̈ dropped: O(ε²)
    if _has(Rq0, modal.qd):
        # the only q̇ term allowed is the structural damping Dψ q̇ (issue 21): on the slow manifold it is
        # O(β ω) relative to Kψ q (ω the motion's frequency), dropped here like q̈; the runtime adds β ω
        # to the reduction's error bound (flexbeam.simulate)
        if not _zero(sp.simplify(_col(Rq0, modal.qd) - modal.Dpsi)):
            raise ReductionError("the q rows depend on q̇ beyond the damping: the rate equation would not be linear")
        Rq0 = _drop(Rq0, modal.qd)
    Kqq = _col(Rq0, modal.q)
    for a in ACC.values():
        if _has(Kqq, a):
            raise ReductionError("the q rows are not affine in q at given accelerations")
    # (stretch): Kqq q = -(Rq0 without the q part)
    stretch = [("M", "q", "q", Kqq), ("f", "q", None, -_drop(Rq0, modal.q))]
    stretch = [b for b in stretch if not _zero(b[3])]
    # (rate): d/dt Rq0 along the motion, ν⃛ = 0, q̈ = 0
    cols = {}
    rest = []
    for c in ("x", "y", "theta", "eta"):
        d = jac(Rq0, POS[c])
        if _zero(d):
            continue
        term = d * VEL[c] if isinstance(VEL[c], sp.MatrixSymbol) else d * VEL[c]
        for a in ("x", "y", "theta", "eta"):
            ca = _col(term, ACC[a]) if _has(term, ACC[a]) else 0
            if not _zero(ca):
                cols.setdefault(a, []).append(ca)
                term = _drop(term, ACC[a])
        if not _zero(term):
            rest.append(term)
    for c in ("x", "y", "theta", "eta"):
        d = jac(Rq0, VEL[c])
        if _zero(d):
            continue
        if any(_has(d, a) for a in ACC.values()):
            raise ReductionError(f"∂R_q/∂{VEL[c]} depends on the accelerations")
        cols.setdefault(c, []).append(d)
    system = []
    for c, v in cols.items():
        system.append(("M", "q", c, add(v, None)))
    system.append(("M", "q", "q", Kqq))
    p0 = add(rest, None)
    if not _zero(p0):
        system.append(("f", "q", None, -p0))
    # rows r: accelerations, q̇ column from the Coriolis / angular-momentum terms, q̈ dropped
    for r in R_ROWS:
        Rr = B.R.get(r, 0)
        if _zero(Rr):
            continue
        Rr0 = _drop(Rr, modal.qdd)
        for c in R_ROWS:
            m = B.M.get((r, c), 0)
            if not _zero(m):
                system.append(("M", r, c, m))
        cq = _col(Rr0, modal.qd) if _has(Rr0, modal.qd) else 0
        if not _zero(cq):
            system.append(("M", r, "q", cq))
        g = Rr0
        for c in R_ROWS:
            g = _drop(g, ACC[c])
        g = _drop(g, modal.qd)
        if not _zero(g):
            system.append(("f", r, None, -g))
    order = {k: i for i, k in enumerate(("x", "y", "theta", "q", "eta"))}
    system.sort(key=lambda b: (b[0], order[b[1]], order.get(b[2], -1)))
    return system, stretch


def parts(B, axial_on, ops, c_parts=None):
    """Generated source parts (NumPy kernels + loop kernels) appended to an axial model module."""
    if not axial_on:
        return []
    from .emit import INTEGRAL_ARGS, SLICE, _function as function, state_lines

    system, stretch = reduced_blocks(B)
    out = []

    def target(a, r, c):
        return f"M[{SLICE[r]}, {SLICE[c]}]" if a == "M" else f"f[{SLICE[r]}]"

    src, ops["reduced_system"] = function(
        "reduced_system", ["nu", "nud"],
        "Reduced axial dofs (derive/axial.py): matrix M and right-hand side f of the linear system for "
        "z = (ẍ_b, ÿ_b, θ̈, q̇, η̈) with the stretch q in nu; f without the loads (F_r in the rows r, "
        "the load rate Ḟ_q in the q rows). Shapes (n, n), (n,).",
        lambda ex: state_lines(ex, ["nu", "nud"]) + ["M = np.zeros((n, n))", "f = np.zeros(n)"],
        [(target(a, r, c), e) for a, r, c, e in system], lambda t, c: f"{t} = {c}", "M, f", True,
    )
    out.append(src)
    out.append(loops.loop_kernel("reduced_system", ["nu", "nud", *INTEGRAL_ARGS], "I",
                                 "the reduced axial system (derive/axial.py).", system, ["M", "f"], c_parts))
    src, ops["stretch"] = function(
        "stretch", ["nu", "nud", "nudd"],
        "Quasi-static stretch (derive/axial.py): K_qq(θ̇) in M[iq, iq] and the right-hand side "
        "Q_q − Σ M_qc ν̈_c (without F_q) in f[iq] of K_qq q = f_q + F_q. Shapes (n, n), (n,).",
        lambda ex: state_lines(ex, ["nu", "nud", "nudd"]) + ["M = np.zeros((n, n))", "f = np.zeros(n)"],
        [(target(a, r, c), e) for a, r, c, e in stretch], lambda t, c: f"{t} = {c}", "M, f", True,
    )
    out.append(src)
    out.append(loops.loop_kernel("stretch", ["nu", "nud", "nudd", *INTEGRAL_ARGS], "I",
                                 "the quasi-static stretch system (derive/axial.py).", stretch, ["M", "f"], c_parts))
    return out


#: entry points of the reduced axial dofs in the driver of an axial model
ENTRY = ("run_reduced", "deriv_reduced", "reduced_full")


def _axial_module(module: str) -> bool:
    return module.split("_", 1)[1].startswith("a")


def entry_points(module: str) -> tuple:
    """Entry points added to the driver of `module` (eom_<letters>): ENTRY for an axial model."""
    return ENTRY if _axial_module(module) else ()


def driver_text(module: str, base: str) -> str:
    """Compiled functions of the reduced axial dofs appended to the driver text `base` of an axial
    model (nothing otherwise): reduced_solve and its wrappers, and run_reduced, the DOP853 loop of
    `base` (its text, renamed) on the reduced right-hand side. A separate loop keeps the compile
    time of the integrated model's `run` unchanged: the reduced one compiles on its first use."""
    if not _axial_module(module):
        return ""
    a = base.index("@_jit\ndef run(")
    loop = (base[a:].replace("def run(", "def run_reduced(", 1).replace("deriv_into(", "reduced_deriv_into(")
            .replace("DOP853 from t to t_end (as scipy.integrate.DOP853).",
                     "DOP853 from t to t_end on the reduced axial dofs (qs = n_a of them; the loop of run)."))
    return DRIVER.replace("@MODULE@", module) + "\n\n" + loop


DRIVER = r'''

# -- reduced axial dofs (derive/axial.py, issue 14) ------------------------------------------------
from .@MODULE@ import _reduced_system_into, _stretch_into  # noqa: E402

reduced_system_into = _inline(_reduced_system_into)
stretch_into = _inline(_stretch_into)
#: time step of the load rate dF_q/dt by a one-sided difference along the motion [s] (x max(1, t))
LOAD_RATE_DT = 1e-5


@_inline
def generalized_into(tl, LD, F):
    """F[dof] += (generalized load profiles at tl)."""
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    for g in range(ngen):
        k = 2 * nf + g
        F[gen_dof[g]] += profile_sum(tl, ch_start[k], ch_start[k + 1], kind, par, tab_t, tab_v)


@numba.njit
def reduced_solve(t, yr, n, na, I, LD, t_hi, W):
    """The reduced axial system at yr = (ν_r, ν̇_r): fills the work rows nu, nud, nudd of W[5].

    The stretch q from K_qq(θ̇) q = Q_q + F_q (the generated `stretch` at ν̈_r = 0: the term
    M_qr ν̈_r = −Mψφ η θ̈ of the q rows, O(η θ̈ / ω_a²), is left out), then the accelerations ν̈_r and
    the stretch rate q̇ from the generated `reduced_system` with the loads F_r and the load rate Ḟ_q
    (one-sided difference along the motion, within the segment: the loads' profiles are smooth there).
    The load projection F_q = ψᵀ b_x does not depend on q, so one body-component evaluation serves both.
    """
    (Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi) = I
    (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
    M, f, F, bx, by, X, Kw = W
    nu, nud, nudd, z, F2, nu2 = X[0], X[1], X[2], X[3], X[4], X[5]
    rq, qv = X[6, :na], X[7, :na]
    nr = n - na
    for i in range(n):
        nu[i] = 0.0
        nud[i] = 0.0
        nudd[i] = 0.0
        F[i] = 0.0
        F2[i] = 0.0
    for i in range(3):
        nu[i] = yr[i]
        nud[i] = yr[nr + i]
    for i in range(3, nr):
        nu[na + i] = yr[i]
        nud[na + i] = yr[nr + i]
    tl = t if t < t_hi else t_hi
    if nf > 0:
        body_components_into(tl, nu, LD, bx, by, bx, by, False)
        load_into(nu, xP, psiP, phiP, CP, bx, by, F)
    generalized_into(tl, LD, F)
    stretch_into(nu, nud, nudd, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi, M, f)
    for i in range(na):
        rq[i] = f[3 + i] + F[3 + i]
        for j in range(na):
            Kw[i, j] = M[3 + i, 3 + j]
    solve_into(Kw, rq, qv)
    for i in range(na):
        nu[3 + i] = qv[i]
    reduced_system_into(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi, Jphiphi, M, f)
    if nf > 0:  # the projection at the stretched state (moment arms)
        load_into(nu, xP, psiP, phiP, CP, bx, by, F)
        generalized_into(tl, LD, F)
    loaded = nf > 0
    for g in range(ngen):
        if gen_dof[g] >= 3 and gen_dof[g] < 3 + na:
            loaded = True
    for i in range(n):
        if i < 3 or i >= 3 + na:
            f[i] += F[i]
    if loaded:  # the q rows: the load rate dF_q/dt along the motion
        dt = LOAD_RATE_DT * max(1.0, abs(tl))
        t2 = tl + dt if tl + dt <= t_hi else tl - dt
        for i in range(n):
            nu2[i] = nu[i] + (t2 - tl) * nud[i]
        if nf > 0:
            body_components_into(t2, nu2, LD, bx, by, bx, by, False)
            load_into(nu2, xP, psiP, phiP, CP, bx, by, F2)
        generalized_into(t2, LD, F2)
        for i in range(3, 3 + na):
            f[i] += (F2[i] - F[i]) / (t2 - tl)
    solve_into(M, f, z)
    for i in range(n):
        if i >= 3 and i < 3 + na:
            nud[i] = z[i]
        else:
            nudd[i] = z[i]


@_inline
def reduced_into(t, yr, out, n, na, I, LD, t_hi, W):
    """(ν̇_r, ν̈_r) of the reduced axial system into out (no allocation)."""
    reduced_solve(t, yr, n, na, I, LD, t_hi, W)
    X = W[5]
    nr = n - na
    for i in range(3):
        out[i] = yr[nr + i]
        out[nr + i] = X[2, i]
    for i in range(3, nr):
        out[i] = yr[nr + i]
        out[nr + i] = X[2, na + i]


@_inline
def reduced_deriv_into(t, y, out, n, qs, I, LD, t_hi, W):
    """deriv_into of the reduced axial dofs (qs = n_a reduced dofs)."""
    reduced_into(t, y, out, n, qs, I, LD, t_hi, W)


@_jit
def deriv_reduced(t, y, n, qs, I, LD, t_hi):
    """(ν̇_r, ν̈_r) of the reduced axial dofs at y = (ν_r, ν̇_r), in a new array."""
    out = np.empty(y.shape[0])
    reduced_into(t, y, out, n, qs, I, LD, t_hi, workspace(n, LD[2]))
    return out


@_jit
def reduced_full(t, yr, n, na, I, LD, t_hi):
    """Full (ν, ν̇) of the reduced axial system at yr = (ν_r, ν̇_r): q and q̇ reconstructed."""
    W = workspace(n, LD[2])
    reduced_solve(t, yr, n, na, I, LD, t_hi, W)
    X = W[5]
    return X[0].copy(), X[1].copy()
'''
