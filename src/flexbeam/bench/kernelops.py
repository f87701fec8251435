"""Arithmetic per evaluation of the compiled right-hand side, counted by running the kernels.

The generated loop kernels (``_rhs_into``, ``_load_projection_body_into``) are plain Python
functions (numba compiles them as they are; their C twins ``fb_rhs_into``,
``fb_load_projection_body_into`` in ``generated/eom_*.c`` have the same CSE'd coefficients, loop
nests and term order, derive/ckernels.py), and the dense solve is the elimination
with partial pivoting of both compiled backends (``solve_into`` of the numba driver and of
``csrc/dop853.c``, transcribed below): run here on arrays of :class:`Counted` numbers, every
floating-point +, −, ×, ÷ and the sin/cos they execute is counted, for the actual mode count and
load points. The count is therefore the same for the C and the numba backend. The DOP853 step's own arithmetic per
evaluation (stage sums, error norm) is counted from its loops: per step of m state components,
Σ_{s=1}^{11} (2s + 2) m for the stages, 25 m for the solution, 56 m for the error norms; divided by
the 12 evaluations of a step.
"""

from __future__ import annotations

import math

import numpy as np


class Counted:
    """A float that counts the arithmetic done with it (class-wide counter)."""

    n = 0
    __slots__ = ("v",)

    def __init__(self, v):
        self.v = float(v.v if isinstance(v, Counted) else v)

    @staticmethod
    def _v(x):
        return x.v if isinstance(x, Counted) else float(x)

    def _op(self, r):
        Counted.n += 1
        return Counted(r)

    def __add__(self, o):
        return self._op(self.v + self._v(o))

    __radd__ = __add__

    def __sub__(self, o):
        return self._op(self.v - self._v(o))

    def __rsub__(self, o):
        return self._op(self._v(o) - self.v)

    def __mul__(self, o):
        return self._op(self.v * self._v(o))

    __rmul__ = __mul__

    def __truediv__(self, o):
        return self._op(self.v / self._v(o))

    def __rtruediv__(self, o):
        return self._op(self._v(o) / self.v)

    def __pow__(self, p):
        Counted.n += 1 if p == 2 else 10
        return Counted(self.v ** self._v(p))

    def __neg__(self):
        return Counted(-self.v)

    def __abs__(self):
        return Counted(abs(self.v))

    def __lt__(self, o):
        return self.v < self._v(o)

    def __le__(self, o):
        return self.v <= self._v(o)

    def __gt__(self, o):
        return self.v > self._v(o)

    def __ge__(self, o):
        return self.v >= self._v(o)

    def __eq__(self, o):
        return self.v == self._v(o)

    def __ne__(self, o):
        return self.v != self._v(o)

    __hash__ = None

    def __float__(self):
        return self.v

    def sin(self):
        Counted.n += 1
        return Counted(math.sin(self.v))

    def cos(self):
        Counted.n += 1
        return Counted(math.cos(self.v))


def _obj(a):
    a = np.asarray(a, float)
    out = np.empty(a.shape, dtype=object)
    for idx in np.ndindex(a.shape):
        out[idx] = Counted(a[idx])
    return out


def solve_into(M, f, x):
    """M x = f into x: the in-place Gaussian elimination with partial pivoting of the compiled
    backends (numba driver ``solve_into``, ``csrc/dop853.c`` ``solve_into``), line by line."""
    n = f.shape[0]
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
                M[c, j], M[p, j] = M[p, j], M[c, j]
            f[c], f[p] = f[p], f[c]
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


def count(model, scene, seed=3) -> dict:
    """Operations per evaluation of the compiled right-hand side of `model` on `scene`'s loads
    (C or numba: the same kernels' loop form and the same solve; numba is not needed)."""
    from flexbeam.runtime import fast
    mod = model.module
    n = model.n
    rng = np.random.default_rng(seed)
    nu = _obj(rng.normal(size=n) * 0.1)
    nud = _obj(rng.normal(size=n) * 0.1)
    I = fast.integral_tuple(model.integrals)
    Io = [float(I[0]), float(I[1])] + [_obj(a) for a in I[2:]]
    M = np.empty((n, n), dtype=object)
    f = np.empty(n, dtype=object)
    Counted.n = 0
    mod._rhs_into(nu, nud, *Io, M, f)
    ops_rhs = Counted.n
    LD = fast.loads(scene, model)
    xP, psiP, phiP, CP = (_obj(a) for a in LD[11:15])
    npts = LD[2]
    bx, by = _obj(rng.normal(size=max(npts, 1))), _obj(rng.normal(size=max(npts, 1)))
    F = np.empty(n, dtype=object)
    Counted.n = 0
    if LD[0] > 0:
        mod._load_projection_body_into(nu, xP, psiP, phiP, CP, bx, by, F)
    ops_load = Counted.n
    Mf = np.array([[Counted(float(M[i, j])) for j in range(n)] for i in range(n)], dtype=object)
    for i in range(n):
        Mf[i, i] = Counted(float(M[i, i]) + 10.0)  # well conditioned, same operation count
    ff = np.array([Counted(float(v)) for v in f], dtype=object)
    x = np.empty(n, dtype=object)
    Counted.n = 0
    solve_into(Mf, ff, x)
    ops_solve = Counted.n
    m = 2 * n
    ops_step = sum(2 * s + 2 for s in range(1, 12)) * m + 25 * m + 56 * m
    ops_dop = ops_step / 12.0
    return dict(ops_rhs=ops_rhs, ops_load=ops_load, ops_solve=ops_solve, ops_dop853_per_eval=ops_dop,
                ops_per_eval=ops_rhs + ops_load + ops_solve + ops_dop, n=n)


def cpu_mhz() -> float | None:
    """Nominal clock of the machine (MHz) from /proc/cpuinfo, if available."""
    try:
        with open("/proc/cpuinfo") as fh:
            vals = [float(line.split(":")[1]) for line in fh if line.lower().startswith("cpu mhz")]
        return max(vals) if vals else None
    except (OSError, ValueError):
        return None
