"""The Exudyn ANCF reference of the crosscheck: a scene on a free-free chain of ANCF cables.

Part of :mod:`flexbeam.references.crosscheck` (see its docstring for what "the same scene" means on the
ANCF side).  :class:`AncfMesh` holds the exact discrete quantities of the chain (mass, centroid,
second moments, interpolation, consistent loads) that the adapter needs to build the initial
state and the loads; the dynamics, the stability limit (Exudyn's ``ComputeODE2Eigenvalues``) and
the energies along the run (Exudyn's ``KineticEnergy`` / ``PotentialEnergy`` outputs of
``ObjectANCFCable2D``) are Exudyn's.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from flexbeam.errors import MissingExtra, OptionError, SolverError
from flexbeam.structure.modes import Beam, axial_modes, bending_modes

EXUDYN_TESTED = "1.13.6"
#: Stability bound of the classical RK4 on the imaginary axis: |h ω| < 2√2.
RK4_LIMIT = 2.0 * math.sqrt(2.0)
#: ... and on the negative real axis (the overdamped modes of a Kelvin–Voigt beam): |h λ| < 2.785.
RK4_REAL_LIMIT = 2.785
#: Default fraction of the RK4 stability limit used as the step.
DEFAULT_SAFETY = 0.85
#: Default number of ANCF elements.
DEFAULT_ELEMENTS = 32
#: Tracked points of the report (SPEC §6): left end, midpoint, right end, centroid.
TRACKED = ("l", "m", "r", "c")
_POINT_LABEL = {"l": "left end", "m": "midpoint", "r": "right end", "c": "centroid"}
#: An ANCF run is declared diverged when a point leaves the mean axis by more than this × L.
DIVERGED_DEFLECTION = 1.0
_E = np.array([[0.0, -1.0], [1.0, 0.0]])
_DOF_RE = re.compile(r"^(x|y|theta|q([1-9][0-9]*)|eta([1-9][0-9]*))$")
_INSTALL_HINT = "install the optional extra: pip install 'flexbeam[crosscheck]' (Exudyn)"


# ============================================================================================
# Exudyn import (lazy: the rest of flexbeam never needs it)
# ============================================================================================
def exudyn_available() -> bool:
    """True when Exudyn can be imported."""
    try:
        import exudyn  # noqa: F401
    except ImportError:
        return False
    return True


def exudyn_version() -> str | None:
    """The installed Exudyn version (None when it is missing)."""
    try:
        import exudyn
    except ImportError:
        return None
    return str(getattr(exudyn, "__version__", "?"))


def _exudyn():
    try:
        import exudyn
        from exudyn import itemInterface
    except ImportError as exc:
        raise MissingExtra(f"the crosscheck needs Exudyn, which is not installed ({exc}): "
                           f"{_INSTALL_HINT}", module="exudyn", extra="crosscheck") from None
    return exudyn, itemInterface


# ============================================================================================
# the discrete beam (NumPy only)
# ============================================================================================
def _hermite(xi: np.ndarray, h: float, deriv: int = 0) -> np.ndarray:
    """Cubic Hermite shape functions of an element of length h at local xi in [0, h], (len, 4).

    Columns: S1 (position of node 0), S2 (slope of node 0), S3 (position of node 1), S4 (slope
    of node 1) -- Exudyn's ObjectANCFCable2D interpolation r = Σ S_k q_k.
    """
    x = np.asarray(xi, float)
    if deriv == 0:
        return np.stack([1 - 3 * x**2 / h**2 + 2 * x**3 / h**3,
                         x - 2 * x**2 / h + x**3 / h**2,
                         3 * x**2 / h**2 - 2 * x**3 / h**3,
                         -x**2 / h + x**3 / h**2], axis=-1)
    if deriv == 1:
        return np.stack([-6 * x / h**2 + 6 * x**2 / h**3,
                         1 - 4 * x / h + 3 * x**2 / h**2,
                         6 * x / h**2 - 6 * x**2 / h**3,
                         -2 * x / h + 3 * x**2 / h**2], axis=-1)
    if deriv == 2:
        return np.stack([-6 / h**2 + 12 * x / h**3,
                         -4 / h + 6 * x / h**2,
                         6 / h**2 - 12 * x / h**3,
                         -2 / h + 6 * x / h**2], axis=-1)
    raise ValueError(deriv)


def _gauss(n: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    g, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * h * (g + 1.0), 0.5 * h * w


class AncfMesh:
    """N equal ANCF cable elements on x ∈ [−L/2, L/2] and the exact discrete quantities.

    Coordinates are held as a *row array* ``Q`` of shape (2(N+1), 2): rows 2i and 2i+1 are the
    position and the slope vector of node i (x, y components in the columns) -- Exudyn's node
    coordinates (x, y, x', y') reshaped.  ``t`` marks the position rows (a rigid translation
    moves only them).  The scalar consistent mass matrix ``Ms`` (rows × rows, γF ∫ S_k S_l dx)
    gives everything quadratic exactly: kinetic energy, centroid, second moments, angular
    momentum.  Strain energy uses Exudyn's own Gauss rules (5 points for the axial term, 3 for
    bending), so it is the exact potential of the element forces Exudyn integrates.
    """

    def __init__(self, beam: Beam, elements: int, member=None):
        if isinstance(elements, bool) or not isinstance(elements, (int, np.integer)) \
                or not 2 <= int(elements) <= 4096:
            raise OptionError(f"elements = {elements!r} is not allowed: it must be an integer "
                              "from 2 to 4096")
        self.beam = beam
        self.member = member  #: a flexbeam.structure.Member (sections, lumped bodies) or None: uniform
        self.N = N = int(elements)
        self.L = L = beam.length if member is None else member.length
        self.h = h = L / N
        self.s = -0.5 * L + h * np.arange(N + 1)
        self.s[-1] = 0.5 * L
        self.rho = beam.mass / L  # γF [kg/m] (uniform; per element: rho_e)
        # per element: mass per length (the piece's mean: exact element mass), EI and EA at the middle
        # (constant on each Exudyn cable; converges with the mesh, the refined run shows how fast)
        if member is None:
            self.rho_e = np.full(N, self.rho)
            self.EI_e, self.EA_e = np.full(N, beam.EI), np.full(N, beam.EA)
        else:
            mid = 0.5 * (self.s[:-1] + self.s[1:]) + 0.5 * L  # member coordinate s
            xg0, wg0 = _gauss(4, h)
            self.rho_e = np.array([float(np.sum(wg0 * _section(member, s0 + 0.5 * L + xg0, "mass_per_length"))) / h
                                   for s0 in self.s[:-1]])
            self.EI_e = _section(member, mid, "EI")
            self.EA_e = _section(member, mid, "EA")
        self.n_rows = nr = 2 * (N + 1)
        self.t = np.zeros(nr)
        self.t[0::2] = 1.0
        self.elem_rows = 2 * np.arange(N)[:, None] + np.arange(4)[None, :]  # (N, 4)
        xg, wg = _gauss(4, h)  # exact for the cubic × cubic mass integrand
        S = _hermite(xg, h)
        me = (S.T * wg) @ S
        Ms = np.zeros((nr, nr))
        for e in range(N):
            r = self.elem_rows[e]
            Ms[np.ix_(r, r)] += self.rho_e[e] * me
        # lumped bodies at nodes: the mass on the node's position rows; the rotary inertia J on its
        # slope rows (T = ½ J |ṙ'|² = ½ J φ̇² |r'|² + the stretch rate², exact to the strain)
        self.body_rows = []  # (position row, mass, inertia)
        for b in (member.bodies if member is not None else ()):
            i = int(round(b.x / h))
            if abs(i * h - b.x) > 1e-9 * L:
                raise OptionError(f"a lumped body at x = {b.x - 0.5 * L:g} m (from the mid-span) is not at a node of "
                                  f"the {N}-element ANCF mesh (nodes every {h:g} m): choose elements so that it is "
                                  "(the ANCF reference lumps bodies at nodes)")
            Ms[2 * i, 2 * i] += b.mass
            self.body_rows.append((2 * i, b.mass, b.inertia))
        self.Ms = Ms  # translational mass (centroid, second moments, mean axis)
        self.Mk = Ms.copy()  # + the bodies' rotary inertia (kinetic energy, angular momentum)
        for r, _, J in self.body_rows:
            self.Mk[r + 1, r + 1] += J
        self.w = Ms @ self.t  # ∫γF S_k dx per row
        self.mass = float(self.t @ self.w)
        # strain-energy quadrature (Exudyn's full integration: Gauss order 9 axial, 5 bending)
        xa, self._wa = _gauss(5, h)
        xb, self._wb = _gauss(3, h)
        self._D1a = _hermite(xa, h, 1)
        self._D1b = _hermite(xb, h, 1)
        self._D2b = _hermite(xb, h, 2)

    # -- interpolation ----------------------------------------------------------------------
    def locate(self, x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows (4,), S (4,), S' (4,)) of the material point x: r(x) = S @ Q[rows]."""
        x = float(x)
        e = int(min(max(math.floor((x - self.s[0]) / self.h), 0), self.N - 1))
        xi = min(max(x - self.s[e], 0.0), self.h)
        return (self.elem_rows[e], _hermite(np.array([xi]), self.h)[0],
                _hermite(np.array([xi]), self.h, 1)[0])

    def point_matrix(self, xs) -> np.ndarray:
        """(np, rows) matrix P with r(x_j) = (P @ Q)[j]."""
        xs = np.atleast_1d(np.asarray(xs, float))
        P = np.zeros((xs.size, self.n_rows))
        for j, x in enumerate(xs):
            rows, S, _ = self.locate(x)
            P[j, rows] += S
        return P

    def distributed(self, func: Callable[[np.ndarray], np.ndarray], points: int = 6
                    ) -> np.ndarray:
        """Consistent row loads ∫ S_k p(x) dx of a scalar line load p(x) [N/m], (rows,)."""
        xg, wg = _gauss(points, self.h)
        S = _hermite(xg, self.h)
        out = np.zeros(self.n_rows)
        for e in range(self.N):
            p = np.asarray(func(self.s[e] + xg), float)
            out[self.elem_rows[e]] += (S.T * wg) @ p
        return out

    # -- exact discrete quantities ----------------------------------------------------------
    def centroid(self, Q: np.ndarray) -> np.ndarray:
        return (self.w @ Q) / self.mass

    def second_moment(self, Q: np.ndarray, rc: np.ndarray | None = None) -> np.ndarray:
        """∫γF (r − r_c)(r − r_c)ᵀ dx (2×2)."""
        rc = self.centroid(Q) if rc is None else rc
        return Q.T @ self.Ms @ Q - self.mass * np.outer(rc, rc)

    def mean_axis(self, Q: np.ndarray, ref: float = 0.0, rc: np.ndarray | None = None) -> float:
        """Orientation of the mass-weighted best-fit line (principal axis), the branch nearest
        ``ref`` (the angle is defined modulo π)."""
        S = self.second_moment(Q, rc)
        a = 0.5 * math.atan2(2.0 * S[0, 1], S[0, 0] - S[1, 1])
        return a + math.pi * round((ref - a) / math.pi)

    def relative(self, Q: np.ndarray, rc: np.ndarray) -> np.ndarray:
        """Rows of Q relative to the point rc (positions shifted, slopes unchanged)."""
        return Q - np.outer(self.t, rc)

    def kinetic_energy(self, V: np.ndarray) -> float:
        return 0.5 * float(np.sum(V * (self.Mk @ V)))

    def body_kinetic_energy(self, V: np.ndarray) -> float:
        """The lumped bodies' part of the kinetic energy (Exudyn's cable outputs leave it out)."""
        return 0.5 * sum(m * float(V[r] @ V[r]) + J * float(V[r + 1] @ V[r + 1]) for r, m, J in self.body_rows)

    def strain_energy(self, Q: np.ndarray) -> float:
        Qe = Q[self.elem_rows]  # (N, 4, 2)
        r1 = np.einsum("gk,ekc->egc", self._D1a, Qe)
        eps = np.sqrt(np.sum(r1 * r1, axis=-1)) - 1.0
        Ua = 0.5 * float(np.sum(self.EA_e[:, None] * eps**2 * self._wa))
        r1 = np.einsum("gk,ekc->egc", self._D1b, Qe)
        r2 = np.einsum("gk,ekc->egc", self._D2b, Qe)
        K = (r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0]) / np.sum(r1 * r1, axis=-1)
        Ub = 0.5 * float(np.sum(self.EI_e[:, None] * K**2 * self._wb))
        return Ua + Ub

    def angular_momentum(self, Q: np.ndarray, V: np.ndarray) -> float:
        """∫γF (r − r_c) × v dx about the centroid (the bodies' spin J φ̇ included)."""
        MV = self.Mk @ V
        H0 = float(Q[:, 0] @ MV[:, 1] - Q[:, 1] @ MV[:, 0])
        rc, vc = self.centroid(Q), self.centroid(V)
        return H0 - self.mass * float(rc[0] * vc[1] - rc[1] * vc[0])

    def moment_of(self, F: np.ndarray, Q: np.ndarray, rc: np.ndarray) -> float:
        """Moment about rc of row loads F: their virtual work on a unit rigid rotation."""
        R = self.relative(Q, rc)
        return float(np.sum(R[:, 0] * F[:, 1] - R[:, 1] * F[:, 0]))

    # -- linear frequencies of the straight beam ---------------------------------------------
    def straight_reference(self) -> np.ndarray:
        """(N+1, 4) Exudyn reference coordinates (x, y, x', y') of the straight beam on the x axis."""
        ref = np.zeros((self.N + 1, 4))
        ref[:, 0], ref[:, 2] = self.s, 1.0
        return ref

    def max_frequency(self) -> float:
        """Highest natural frequency [rad/s] (axial and bending) of the straight chain: Exudyn's
        ``ComputeODE2Eigenvalues`` of the free-free system (dense; ω² of M⁻¹K at rest)."""
        exu, ii = _exudyn()
        import exudyn.solver

        SC = exu.SystemContainer()
        mbs = SC.AddSystem()
        ref = self.straight_reference()
        _add_cable(mbs, ii, self, ref, np.zeros_like(ref), np.zeros_like(ref))
        mbs.Assemble()
        values = exudyn.solver.ComputeODE2Eigenvalues(mbs, useSparseSolver=False)[0]
        return float(math.sqrt(max(float(np.max(values)), 0.0)))


