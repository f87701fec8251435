"""Lowering of the modal matrix expressions to explicit scalar loops (allocation-free kernels).

The NumPy kernels of :mod:`derive.codegen` evaluate ``eta @ Mphiphi @ eta`` and friends with
array operations: right for the NumPy backend, but every operation allocates a temporary, and for
the small systems of this project (n ≈ 5–30) the allocations, not the arithmetic, set the cost of
one call in compiled code. This module prints the same expressions as loops that write into
caller-owned arrays, for the compiled backend:

    M[2, 2] = J0 + eta @ Mphiphi @ eta + ...     →   acc = J0
                                                      for a in range(nb):
                                                          for b in range(nb):
                                                              acc += nu[oe + a]*Mphiphi[a, b]*nu[oe + b]
                                                      M[2, 2] = acc

Each output expression is expanded into a sum of terms ``c · F1 F2 ... Fk`` (c a scalar, Fi a
modal matrix symbol or its transpose); element (i, j) of a term is the sum over its inner indices
of the product of factor elements. Terms with the same loop structure are fused into one loop
nest. Scalar coefficients share one common-subexpression elimination. Nothing here changes what
is computed: the generated tests compare every loop kernel with its NumPy twin.
"""

from __future__ import annotations

import re

import sympy as sp
from sympy.matrices.expressions.matexpr import MatrixExpr

from . import modal
from .printer import ONE, ModalPrinter

#: symbolic dimension → loop bound in the kernels
DIM = {modal.n_a: "na", modal.n_b: "nb", modal.n_p: "npt"}
#: state vectors → (array, offset variable)
STATE = {
    "q": ("nu", "3"), "eta": ("nu", "oe"),
    "qd": ("nud", "3"), "etad": ("nud", "oe"),
    "qdd": ("nudd", "3"), "etadd": ("nudd", "oe"),
}
#: per-point contractions Σ_p b_p C(x_p) of the point-set kernels
CONTRACTED = {"Cbx": "bx", "Cby": "by"}

_printer = ModalPrinter()


def _dim(d):
    if d == 1:
        return None
    if d not in DIM:
        raise ValueError(f"no loop bound for dimension {d}")
    return DIM[d]


def expand(e):
    """e as a list of (scalar coefficient, [factors]) with factors MatrixSymbols or their transposes."""
    if not isinstance(e, MatrixExpr):
        return [] if e == 0 else [(e, [])]
    if isinstance(e, sp.ZeroMatrix) or e.is_ZeroMatrix:
        return []
    if isinstance(e, sp.MatrixSymbol):
        return [(sp.Integer(1), [] if e == ONE else [e])]
    if isinstance(e, sp.MatAdd):
        return [t for a in e.args for t in expand(a)]
    if isinstance(e, sp.MatMul):
        out = [(sp.Integer(1), [])]
        for a in e.args:
            sub = expand(a)
            out = [(c1 * c2, f1 + f2) for c1, f1 in out for c2, f2 in sub]
        return out
    if isinstance(e, sp.Transpose):
        arg = e.arg
        if isinstance(arg, sp.MatrixSymbol):
            return [(sp.Integer(1), [] if arg == ONE else [e])]
        return [(c, [_transpose(f) for f in reversed(fs)]) for c, fs in expand(arg)]
    raise ValueError(f"cannot lower {type(e).__name__}: {e}")


def _transpose(f):
    return f.arg if isinstance(f, sp.Transpose) else sp.Transpose(f)


class _Names:
    def __init__(self):
        self.k = 0

    def new(self):
        self.k += 1
        return f"k{self.k}"


def _element(f, a, b, lang="py"):
    """(code, extra loops) of element (a, b) of factor f; a, b are index codes or None (unit dim).

    lang "c": row-major flat indexing of the C kernels (the column count is the symbolic dimension).
    """
    if isinstance(f, sp.Transpose):
        return _element(f.arg, b, a, lang)
    name = f.name
    r, c = f.shape
    if name == "onesP":
        return "", []
    if name in CONTRACTED:
        return None, [name]  # handled by the caller (needs its own loop over the points)
    idx = [x for x, d in ((a, r), (b, c)) if d != 1]
    if name in STATE:
        arr, off = STATE[name]
        (i,) = idx
        return f"{arr}[{off} + {i}]", []
    if len(idx) == 0:
        return name, []
    if lang == "c" and len(idx) == 2:
        return f"{name}[({idx[0]})*{_dim(c)} + {idx[1]}]", []
    return f"{name}[{', '.join(idx)}]", []


