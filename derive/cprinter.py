"""C99 printer of the scalar coefficients of the loop kernels (derive/loops.py, C kernels).

The same SymPy expressions the NumPy and loop kernels print, with the names of the rigid-body jet
symbols of :mod:`derive.printer` (``th``, ``thd``, ...): only ``math.h`` functions appear.
"""

from __future__ import annotations

from sympy.printing.c import C99CodePrinter

from .printer import RIGID_NAMES


class CPrinter(C99CodePrinter):
    """C99 code of scalar SymPy expressions with the kernels' variable names."""

    def __init__(self):
        super().__init__({"strict": False})

    def _print_Symbol(self, e):
        return RIGID_NAMES.get(e.name, e.name)
