"""NumPy printer for the modal matrix expressions of :mod:`derive.modal`.

Vectors (n×1 or 1×n matrix symbols) are printed as 1-D NumPy arrays, so a transpose of a vector
is a no-op and ``vᵀ A w`` prints as ``v @ A @ w``. Scalar factors multiply the ``@`` chain.
"""

from __future__ import annotations

import sympy as sp
from sympy.matrices.expressions.matexpr import MatrixExpr
from sympy.printing.numpy import NumPyPrinter

from . import modal

#: a 1×1 unit used to add plain scalars to 1×1 matrix expressions (printed as nothing)
ONE = sp.MatrixSymbol("ONE", 1, 1)

#: code names of the rigid-body jet symbols
RIGID_NAMES = {
    "x_b": "xb", "x_b_t": "xbd", "x_b_tt": "xbdd",
    "y_b": "yb", "y_b_t": "ybd", "y_b_tt": "ybdd",
    "theta": "th", "theta_t": "thd", "theta_tt": "thdd",
}


def is_vector(e) -> bool:
    r, c = e.shape
    return r == 1 or c == 1


class ModalPrinter(NumPyPrinter):
    """Prints SymPy scalars with NumPy, and modal matrix expressions with ``@``."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": True, "inline": True, "allow_unknown_functions": False})
        self.module_imports.clear()

    def _module_format(self, fqn, register=True):
        return "np." + fqn.split(".", 1)[1] if fqn.startswith("numpy.") else fqn

    def _print_Symbol(self, e):
        return RIGID_NAMES.get(e.name, e.name)

    def _print_MatrixSymbol(self, e):
        if e == ONE:
            return "1.0"
        return e.name

    def _print_Transpose(self, e):
        inner = e.arg
        if is_vector(inner):
            return self._print(inner)
        s = self._print(inner)
        return f"{s}.T" if isinstance(inner, sp.MatrixSymbol) else f"({s}).T"

    def _print_MatMul(self, e):
        scalars = [a for a in e.args if not isinstance(a, MatrixExpr)]
        mats = [a for a in e.args if isinstance(a, MatrixExpr) and a != ONE]
        sc = self._print(sp.Mul(*scalars)) if scalars else None
        if not mats:
            return sc if sc is not None else "1.0"
        if isinstance(mats[0], sp.Transpose) and mats[0].arg == modal.ones:
            rest = mats[1:]
            chain = f"np.sum({self._chain(rest)})"
        else:
            chain = self._chain(mats)
        if sc is None or sc == "1":
            return chain
        if sc == "-1":
            return f"-{chain}" if len(mats) == 1 and isinstance(mats[0], sp.MatrixSymbol) else f"-({chain})"
        return f"{self.parenthesize(sp.Mul(*scalars), 50)}*{chain}" if len(mats) == 1 and isinstance(mats[0], sp.MatrixSymbol) else f"{self.parenthesize(sp.Mul(*scalars), 50)}*({chain})"

    def _chain(self, mats):
        parts = []
        for m in mats:
            s = self._print(m)
            if isinstance(m, (sp.MatAdd,)):
                s = f"({s})"
            elif isinstance(m, sp.MatMul):
                s = f"({s})"
            parts.append(s)
        return " @ ".join(parts)

    def _print_MatAdd(self, e):
        terms = [self._print(a) for a in e.args]
        out = terms[0]
        for s in terms[1:]:
            out += f" - {s[1:]}" if s.startswith("-") else f" + {s}"
        return out

    def _print_ZeroMatrix(self, e):
        return "0.0"


def ops_count(expr) -> int:
    """Rough count of floating-point operations of a printed modal expression.

    Scalar operations count one; a matrix-vector product of symbolic size counts one per
    product (reported per call of a NumPy kernel, since sizes are only known at run time).
    """
    if isinstance(expr, MatrixExpr):
        n = 0
        for a in sp.preorder_traversal(expr):
            if isinstance(a, sp.MatMul):
                n += sum(1 for b in a.args if isinstance(b, MatrixExpr)) - 1 + (1 if any(not isinstance(b, MatrixExpr) for b in a.args) else 0)
            elif isinstance(a, sp.MatAdd):
                n += len(a.args) - 1
        return n
    return int(sp.count_ops(expr))