def term_code(factors, i, j, names, lang="py"):
    """(loops, product code) of element (i, j) of a chain of factors.

    loops: list of (index variable, bound) of the inner sums, outermost first.
    """
    dims = [factors[0].shape[0]] + [f.shape[1] for f in factors]
    idx = [i] + [None] * (len(factors) - 1) + [j]
    loops = []
    for m in range(1, len(factors)):
        d = _dim(dims[m])
        if d is not None:
            v = names.new()
            idx[m] = v
            loops.append((v, d))
    parts = []
    for m, f in enumerate(factors):
        code, extra = _element(f, idx[m], idx[m + 1], lang)
        if extra:  # Σ_p b_p C[p, a, b]
            p = names.new()
            loops.append((p, "npt"))
            aa, bb = (idx[m], idx[m + 1]) if not isinstance(f, sp.Transpose) else (idx[m + 1], idx[m])
            code = (f"C[{p}, {aa}, {bb}]*{CONTRACTED[extra[0]]}[{p}]" if lang == "py" else
                    f"C[({p}*nb + {aa})*nb + {bb}]*{CONTRACTED[extra[0]]}[{p}]")
        if code:
            parts.append(code)
    return loops, "*".join(parts) if parts else "1.0"


def scalar_cse(outputs, pairs=None):
    """Joint CSE of the scalar coefficients of all terms: (lines, [(target, [(coef code, factors)])]);
    pairs: a list that receives the (symbol, expression) pairs of the lines (for the C kernels)."""
    expanded = [(t, expand(e)) for t, e in outputs]
    coefs = [c for _, ts in expanded for c, _ in ts]
    repl, reduced = sp.cse(coefs, symbols=sp.numbered_symbols("c"), order="canonical") if coefs else ([], [])
    lines = [f"{_printer.doprint(s)} = {_printer.doprint(e)}" for s, e in repl]
    if pairs is not None:
        pairs.extend(repl)
    out, k = [], 0
    for t, ts in expanded:
        row = []
        for _, fs in ts:
            row.append((reduced[k], fs))
            k += 1
        out.append((t, row))
    return lines, out


def _num(c):
    """A rational as a float literal (no operator-precedence surprises in products)."""
    return repr(float(c)) if not c.is_Integer else str(int(c))


def _coef_prefix(c, pr=None):
    """(sign, code) so that a term is written `acc += code*product` or `acc -= ...`."""
    pr = pr or _printer
    if c == 1:
        return "+", ""
    if c == -1:
        return "-", ""
    if isinstance(c, sp.Mul) and c.args[0] == -1:
        return "-", pr.parenthesize(-c, 50) + "*"
    if c.is_Number and c < 0:
        return "-", _num(-c) + "*"
    if c.is_Number:
        return "+", _num(c) + "*"
    return "+", pr.parenthesize(c, 50) + "*"


class _Py:
    """Statement syntax of the Python (numba) loop kernels."""

    printer = _printer
    end = ""

    @staticmethod
    def loop(v, d):
        return f"for {v} in range({d}):"

    @staticmethod
    def close():
        return None

    @staticmethod
    def target(array, idx):
        return f"{array}[" + ", ".join(idx) + "]"

    @staticmethod
    def init(name, code):
        return f"{name} = {code}"


class _C:
    """Statement syntax of the C99 kernels (row-major flat arrays, M is n x n)."""

    end = ";"

    def __init__(self):
        from .cprinter import CPrinter

        self.printer = CPrinter()

    @staticmethod
    def loop(v, d):
        return f"for (int {v} = 0; {v} < {d}; ++{v}) {{"

    @staticmethod
    def close():
        return "}"

    @staticmethod
    def target(array, idx):
        if len(idx) == 2:
            return f"{array}[({idx[0]})*n + {idx[1]}]"
        return f"{array}[{idx[0]}]"

    @staticmethod
    def init(name, code):
        return f"double {name} = {code};"


