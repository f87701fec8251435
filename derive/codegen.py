"""Code generation: one NumPy module per effect set from a :class:`derive.virtual_work.Derivation`.

For an effect set E the model keeps exactly the terms whose effects are a subset of E (SPEC §4),
collects them into the blocks of

    M(ν) ν̈ + K(θ̇) ν = Q(ν, ν̇) + F_ext

and prints them with a joint common-subexpression elimination per function. The modal integrals
stay symbols of symbolic size, so the code works for any number of modes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp
from sympy.matrices.expressions.matexpr import MatrixExpr

from . import axial as axred
from . import loops, modal
from .beam import FLOATING, RIGID
from .printer import ONE, ModalPrinter, ops_count
from .virtual_work import EFFECTS, Derivation

LETTERS = {"axial": "a", "inertial": "i", "centrifugal": "c", "coriolis": "k", "foreshortening": "f", "rotary": "r",
           "relief": "m"}
#: the paper's four models (Un, Z, Sz, F: exactly its equations, the mean of w_c neglected) and FR,
#: the first-order model with the mean of the foreshortening kept (effect `relief`, issue 22)
PRESETS = {
    "Un": frozenset({"axial", "rotary"}),
    "Z": frozenset({"axial", "inertial", "centrifugal", "coriolis", "rotary"}),
    "Sz": frozenset({"inertial", "centrifugal", "coriolis", "rotary"}),
    "F": frozenset(EFFECTS) - {"relief"},
    "FR": frozenset(EFFECTS),
}
ROWS = ("x", "y", "theta", "q", "eta")
SLICE = {"x": "0", "y": "1", "theta": "2", "q": "iq", "eta": "ie"}


def module_name(effects) -> str:
    letters = "".join(LETTERS[e] for e in EFFECTS if e in effects)
    return "eom_" + (letters or "0")


def all_effect_sets():
    """Every effect set with a model: `relief` only with `foreshortening` (it is the mean of w_c;
    without w_c it has no term, and a second copy of the module would be a duplicate)."""
    sets = []
    for mask in range(2 ** len(EFFECTS)):
        s = frozenset(e for i, e in enumerate(EFFECTS) if mask >> i & 1)
        if "relief" in s and "foreshortening" not in s:
            continue
        sets.append(s)
    return sorted(sets, key=lambda s: (len(s), module_name(s)))


def loop_kernels(effects) -> bool:
    """Whether a free-beam module carries the numba loop kernels of the compiled drivers: not with
    `relief` (its point kernels take C̄ too; the numba backend is being replaced, issue 22 keeps
    relief on the NumPy backend)."""
    return "relief" not in effects


# -- helpers on modal expressions ------------------------------------------------------------------
def is_matrix(e) -> bool:
    return isinstance(e, MatrixExpr)


def jac(expr, var):
    """∂expr/∂var in Jacobian layout (rows of expr, columns of var); var a vector or a scalar.

    Differentiates term by term (SymPy's matrix calculus leaves some sums unevaluated) and
    refuses to return an unevaluated derivative.
    """
    if _is_zero(expr) or not expr.has(var):
        return 0
    if isinstance(expr, (sp.MatAdd, sp.Add)):
        return add([jac(a, var) for a in expr.args], None)
    if isinstance(var, sp.MatrixSymbol):
        d = expr.diff(var)
        if _is_zero(d):
            return 0
        d = d.T if is_matrix(d) else d
    else:
        d = expr.diff(var)
    if d.has(sp.Derivative):
        raise ValueError(f"SymPy left an unevaluated derivative of {expr} by {var}")
    return d


def _is_zero(e) -> bool:
    return e == 0 or isinstance(e, sp.ZeroMatrix) or (is_matrix(e) and e.is_ZeroMatrix)


def add(terms, matrix_shape):
    """Sum of scalar and matrix terms; scalars are lifted to 1×1 with ONE when needed."""
    terms = [t for t in terms if not _is_zero(t)]
    if not terms:
        return 0
    if any(is_matrix(t) for t in terms):
        lifted = [t if is_matrix(t) else t * ONE for t in terms]
        return sp.MatAdd(*lifted).doit() if len(lifted) > 1 else lifted[0]
    return sp.Add(*terms)


@dataclass
class Blocks:
    """Blocks of M, K, Q and the full residual rows of one effect set."""

    M: dict
    K: dict
    Q: dict
    R: dict


def equation_blocks(deriv: Derivation, effects) -> Blocks:
    terms = [t for t in deriv.select(effects) if t.source in ("inertia", "strain")]
    accel_rigid = {n + "_tt": row for n, row in zip(RIGID, ("x", "y", "theta"))}
    rigid_syms = {s.name: s for s in sp.Add(*[t.coeff for t in terms]).free_symbols}
    M, K, Q, R = {}, {}, {}, {}
    for t in terms:
        e = t.coeff * t.form
        R.setdefault(t.row, []).append(e)
        accel = False
        for name, col in accel_rigid.items():
            s = rigid_syms.get(name)
            if s is not None and t.coeff.has(s):
                M.setdefault((t.row, col), []).append(sp.diff(t.coeff, s) * t.form)
                accel = True
        for col, vec in (("q", modal.qdd), ("eta", modal.etadd)):
            if is_matrix(t.form) and t.form.has(vec):
                M.setdefault((t.row, col), []).append(t.coeff * jac(t.form, vec))
                accel = True
        if accel:
            continue
        if t.row in ("q", "eta") and is_matrix(t.form) and (t.form.has(modal.q) or t.form.has(modal.eta)):
            for col, vec in (("q", modal.q), ("eta", modal.eta)):
                if t.form.has(vec):
                    K.setdefault((t.row, col), []).append(t.coeff * jac(t.form, vec))
            continue
        Q.setdefault(t.row, []).append(-e)
    return Blocks(
        M={k: add(v, None) for k, v in M.items()},
        K={k: add(v, None) for k, v in K.items()},
        Q={k: add(v, None) for k, v in Q.items()},
        R={k: add(v, None) for k, v in R.items()},
    )


# -- printing -----------------------------------------------------------------------------------------
_printer = ModalPrinter()


def pr(e) -> str:
    return _printer.doprint(e)


def cse_lines(outputs):
    """Joint CSE over all outputs; returns (lines, printed outputs, ops before, ops after)."""
    exprs = [o for o in outputs]
    before = sum(ops_count(e) for e in exprs if not _is_zero(e))
    repl, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), order="canonical")
    # inline trivial replacements (a transposed vector, a bare symbol)
    keep, sub = [], {}
    for s, e in repl:
        e = e.xreplace(sub)
        if isinstance(e, (sp.Symbol, sp.MatrixSymbol)) or (isinstance(e, sp.Transpose) and isinstance(e.arg, sp.MatrixSymbol)):
            sub[s] = e
        else:
            keep.append((s, e))
    reduced = [r.xreplace(sub) if hasattr(r, "xreplace") else r for r in reduced]
    lines = [f"{pr(s)} = {pr(e)}" for s, e in keep]
    after = sum(ops_count(e) for _, e in keep) + sum(ops_count(r) for r in reduced if not _is_zero(r))
    return lines, [pr(r) for r in reduced], before, after


def used_integrals(exprs):
    names = set()
    for e in exprs:
        if hasattr(e, "atoms"):
            names |= {a.name for a in e.atoms(sp.MatrixSymbol)} | {a.name for a in e.atoms(sp.Symbol)}
    order = ["Mb", "J0", "Sxpsi", "Sxphi", "Mpsipsi", "Mpsiphi", "Mphiphi", "Rphiphi", "G", "Kpsi", "Kphi"]
    return [n for n in order if n in names]


def state_lines(exprs, names):
    """Unpack only the state components the expressions use."""
    used = set()
    for e in exprs:
        if hasattr(e, "atoms"):
            used |= {a.name for a in e.atoms(sp.MatrixSymbol)} | {a.name for a in e.atoms(sp.Symbol)}
    lines = []
    table = {
        "nu": (("x_b", "xb = nu[0]"), ("y_b", "yb = nu[1]"), ("theta", "th = nu[2]"), ("q", "q = nu[iq]"), ("eta", "eta = nu[ie]")),
        "nud": (("x_b_t", "xbd = nud[0]"), ("y_b_t", "ybd = nud[1]"), ("theta_t", "thd = nud[2]"), ("qd", "qd = nud[iq]"), ("etad", "etad = nud[ie]")),
        "nudd": (("x_b_tt", "xbdd = nudd[0]"), ("y_b_tt", "ybdd = nudd[1]"), ("theta_tt", "thdd = nudd[2]"), ("qdd", "qdd = nudd[iq]"), ("etadd", "etadd = nudd[ie]")),
    }
    for n in names:
        for sym, line in table[n]:
            if sym in used:
                lines.append(line)
    return lines


def indent(lines, n=4):
    return [" " * n + ln if ln else "" for ln in lines]


INTEGRAL_ARGS = ("Mb", "J0", "Sxpsi", "Sxphi", "Mpsipsi", "Mpsiphi", "Mphiphi", "Rphiphi", "G", "Kpsi", "Kphi",
                 "Dpsi", "Dphi", "Jphi", "Jphiphi")
#: a clamped description's kernels take the hub's integrals too (derive.modal.HUB_INTEGRALS)
HUB_ARGS = INTEGRAL_ARGS + ("S0", "Spsi", "Sphi", "Cmean", "Mh", "Jh")
POINT_ARGS = ("xP", "psiP", "phiP", "C")
POINT_FROM = {"xP": "P.x", "psiP": "P.psi", "phiP": "P.phi", "C": "P.C", "dphiP": "P.dphi", "Cbar": "P.Cbar"}
#: the point-set arrays of the load and position kernels of a model with `relief`: C̄ too
RELIEF_POINT_ARGS = POINT_ARGS + ("Cbar",)
#: the point-set arrays of the point-moment kernels (the slopes φ'(x_j) instead of C(x_j))
MOMENT_ARGS = ("xP", "psiP", "phiP", "dphiP")
MOMENT_CHECK = [
    "m = np.asarray(m, dtype=float)",
    "if m.shape != (P.x.shape[0],):",
    "    raise ValueError(f'm must have shape (n_points,) = {(P.x.shape[0],)}, got {m.shape}')",
]


def _function(name, state, doc, body_pre, outputs, assign, ret, axial, kind="I", extra=(), post=(), data=None, checks=None,
             idata=None):
    """Assemble one generated function as a pure-array kernel ``_name`` and a checked wrapper.

    The kernel takes the state arrays and the modal integrals (kind "I") or the point-set
    arrays (kind "P") as plain arguments and uses only NumPy operations that numba can compile
    (no attribute access, no einsum, no string formatting); the wrapper checks shapes and
    unpacks the integrals or the point set.
    outputs: list of (target, expr); assign(target, code) -> line; extra: (kernel arg, wrapper expr).
    """
    exprs = [e for _, e in outputs]
    cse, printed, ops_before, ops_after = cse_lines(exprs)
    if data is None:
        data = (idata or INTEGRAL_ARGS) if kind == "I" else POINT_ARGS
    kargs = list(state) + list(data) + [k for k, _ in extra]
    body = ["na, nb = Mpsipsi.shape[0], Mphiphi.shape[0]" if kind == "I" else "na, nb = psiP.shape[1], phiP.shape[1]"]
    body += ["n = 3 + na + nb", "iq, ie = slice(3, 3 + na), slice(3 + na, n)"]
    body += body_pre(exprs) + cse
    for (target, _), code in zip(outputs, printed):
        if code in ("0", "0.0"):
            continue
        body.append(assign(target, code))
    body += list(post)
    body.append(f"return {ret}")
    kernel = [f"def _{name}({', '.join(kargs)}):", f'    """Kernel of `{name}` (plain arrays; numba-compilable). ops: {ops_after} after CSE ({ops_before} before)."""']
    kernel += indent(body)
    # extra kernel arguments: (name, wrapper expression); "@arg=expr" also adds `arg` to the wrapper signature
    wargs = [*state] + ([f"I.{a}" for a in data] if kind == "I" else [POINT_FROM[a] for a in data]) + [w.split("=", 1)[1] if w.startswith("@") else w for _, w in extra]
    wsig = ", ".join(list(state) + (["I"] if kind == "I" else ["P"]) + [w[1:].split("=")[0] for _, w in extra if w.startswith("@")])
    wrapper = [f"def {name}({wsig}):", f'    """{doc.strip()}"""']
    checks = _state_check(state, axial, kind) + list(checks or [])
    if extra and extra[0][0] == "bx":
        checks += [
            "if b.shape != (P.x.shape[0], 2):",
            "    raise ValueError(f'b must have shape (n_points, 2) = {(P.x.shape[0], 2)}, got {b.shape}')",
        ]
    wrapper += indent(checks + [f"return _{name}({', '.join(wargs)})"])
    return "\n".join(kernel) + "\n\n\n" + "\n".join(wrapper) + "\n", ops_after


SHAPE_CHECK = [
    "na, nb = I.Mpsipsi.shape[0], I.Mphiphi.shape[0]",
    "n = 3 + na + nb",
]


def _state_check(names, axial, dims="I"):
    """Shape checks of the wrapper (the kernels assume correct shapes)."""
    lines = list(SHAPE_CHECK)
    if dims == "P":
        lines[0] = "na, nb = P.psi.shape[1], P.phi.shape[1]"
    if not axial:
        lines += [
            "if na:",
            "    raise ValueError(f'this model has no axial dofs (effect \"axial\" is off) but the modal data have n_axial = {na}; build them with n_axial=0')",
        ]
    for n in names:
        lines += [
            f"if {n}.shape != (n,):",
            f"    raise ValueError(f'{n} must have shape ({{n}},) = 3 + n_axial + n_bending, got {{{n}.shape}}')",
        ]
    return lines


def block_target(row, col):
    return f"M[{SLICE[row]}, {SLICE[col]}]"


def generate_module(deriv: Derivation, effects, source_hash: str, header: str, description=FLOATING, c_parts=None) -> tuple[str, dict]:
    """Text of the model module of one effect set of one beam description (and its op counts).

    The free beam's modules (derive.beam.FLOATING) also carry the numba loop kernels of the compiled
    drivers; a clamped description's (derive.beam.HUB) are NumPy models assembled per appendage by
    flexbeam.hub and take the hub integrals (HUB_ARGS) too.
    c_parts: a list that receives the C99 twins of the loop kernels (derive/loops.py c_kernel), the
    kernels of the C backend (derive/ckernels.py writes them into eom_<letters>.c).
    """
    effects = frozenset(effects)
    hub = description.clamped
    iargs = HUB_ARGS if hub else INTEGRAL_ARGS
    if hub and "relief" in effects:
        raise ValueError("relief is a term of the free beam only (the hub frame keeps ∫γ w_c dV as Cmean)")
    pargs = RELIEF_POINT_ARGS if "relief" in effects else POINT_ARGS
    loops_on = not hub and loop_kernels(effects)
    function = functools.partial(_function, idata=iargs)
    axial = "axial" in effects
    B = equation_blocks(deriv, effects)
    rows = [r for r in ROWS if axial or r != "q"]
    preset = [k for k, v in PRESETS.items() if v == effects]
    title = f"preset {preset[0]}" if preset else "custom effect set"
    eff_list = ", ".join(e for e in EFFECTS if e in effects) or "none (rigid body + free-free bending, no coupling)"
    ops = {}
    parts = []

    what = ("Equations of motion of the free-free beam in the floating frame at its instantaneous centroid:" if not hub else
            "Equations of motion of one beam clamped at its root x = r to a rigid hub, in the hub frame\n"
            "(x_b, y_b the hub centre, theta the hub angle; for an appendage mounted at angle alpha, pass\n"
            "theta + alpha: flexbeam.hub assembles several). Rows x, y, theta include the hub's own Mh, Jh:")
    doc = f'''"""Generated flexbeam model: {title}. Effects: {eff_list}.

{header}

{what}

    M(nu) nu'' + K(theta') nu = Q(nu, nu') + F_ext

State order: nu = (x_b [m], y_b [m], theta [rad], q_1..q_na, eta_1..eta_nb); q, eta are the
modal coordinates of the mass-normalised axial and bending modes [m*sqrt(kg)]; nud = d(nu)/dt.
n = 3 + na + nb with na = I.Mpsipsi.shape[0] (must be 0 without the axial effect) and
nb = I.Mphiphi.shape[0]. I: flexbeam.modes.ModalIntegrals{' (+ hub Mh, Jh: flexbeam.hub)' if hub else ''}, P: flexbeam.modes.PointEval.
Only terms whose effects are all in EFFECTS are in this file (SPEC §4).
Each function `name` checks shapes and calls its kernel `_name`, which takes plain arrays and
uses only NumPy operations numba can compile (flexbeam's optional compiled backend).
"""
import numpy as np

EFFECTS = frozenset({sorted(effects)!r})
CONTENT_HASH = "{source_hash}"  # sha256 of this file with both stamps replaced by the placeholder (derive/__main__.py)
SYMPY_VERSION = "{sp.__version__}"
'''
    parts.append(doc)

    # -- mass matrix ----------------------------------------------------------------------------
    outs = [(block_target(r, c), e) for (r, c), e in sorted(B.M.items(), key=lambda kv: (ROWS.index(kv[0][0]), ROWS.index(kv[0][1])))]
    src, ops["mass_matrix"] = function(
        "mass_matrix", ["nu"], "Mass matrix M(nu), shape (n, n).",
        lambda ex: state_lines(ex, ["nu"]) + ["M = np.zeros((n, n))"],
        outs, lambda t, c: f"{t} = {c}", "M", axial,
    )
    parts.append(src)

    # -- stiffness ------------------------------------------------------------------------------
    outs = [(block_target(r, c), e) for (r, c), e in sorted(B.K.items(), key=lambda kv: ROWS.index(kv[0][0]))]
    src, ops["stiffness"] = function(
        "stiffness", ["nud"], "Stiffness K(theta'), shape (n, n): only the K44 (q) and K55 (eta) blocks.",
        lambda ex: state_lines(ex, ["nud"]) + ["K = np.zeros((n, n))"],
        [(t.replace("M[", "K["), e) for t, e in outs], lambda t, c: f"{t} = {c}", "K", axial,
    )
    parts.append(src)

    # -- forces -----------------------------------------------------------------------------------
    outs = [(f"Q[{SLICE[r]}]", B.Q[r]) for r in rows if r in B.Q]
    src, ops["forces"] = function(
        "forces", ["nu", "nud"], "Velocity-dependent generalized forces Q(nu, nud) without external loads, shape (n,).",
        lambda ex: state_lines(ex, ["nu", "nud"]) + ["Q = np.zeros(n)"],
        outs, lambda t, c: f"{t} = {c}", "Q", axial,
    )
    parts.append(src)

    # -- fused right-hand side: M and f = Q - K nu --------------------------------------------------
    fK = {}
    for (r, c), e in B.K.items():
        vec = modal.q if c == "q" else modal.eta
        fK.setdefault(r, []).append(-(e * vec))
    f_rows = {r: add([B.Q.get(r, 0)] + fK.get(r, []), None) for r in rows}
    outs = [(block_target(r, c), e) for (r, c), e in sorted(B.M.items(), key=lambda kv: (ROWS.index(kv[0][0]), ROWS.index(kv[0][1])))]
    outs += [(f"f[{SLICE[r]}]", e) for r, e in f_rows.items() if not _is_zero(e)]
    src, ops["rhs"] = function(
        "rhs", ["nu", "nud"], "Mass matrix and force vector of M nu'' = f, f = Q - K nu (no external loads).",
        lambda ex: state_lines(ex, ["nu", "nud"]) + ["M = np.zeros((n, n))", "f = np.zeros(n)"],
        outs, lambda t, c: f"{t} = {c}", "M, f", axial,
    )
    parts.append(src)
    blocks = [("M", r, c, e) for (r, c), e in sorted(B.M.items(), key=lambda kv: (ROWS.index(kv[0][0]), ROWS.index(kv[0][1])))]
    blocks += [("f", r, None, e) for r, e in f_rows.items() if not _is_zero(e)]
    if loops_on:
        parts.append(loops.loop_kernel("rhs", ["nu", "nud", *INTEGRAL_ARGS], "I", "M and f of M nu'' = f.", blocks, ["M", "f"], c_parts))
    elif hub and c_parts is not None:  # the hub's appendage kernel in C (flexbeam.hub, backend "c"): no Python twin
        c_parts.append(loops.c_only_kernel("rhs", ["nu", "nud", *HUB_ARGS], "I", "M and f of M nu'' = f (one appendage).",
                                           blocks, ["M", "f"]))

    # -- residual Jacobians --------------------------------------------------------------------------
    pos = {"x": sp.Symbol("x_b", real=True), "y": sp.Symbol("y_b", real=True), "theta": sp.Symbol("theta", real=True), "q": modal.q, "eta": modal.eta}
    vel = {"x": sp.Symbol("x_b_t", real=True), "y": sp.Symbol("y_b_t", real=True), "theta": sp.Symbol("theta_t", real=True), "q": modal.qd, "eta": modal.etad}
    outs = []
    for name, vars_ in (("Jp", pos), ("Jv", vel)):
        for r in rows:
            if r not in B.R:
                continue
            for c in rows:
                d = jac(B.R[r], vars_[c])
                if not _is_zero(d):
                    outs.append((f"{name}[{SLICE[r]}, {SLICE[c]}]", d))
    src, ops["residual_jacobians"] = function(
        "residual_jacobians", ["nu", "nud", "nudd"],
        "Jacobians of the residual R = M nu'' + K nu - Q: (dR/dnu, dR/dnud) at given nu''. Shapes (n, n).",
        lambda ex: state_lines(ex, ["nu", "nud", "nudd"]) + ["Jp = np.zeros((n, n))", "Jv = np.zeros((n, n))"],
        outs, lambda t, c: f"{t} = {c}", "Jp, Jv", axial,
    )
    parts.append(src)

    # -- energies ------------------------------------------------------------------------------------
    kin = [t.coeff * t.form for t in deriv.select(effects, source="kinetic")]
    src, ops["kinetic_energy"] = function(
        "kinetic_energy", ["nu", "nud"], "Kinetic energy T = 1/2 int(gamma v.v dV), derived from the velocity field directly [J].",
        lambda ex: state_lines(ex, ["nu", "nud"]),
        [("T", add(kin, None))], lambda t, c: f"{t} = {c}", "T", axial,
    )
    parts.append(src)
    pot = [t.coeff * t.form for t in deriv.select(effects, source="potential")]
    src, ops["potential_energy"] = function(
        "potential_energy", ["nu"], "Strain energy U = 1/2 q.Kpsi.q + 1/2 eta.Kphi.eta [J].",
        lambda ex: state_lines(ex, ["nu"]),
        [("U", add(pot, None))], lambda t, c: f"{t} = {c}", "U", axial,
    )
    parts.append(src)
    # the damping rows D v̇ (derive.virtual_work.integrate_damping) give the dissipated power v̇ᵀ D v̇
    rates = {"q": modal.qd, "eta": modal.etad}
    diss = [rates[t.row].T * t.form for t in deriv.select(effects, source="strain") if t.monomial.startswith("damping")]
    src, ops["dissipation"] = function(
        "dissipation", ["nud"], "Power dissipated by the structural damping, qd.Dpsi.qd + etad.Dphi.etad [W] (>= 0).",
        lambda ex: state_lines(ex, ["nud"]),
        [("Pd", add(diss, None))], lambda t, c: f"{t} = {c}", "Pd", axial,
    )
    parts.append(src)

    # -- point loads ------------------------------------------------------------------------------------
    loads = {}
    for t in deriv.select(effects, source="load"):
        if t.row == "q" and not axial:
            continue
        loads.setdefault(t.row, []).append(t.coeff * t.form)
    Lrows = {r: add(v, None) for r, v in loads.items()}
    load_extra = (("bx", "@b=np.ascontiguousarray(b[:, 0])"), ("by", "np.ascontiguousarray(b[:, 1])"))

    def load_pre(ex):
        lines = state_lines(ex, ["nu"])
        names = {a.name for e in ex if hasattr(e, "atoms") for a in e.atoms(sp.MatrixSymbol)}
        if "Cbx" in names:
            lines.append("Cbx = (bx @ C.reshape(C.shape[0], nb * nb)).reshape(nb, nb)  # sum_j bx_j C(x_j)")
        if "Cby" in names:
            lines.append("Cby = (by @ C.reshape(C.shape[0], nb * nb)).reshape(nb, nb)  # sum_j by_j C(x_j)")
        syms = {a.name for e in ex if hasattr(e, "free_symbols") for a in e.free_symbols}
        for tot, b in (("sum_bx", "bx"), ("sum_by", "by")):
            if tot in syms:
                lines.append(f"{tot} = np.sum({b})  # sum_j {b}_j (relief: C̄ multiplies the total load)")
        return lines

    outs = [(f"F[{SLICE[r]}]", Lrows[r]) for r in rows if r in Lrows]
    src, ops["load_projection_body"] = function(
        "load_projection_body", ["nu"],
        "Generalized forces of point forces with BODY components b (n_points, 2) at the points of P, shape (n,).",
        lambda ex: load_pre(ex) + ["F = np.zeros(n)"], outs, lambda t, c: f"{t} = {c}", "F", axial, "P", load_extra,
        data=pargs,
    )
    parts.append(src)
    blocks = [("F", r, None, Lrows[r]) for r in rows if r in Lrows]
    if loops_on:
        parts.append(loops.loop_kernel("load_projection_body", ["nu", *POINT_ARGS, "bx", "by"], "P",
                                   "generalized forces of point forces with body components (bx, by).", blocks, ["F"], c_parts))
    outs = []
    for r in rows:
        if r not in Lrows:
            continue
        for c in rows:
            d = jac(Lrows[r], pos[c])
            if not _is_zero(d):
                outs.append((f"J[{SLICE[r]}, {SLICE[c]}]", d))
    src, ops["load_jacobian_body"] = function(
        "load_jacobian_body", ["nu"],
        "d(load_projection_body)/dnu at fixed body components b, shape (n, n).",
        lambda ex: load_pre(ex) + ["J = np.zeros((n, n))"], outs, lambda t, c: f"{t} = {c}", "J", axial, "P", load_extra,
        data=pargs,
    )
    parts.append(src)
    parts.append(LOAD_WRAPPERS)

    # -- point moments -----------------------------------------------------------------------------------
    mom = {}
    for t in deriv.select(effects, source="moment"):
        mom.setdefault(t.row, []).append(t.coeff * t.form)
    Mrows = {r: add(v, None) for r, v in mom.items()}
    outs = [(f"F[{SLICE[r]}]", Mrows[r]) for r in rows if r in Mrows]
    src, ops["load_projection_moment"] = function(
        "load_projection_moment", ["nu"],
        "Generalized forces of point moments m (n_points,) [N m, counter-clockwise] at the points of P, shape (n,).",
        lambda ex: state_lines(ex, ["nu"]) + ["F = np.zeros(n)"], outs, lambda t, c: f"{t} = {c}", "F", axial, "P",
        (("m", "@m=m"),), data=MOMENT_ARGS, checks=MOMENT_CHECK,
    )
    parts.append(src)
    blocks = [("F", r, None, Mrows[r]) for r in rows if r in Mrows]
    if loops_on:
        parts.append(loops.loop_kernel("load_projection_moment", ["nu", *MOMENT_ARGS, "m"], "P",
                                   "generalized forces of point moments m.", blocks, ["F"], c_parts))

    # -- point kinematics ------------------------------------------------------------------------------
    pk = {}
    for t in deriv.select(effects, source="position"):
        pk.setdefault(t.row, []).append(t.coeff * t.form)
    bxe, bye = add(pk["bx"], None), add(pk["by"], None)

    def pos_pre(ex):
        lines = state_lines(ex, ["nu"])
        names = {a.name for e in ex if hasattr(e, "atoms") for a in e.atoms(sp.MatrixSymbol)}
        if "etaCeta_P" in names:
            lines.append("etaCeta_P = (C.reshape(C.shape[0] * nb, nb) @ eta).reshape(C.shape[0], nb) @ eta  # eta.C(x_j).eta")
        if "onesP" in names:
            lines.append("onesP = np.ones(xP.shape[0])")
        syms = {a.name for e in ex if hasattr(e, "free_symbols") for a in e.free_symbols}
        if "etaCbar_eta" in syms:
            lines.append("etaCbar_eta = eta @ Cbar @ eta  # relief: eta.Cbar.eta = -2 w̄_c (the same at every point)")
        return lines + ["c, s = np.cos(nu[2]), np.sin(nu[2])", "r = np.empty((xP.shape[0], 2))"]

    src, ops["point_positions"] = function(
        "point_positions", ["nu"],
        "Inertial positions r_j = r0 + A(theta) (x_j + u1_j, u2_j) of the points of P, shape (n_points, 2).",
        lambda ex: pos_pre(ex), [("u", bxe), ("v", bye)], lambda t, c: f"{t} = {c}",
        "r", axial, "P", post=["r[:, 0] = nu[0] + c * u - s * v", "r[:, 1] = nu[1] + s * u + c * v"], data=pargs,
    )
    parts.append(src)
    if c_parts is not None and loops_on:  # the output kernels of the C backend (no Python twin: NumPy has its own)
        c_parts.append(loops.c_only_kernel("point_uv", ["nu", *POINT_ARGS], "P",
                                           "body-frame displacements-plus-positions (u, v) of the points of P.",
                                           [("u", "p", None, bxe), ("v", "p", None, bye)], ["u", "v"]))
        c_parts.append(loops.c_only_kernel("energy", ["nu", "nud", *INTEGRAL_ARGS], "I",
                                           "kinetic energy T in E[0], strain energy U in E[1].",
                                           [("E", "x", None, add(kin, None)), ("E", "y", None, add(pot, None))], ["E"]))
    if not hub:  # the free beam only: the hub runtime integrates its axial dofs
        parts += axred.parts(B, axial, ops, c_parts)  # issue 14: reduced axial dofs (derive/axial.py)
    parts.append(f"OPS = {dict(sorted(ops.items()))!r}\n")
    return "\n\n".join(p.rstrip("\n") + "\n" for p in parts).replace("\n\n\n\n", "\n\n\n"), ops


LOAD_WRAPPERS = '''def _body_components(nu, fb, fi):
    """Body components b = fb + A(theta)^T fi and db/dtheta."""
    c, s = np.cos(nu[2]), np.sin(nu[2])
    bi = np.stack((c * fi[:, 0] + s * fi[:, 1], -s * fi[:, 0] + c * fi[:, 1]), axis=1)
    dbi = np.stack((bi[:, 1], -bi[:, 0]), axis=1)
    return fb + bi, dbi


def load_projection(nu, P, fb, fi):
    """Generalized forces of point forces: fb body components, fi inertial (dead) components, (n_points, 2) each."""
    b, _ = _body_components(nu, fb, fi)
    return load_projection_body(nu, P, b)


def load_jacobian(nu, P, fb, fi):
    """d(load_projection)/dnu including the rotation of dead loads into the body frame."""
    b, db = _body_components(nu, fb, fi)
    J = load_jacobian_body(nu, P, b)
    J[:, 2] += load_projection_body(nu, P, db)
    return J
'''
