"""Cross-check a scene against a geometrically exact beam: an Exudyn ANCF adapter.

The question a user of a reduced (assumed-modes) model asks before trusting it is *how far is it
from the real, geometrically nonlinear beam on my maneuver?*  This module answers it with an
established engine, `Exudyn <https://github.com/jgerstmayr/EXUDYN>`_ (optional dependency:
``pip install 'flexbeam[crosscheck]'``): the scene is rebuilt as a free-free chain of 2D ANCF
cable elements (``ObjectANCFCable2D``: axial strain ε = |r'| − 1 with stiffness EF, material
curvature K = r' × r'' / |r'|² with stiffness EI, no damping, no rotary inertia of the section),
integrated by Exudyn's explicit RK4 (``RK44``) with a fixed step just under its stability limit,
and compared with a model run (:func:`flexbeam.simulate`).

What is "the same scene" on the ANCF side
-----------------------------------------
* **Initial state.**  The modal perturbations of ``scene.initial`` become nodal positions and
  slopes of the *inextensible* shape: axial u1 = ψq + w_c with the foreshortening
  w_c(x) = −½∫₀ˣ w2'² dξ (counted from the centre, so that the shape is not pushed to one
  side), transverse u2 = φη; slopes (1 + u1', u2').  The discrete beam is then translated and
  rotated so that its mass centroid is exactly (x, y) and its mean axis exactly θ of the scene.
  The velocity is the rigid-body field v = (vx, vy) + ω E (r − r_c) (slopes: ω E r').
* **Loads.**  A point force at the material point x acts at that point of the centreline
  (consistent nodal forces from the cubic shape functions).  ``frame = "inertial"``: dead;
  ``frame = "body"``: its components are taken along the axes of the *mean-axis frame* of the
  current deformed beam (the counterpart of the model's floating frame).  Couples are two such
  body forces ±M/L at the ends, exactly as in the model (their moment is M × chord/L on both
  sides; see docs/crosscheck.md).  Generalized loads: ``theta`` (a torque) is the distributed
  field f = τ γF E (r − r_c)/J_c, whose virtual work is τ δθ for every rigid rotation and zero
  for translations; ``x``, ``y`` are mass-proportional (a uniform acceleration); ``q<k>`` and
  ``eta<k>`` are distributed loads γF ψ_k, γF φ_k along the mean-axis frame (the virtual work of
  a mass-normalised mode coordinate).
* **Output.**  The SPEC §6 columns from the deformed ANCF beam: points by cubic interpolation at
  their material coordinate, the centroid as the mass-weighted mean (consistent mass), ``theta``
  as the orientation of the mass-weighted best-fit line (the principal axis of the mass
  distribution, unwrapped continuously).  Energy (kinetic with the consistent mass matrix plus
  strain energy with Exudyn's own Gauss rules), angular momentum about the centroid (exact for
  the cubic interpolation), the work of the loads and their angular impulse about the centroid
  (accumulated at every step).

The report (:meth:`Crosscheck.report`) gives, for each tracked point, the maximum and RMS
distance between the model and the ANCF beam -- in position and in deflection relative to each
run's own mean axis --, the energy and angular-momentum balance of both runs, their wall and CPU
times, and the convergence of the ANCF side: the mesh and step used and the change when both are
refined once.  See ``docs/crosscheck.md``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from flexbeam.errors import OptionError, SolverError
from flexbeam.modes import Beam, axial_modes, bending_modes

__all__ = [
    "EXUDYN_TESTED",
    "exudyn_available",
    "exudyn_version",
    "AncfMesh",
    "AncfResult",
    "simulate_ancf",
    "default_step",
    "resolve_step",
    "compare_runs",
    "Crosscheck",
    "crosscheck",
    "write_crosscheck",
    "TRACKED",
]

#: The Exudyn version this adapter was written and validated with (pyproject's extra pins it).
EXUDYN_TESTED = "1.13.6"
#: Stability bound of the classical RK4 on the imaginary axis: |h ω| < 2√2.
RK4_LIMIT = 2.0 * math.sqrt(2.0)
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
        raise OptionError(f"the crosscheck needs Exudyn, which is not installed ({exc}): "
                          f"{_INSTALL_HINT}") from None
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

    def __init__(self, beam: Beam, elements: int):
        if isinstance(elements, bool) or not isinstance(elements, (int, np.integer)) \
                or not 2 <= int(elements) <= 4096:
            raise OptionError(f"elements = {elements!r} is not allowed: it must be an integer "
                              "from 2 to 4096")
        self.beam = beam
        self.N = N = int(elements)
        self.L = L = beam.length
        self.h = h = L / N
        self.s = -0.5 * L + h * np.arange(N + 1)
        self.s[-1] = 0.5 * L
        self.rho = beam.mass / L  # γF [kg/m]
        self.n_rows = nr = 2 * (N + 1)
        self.t = np.zeros(nr)
        self.t[0::2] = 1.0
        self.elem_rows = 2 * np.arange(N)[:, None] + np.arange(4)[None, :]  # (N, 4)
        xg, wg = _gauss(4, h)  # exact for the cubic × cubic mass integrand
        S = _hermite(xg, h)
        me = self.rho * (S.T * wg) @ S
        Ms = np.zeros((nr, nr))
        for e in range(N):
            r = self.elem_rows[e]
            Ms[np.ix_(r, r)] += me
        self.Ms = Ms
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
        return 0.5 * float(np.sum(V * (self.Ms @ V)))

    def strain_energy(self, Q: np.ndarray) -> float:
        Qe = Q[self.elem_rows]  # (N, 4, 2)
        r1 = np.einsum("gk,ekc->egc", self._D1a, Qe)
        eps = np.sqrt(np.sum(r1 * r1, axis=-1)) - 1.0
        Ua = 0.5 * self.beam.EA * float(np.sum(eps**2 * self._wa))
        r1 = np.einsum("gk,ekc->egc", self._D1b, Qe)
        r2 = np.einsum("gk,ekc->egc", self._D2b, Qe)
        K = (r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0]) / np.sum(r1 * r1, axis=-1)
        Ub = 0.5 * self.beam.EI * float(np.sum(K**2 * self._wb))
        return Ua + Ub

    def angular_momentum(self, Q: np.ndarray, V: np.ndarray) -> float:
        """∫γF (r − r_c) × v dx about the centroid."""
        MV = self.Ms @ V
        H0 = float(Q[:, 0] @ MV[:, 1] - Q[:, 1] @ MV[:, 0])
        rc, vc = self.centroid(Q), self.centroid(V)
        return H0 - self.mass * float(rc[0] * vc[1] - rc[1] * vc[0])

    def moment_of(self, F: np.ndarray, Q: np.ndarray, rc: np.ndarray) -> float:
        """Moment about rc of row loads F: their virtual work on a unit rigid rotation."""
        R = self.relative(Q, rc)
        return float(np.sum(R[:, 0] * F[:, 1] - R[:, 1] * F[:, 0]))

    # -- linear frequencies of the straight beam ---------------------------------------------
    def max_frequency(self) -> float:
        """Highest natural frequency of the straight discrete beam [rad/s] (axial and bending)."""
        from scipy.linalg import eigh

        ka = np.zeros_like(self.Ms)
        kb = np.zeros_like(self.Ms)
        xg, wg = _gauss(4, self.h)
        D1 = _hermite(xg, self.h, 1)
        D2 = _hermite(xg, self.h, 2)
        kae = self.beam.EA * (D1.T * wg) @ D1
        kbe = self.beam.EI * (D2.T * wg) @ D2
        for e in range(self.N):
            r = self.elem_rows[e]
            ka[np.ix_(r, r)] += kae
            kb[np.ix_(r, r)] += kbe
        wa = eigh(ka, self.Ms, eigvals_only=True, subset_by_index=[self.n_rows - 1,
                                                                  self.n_rows - 1])
        wb = eigh(kb, self.Ms, eigvals_only=True, subset_by_index=[self.n_rows - 1,
                                                                  self.n_rows - 1])
        return float(math.sqrt(max(wa[-1], wb[-1], 0.0)))


def default_step(beam: Beam, elements: int, dt_out: float, safety: float = DEFAULT_SAFETY
                 ) -> tuple[float, float]:
    """(step, RK4 stability limit): ``safety`` × 2√2/ω_max, shortened so that dt_out is a whole
    number of steps (breakpoints on the output grid then fall on step boundaries)."""
    return resolve_step(beam, elements, dt_out, None, safety)


def resolve_step(beam: Beam, elements: int, dt_out: float, step: float | None = None,
                 safety: float = DEFAULT_SAFETY) -> tuple[float, float]:
    """(step, stability limit) of an ANCF run: the default (see :func:`default_step`) or a
    checked user step (positive, below the RK4 stability limit, a whole fraction of dt_out)."""
    if isinstance(safety, bool) or not isinstance(safety, (int, float)) \
            or not 0.0 < safety <= 1.0:
        raise OptionError(f"safety = {safety!r} is not allowed: it must be in (0, 1]")
    limit = RK4_LIMIT / AncfMesh(beam, elements).max_frequency()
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
    L = beam.length
    nb = max([m for m, _ in ic.bending], default=0)
    na = max([m for m, _ in ic.axial], default=0)
    w2 = np.zeros_like(s)
    w2p = np.zeros_like(s)
    w1 = np.zeros_like(s)
    w1p = np.zeros_like(s)
    eta = np.zeros(nb)
    if nb:
        tip = bending_modes(beam, nb, [0.5 * L])[0]
        for mode, d in ic.bending:
            eta[mode - 1] = d / tip[mode - 1]
        w2 = bending_modes(beam, nb, s) @ eta
        w2p = bending_modes(beam, nb, s, deriv=1) @ eta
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
            d = bending_modes(beam, nb, np.clip(s[e] + xg, -0.5 * L, 0.5 * L), deriv=1) @ eta
            seg[e] = -0.5 * float(np.sum(wg * d * d))
        cum = np.concatenate([[0.0], np.cumsum(seg)])  # from the left end
        e0 = min(int(math.floor(-s[0] / mesh.h)), mesh.N - 1)  # element holding x = 0
        c0 = cum[e0]
        if -s[e0] > 1e-12 * L:  # centre inside the element: integrate from s[e0] to 0
            xg0, wg0 = _gauss(8, -s[e0])
            d = bending_modes(beam, nb, s[e0] + xg0, deriv=1) @ eta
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
        self.active = bool(self.point or self.uniform or self.torque or self.modal)
        self.needs_axis = any(p[2] == "body" for p in self.point) or bool(self.modal)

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
        if self.torque:
            tau = sum(p(t) for p in self.torque)
            if tau != 0.0:
                rc = mesh.centroid(Q)
                R = mesh.relative(Q, rc)
                J = float(np.trace(mesh.second_moment(Q, rc)))
                F += (tau / J) * (mesh.Ms @ (R @ _E.T))
        return F


# ============================================================================================
# the ANCF run
# ============================================================================================
@dataclass
class AncfResult:
    """Samples of one ANCF run (like :class:`flexbeam.simulate.Result`)."""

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
    exu, ii = _exudyn()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    mesh = AncfMesh(scene.beam, elements)
    N, nr = mesh.N, mesh.n_rows
    dt_out = float(scene.dt_out)
    step, limit = resolve_step(scene.beam, N, dt_out, step, safety)
    m_out = int(round(dt_out / step))
    t_final = float(scene.t_end if t_end is None else min(t_end, scene.t_end))
    ts = np.asarray(scene.output_times(), float)
    ts = ts[ts <= t_final * (1 + 1e-12)]
    n_samples = len(ts)
    n_steps = (n_samples - 1) * m_out

    Q0, V0, info = initial_rows(scene, mesh)
    loads = AncfLoads(scene, mesh)
    ref = np.empty((N + 1, 4))
    ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 3] = mesh.s, 0.0, 1.0, 0.0
    q0 = Q0.reshape(N + 1, 4) - ref
    v0 = V0.reshape(N + 1, 4)

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes = [mbs.AddNode(ii.NodePoint2DSlope1(referenceCoordinates=list(ref[i]),
                                              initialCoordinates=list(q0[i]),
                                              initialVelocities=list(v0[i])))
             for i in range(N + 1)]
    for e in range(N):
        mbs.AddObject(ii.ObjectANCFCable2D(length=mesh.h, massPerLength=mesh.rho,
                                           bendingStiffness=scene.beam.EI,
                                           axialStiffness=scene.beam.EA,
                                           nodeNumbers=[nodes[e], nodes[e + 1]]))
    ref_flat = ref.reshape(-1)
    n_coord = 4 * (N + 1)
    # state shared by the user functions
    st = {"k": 0, "theta": float(scene.initial.theta), "theta_prev": float(scene.initial.theta),
          "F": np.zeros(n_coord), "work": 0.0, "imp": 0.0, "q_prev": q0.reshape(-1).copy(),
          "status": "success", "message": ""}
    sd = mbs.systemData
    obj = None
    if loads.active:
        F0 = loads.rows(0.5 * step, Q0, float(scene.initial.theta)).reshape(-1)
        st["F"] = F0
        obj = mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=nodes,
                                                 massMatrix=np.zeros((n_coord, n_coord)),
                                                 forceVector=F0))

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
        kin[i] = mesh.kinetic_energy(V)
        strain[i] = mesh.strain_energy(Q)
        H[i] = mesh.angular_momentum(Q, V)
    return AncfResult(
        scene=scene, elements=N, step=step, stability_limit=limit, t=ts, points=pts,
        centroid=cen, theta=th, kinetic=kin, strain=strain, angular_momentum=H,
        work=samples_w[:n_ok], angular_impulse=samples_i[:n_ok], status=status,
        message=message, nsteps=int(st["k"]), cpu_time=cpu, wall_time=wall, setup_time=setup,
        initial_info=info, exudyn_version=exudyn_version() or "", Q=Qs, V=Vs)


# ============================================================================================
# the model side: a finer internal grid for the balance of work and angular impulse
# ============================================================================================
#: The model's work and angular impulse are summed on an internal grid of at most this step [s].
BALANCE_STEP = 0.01


def _model_loads(scene, model):
    """[(kind, ...)] of the scene's loads for the model's balance (see _model_balance)."""
    gen = [(model.dof_index(g.dof), g.profile) for g in scene.generalized]
    return list(scene.point_forces), gen


def _model_balance(result, scene) -> tuple[np.ndarray, np.ndarray]:
    """(work, angular impulse) of the loads along a model run, cumulative at its samples.

    Work: Σ f(t_mid)·Δr_j at the load points (exact for piecewise-constant dead forces; a body
    force turns with the frame angle at mid-interval) plus Σ g(t_mid) Δν for generalized loads.
    Angular impulse: Σ F_θ,ext(t_mid, ν_mid) Δt, the generalized θ-force of all loads -- the
    rate of the model's angular momentum about the centroid.  Both sums are second order in
    the sample step; they are Richardson-extrapolated from the samples and every other sample
    (fourth order) at the even samples (the output times: see run_model).
    """
    mdl = result.model
    t, nu = result.t, result.nu
    n = len(t)
    W, I = np.zeros(n), np.zeros(n)
    pfs, gen = _model_loads(scene, mdl)
    if n < 2 or (not pfs and not gen):
        return W, I
    P = mdl.points([p.x for p in pfs]) if pfs else None
    R = np.array([mdl.point_positions(nu[i], P) for i in range(n)]) if pfs else None

    def increment(i: int, j: int) -> tuple[float, float]:
        tm = 0.5 * (t[i] + t[j])
        num = 0.5 * (nu[i] + nu[j])
        dW = 0.0
        Fth = 0.0
        if pfs:
            fb = np.zeros((len(pfs), 2))
            fi = np.zeros((len(pfs), 2))
            for k, p in enumerate(pfs):
                v = (p.fx(tm), p.fy(tm))
                if p.frame == "body":
                    fb[k] = v
                else:
                    fi[k] = v
            f_in = fb @ _rot(float(num[2])).T + fi
            dW += float(np.sum(f_in * (R[j] - R[i])))
            Fth += float(mdl.load_projection(num, P, fb, fi)[2])
        for k, prof in gen:
            g = prof(tm)
            dW += g * float(nu[j, k] - nu[i, k])
            if k == 2:
                Fth += g
        return dW, Fth * (t[j] - t[i])

    for i in range(n - 1):
        dW, dI = increment(i, i + 1)
        W[i + 1] = W[i] + dW
        I[i + 1] = I[i] + dI
    Wc, Ic = 0.0, 0.0
    for i in range(0, n - 2, 2):
        dW, dI = increment(i, i + 2)
        Wc += dW
        Ic += dI
        j = i + 2
        W[j], I[j] = W[j] + (W[j] - Wc) / 3.0, I[j] + (I[j] - Ic) / 3.0
    return W, I


class _ModelRun:
    """A model Result (subsampled to the scene's output times) with the balance columns."""

    def __init__(self, result, scene, idx, work, impulse):
        self.full = result
        self.result = dataclasses.replace(
            result, scene=scene, t=result.t[idx], nu=result.nu[idx], nud=result.nud[idx],
            points={k: v[idx] for k, v in result.points.items()}, energy=result.energy[idx],
            angular_momentum=result.angular_momentum[idx])
        self.work = work[idx]
        self.angular_impulse = impulse[idx]

    ok = property(lambda self: True)  # written under its fixed name even when it diverged
    status = property(lambda self: self.result.status)
    message = property(lambda self: self.result.message)
    t = property(lambda self: self.result.t)
    energy = property(lambda self: self.result.energy)
    angular_momentum = property(lambda self: self.result.angular_momentum)
    cpu_time = property(lambda self: self.result.cpu_time)
    wall_time = property(lambda self: self.result.wall_time)

    @property
    def name(self) -> str:
        return str(self.result.model.name)

    def columns(self) -> dict:
        cols = dict(self.result.columns())
        cols["work"] = self.work
        cols["ang_impulse"] = self.angular_impulse
        return cols

    def meta(self) -> dict:
        meta = self.result.meta()
        meta["written_by"] = "flexbeam crosscheck (model.csv is written under this name even " \
                             "when the run did not succeed: see status)"
        return meta


def run_model(scene, model="F", *, n_axial=None, n_bending=None, effects=None, method=None,
              rtol=None, atol=None, progress=None) -> _ModelRun:
    """The model side of the crosscheck: :func:`flexbeam.simulate` sampled at the scene's output
    times, plus the work and angular impulse of its loads (from an internal grid of at most
    :data:`BALANCE_STEP` when the scene has loads)."""
    from flexbeam.simulate import simulate

    has_loads = bool(scene.point_forces or scene.generalized)
    k = 2 * max(1, math.ceil(scene.dt_out / (2 * BALANCE_STEP) - 1e-9)) if has_loads else 1
    fine = dataclasses.replace(scene, dt_out=scene.dt_out / k) if k > 1 else scene
    res = simulate(fine, model, n_axial=n_axial, n_bending=n_bending, effects=effects,
                   method=method, rtol=rtol, atol=atol, progress=progress)
    W, I = _model_balance(res, scene)
    ts = np.asarray(scene.output_times(), float)
    idx = np.arange(0, len(res.t), k)
    idx = idx[: min(len(idx), len(ts))]
    if len(idx) and not np.allclose(res.t[idx], ts[: len(idx)], rtol=0, atol=1e-9 * scene.t_end):
        raise SolverError("internal: the model samples do not fall on the output times")
    return _ModelRun(res, scene, idx, W, I)


# ============================================================================================
# comparison
# ============================================================================================
def _deflection(xy: np.ndarray, c: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Transverse coordinate of a point relative to a run's own mean axis (centroid, theta)."""
    return -np.sin(theta) * (xy[:, 0] - c[:, 0]) + np.cos(theta) * (xy[:, 1] - c[:, 1])


def _stats(d: np.ndarray, t: np.ndarray) -> dict:
    if d.size == 0:
        return {"max": math.nan, "rms": math.nan, "t_max": math.nan, "final": math.nan}
    i = int(np.nanargmax(d)) if np.any(np.isfinite(d)) else 0
    return {"max": float(d[i]), "rms": float(np.sqrt(np.mean(d**2))), "t_max": float(t[i]),
            "final": float(d[-1])}


def compare_runs(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray],
                 points=TRACKED) -> dict:
    """Distances between two runs' columns (dicts with t, x<p>, y<p>, xc, yc, theta).

    Per point p: ``position`` -- |r_a − r_b|; ``deflection`` -- the difference of the transverse
    coordinates relative to each run's own mean axis (centroid and theta); each as max, RMS,
    time of the max, final value, over the common samples.  ``theta``: |θ_a − θ_b|.
    """
    n = min(len(a["t"]), len(b["t"]))
    t = np.asarray(a["t"][:n], float)
    if n and not np.allclose(t, b["t"][:n], rtol=0, atol=1e-9 * max(1.0, float(t[-1]))):
        raise OptionError("the two runs are not sampled at the same times")
    ca = np.column_stack([a["xc"][:n], a["yc"][:n]])
    cb = np.column_stack([b["xc"][:n], b["yc"][:n]])
    tha, thb = np.asarray(a["theta"][:n]), np.asarray(b["theta"][:n])
    out: dict[str, Any] = {"samples": n, "t_end": float(t[-1]) if n else 0.0, "points": {}}
    for p in points:
        ra = np.column_stack([a["x" + p][:n], a["y" + p][:n]])
        rb = np.column_stack([b["x" + p][:n], b["y" + p][:n]])
        entry = {"position": _stats(np.hypot(*(ra - rb).T), t)}
        if p != "c":
            dd = np.abs(_deflection(ra, ca, tha) - _deflection(rb, cb, thb))
            entry["deflection"] = _stats(dd, t)
        out["points"][p] = entry
    out["theta"] = _stats(np.abs(tha - thb), t)
    return out


def balance(run) -> dict:
    """Energy and angular-momentum balance of a run with ``t, energy, angular_momentum, work,
    angular_impulse``: residuals E − E0 − W and H − H0 − ∫M dt (max absolute and relative to
    the scale of the quantity)."""
    E, H = np.asarray(run.energy, float), np.asarray(run.angular_momentum, float)
    W, I = np.asarray(run.work, float), np.asarray(run.angular_impulse, float)
    out = {}
    for key, X, Y in (("energy", E, W), ("angmom", H, I)):
        if X.size == 0:
            out[key] = {"initial": math.nan, "final": math.nan, "max_residual": math.nan,
                        "relative": math.nan, "input": math.nan}
            continue
        res = X - X[0] - Y
        scale = max(float(np.max(np.abs(X))), float(np.max(np.abs(Y))), 1e-300)
        out[key] = {"initial": float(X[0]), "final": float(X[-1]), "input": float(Y[-1]),
                    "max_residual": float(np.max(np.abs(res))),
                    "relative": float(np.max(np.abs(res)) / scale)}
    return out


# ============================================================================================
# the crosscheck
# ============================================================================================
@dataclass
class Crosscheck:
    """Both runs, the refined reference and the comparison (see :func:`crosscheck`)."""

    scene: object
    model: _ModelRun
    ancf: AncfResult
    refined: AncfResult | None
    distance: dict
    convergence: dict | None
    balances: dict
    points: tuple

    def report(self) -> str:
        """The report as Markdown."""
        return _report(self)

    def plot(self, path) -> Path:
        """The overlay figure (PNG)."""
        return _plot(self, Path(path))


def _refined_step(scene, elements: int, step: float, safety: float) -> float:
    ref_default, _ = default_step(scene.beam, 2 * elements, scene.dt_out, safety)
    target = min(0.5 * step, ref_default)
    m = max(1, math.ceil(scene.dt_out / target - 1e-9))
    return scene.dt_out / m


def crosscheck(scene, model="F", *, n_axial=None, n_bending=None, effects=None, method=None,
               rtol=None, atol=None, elements: int | None = None, step: float | None = None,
               refine: bool = True, safety: float = DEFAULT_SAFETY,
               progress: Callable[[str, float, float], None] | None = None) -> Crosscheck:
    """Run ``scene`` with the model and with the Exudyn ANCF beam and compare them.

    model, n_axial, n_bending, effects, method, rtol, atol: as for :func:`flexbeam.simulate`;
    elements (default 32), step (default: just under the RK4 stability limit): the ANCF
    reference; refine: also run 2×elements with at most half the step, and report the change
    (the accuracy of the reference).  progress: callable(stage, t, t_end) with stage 'model',
    'ancf' or 'refined'.
    """
    if isinstance(scene, str):
        from flexbeam.scenes import load_scene

        scene = load_scene(scene)
    _exudyn()  # fail before the model run when Exudyn is missing
    elements = DEFAULT_ELEMENTS if elements is None else elements
    resolve_step(scene.beam, elements, scene.dt_out, step, safety)  # bad options: fail early

    def stage(name):
        return None if progress is None else (lambda t, te: progress(name, t, te))

    mrun = run_model(scene, model, n_axial=n_axial, n_bending=n_bending, effects=effects,
                     method=method, rtol=rtol, atol=atol, progress=stage("model"))
    ancf = simulate_ancf(scene, elements, step, safety=safety, progress=stage("ancf"))
    refined = None
    if refine:
        h2 = _refined_step(scene, elements, ancf.step, safety)
        refined = simulate_ancf(scene, 2 * elements, h2, safety=safety,
                                progress=stage("refined"))
    points = tuple(TRACKED) + tuple(nm for nm, _ in scene.points if nm not in TRACKED)
    distance = compare_runs(mrun.columns(), ancf.columns(), points)
    conv = compare_runs(ancf.columns(), refined.columns(), points) if refined else None
    bal = {"model": balance(mrun), "ancf": balance(ancf)}
    if refined is not None:
        bal["refined"] = balance(refined)
    return Crosscheck(scene, mrun, ancf, refined, distance, conv, bal, points)


# ============================================================================================
# report
# ============================================================================================
def _g(x: float, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def _model_desc(run: _ModelRun) -> tuple[str, str]:
    r = run.result
    m = r.model
    eff = ", ".join(e for e in ("axial", "inertial", "centrifugal", "coriolis",
                                "foreshortening", "rotary") if e in m.effects) or "none"
    return (f"model {m.name} (effects {eff}; n_axial = {m.n_axial}, n_bending = {m.n_bending})",
            f"{r.method}, rtol = {r.rtol:g}, atol = {r.atol:g}")


def _ancf_desc(a: AncfResult) -> tuple[str, str]:
    return (f"{a.elements} ANCF cable elements (element length {a.scene.beam.length / a.elements:.4g} m)",
            f"RK44, h = {a.step:.4g} s ({a.step / a.stability_limit:.2f} × the stability limit "
            f"{a.stability_limit:.4g} s), {a.nsteps} steps")


def _resolution(cc: Crosscheck, p: str, what: str = "position") -> float:
    if cc.convergence is None:
        return math.nan
    return cc.convergence["points"][p][what]["max"]


def _mean_wc(run: _ModelRun) -> float | None:
    """max |∫γ w_c dV| / M_b = max |½ ηᵀ Cmean η| / M_b along a run with foreshortening."""
    r = run.result
    m = r.model
    if "foreshortening" not in m.effects or m.n_bending == 0 or len(r.t) == 0:
        return None
    eta = r.nu[:, 3 + m.n_axial:]
    C = np.asarray(m.integrals.Cmean, float)
    vals = 0.5 * np.einsum("ti,ij,tj->t", eta, C, eta) / float(m.integrals.Mb)
    vals = vals[np.isfinite(vals)]
    return float(np.max(np.abs(vals))) if vals.size else None


def _report(cc: Crosscheck) -> str:
    sc, mr, an, rf = cc.scene, cc.model, cc.ancf, cc.refined
    mname = mr.name
    lines: list[str] = []
    add = lines.append
    add(f"# Cross-check of scene `{sc.name}`: model {mname} vs a geometrically exact beam "
        f"(Exudyn ANCF)")
    add("")
    add(sc.describe().replace("\n", "  \n"))
    add("")
    params = dict(getattr(sc, "params", {}))
    if params and "source" not in params:  # a built-in: show what differs from its defaults
        try:
            from flexbeam.scenes import builtin_defaults

            defaults = builtin_defaults(sc.name)
        except Exception:  # noqa: BLE001 - a scene built by hand
            defaults = {}
        changed = {k: v for k, v in params.items() if defaults.get(k) != v}
        add("Parameters: " + (", ".join(f"`{k} = {v:g}`" if isinstance(v, float) else
                                        f"`{k} = {v}`" for k, v in changed.items())
                              or "the defaults") + ".")
        add("")
    elif params:
        add(f"Scene file: `{params['source']}`.")
        add("")
    add("## Runs")
    add("")
    mdesc, mint = _model_desc(mr)
    adesc, aint = _ancf_desc(an)
    head = ["", f"model {mname}", "ANCF reference"]
    rows = [["what", mdesc, adesc], ["integrator", mint, aint],
            ["status", f"{mr.status}: {mr.message}", f"{an.status}: {an.message}"],
            ["samples", str(len(mr.t)), str(len(an.t))],
            ["wall time [s]", _g(mr.wall_time), _g(an.wall_time)],
            ["CPU time [s]", _g(mr.cpu_time), _g(an.cpu_time)]]
    if rf is not None:
        head.append("ANCF refined")
        rdesc, rint = _ancf_desc(rf)
        for row, v in zip(rows, [rdesc, rint, f"{rf.status}: {rf.message}", str(len(rf.t)),
                                 _g(rf.wall_time), _g(rf.cpu_time)]):
            row.append(v)
    add("| " + " | ".join(head) + " |")
    add("|" + "---|" * len(head))
    for row in rows:
        add("| " + " | ".join(row) + " |")
    add("")
    if mr.status != "success":
        add(f"**The model run did not succeed ({mr.status}: {mr.message}).** The distances "
            f"below cover its samples up to t = {mr.t[-1] if len(mr.t) else 0:g} s.")
        add("")
    if an.status != "success":
        add(f"**The ANCF reference did not succeed ({an.status}: {an.message}): the comparison "
            "is not trustworthy.**")
        add("")
    d = cc.distance
    add(f"## Distance model {mname} − ANCF")
    add("")
    add(f"Over {d['samples']} common samples, t = 0 … {d['t_end']:g} s.  *Position*: "
        "|r_model − r_ANCF|.  *Deflection*: difference of the transverse coordinate of the point "
        "relative to each run's own mean axis (centroid and theta).  *Reference accuracy*: the "
        "largest change of the ANCF solution when mesh and step are refined once.")
    add("")
    add("| point | max position [m] | RMS position [m] | at t [s] | final [m] | max deflection [m] "
        "| RMS deflection [m] | reference accuracy [m] |")
    add("|---|---|---|---|---|---|---|---|")
    worst = (None, -1.0)
    for p in cc.points:
        e = d["points"][p]
        pos = e["position"]
        de = e.get("deflection")
        res = _resolution(cc, p)
        label = _POINT_LABEL.get(p, f"point {p}")
        add(f"| {label} | {_g(pos['max'])} | {_g(pos['rms'])} | {_g(pos['t_max'], 4)} | "
            f"{_g(pos['final'])} | {_g(de['max']) if de else '–'} | "
            f"{_g(de['rms']) if de else '–'} | {_g(res)} |")
        if p != "c" and math.isfinite(pos["max"]) and pos["max"] > worst[1]:
            worst = (p, pos["max"])
    th = d["theta"]
    add(f"| theta [rad] | {_g(th['max'])} | {_g(th['rms'])} | {_g(th['t_max'], 4)} | "
        f"{_g(th['final'])} | | | "
        f"{_g(cc.convergence['theta']['max']) if cc.convergence else '–'} |")
    add("")
    if worst[0] is not None:
        p, dist = worst
        res = _resolution(cc, p)
        label = _POINT_LABEL.get(p, f"point {p}")
        if math.isfinite(res):
            if dist > 10.0 * res:
                add(f"The largest distance, {dist:.3g} m at the {label}, is {dist / max(res, 1e-300):.2g} "
                    f"times the accuracy of the reference ({res:.2g} m): it is the model's error "
                    "on this maneuver, not the reference's.")
            else:
                add(f"The largest distance, {dist:.3g} m at the {label}, is not well above the "
                    f"accuracy of the reference ({res:.2g} m): refine the reference "
                    f"(`--elements {2 * an.elements}`) before reading it as the model's error.")
        else:
            add(f"The largest distance is {dist:.3g} m at the {label} (reference accuracy not "
                "estimated: run without `--no-refine`).")
        add("")
    wc = _mean_wc(mr)
    if wc is not None:
        add(f"Diagnostic: model {mname} leaves the mean of the foreshortening w_c uncompensated "
            f"(SPEC §1); it shifts all the model's points along its axis with respect to the "
            f"true centroid by up to {wc:.3g} m.")
        add("")
    add("## Convergence of the ANCF reference")
    add("")
    add(f"Used: {adesc}; {aint}.")
    if rf is not None and cc.convergence is not None:
        rdesc, rint = _ancf_desc(rf)
        add(f"Refined once: {rdesc}; {rint}.")
        add("")
        add("| point | max change, position [m] | RMS change [m] | max change, deflection [m] |")
        add("|---|---|---|---|")
        for p in cc.points:
            e = cc.convergence["points"][p]
            de = e.get("deflection")
            add(f"| {_POINT_LABEL.get(p, f'point {p}')} | {_g(e['position']['max'])} | "
                f"{_g(e['position']['rms'])} | {_g(de['max']) if de else '–'} |")
        add(f"| theta [rad] | {_g(cc.convergence['theta']['max'])} | "
            f"{_g(cc.convergence['theta']['rms'])} | |")
    else:
        add("")
        add("Not refined (`--no-refine`): the accuracy of the reference is not estimated.")
    add("")
    add("## Energy and angular-momentum balance")
    add("")
    add("Residuals E(t) − E(0) − W(t) and H(t) − H(0) − ∫M dt, with W the work of the loads and "
        "∫M dt their angular impulse about the centroid (zero without loads: then these are the "
        "drifts of the conserved quantities).  Relative: to the largest |E|, |W| (|H|, |∫M|).")
    add("")
    add("| run | E(0) [J] | W(end) [J] | max energy residual [J] | relative | H(0) [kg m²/s] "
        "| ∫M dt (end) | max H residual | relative |")
    add("|---|---|---|---|---|---|---|---|---|")
    names = {"model": f"model {mname}", "ancf": f"ANCF {an.elements} el",
             "refined": f"ANCF {rf.elements} el" if rf else ""}
    for key, b in cc.balances.items():
        e, h = b["energy"], b["angmom"]
        add(f"| {names[key]} | {_g(e['initial'], 10)} | {_g(e['input'], 6)} | "
            f"{_g(e['max_residual'])} | {_g(e['relative'])} | {_g(h['initial'], 10)} | "
            f"{_g(h['input'], 6)} | {_g(h['max_residual'])} | {_g(h['relative'])} |")
    add("")
    add("The ANCF run has no rotary inertia of the section (the model's `rotary` effect, R_phiphi, "
        "has no counterpart) and its initial shape is the inextensible one centred on the "
        "scene's centroid (see docs/crosscheck.md).")
    add("")
    add(f"Exudyn {an.exudyn_version}; initial centroid correction {an.initial_info.get('centroid_shift', 0):.2g} m, "
        f"mean-axis correction {an.initial_info.get('axis_rotation', 0):.2g} rad.")
    add("")
    return "\n".join(lines)


# ============================================================================================
# plot
# ============================================================================================
def _plot(cc: Crosscheck, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    import io as _io

    from flexbeam.io import atomic_write_bytes

    mc, ac = cc.model.columns(), cc.ancf.columns()
    n = min(len(mc["t"]), len(ac["t"]))
    t = ac["t"][:n]
    fig = Figure(figsize=(13, 9), layout="constrained")
    (ax_p, ax_d), (ax_e, ax_b) = fig.subplots(2, 2)
    colors = {"l": "C0", "m": "C1", "r": "C2", "c": "C3"}
    mname = cc.model.name
    for p in ("l", "m", "r"):
        ax_p.plot(mc["x" + p][:n], mc["y" + p][:n], "-", color=colors[p], lw=1.0,
                  label=f"{_POINT_LABEL[p]}, {mname}")
        ax_p.plot(ac["x" + p][:n], ac["y" + p][:n], "--", color="k", lw=0.7)
    ax_p.plot([], [], "--", color="k", lw=0.7, label="ANCF")
    ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.set_xlabel("X [m]")
    ax_p.set_ylabel("Y [m]")
    ax_p.set_title("X–Y paths")
    cm = np.column_stack([mc["xc"][:n], mc["yc"][:n]])
    ca = np.column_stack([ac["xc"][:n], ac["yc"][:n]])
    for p in ("l", "m", "r"):
        dm = _deflection(np.column_stack([mc["x" + p][:n], mc["y" + p][:n]]), cm, mc["theta"][:n])
        da = _deflection(np.column_stack([ac["x" + p][:n], ac["y" + p][:n]]), ca, ac["theta"][:n])
        ax_d.plot(t, dm, "-", color=colors[p], lw=1.0, label=f"{_POINT_LABEL[p]}, {mname}")
        ax_d.plot(t, da, "--", color="k", lw=0.7)
    ax_d.plot([], [], "--", color="k", lw=0.7, label="ANCF")
    ax_d.set_xlabel("t [s]")
    ax_d.set_ylabel("deflection from the mean axis [m]")
    ax_d.set_title("deflection relative to the mean axis")
    tiny = 1e-12
    for p in cc.points[:4]:
        d = np.hypot(mc["x" + p][:n] - ac["x" + p][:n], mc["y" + p][:n] - ac["y" + p][:n])
        ax_e.semilogy(t, np.maximum(d, tiny), "-", color=colors.get(p), lw=1.0,
                      label=f"{_POINT_LABEL.get(p, p)}: {mname} − ANCF")
    if cc.refined is not None:
        rc = cc.refined.columns()
        k = min(n, len(rc["t"]))
        d = np.max([np.hypot(ac["x" + p][:k] - rc["x" + p][:k], ac["y" + p][:k] - rc["y" + p][:k])
                    for p in ("l", "m", "r")], axis=0)
        ax_e.semilogy(t[:k], np.maximum(d, tiny), ":", color="0.4", lw=1.2,
                      label=f"ANCF change on refinement ({cc.ancf.elements}→{cc.refined.elements} el)")
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel("distance [m]")
    ax_e.set_title("distance between the runs")
    for key, run, style in (("model", cc.model, "-"), ("ancf", cc.ancf, "--")):
        E, W = np.asarray(run.energy, float), np.asarray(run.work, float)
        H, I = np.asarray(run.angular_momentum, float), np.asarray(run.angular_impulse, float)
        if E.size == 0:
            continue
        tt = np.asarray(run.t, float)
        se = max(float(np.max(np.abs(E))), float(np.max(np.abs(W))), 1e-300)
        sh = max(float(np.max(np.abs(H))), float(np.max(np.abs(I))), 1e-300)
        lab = mname if key == "model" else "ANCF"
        ax_b.semilogy(tt, np.maximum(np.abs(E - E[0] - W) / se, 1e-17), style, color="C0",
                      lw=1.0, label=f"energy, {lab}")
        ax_b.semilogy(tt, np.maximum(np.abs(H - H[0] - I) / sh, 1e-17), style, color="C3",
                      lw=1.0, label=f"angular momentum, {lab}")
    ax_b.set_xlabel("t [s]")
    ax_b.set_ylabel("relative residual")
    ax_b.set_title("balance: |E − E0 − W|, |H − H0 − ∫M dt| (relative)")
    for ax in (ax_p, ax_d, ax_e, ax_b):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    fig.suptitle(f"crosscheck {cc.scene.name}: model {mname} vs ANCF ({cc.ancf.elements} elements)")
    FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())
    return path


# ============================================================================================
# files
# ============================================================================================
def write_crosscheck(cc: Crosscheck, out_dir) -> dict:
    """Write model.csv, ancf.csv (+ .meta.json sidecars), ancf_refined.csv, report.md and
    overlay.png into ``out_dir`` (created if missing); returns {name: path}."""
    from flexbeam.io import atomic_write_text, write_result

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {str(out)!r} is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    files["model"] = write_result(cc.model, out / "model.csv").csv
    files["ancf"] = write_result(cc.ancf, out / "ancf.csv").csv
    if cc.refined is not None:
        files["refined"] = write_result(cc.refined, out / "ancf_refined.csv").csv
    files["plot"] = cc.plot(out / "overlay.png")
    report = cc.report()
    report += ("\n## Files\n\n" + "\n".join(
        f"- `{Path(p).name}`" for p in files.values()) + "\n- `report.md` (this file)\n")
    files["report"] = out / "report.md"
    atomic_write_text(files["report"], report)
    return files