def block_lines(array, row, col, rdim, cdim, terms, names, lang=_Py):
    """Loops computing one output block: array[row..., col...] = Σ terms.

    row/col: (offset code, dim) with dim a loop bound or None for a single index.
    terms: [(coefficient, factors)] whose chains have shape (rdim, cdim).
    lang: the statement syntax (_Py for the numba loop kernels, a _C for the C kernels): the same
    loop structure, terms and order in both.
    """
    L = lang
    e = L.end
    lines = []
    ind = ""
    closes = []
    i = j = None
    if rdim is not None:
        i = "i"
        lines.append(L.loop("i", rdim))
        closes.append(ind)
        ind += "    "
    if cdim is not None:
        j = "j"
        lines.append(ind + L.loop("j", cdim))
        closes.append(ind)
        ind += "    "
    # group by loop structure (fused loop nests)
    groups = {}
    order = []
    for c, fs in terms:
        if not fs:
            loops, prod = [], "1.0"
        else:
            loops, prod = term_code(fs, i, j, names, "py" if L is _Py else "c")
        key = tuple(d for _, d in loops)
        if key not in groups:
            groups[key] = (loops, [])
            order.append(key)
        # rename this term's loop variables to the group's
        gl = groups[key][0]
        for (v, _), (gv, _) in zip(loops, gl):
            if v != gv:
                prod = _rename(prod, v, gv)
        groups[key][1].append((c, prod))
    target = L.target(array, [_index(off, v) for off, v in ((row[0], i), (col[0], j)) if off is not None])
    init = _sum_code(groups[()][1], L.printer) if () in groups else "0.0"
    if order == [()]:  # no inner sums: one assignment
        lines.append(ind + f"{target} = {init}{e}")
    else:
        lines.append(ind + (f"acc = {init}" if L is _Py else f"double acc = {init};"))
        for key in order:
            if key == ():
                continue
            loops, tl = groups[key]
            li = ind
            inner = []
            for v, d in loops:
                lines.append(li + L.loop(v, d))
                inner.append(li)
                li += "    "
            for c, prod in tl:
                sign, code = _term(c, prod, L.printer)
                lines.append(li + f"acc {sign}= {code}{e}")
            if L is not _Py:
                lines += [x + "}" for x in reversed(inner)]
        lines.append(ind + f"{target} = acc{e}")
    if L is not _Py:
        if rdim is None and cdim is None and order != [()]:
            lines = ["{"] + ["    " + x for x in lines] + ["}"]
        elif order != [()]:  # acc is declared inside the innermost output loop: already scoped
            pass
        lines += [x + "}" for x in reversed(closes)]
    return lines


def _term(c, prod, pr=None):
    """(sign, code) of the term c·prod, written `acc += code` or `acc -= code`."""
    sign, cc = _coef_prefix(c, pr)
    return sign, (cc[:-1] if prod == "1.0" and cc else cc + prod)


def _sum_code(tl, pr=None):
    """Code of Σ c·prod for terms without inner sums."""
    out = ""
    for c, prod in tl:
        sign, code = _term(c, prod, pr)
        out += (f" {sign} " if out else ("-" if sign == "-" else "")) + code
    return out


def _index(off, v):
    if v is None:
        return off
    return v if off == "0" else f"{off} + {v}"


def _rename(code, old, new):
    return re.sub(rf"\b{old}\b", new, code)


#: row/column name of an equation block → (offset code, loop bound or None)
POS = {"x": ("0", None), "y": ("1", None), "theta": ("2", None), "q": ("3", "na"), "eta": ("oe", "nb"),
       "p": ("0", "npt")}  # p: the points of a point set (the output kernels of the C backend)
SCALAR_STATE = {
    "theta": "th = nu[2]", "theta_t": "thd = nud[2]", "theta_tt": "thdd = nudd[2]",
    "x_b": "xb = nu[0]", "x_b_t": "xbd = nud[0]", "x_b_tt": "xbdd = nudd[0]",
    "y_b": "yb = nu[1]", "y_b_t": "ybd = nud[1]", "y_b_tt": "ybdd = nudd[1]",
}


#: scalar arguments of the kernels (everything else is an array)
SCALARS = ("Mb", "J0", "S0", "Mh", "Jh")


def loop_kernel(name, args, kind, doc, blocks, arrays, c_out=None):
    """Source of an allocation-free loop kernel ``_{name}_into(args..., arrays...)``.

    blocks: list of (array, row, col, expr) with row/col keys of POS (col None for vectors);
    arrays: the output arrays (zeroed first, then every nonzero block written).
    c_out: a list to which the C99 twin of the kernel (c_kernel, same CSE, loops and term order) is
    appended.
    """
    outputs = [((a, r, c), e) for a, r, c, e in blocks]
    pairs = []
    cse, terms = scalar_cse(outputs, pairs)
    syms = set()
    for _, e in outputs:
        if hasattr(e, "free_symbols"):
            syms |= {s.name for s in e.free_symbols if isinstance(s, sp.Symbol)}
    body = ["na, nb = Mpsipsi.shape[0], Mphiphi.shape[0]" if kind == "I" else "na, nb = psiP.shape[1], phiP.shape[1]"]
    if kind == "P":
        body.append("npt = xP.shape[0]")
    body.append("oe = 3 + na")
    body += [ln for s, ln in SCALAR_STATE.items() if s in syms]
    body += cse
    for a in arrays:
        body.append(f"{a}[:] = 0.0" if a in ("f", "F", "Q") else f"{a}[:, :] = 0.0")
    blk, ops = _blocks(outputs, terms, _Py)
    body += blk
    head = [f"def _{name}_into({', '.join(list(args) + list(arrays))}):",
            f'    """Loop kernel of `{name}`: {doc} Writes {", ".join(arrays)} in place, allocates nothing '
            f'(compiled backend). {ops} terms."""']
    if c_out is not None:
        c_out.append(c_kernel(name, args, kind, doc, arrays, outputs, terms, syms, ops, pairs))
    return "\n".join(head + ["    " + ln for ln in body] + ["    return None"]) + "\n"


