"""What code generation and the reduced-axial condensation share (derive.codegen, derive.axial):
the blocks of M, K, Q of an effect set, Jacobians of matrix expressions, the printer with its joint
CSE, and the assembly of one generated function (a kernel and its checked wrapper)."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.matrices.expressions.matexpr import MatrixExpr

from . import modal
from .beam import RIGID
from .printer import ONE, ModalPrinter, ops_count
from .virtual_work import Derivation

ROWS = ("x", "y", "theta", "q", "eta")
SLICE = {"x": "0", "y": "1", "theta": "2", "q": "iq", "eta": "ie"}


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