def _section(member, s, name: str) -> np.ndarray:
    """Section property ``name`` of a member at member coordinates s (array)."""
    s = np.atleast_1d(np.asarray(s, float))
    out = np.empty_like(s)
    for i, v in enumerate(s):
        for p in member.sections:
            if v <= p.x1 + 1e-12 * member.length:
                out[i] = p.value(name, min(max(v, p.x0), p.x1))
                break
        else:
            out[i] = member.sections[-1].value(name, member.sections[-1].x1)
    return out


def _add_cable(mbs, ii, mesh: "AncfMesh", ref: np.ndarray, q0: np.ndarray, v0: np.ndarray):
    """The chain of ObjectANCFCable2D on NodePoint2DSlope1 nodes: (nodes, cable objects)."""
    beam = mesh.beam
    nodes = [mbs.AddNode(ii.NodePoint2DSlope1(referenceCoordinates=list(ref[i]),
                                              initialCoordinates=list(q0[i]),
                                              initialVelocities=list(v0[i])))
             for i in range(mesh.N + 1)]
    # Kelvin–Voigt damping (flexbeam's β [s]): Exudyn's cable damping stresses are d_b κ̇ and d_a ε̇,
    # so d_b = β EI and d_a = β EA
    beta = float(getattr(beam, "damping", 0.0) or 0.0)
    # per element (an AncfMesh; another mesh-like object, e.g. the hub reference's, is uniform)
    rho_e = getattr(mesh, "rho_e", None)
    rho_e = np.full(mesh.N, mesh.rho) if rho_e is None else rho_e
    EI_e = getattr(mesh, "EI_e", None)
    EI_e = np.full(mesh.N, beam.EI) if EI_e is None else EI_e
    EA_e = getattr(mesh, "EA_e", None)
    EA_e = np.full(mesh.N, beam.EA) if EA_e is None else EA_e
    cables = [mbs.AddObject(ii.ObjectANCFCable2D(length=mesh.h, massPerLength=float(rho_e[e]),
                                                 bendingStiffness=float(EI_e[e]),
                                                 axialStiffness=float(EA_e[e]),
                                                 bendingDamping=beta * float(EI_e[e]),
                                                 axialDamping=beta * float(EA_e[e]),
                                                 nodeNumbers=[nodes[e], nodes[e + 1]]))
              for e in range(mesh.N)]
    return nodes, cables