def _blocks(outputs, terms, lang):
    """(lines, term count) of all output blocks in the syntax lang."""
    names = _Names()
    ops = 0
    body = []
    for (array, r, c), ts in terms:
        if not ts:
            continue
        e = dict(outputs)[(array, r, c)]
        shape = e.shape if isinstance(e, MatrixExpr) else (1, 1)
        rdim, cdim = _dim(shape[0]), _dim(shape[1])
        row = POS[r]
        col = POS[c] if c is not None else (None, None)
        if (row[1], col[1]) != (rdim, cdim):
            raise ValueError(f"block {array}[{r}, {c}] has shape {shape}, expected ({row[1]}, {col[1]})")
        for cf, fs in ts:
            if not fs and (rdim or cdim):
                raise ValueError(f"scalar term {cf} in the non-scalar block {array}[{r}, {c}]")
        body += block_lines(array, row, col, rdim, cdim, ts, names, lang)
        ops += len(ts)
    return body, ops


def c_signature(name, args, kind, arrays):
    """C prototype of kernel `name`: dimensions first, then the arguments of the loop kernel."""
    dims = ["int na", "int nb"] + (["int npt"] if kind == "P" else [])
    ps = [f"double {a}" if a in SCALARS else f"const double *{a}" for a in args]
    ps += [f"double *{a}" for a in arrays]
    return f"static inline void fb_{name}_into({', '.join(dims + ps)})"


#: sizes of the C kernels' output arrays other than the n-vectors and n x n matrices
C_SIZES = {"u": "npt", "v": "npt", "E": "2"}


def c_only_kernel(name, args, kind, doc, blocks, arrays):
    """The C kernel of blocks without a Python twin (the output kernels: positions and energies,
    which the NumPy module evaluates with array kernels): the same IR as loop_kernel."""
    out = []
    loop_kernel(name, args, kind, doc, blocks, arrays, out)
    return out[0]


def c_kernel(name, args, kind, doc, arrays, outputs, terms, syms, ops, cse_pairs):
    """C99 twin of loop_kernel's kernel: the same CSE'd coefficients and loop nests, row-major flat
    arrays (M is n x n, n = 3 + na + nb), no allocation."""
    C = _C()
    body = ["const int n = 3 + na + nb;", "const int oe = 3 + na;", "(void)n; (void)oe;"]
    for s, ln in SCALAR_STATE.items():
        if s in syms:
            v, rhs = ln.split(" = ")
            body.append(f"const double {v} = {rhs};")
    # relief (issue 22): the total loads Σ_p b_p and ηᵀC̄η, scalars of the CSE'd coefficients
    for tot, b in (("sum_bx", "bx"), ("sum_by", "by")):
        if tot in syms:
            body.append(f"double {tot} = 0.0;  /* sum_p {b}_p */")
            body.append(f"for (int p = 0; p < npt; ++p) {tot} += {b}[p];")
    if "etaCbar_eta" in syms:
        body += ["double etaCbar_eta = 0.0;  /* eta.Cbar.eta = -2 w̄_c */",
                 "for (int a = 0; a < nb; ++a)",
                 "    for (int b = 0; b < nb; ++b) etaCbar_eta += nu[oe + a]*Cbar[a*nb + b]*nu[oe + b];"]
    body += [f"const double {C.printer.doprint(s)} = {C.printer.doprint(e)};" for s, e in cse_pairs]
    if any(hasattr(e, "atoms") and any(m.name == "etaCeta_P" for m in e.atoms(sp.MatrixSymbol)) for _, e in outputs):
        body += ["double etaCeta_P[npt > 0 ? npt : 1];  /* eta.C(x_p).eta */",
                 "for (int p = 0; p < npt; ++p) {", "    double acc = 0.0;",
                 "    for (int a = 0; a < nb; ++a)",
                 "        for (int b = 0; b < nb; ++b) acc += nu[oe + a]*C[(p*nb + a)*nb + b]*nu[oe + b];",
                 "    etaCeta_P[p] = acc;", "}"]
    for a in arrays:
        size = C_SIZES.get(a, "n" if a in ("f", "F", "Q") else "n*n")
        body.append(f"for (int z = 0; z < {size}; ++z) {a}[z] = 0.0;")
    blk, _ = _blocks(outputs, terms, C)
    body += blk
    head = [f"/* `{name}`: {doc} Writes {', '.join(arrays)}; {ops} terms. */", c_signature(name, args, kind, arrays) + " {"]
    return "\n".join(head + ["    " + ln for ln in body] + ["}"]) + "\n"