def exudyn_energies(mbs, cables, q: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """(kinetic, strain) energy [J] of the cables at coordinates q, velocities v: Exudyn's
    ``KineticEnergy`` and ``PotentialEnergy`` outputs of each ObjectANCFCable2D, summed."""
    import exudyn as exu

    sd = mbs.systemData
    cur = exu.ConfigurationType.Current
    sd.SetODE2Coordinates(list(q), configuration=cur)
    sd.SetODE2Coordinates_t(list(v), configuration=cur)
    kin = sum(float(mbs.GetObjectOutputBody(o, exu.OutputVariableType.KineticEnergy,
                                            localPosition=[0.0, 0.0, 0.0], configuration=cur))
              for o in cables)
    pot = sum(float(mbs.GetObjectOutputBody(o, exu.OutputVariableType.PotentialEnergy,
                                            localPosition=[0.0, 0.0, 0.0], configuration=cur))
              for o in cables)
    return kin, pot


def default_step(beam: Beam, elements: int, dt_out: float, safety: float = DEFAULT_SAFETY, member=None
                 ) -> tuple[float, float]:
    """(step, RK4 stability limit): ``safety`` × 2√2/ω_max, shortened so that dt_out is a whole
    number of steps (breakpoints on the output grid then fall on step boundaries)."""
    return resolve_step(beam, elements, dt_out, None, safety, member=member)


def resolve_step(beam: Beam, elements: int, dt_out: float, step: float | None = None,
                 safety: float = DEFAULT_SAFETY, member=None) -> tuple[float, float]:
    """(step, stability limit) of an ANCF run: the default (see :func:`default_step`) or a
    checked user step (positive, below the RK4 stability limit, a whole fraction of dt_out)."""
    if isinstance(safety, bool) or not isinstance(safety, (int, float)) \
            or not 0.0 < safety <= 1.0:
        raise OptionError(f"safety = {safety!r} is not allowed: it must be in (0, 1]")
    w_max = AncfMesh(beam, elements, member).max_frequency()
    limit = RK4_LIMIT / w_max
    beta = float(getattr(beam, "damping", 0.0) or 0.0)
    if beta > 0.0:  # Kelvin–Voigt: the fastest mode's eigenvalue reaches −β ω² on the real axis
        limit = min(limit, RK4_REAL_LIMIT / (beta * w_max * w_max))
    if step is None:
        m = max(1, math.ceil(dt_out / (safety * limit) - 1e-9))
        return dt_out / m, limit
    if isinstance(step, bool) or not isinstance(step, (int, float)) \
            or not math.isfinite(step) or step <= 0:
        raise OptionError(f"step = {step!r} is not allowed: it must be a number > 0 s")
    step = float(step)
    if step > limit:
        raise OptionError(f"step = {step:g} s is above the RK4 stability limit {limit:.4g} s "
                          f"of {elements} elements: the explicit run would blow up; use "
                          f"step <= {limit:.3g} s or fewer elements")
    per_sample = dt_out / step
    m = int(round(per_sample))
    if m < 1 or abs(per_sample - m) > 1e-6 * per_sample:
        raise OptionError(f"step = {step:g} s is not allowed: the output step dt_out = "
                          f"{dt_out:g} s must be a whole number of steps (e.g. step = "
                          f"{dt_out / math.ceil(per_sample):.6g} s)")
    return dt_out / m, limit


# ============================================================================================
# initial state and loads on the ANCF beam
# ============================================================================================
def _rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def initial_rows(scene, mesh: AncfMesh) -> tuple[np.ndarray, np.ndarray, dict]:
    """(Q0, V0, info): nodal positions/slopes and velocities of the scene's initial state.

    info holds the size of the centroid and mean-axis corrections applied after discretisation.
    """
    beam, ic, s = scene.beam, scene.initial, mesh.s
    L = mesh.L
    nb = max([m for m, _ in ic.bending], default=0)
    na = max([m for m, _ in ic.axial], default=0)
    member = getattr(scene, "member", None)
    if member is None:
        bend = bending_modes  # the uniform beam's shapes
    else:  # the member's own mode shapes (finite elements; frame at its centroid)
        if na:
            raise OptionError(f"scene {scene.name!r}: an initial axial perturbation of a member has no ANCF form "
                              "yet (the member's axial modes); start it unstretched")
        from flexbeam.structure import member_modes

        mm = member_modes(member, 0, max(nb, 1))
        shift = 0.5 * L - member.centroid

        def bend(_beam, n, x, deriv=0):  # the member's, in place of the uniform beam's
            P = mm.point_eval(np.atleast_1d(np.asarray(x, float)) + shift)
            return (P.phi if deriv == 0 else P.dphi)[:, :n]
    w2 = np.zeros_like(s)
    w2p = np.zeros_like(s)
    w1 = np.zeros_like(s)
    w1p = np.zeros_like(s)
    eta = np.zeros(nb)
    if nb:
        tip = bend(beam, nb, [0.5 * L])[0]
        for mode, d in ic.bending:
            eta[mode - 1] = d / tip[mode - 1]
        w2 = bend(beam, nb, s) @ eta
        w2p = bend(beam, nb, s, deriv=1) @ eta
    if na:
        tip = axial_modes(beam, na, [0.5 * L])[0]
        q = np.zeros(na)
        for mode, d in ic.axial:
            q[mode - 1] = d / tip[mode - 1]
        w1 = axial_modes(beam, na, s) @ q
        w1p = axial_modes(beam, na, s, deriv=1) @ q
    # foreshortening w_c(x) = -1/2 ∫_0^x w2'^2 (from the centre), node by node with Gauss
    wc = np.zeros_like(s)
    if nb:
        xg, wg = _gauss(8, mesh.h)
        seg = np.zeros(mesh.N)
        for e in range(mesh.N):
            d = bend(beam, nb, np.clip(s[e] + xg, -0.5 * L, 0.5 * L), deriv=1) @ eta
            seg[e] = -0.5 * float(np.sum(wg * d * d))
        cum = np.concatenate([[0.0], np.cumsum(seg)])  # from the left end
        e0 = min(int(math.floor(-s[0] / mesh.h)), mesh.N - 1)  # element holding x = 0
        c0 = cum[e0]
        if -s[e0] > 1e-12 * L:  # centre inside the element: integrate from s[e0] to 0
            xg0, wg0 = _gauss(8, -s[e0])
            d = bend(beam, nb, s[e0] + xg0, deriv=1) @ eta
            c0 -= 0.5 * float(np.sum(wg0 * d * d))
        wc = cum - c0
    pos = np.stack([s + w1 + wc, w2], axis=1)
    slope = np.stack([1.0 + w1p - 0.5 * w2p**2, w2p], axis=1)
    Q = np.empty((mesh.n_rows, 2))
    Q[0::2] = pos
    Q[1::2] = slope
    # exact centroid and mean axis of the discrete beam: translate / rotate onto the scene's
    rc = mesh.centroid(Q)
    a = mesh.mean_axis(Q, 0.0, rc)
    A = _rot(ic.theta - a)
    target = np.array([ic.x, ic.y])
    Q = mesh.relative(Q, rc) @ A.T + np.outer(mesh.t, target)
    info = {"centroid_shift": float(np.hypot(*rc)), "axis_rotation": float(a)}
    # rigid velocity field about the centroid
    R = mesh.relative(Q, target)
    V = np.outer(mesh.t, [ic.vx, ic.vy]) + ic.omega * (R @ _E.T)
    return Q, V, info


class AncfLoads:
    """The scene's loads as consistent row loads on the ANCF beam (see the module docstring)."""

    def __init__(self, scene, mesh: AncfMesh):
        self.mesh = mesh
        # point moments: M δφ with φ the section's angle, the direction of the slope r'(x):
        # δφ = (r'_x δr'_y − r'_y δr'_x)/|r'|², a configuration-dependent row load
        self.moments = []  # (rows, S', profile)
        for pm in getattr(scene, "point_moments", ()):
            rows, _, S1 = mesh.locate(pm.x)
            self.moments.append((rows, S1, pm.moment))
        self.held = {}  # the controllers' held commands: actuator key -> value (flexbeam.runtime.control)
        self.held_rows = {}  # point-moment actuator stations: key -> (rows, S')
        self.point = []  # (rows, S, frame, fx, fy)
        for pf in scene.point_forces:
            rows, S, _ = mesh.locate(pf.x)
            self.point.append((rows, S, pf.frame, pf.fx, pf.fy))
        self.uniform = []  # (component, profile): mass-proportional
        self.torque = []  # profiles
        self.modal = []  # (body component, row vector, profile)
        beam = scene.beam
        for gl in scene.generalized:
            m = _DOF_RE.match(gl.dof)
            if m is None:  # pragma: no cover - validated by the scene
                raise OptionError(f"generalized load on {gl.dof!r}: unknown coordinate")
            if gl.dof in ("x", "y"):
                self.uniform.append((0 if gl.dof == "x" else 1, gl.profile))
            elif gl.dof == "theta":
                self.torque.append(gl.profile)
            elif getattr(scene, "member", None) is not None:
                raise OptionError(f"a generalized load on {gl.dof!r} of a member has no ANCF form yet (the member's "
                                  "modes): cross-check point forces and moments instead")
            elif m.group(2):
                k = int(m.group(2))
                vec = mesh.distributed(lambda x, k=k: mesh.rho * axial_modes(beam, k, np.clip(
                    x, -0.5 * beam.length, 0.5 * beam.length))[:, k - 1])
                self.modal.append((0, vec, gl.profile))
            else:
                k = int(m.group(3))
                vec = mesh.distributed(lambda x, k=k: mesh.rho * bending_modes(beam, k, np.clip(
                    x, -0.5 * beam.length, 0.5 * beam.length))[:, k - 1])
                self.modal.append((1, vec, gl.profile))
        controllers = tuple(getattr(scene, "controllers", ()))
        self.active = bool(self.point or self.uniform or self.torque or self.modal or self.moments or controllers)
        self.needs_axis = (any(p[2] == "body" for p in self.point) or bool(self.modal)
                           or any(c.actuator == "couple" for c in controllers))

    def hold(self, commands: Mapping) -> None:
        """The controllers' commands held from now on: {'torque': u, 'couple': u, ('point_moment', x): u}."""
        for k in commands:
            if isinstance(k, tuple) and k not in self.held_rows:
                rows, _, S1 = self.mesh.locate(k[1])
                self.held_rows[k] = (rows, S1)
        self.held = dict(commands)

    @staticmethod
    def _moment(F, rows, S1, Q, m) -> None:
        r1 = S1 @ Q[rows]
        F[rows] += (m / float(r1 @ r1)) * np.outer(S1, np.array([-r1[1], r1[0]]))

    def rows(self, t: float, Q: np.ndarray, theta: float | None) -> np.ndarray:
        """Row loads (rows, 2) at time t for the configuration Q (mean-axis angle theta)."""
        mesh = self.mesh
        F = np.zeros((mesh.n_rows, 2))
        A = _rot(theta) if (self.needs_axis and theta is not None) else None
        for rows, S, frame, fx, fy in self.point:
            f = np.array([fx(t), fy(t)])
            if frame == "body":
                f = A @ f
            F[rows] += np.outer(S, f)
        for c, prof in self.uniform:
            F[:, c] += mesh.w * (prof(t) / mesh.mass)
        for c, vec, prof in self.modal:
            F += np.outer(vec * prof(t), A[:, c])
        for rows, S1, prof in self.moments:
            m = prof(t)
            if m != 0.0:
                self._moment(F, rows, S1, Q, m)
        held = self.held
        for k, u in held.items():
            if isinstance(k, tuple) and u != 0.0:  # a point-moment actuator
                rows, S1 = self.held_rows[k]
                self._moment(F, rows, S1, Q, u)
        if held.get("couple"):  # end forces ∓u/L along the body y axis
            u, L = held["couple"], mesh.L
            Ab = _rot(theta)
            for x, sgn in ((-0.5 * L, -1.0), (0.5 * L, 1.0)):
                rows, S, _ = mesh.locate(x)
                F[rows] += np.outer(S, Ab @ np.array([0.0, sgn * u / L]))
        if self.torque or held.get("torque"):
            tau = sum(p(t) for p in self.torque) + held.get("torque", 0.0)
            if tau != 0.0:
                rc = mesh.centroid(Q)
                R = mesh.relative(Q, rc)
                # the consistent load of a rigid rotation's acceleration field (the bodies' spin included)
                J = float(np.trace(mesh.second_moment(Q, rc))) + sum(Jb * float(Q[r + 1] @ Q[r + 1])
                                                                     for r, _, Jb in mesh.body_rows)
                F += (tau / J) * (mesh.Mk @ (R @ _E.T))
        return F


class _AncfMeasurement:
    """What a controller measures on the ANCF beam (flexbeam.runtime.control.Measurement's sensors):
    the frame angle θ (the mean axis, unwrapped) and its rate, and the tangent angle at a station
    (the direction of the slope r'(x)) and its rate (r' × ṙ')/|r'|²."""

    def __init__(self, t, mesh: AncfMesh, Q, V, theta_ref):
        self.t, self._mesh, self._Q, self._V = float(t), mesh, Q, V
        rc, vc = mesh.centroid(Q), mesh.centroid(V)
        S = mesh.second_moment(Q, rc)
        dS = Q.T @ mesh.Ms @ V + V.T @ mesh.Ms @ Q - mesh.mass * (np.outer(rc, vc) + np.outer(vc, rc))
        x, y = S[0, 0] - S[1, 1], 2.0 * S[0, 1]
        dx, dy = dS[0, 0] - dS[1, 1], 2.0 * dS[0, 1]
        self.theta = mesh.mean_axis(Q, theta_ref, rc)
        self.theta_dot = 0.5 * (x * dy - y * dx) / (x * x + y * y)
        self.x, self.y = float(rc[0]), float(rc[1])
        self.vx, self.vy = float(vc[0]), float(vc[1])

    def _slope(self, x):
        rows, _, S1 = self._mesh.locate(float(x))
        return S1 @ self._Q[rows], S1 @ self._V[rows]

    def tangent(self, x) -> float:
        r1, _ = self._slope(x)
        a = math.atan2(r1[1], r1[0])
        return a + 2.0 * math.pi * round((self.theta - a) / (2.0 * math.pi))

    def tangent_rate(self, x) -> float:
        r1, v1 = self._slope(x)
        return float(r1[0] * v1[1] - r1[1] * v1[0]) / float(r1 @ r1)


class _AncfLoop:
    """The scene's [[controller]] tables closed on the ANCF beam: the same PD laws
    (flexbeam.runtime.control.PDController), sampled at the same instants t_k = k / sample_rate (RK4
    step boundaries), their commands held until t_{k+1} as loads of the same kind (a torque, a couple,
    a point moment at the same station). ``appendages``: a hub scene's appendage labels (the stations are then
    (appendage, x), flexbeam.references.ancf_bus)."""

    def __init__(self, scene, step: float, appendages=None):
        from flexbeam.runtime.control import PDController

        self.ctrls = [PDController(sp, appendages) for sp in scene.controllers]
        self.every = []
        for sp in scene.controllers:
            n = 1.0 / (sp.sample_rate * step)
            k = int(round(n))
            if k < 1 or abs(n - k) > 1e-6 * n:  # pragma: no cover - the step is chosen to fit (common_step)
                raise OptionError(f"controller {sp.label!r}: its sample period is not a whole number of RK4 steps")
            self.every.append(k)

    def sample(self, k_step: int, t: float, meas, loads, force: bool = False) -> None:
        due = [i for i, n in enumerate(self.every) if force or k_step % n == 0]
        if not due:
            return
        for i in due:
            self.ctrls[i].last = self.ctrls[i](t, meas)
        total: dict = {}
        for c in self.ctrls:
            for key, u in getattr(c, "last", {}).items():
                total[key] = total.get(key, 0.0) + float(u)
        loads.hold(total)


def common_step(scene, step: float) -> float:
    """The largest step <= ``step`` that divides dt_out and every controller's sample period."""
    periods = [1.0 / c.sample_rate for c in getattr(scene, "controllers", ())]
    if not periods:
        return step
    dt_out = float(scene.dt_out)
    m0 = int(round(dt_out / step))
    for m in range(m0, 50 * m0 + 1):
        h = dt_out / m
        if all(abs(T / h - round(T / h)) <= 1e-6 * (T / h) for T in periods):
            return h
    raise OptionError(f"the controllers' sample periods {periods} s and dt_out = {dt_out:g} s have no common "
                      f"RK4 step below {step:.3g} s: choose sample rates whose periods are multiples of a "
                      "fraction of dt_out")


# ============================================================================================
# the ANCF run
# ============================================================================================
@dataclass
class AncfResult:
    """Samples of one ANCF run (like :class:`flexbeam.runtime.simulate.Result`)."""

    scene: object
    elements: int
    step: float
    stability_limit: float
    t: np.ndarray
    points: dict
    centroid: np.ndarray
    theta: np.ndarray
    kinetic: np.ndarray
    strain: np.ndarray
    angular_momentum: np.ndarray
    work: np.ndarray
    angular_impulse: np.ndarray
    status: str = "success"
    message: str = ""
    nsteps: int = 0
    cpu_time: float = 0.0
    wall_time: float = 0.0
    setup_time: float = 0.0
    initial_info: dict = field(default_factory=dict)
    exudyn_version: str = ""
    Q: np.ndarray | None = field(default=None, repr=False)  #: nodal rows at the samples
    V: np.ndarray | None = field(default=None, repr=False)
    #: the scene's controllers closed on the ANCF beam: label -> their signals per sample instant
    #: (t, reference, measured, error, command; as flexbeam.runtime.control.PDController.history)
    control: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "success"

    @property
    def energy(self) -> np.ndarray:
        return self.kinetic + self.strain

    @property
    def name(self) -> str:
        return f"ANCF {self.elements} el"

    def columns(self) -> dict:
        """SPEC §6 columns first, then extra points and the balance columns."""
        cols = {"t": self.t}
        for nm in ("l", "m", "r"):
            cols["x" + nm] = self.points[nm][:, 0]
            cols["y" + nm] = self.points[nm][:, 1]
        cols["xc"], cols["yc"] = self.centroid[:, 0], self.centroid[:, 1]
        cols["theta"] = self.theta
        for nm, xy in self.points.items():
            if nm not in ("l", "m", "r"):
                cols["x" + nm] = xy[:, 0]
                cols["y" + nm] = xy[:, 1]
        cols["energy"] = self.energy
        cols["angmom"] = self.angular_momentum
        cols["kinetic"] = self.kinetic
        cols["strain"] = self.strain
        cols["work"] = self.work
        cols["ang_impulse"] = self.angular_impulse
        return cols

    def meta(self) -> dict:
        sc = self.scene
        return {
            "status": self.status,
            "message": self.message,
            "scene": getattr(sc, "name", str(sc)),
            "params": dict(getattr(sc, "params", {})),
            "model": self.name,
            "engine": f"Exudyn {self.exudyn_version}",
            "element": "ObjectANCFCable2D (eps = |r'|-1, K = r' x r''/|r'|^2, no damping, "
                       "no rotary inertia)",
            "elements": self.elements,
            "solver": "RK44 (explicit, fixed step)",
            "step": self.step,
            "stability_limit": self.stability_limit,
            "nsteps": self.nsteps,
            "cpu_time": self.cpu_time,
            "wall_time": self.wall_time,
            "setup_time": self.setup_time,
            "initial": self.initial_info,
            "t_reached": float(self.t[-1]) if len(self.t) else 0.0,
            "theta": "orientation of the mass-weighted best-fit line (mean axis), unwrapped",
            "centroid": "mass-weighted mean (consistent mass matrix)",
            "warnings": [],
        }


def _rk4_settings(exu, n_steps: int, step: float):
    """Exudyn's simulation settings of a fixed-step RK44 run with no output files."""
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.startTime = 0.0
    ti.endTime = n_steps * step
    ti.numberOfSteps = max(n_steps, 1)
    ti.automaticStepSize = False
    ti.verboseMode = 0
    ti.explicit.computeEndOfStepAccelerations = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = max(ti.endTime, 1.0)
    ss.show.statistics = False
    ss.show.computationTime = False
    ss.show.globalTimers = False
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    return ss


def _sample_outputs(scene, mesh: "AncfMesh", mbs, cables, Qs: np.ndarray, Vs: np.ndarray,
                    ref_flat: np.ndarray) -> dict:
    """Points, centroid, mean axis, energies (Exudyn's) and angular momentum of the samples."""
    n_ok, nr = len(Qs), mesh.n_rows
    names = [nm for nm, _ in scene.points]
    P = mesh.point_matrix([x for _, x in scene.points])
    pts = {nm: np.empty((n_ok, 2)) for nm in names}
    cen = np.empty((n_ok, 2))
    th = np.empty(n_ok)
    kin, strain, H = np.empty(n_ok), np.empty(n_ok), np.empty(n_ok)
    ref_th = float(scene.initial.theta)
    for i in range(n_ok):
        Q = Qs[i].reshape(nr, 2)
        V = Vs[i].reshape(nr, 2)
        xy = P @ Q
        for j, nm in enumerate(names):
            pts[nm][i] = xy[j]
        rc = mesh.centroid(Q)
        cen[i] = rc
        ref_th = th[i] = mesh.mean_axis(Q, ref_th, rc)
        kin[i], strain[i] = exudyn_energies(mbs, cables, Qs[i] - ref_flat, Vs[i])
        kin[i] += mesh.body_kinetic_energy(V)
        H[i] = mesh.angular_momentum(Q, V)
    return dict(points=pts, centroid=cen, theta=th, kinetic=kin, strain=strain,
                angular_momentum=H)


def simulate_ancf(scene, elements: int = DEFAULT_ELEMENTS, step: float | None = None, *,
                  safety: float = DEFAULT_SAFETY, t_end: float | None = None,
                  progress: Callable[[float, float], None] | None = None) -> AncfResult:
    """Run ``scene`` on N = ``elements`` Exudyn ANCF cable elements with RK4 (see the module
    docstring); returns an :class:`AncfResult` sampled at the scene's output times.

    step: the RK4 step [s] (default: ``safety`` × the stability limit, rounded so that
    ``scene.dt_out`` is a whole number of steps); a step above the stability limit is refused.
    """
    if isinstance(scene, str):
        from flexbeam.scenes import load_scene

        scene = load_scene(scene)
    if getattr(scene.beam, "modal_damping", ()):
        raise OptionError(f"scene {scene.name!r} has modal damping ratios (beam.modal_damping): they are defined on "
                          "the model's modes and have no form on the ANCF beam; cross-check with the Kelvin–Voigt "
                          "beam.damping = β instead")
    exu, ii = _exudyn()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    member = getattr(scene, "member", None)
    mesh = AncfMesh(scene.beam, elements, member)
    N, nr = mesh.N, mesh.n_rows
    dt_out = float(scene.dt_out)
    step, limit = resolve_step(scene.beam, N, dt_out, step, safety, member=member)
    step = common_step(scene, step)
    m_out = int(round(dt_out / step))
    t_final = float(scene.t_end if t_end is None else min(t_end, scene.t_end))
    ts = np.asarray(scene.output_times(), float)
    ts = ts[ts <= t_final * (1 + 1e-12)]
    n_samples = len(ts)
    n_steps = (n_samples - 1) * m_out

    Q0, V0, info = initial_rows(scene, mesh)
    loads = AncfLoads(scene, mesh)
    ref = mesh.straight_reference()
    q0 = Q0.reshape(N + 1, 4) - ref
    v0 = V0.reshape(N + 1, 4)

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes, cables = _add_cable(mbs, ii, mesh, ref, q0, v0)
    ref_flat = ref.reshape(-1)
    n_coord = 4 * (N + 1)
    # state shared by the user functions
    st = {"k": 0, "theta": float(scene.initial.theta), "theta_prev": float(scene.initial.theta),
          "F": np.zeros(n_coord), "work": 0.0, "imp": 0.0, "q_prev": q0.reshape(-1).copy(),
          "status": "success", "message": ""}
    sd = mbs.systemData
    obj = None
    loop = _AncfLoop(scene, step) if getattr(scene, "controllers", ()) else None
    if loop is not None:  # the first sample, at t = 0
        loop.sample(0, 0.0, _AncfMeasurement(0.0, mesh, Q0, V0, float(scene.initial.theta)), loads, force=True)
    if loads.active or mesh.body_rows:  # the loads' force vector and the lumped bodies' mass
        F0 = loads.rows(0.5 * step, Q0, float(scene.initial.theta)).reshape(-1) if loads.active else np.zeros(n_coord)
        st["F"] = F0
        Mb = np.zeros((n_coord, n_coord))
        for r, m, J in mesh.body_rows:  # row r = 2i (position of node i): coordinates 4i, 4i+1; slope 4i+2, 4i+3
            i = r // 2
            Mb[4 * i, 4 * i] = Mb[4 * i + 1, 4 * i + 1] = m
            Mb[4 * i + 2, 4 * i + 2] = Mb[4 * i + 3, 4 * i + 3] = J
        obj = mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=nodes, massMatrix=Mb, forceVector=F0))

    samples_q = np.full((n_samples, n_coord), np.nan)
    samples_v = np.full((n_samples, n_coord), np.nan)
    samples_w = np.zeros(n_samples)
    samples_i = np.zeros(n_samples)
    samples_q[0] = q0.reshape(-1)
    samples_v[0] = v0.reshape(-1)
    L = mesh.L
    last_prog = [time.monotonic()]

    def pre_step(mbs_, t):
        # the loads of the step [t_lo, t_lo + h], frozen at its midpoint: time t_lo + h/2 and
        # the predicted configuration Q + V h/2 (second order; a jump of a profile at a step
        # boundary acts on the correct side)
        t_lo = (round(t / step) - 1) * step
        q = sd.GetODE2Coordinates()
        v = sd.GetODE2Coordinates_t()
        Qm = (q + 0.5 * step * v + ref_flat).reshape(nr, 2)
        th = None
        if loads.needs_axis:  # extrapolate the unwrapping reference to mid-step
            ref_th = st["theta"] + 0.5 * (st["theta"] - st["theta_prev"])
            th = mesh.mean_axis(Qm, ref_th)
        F = loads.rows(t_lo + 0.5 * step, Qm, th).reshape(-1)
        st["F"] = F
        mbs_.SetObjectParameter(obj, "forceVector", F)
        return True

    def post_step(mbs_, t):  # also called once for the initial state (t = 0): skipped
        k = int(round(t / step))
        if k <= st["k"]:
            return True
        st["k"] = k
        q = sd.GetODE2Coordinates()
        if loads.active:  # the applied (frozen) loads: exact work, trapezoidal angular impulse
            F = st["F"]
            st["work"] += float(F @ (q - st["q_prev"]))
            Qa = (0.5 * (q + st["q_prev"]) + ref_flat).reshape(nr, 2)
            st["imp"] += mesh.moment_of(F.reshape(nr, 2), Qa, mesh.centroid(Qa)) * step
            st["q_prev"] = q
            if loads.needs_axis:
                Q = (q + ref_flat).reshape(nr, 2)
                st["theta_prev"], st["theta"] = st["theta"], mesh.mean_axis(Q, st["theta"])
        if loop is not None and k < n_steps:  # the controllers due at t_k = k h (held from t_k on)
            Q = (q + ref_flat).reshape(nr, 2)
            V = sd.GetODE2Coordinates_t().reshape(nr, 2)
            loop.sample(k, k * step, _AncfMeasurement(k * step, mesh, Q, V, st["theta"]), loads)
        if k % m_out == 0:
            j = k // m_out
            samples_q[j] = q
            samples_v[j] = sd.GetODE2Coordinates_t()
            samples_w[j] = st["work"]
            samples_i[j] = st["imp"]
            if not np.all(np.isfinite(q)):
                st["status"], st["message"] = "diverged", f"non-finite state at t = {t:.6g} s"
                return False
            Q = (q + ref_flat).reshape(nr, 2)
            rc = mesh.centroid(Q)
            th = mesh.mean_axis(Q, st["theta"], rc)
            if not loads.needs_axis:
                st["theta"] = th
            nrm = np.array([-math.sin(th), math.cos(th)])
            dmax = float(np.max(np.abs((Q[0::2] - rc) @ nrm)))
            if dmax > DIVERGED_DEFLECTION * L:
                st["status"] = "diverged"
                st["message"] = (f"the deflection reached {dmax:.3g} m at t = {t:.4g} s")
                return False
            if progress is not None and time.monotonic() - last_prog[0] > 0.2:
                progress(float(t), t_final)
                last_prog[0] = time.monotonic()
        return True

    def guarded(fn):
        # an exception inside an Exudyn user function (including Ctrl-C, which Python delivers
        # there) stops the run cleanly and is re-raised after SolveDynamic returns
        def wrapper(mbs_, t):
            try:
                return fn(mbs_, t)
            except BaseException as exc:  # noqa: BLE001 - re-raised below
                st["exc"] = exc
                return False
        return wrapper

    if loads.active:
        mbs.SetPreStepUserFunction(guarded(pre_step))
    mbs.SetPostStepUserFunction(guarded(post_step))
    mbs.Assemble()
    ltg = [list(sd.GetNodeLTGODE2(nd)) for nd in nodes]
    if ltg != [list(range(4 * i, 4 * i + 4)) for i in range(N + 1)]:  # pragma: no cover
        raise SolverError("unexpected Exudyn coordinate layout of the ANCF nodes")

    ss = _rk4_settings(exu, n_steps, step)
    setup = time.perf_counter() - wall0
    status, message = "success", f"reached t = {ts[-1]:g} s"
    if n_steps > 0:
        try:
            ok = exu.SolveDynamic(mbs, ss, solverType=exu.DynamicSolverType.RK44)
        except Exception as exc:  # noqa: BLE001 - Exudyn's ModelError and friends
            ok, message = False, f"Exudyn failed: {exc}"
            status = "failed"
        exc = st.get("exc")
        if isinstance(exc, KeyboardInterrupt):
            raise exc
        if exc is not None:
            raise SolverError(f"the ANCF run failed at t = {st['k'] * step:.6g} s: "
                              f"{type(exc).__name__}: {exc}") from exc
        if st["status"] != "success":
            status, message = st["status"], st["message"]
        elif not ok and status == "success":
            status, message = "failed", f"Exudyn SolveDynamic failed at t = {st['k'] * step:.6g} s"
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if progress is not None:
        progress(t_final if status == "success" else st["k"] * step, t_final)

    n_done = min(st["k"] // m_out + 1, n_samples)
    ts = ts[:n_done]
    Qs = samples_q[:n_done] + ref_flat
    Vs = samples_v[:n_done]
    keep = np.all(np.isfinite(Qs), axis=1) & np.all(np.isfinite(Vs), axis=1)
    n_ok = int(np.argmin(keep)) if not keep.all() else len(keep)
    ts, Qs, Vs = ts[:n_ok], Qs[:n_ok], Vs[:n_ok]
    out = _sample_outputs(scene, mesh, mbs, cables, Qs, Vs, ref_flat)
    return AncfResult(
        scene=scene, elements=N, step=step, stability_limit=limit, t=ts, **out,
        work=samples_w[:n_ok], angular_impulse=samples_i[:n_ok], status=status,
        message=message, nsteps=int(st["k"]), cpu_time=cpu, wall_time=wall, setup_time=setup,
        initial_info=info, exudyn_version=exudyn_version() or "", Q=Qs, V=Vs,
        control={} if loop is None else {sp.label or f"controller[{i + 1}]": {k: np.array(v) for k, v in c.history.items()}
                                         for i, (sp, c) in enumerate(zip(scene.controllers, loop.ctrls))})


