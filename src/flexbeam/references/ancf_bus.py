"""Exudyn ANCF reference of a hub scene: a rigid bus with clamped cable appendages (issue 24).

The geometrically exact counterpart of :class:`flexbeam.scenes.hub.HubScene` — a rigid bus, free
(moved by its torque, generalized loads and controllers) or with a prescribed angle, carrying beam
appendages clamped at radius r and mount angle α — built from the pieces of the two other ANCF
references:

* **the bus** is an Exudyn ``NodeRigidBody2D`` (x_b, y_b, θ_b) with an ``ObjectRigidBody2D`` of the
  hub's mass and inertia about its centre. A prescribed bus is held to its motion by one
  ``CoordinateVectorConstraint`` to ground, c = (x_b, y_b, θ_b − θ(t)) (Python user function with its
  Jacobian);
* **each appendage** is a chain of ``ObjectANCFCable2D`` elements (:mod:`flexbeam.references.ancf`:
  the member's sections per element, lumped bodies at nodes, Kelvin–Voigt damping β as the cables'
  axial and bending damping) along its mount direction;
* **the clamp** of an appendage's root node (x, y, x', y') to the bus is one
  ``CoordinateVectorConstraint`` between the two nodes with φ = θ_b + α:
  c = (x − x_b − r cos φ, y − y_b − r sin φ, −sin φ x' + cos φ y') — the root sits on the bus and its
  slope points along the mount direction, its length (the axial strain at the root) stays free, as in
  :mod:`flexbeam.references.ancf_hub`, whose direction-only clamp this generalises to a moving bus;
* **loads** — point forces (``frame = "body"``: components in the appendage's mount frame θ_b + α),
  point moments (the configuration-dependent row load of the section's rotation, as on the free
  beam), generalized loads on the bus (x, y: a force on its centre; theta: a torque), the hub torque
  profile — are one generic force vector, frozen over each step at its midpoint (time and predicted
  configuration), as in the free-beam reference;
* **controllers** are the scene's PD laws (flexbeam.runtime.control.PDController) sampled at the same
  instants k / sample_rate (step boundaries), measuring what the model's sensors measure — the bus
  angle and rate (``sensor = "frame"``), or the tangent angle θ_b + (section angle − mount direction)
  at a station and its rate (``"tangent"``) — their commands held as loads of the same kind (a bus
  torque, a point moment at the same station).

Integration: Exudyn's ``GeneralizedAlpha`` (index 3) with a fixed step, as for Kane's benchmark
(:mod:`flexbeam.references.ancf_hub`: an explicit solver does not take the clamp constraints, and
the axial modes of the cables are stiff). The default step keeps ω h ≤ :data:`STEP_ACCURACY` for the
fourth clamped-free bending frequency of the stiffest appendage (from :data:`MIN_STEP` to :data:`MAX_STEP`), a whole
fraction of dt_out and of every controller's sample period; the cross-check's refined run halves it
and doubles the elements.

The start: at rest and undeformed at the bus's θ(0) (the model's start). A prescribed motion must
start from rest (θ̇(0) = 0, as Kane's spin-up does): Exudyn's initial accelerations ignore the time
dependence and the quadratic velocity terms of the constraints, which are exact only then.

Outputs per sample (the model's hub columns, :meth:`AncfHubResult.columns`): θ, θ̇ of the bus, each
appendage's tip in its mount frame (tip_u, tip_v: from (r + L, 0)) and inertial (xtip, ytip), the bus
centre (xc, yc), energy (cables with Exudyn's outputs, lumped bodies, bus), angular momentum about the
inertial origin, the loads' work and angular impulse (accumulated at every step).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from flexbeam.errors import OptionError, ParameterError, SolverError
from flexbeam.references.ancf import AncfMesh, _AncfLoop, _add_cable, _exudyn, _rk4_settings, _rot, common_step, \
    exudyn_energies, exudyn_version
from flexbeam.references.ancf_hub import NEWTON_REL_TOL, SPECTRAL_RADIUS, _newton_iterations, solve_outcome

__all__ = ["AncfHubResult", "simulate_ancf_hub", "default_hub_step", "DEFAULT_HUB_ELEMENTS"]

#: ANCF elements per appendage (the cross-check's refined run doubles them)
DEFAULT_HUB_ELEMENTS = 16
#: default step: ω h for the fourth clamped-free bending frequency of the stiffest appendage
STEP_ACCURACY = 0.05
#: default step at most / at least this [s] (the floor: a very stiff appendage would otherwise ask for millions
#: of steps; the implicit method is stable at any step, the accuracy of the high modes is then given up)
MAX_STEP = 1e-3
MIN_STEP = 2e-5
#: β_k L of the clamped-free beam's fourth bending mode
_BETA4_L = 10.995540734875467
#: Newton's absolute residual tolerance [N]. Kane's 1e-6 (flexbeam.references.ancf_hub) is below the round-off of
#: the bus coupled to two 32-element arms (Exudyn's Newton then fails); 1e-4 changes the tips by about 1e-8 m where
#: both converge (16 elements)
HUB_NEWTON_ABS_TOL = 1e-4
#: restart the integration at every controller sample (see simulate_ancf_hub)
RESTART_AT_SAMPLES = True
#: a run is declared diverged when a tip leaves its mount axis by more than this × its length
DIVERGED_DEFLECTION = 1.0


def default_hub_step(scene) -> float:
    """The default generalized-α step [s] of a hub scene (see the module docstring)."""
    om = 0.0
    for a in scene.appendages:
        b = a.beam
        om = max(om, _BETA4_L**2 * math.sqrt(b.EI / (b.mass / b.length) / b.length**4))
    h = max(MIN_STEP, min(MAX_STEP, STEP_ACCURACY / om)) if om > 0 else MAX_STEP
    m = max(1, math.ceil(scene.dt_out / h - 1e-9))
    return common_step(scene, scene.dt_out / m)


def _check_scene(scene) -> None:
    if not hasattr(scene, "appendages"):
        raise OptionError("simulate_ancf_hub takes a hub scene (flexbeam.scenes.hub.HubScene); for a free beam use "
                          "flexbeam.references.ancf.simulate_ancf")
    for a in scene.appendages:
        if getattr(a.beam, "modal_damping", ()):
            raise OptionError(f"appendage {a.label!r} has modal damping ratios (modal_damping): they are defined on "
                              "the model's modes and have no form on the ANCF cables; cross-check with the "
                              "Kelvin–Voigt damping = β instead")
    if scene.prescribed:
        th0, thd0, _ = scene.motion(0.0)
        if abs(thd0) > 1e-12:
            raise OptionError(f"scene {scene.name!r}: the prescribed motion starts spinning (theta'(0) = {thd0:g} "
                              "rad/s): the ANCF reference starts a prescribed bus from rest only (Exudyn's initial "
                              "accelerations ignore the constraints' time dependence and velocity terms); "
                              "start the motion from rest, e.g. hub.motion kind = 'kane'")


class _Appendage:
    """One appendage's mesh, its place in the global coordinates and its reference rows."""

    def __init__(self, k: int, app, hub, elements: int, theta0: float):
        self.k, self.app = k, app
        self.alpha = float(app.angle)
        self.r = float(hub.radius)
        member = None if app.is_uniform else app.member(0.0)
        self.mesh = AncfMesh(app.beam, elements, member)
        self.L = self.mesh.L
        N = self.mesh.N
        x = self.mesh.s + 0.5 * self.L  # from the root
        A = _rot(theta0 + self.alpha)
        pos = (np.column_stack([self.r + x, np.zeros_like(x)])) @ A.T
        slope = np.tile(A[:, 0], (N + 1, 1))
        self.ref = np.empty((N + 1, 4))
        self.ref[:, 0:2], self.ref[:, 2:4] = pos, slope
        self.offset = 0  # global index of its first coordinate (set after Assemble)

    @property
    def n(self) -> int:
        return 4 * (self.mesh.N + 1)

    def rows(self, q: np.ndarray) -> np.ndarray:
        """Row array (2(N+1), 2) of this appendage from the global coordinates (reference included)."""
        return (q[self.offset:self.offset + self.n] + self.ref.reshape(-1)).reshape(-1, 2)

    def locate(self, x: float):
        """rows, S, S' of the material point x from the root."""
        return self.mesh.locate(float(x) - 0.5 * self.L)


class _HubLoads:
    """The hub scene's loads as one generic force vector over the appendages' and the bus's coordinates."""

    def __init__(self, scene, apps: list, n: int, bus: int):
        self.apps, self.n, self.bus = apps, n, bus
        self.point = []  # (app, rows, S, frame, fx, fy)
        for pf in scene.point_forces:
            ap = apps[pf.member]
            rows, S, _ = ap.locate(pf.x)
            self.point.append((ap, rows, S, pf.frame, pf.fx, pf.fy))
        self.moments = []  # (app, rows, S', profile)
        for pm in scene.point_moments:
            ap = apps[pm.member]
            rows, _, S1 = ap.locate(pm.x)
            self.moments.append((ap, rows, S1, pm.moment))
        self.bus_loads = []  # (coordinate 0/1/2, profile)
        for g in scene.generalized:
            self.bus_loads.append(({"x": 0, "y": 1, "theta": 2}[g.dof], g.profile))
        if scene.torque is not None:
            self.bus_loads.append((2, scene.torque))
        self.held: dict = {}
        self.held_rows: dict = {}
        self.active = bool(self.point or self.moments or self.bus_loads or scene.controllers)

    def hold(self, commands) -> None:
        for key in commands:
            if isinstance(key, tuple) and key not in self.held_rows:
                ap = self.apps[key[2]]
                rows, _, S1 = ap.locate(key[1])
                self.held_rows[key] = (ap, rows, S1)
        self.held = dict(commands)

    @staticmethod
    def _moment(F, rows, S1, Q, m) -> None:
        r1 = S1 @ Q[rows]
        F[rows] += (m / float(r1 @ r1)) * np.outer(S1, np.array([-r1[1], r1[0]]))

    def vector(self, t: float, q: np.ndarray) -> np.ndarray:
        """The generalized force vector at time t, configuration q (global coordinates, reference included
        through each appendage's rows)."""
        out = np.zeros(self.n)
        Fk = {}
        Qk = {}

        def F_of(ap):
            if ap.k not in Fk:
                Fk[ap.k] = np.zeros((2 * (ap.mesh.N + 1), 2))
                Qk[ap.k] = ap.rows(q)
            return Fk[ap.k], Qk[ap.k]

        th = float(q[self.bus + 2])
        for ap, rows, S, frame, fx, fy in self.point:
            f = np.array([fx(t), fy(t)])
            if frame == "body":
                f = _rot(th + ap.alpha) @ f
            F, _ = F_of(ap)
            F[rows] += np.outer(S, f)
        for ap, rows, S1, prof in self.moments:
            m = prof(t)
            if m != 0.0:
                F, Q = F_of(ap)
                self._moment(F, rows, S1, Q, m)
        for key, u in self.held.items():
            if isinstance(key, tuple) and u != 0.0:
                ap, rows, S1 = self.held_rows[key]
                F, Q = F_of(ap)
                self._moment(F, rows, S1, Q, u)
        for c, prof in self.bus_loads:
            out[self.bus + c] += prof(t)
        out[self.bus + 2] += self.held.get("torque", 0.0)
        for k, F in Fk.items():
            ap = self.apps[k]
            out[ap.offset:ap.offset + ap.n] += F.reshape(-1)
        return out

    def moment(self, F: np.ndarray, q: np.ndarray) -> float:
        """Moment about the inertial origin of the generalized force F (its work on a unit rigid rotation)."""
        b = self.bus
        M = F[b + 2] + q[b] * F[b + 1] - q[b + 1] * F[b]
        for ap in self.apps:
            Q = ap.rows(q)
            Fr = F[ap.offset:ap.offset + ap.n].reshape(-1, 2)
            M += float(np.sum(Q[:, 0] * Fr[:, 1] - Q[:, 1] * Fr[:, 0]))
        return float(M)


class _HubMeasurement:
    """What a controller measures on the ANCF hub (flexbeam.runtime.control.Measurement's sensors): the bus
    angle and rate, its centre, and the tangent angle θ_b + (slope direction − mount direction) at a
    station (k, x) of appendage k and its rate (r' × ṙ')/|r'|²."""

    def __init__(self, t, apps, bus, q, v):
        self.t = float(t)
        self._apps, self._q, self._v = apps, q, v
        self.x, self.y, self.theta = float(q[bus]), float(q[bus + 1]), float(q[bus + 2])
        self.vx, self.vy, self.theta_dot = float(v[bus]), float(v[bus + 1]), float(v[bus + 2])

    def _slope(self, st):
        k, x = st
        ap = self._apps[int(k)]
        rows, _, S1 = ap.locate(x)
        Q = ap.rows(self._q)
        V = self._v[ap.offset:ap.offset + ap.n].reshape(-1, 2)
        return ap, S1 @ Q[rows], S1 @ V[rows]

    def tangent(self, st) -> float:
        ap, r1, _ = self._slope(st)
        a = math.atan2(r1[1], r1[0]) - ap.alpha
        return a + 2.0 * math.pi * round((self.theta - a) / (2.0 * math.pi))

    def tangent_rate(self, st) -> float:
        _, r1, v1 = self._slope(st)
        return float(r1[0] * v1[1] - r1[1] * v1[0]) / float(r1 @ r1)


@dataclass
class AncfHubResult:
    """Samples of one ANCF hub run (the columns of a model's hub Result)."""

    scene: object
    elements: int
    step: float
    t: np.ndarray
    bus: np.ndarray  #: (n, 3) x_b, y_b, θ_b
    bus_rate: np.ndarray  #: (n, 3)
    tips: np.ndarray  #: (n, n_appendages, 2) inertial tip positions
    tips_local: np.ndarray  #: (n, n_appendages, 2) tip_u, tip_v in each mount frame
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
    newton_iterations: int = 0
    exudyn_version: str = ""
    control: dict = field(default_factory=dict)
    Q: np.ndarray | None = field(default=None, repr=False)  #: global coordinates (reference included) per sample

    @property
    def ok(self) -> bool:
        return self.status == "success"

    @property
    def energy(self) -> np.ndarray:
        return self.kinetic + self.strain

    @property
    def name(self) -> str:
        return f"ANCF {self.elements} el/appendage"

    def columns(self) -> dict:
        cols = {"t": self.t, "theta": self.bus[:, 2], "theta_dot": self.bus_rate[:, 2]}
        n = self.tips.shape[1]
        sfx = ["" if k == 0 else f"_{k + 1}" for k in range(n)]
        for k in range(n):
            cols["tip_u" + sfx[k]] = self.tips_local[:, k, 0]
            cols["tip_v" + sfx[k]] = self.tips_local[:, k, 1]
        for k in range(n):
            cols["xtip" + sfx[k]] = self.tips[:, k, 0]
            cols["ytip" + sfx[k]] = self.tips[:, k, 1]
        cols["xc"], cols["yc"] = self.bus[:, 0], self.bus[:, 1]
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
            "status": self.status, "message": self.message, "scene": getattr(sc, "name", str(sc)),
            "params": dict(getattr(sc, "params", {})), "model": self.name, "engine": f"Exudyn {self.exudyn_version}",
            "element": "ObjectANCFCable2D per appendage, clamped to an ObjectRigidBody2D bus "
                       "(CoordinateVectorConstraint: root on the bus, slope along the mount direction)",
            "elements_per_appendage": self.elements, "solver": "GeneralizedAlpha (index 3, fixed step)",
            "spectral_radius": SPECTRAL_RADIUS, "step": self.step, "nsteps": self.nsteps,
            "newton_iterations": self.newton_iterations, "cpu_time": self.cpu_time, "wall_time": self.wall_time,
            "t_reached": float(self.t[-1]) if len(self.t) else 0.0,
            "columns": "theta, theta_dot: the bus; tip_u, tip_v: each tip in its mount frame from (r + L, 0); "
                       "xc, yc: the bus centre; angmom about the inertial origin",
            "warnings": [],
        }


def simulate_ancf_hub(scene, elements: int = DEFAULT_HUB_ELEMENTS, step: float | None = None, *,
                      spectral_radius: float = SPECTRAL_RADIUS, t_end: float | None = None,
                      progress: Callable[[float, float], None] | None = None) -> AncfHubResult:
    """Run the hub scene on ``elements`` ANCF cables per appendage and a rigid bus (see the module
    docstring); returns an :class:`AncfHubResult` at the scene's output times."""
    _check_scene(scene)
    exu, ii = _exudyn()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    dt_out = float(scene.dt_out)
    if step is None:
        step = default_hub_step(scene)
    else:
        if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step <= 0:
            raise ParameterError(f"step = {step!r} s is not allowed: it must be a finite number > 0")
        m = max(1, math.ceil(dt_out / float(step) - 1e-9))
        step = common_step(scene, dt_out / m)
    sr = float(spectral_radius)
    if not 0.0 <= sr < 1.0:
        raise OptionError(f"spectral_radius = {spectral_radius!r} is not allowed: it must be in [0, 1)")
    m_out = int(round(dt_out / step))
    t_final = float(scene.t_end if t_end is None else min(t_end, scene.t_end))
    ts = np.asarray(scene.output_times(), float)
    ts = ts[ts <= t_final * (1 + 1e-12)]
    n_samples = len(ts)
    n_steps = (n_samples - 1) * m_out
    th0 = float(scene.motion(0.0)[0]) if scene.prescribed else 0.0

    apps = [_Appendage(k, a, scene.hub, elements, th0) for k, a in enumerate(scene.appendages)]
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes, cables = [], []
    for ap in apps:
        nd, cb = _add_cable(mbs, ii, ap.mesh, ap.ref, np.zeros_like(ap.ref), np.zeros_like(ap.ref))
        ap.nodes = nd
        nodes += nd
        cables += cb
    hub = scene.hub
    nbus = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, th0]))
    nodes.append(nbus)
    mass, inertia = hub.mass, hub.inertia
    if scene.prescribed:  # the bus's mass only changes the drive's reaction
        mass, inertia = mass or 1.0, inertia or 1.0
    elif mass <= 0.0 or inertia <= 0.0:
        raise OptionError(f"scene {scene.name!r}: a free bus of mass {mass:g} kg and inertia {inertia:g} kg m^2 has no "
                          "rigid body on the ANCF side (Exudyn's index-3 system needs the bus's own mass): give the "
                          "hub a mass and an inertia > 0")
    mbs.AddObject(ii.ObjectRigidBody2D(mass=float(mass), inertia=float(inertia), nodeNumber=nbus))
    m_bus = mbs.AddMarker(ii.MarkerNodeCoordinates(nodeNumber=nbus))
    st = {"k": 0, "status": "success", "message": "", "exc": None, "work": 0.0, "imp": 0.0}

    def guarded(fn):
        def wrapper(*args):
            try:
                return fn(*args)
            except BaseException as exc:  # noqa: BLE001 - re-raised after SolveDynamic
                st["exc"] = exc
                raise
        return wrapper

    for ap in apps:
        m_root = mbs.AddMarker(ii.MarkerNodeCoordinates(nodeNumber=ap.nodes[0]))

        def clamp(mbs_, t, item, q, q_t, velocity_level, r=ap.r, al=ap.alpha):
            xb, yb, th, x0, y0, xp, yp = q
            ph = th + al
            c, s = math.cos(ph), math.sin(ph)
            if velocity_level:
                vxb, vyb, thd, vx0, vy0, vxp, vyp = q_t
                return [vx0 - vxb + r * s * thd, vy0 - vyb - r * c * thd,
                        -s * vxp + c * vyp - thd * (c * xp + s * yp)]
            return [x0 - xb - r * c, y0 - yb - r * s, -s * xp + c * yp]

        def clamp_jac(mbs_, t, item, q, q_t, velocity_level, r=ap.r, al=ap.alpha):
            ph = q[2] + al
            c, s = math.cos(ph), math.sin(ph)
            xp, yp = q[5], q[6]
            return np.array([[-1.0, 0.0, r * s, 1.0, 0.0, 0.0, 0.0],
                             [0.0, -1.0, -r * c, 0.0, 1.0, 0.0, 0.0],
                             [0.0, 0.0, -c * xp - s * yp, 0.0, 0.0, -s, c]])

        mbs.AddObject(ii.ObjectConnectorCoordinateVector(
            markerNumbers=[m_bus, m_root], scalingMarker0=np.zeros((3, 3)), scalingMarker1=np.zeros((3, 4)),
            constraintUserFunction=guarded(clamp), jacobianUserFunction=guarded(clamp_jac)))
    if scene.prescribed:
        ground = mbs.AddNode(ii.NodePointGround())
        m_ground = mbs.AddMarker(ii.MarkerNodeCoordinates(nodeNumber=ground))
        motion = scene.motion

        def drive(mbs_, t, item, q, q_t, velocity_level):
            th, thd, _ = motion(t)
            if velocity_level:
                return [q_t[0], q_t[1], q_t[2] - thd]
            return [q[0], q[1], q[2] - th]

        def drive_jac(mbs_, t, item, q, q_t, velocity_level):
            return np.eye(3)

        mbs.AddObject(ii.ObjectConnectorCoordinateVector(
            markerNumbers=[m_ground, m_bus], scalingMarker0=np.zeros((3, 1)), scalingMarker1=np.zeros((3, 3)),
            constraintUserFunction=guarded(drive), jacobianUserFunction=guarded(drive_jac)))

    n_coord = sum(ap.n for ap in apps) + 3
    Mb = np.zeros((n_coord, n_coord))
    off = 0
    for ap in apps:
        for r, m, J in ap.mesh.body_rows:  # node i = r // 2: position coordinates 4i, 4i+1; slope 4i+2, 4i+3
            i = off + 4 * (r // 2)
            Mb[i, i] = Mb[i + 1, i + 1] = m
            Mb[i + 2, i + 2] = Mb[i + 3, i + 3] = J
        off += ap.n
    gen = mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=nodes, massMatrix=Mb, forceVector=np.zeros(n_coord)))
    mbs.Assemble()
    sd = mbs.systemData
    ltg = [c for nd in nodes for c in sd.GetNodeLTGODE2(nd)]
    if ltg != list(range(n_coord)):  # pragma: no cover - Exudyn numbers the coordinates in node order
        raise SolverError("unexpected Exudyn coordinate layout of the ANCF hub")
    off = 0
    for ap in apps:
        ap.offset = off
        off += ap.n
    bus = off
    loads = _HubLoads(scene, apps, n_coord, bus)
    loop = _AncfLoop(scene, step, [a.label for a in scene.appendages]) if scene.controllers else None
    ref0 = np.zeros(n_coord)  # the reference values of every coordinate: apps' rows, the bus at θ0
    for ap in apps:
        ref0[ap.offset:ap.offset + ap.n] = ap.ref.reshape(-1)
    ref0[bus + 2] = th0
    qd0 = np.zeros(n_coord)

    def disp(q):  # appendage rows take their reference separately (ap.rows); the bus's absolute coordinates
        out = np.array(q, float)
        out[bus:bus + 3] += ref0[bus:bus + 3]
        return out

    if loop is not None:
        loop.sample(0, 0.0, _HubMeasurement(0.0, apps, bus, disp(np.zeros(n_coord)), qd0), loads, force=True)
    samples_q = np.full((n_samples, n_coord), np.nan)
    samples_v = np.full((n_samples, n_coord), np.nan)
    samples_w = np.zeros(n_samples)
    samples_i = np.zeros(n_samples)
    samples_q[0], samples_v[0] = 0.0, 0.0
    st["F"] = loads.vector(0.5 * step, disp(np.zeros(n_coord))) if loads.active else np.zeros(n_coord)
    st["q_prev"] = np.zeros(n_coord)
    last_prog = [time.monotonic()]

    def pre_step(mbs_, t):
        t_lo = (round(t / step) - 1) * step
        q = np.asarray(sd.GetODE2Coordinates())
        v = np.asarray(sd.GetODE2Coordinates_t())
        F = loads.vector(t_lo + 0.5 * step, disp(q + 0.5 * step * v))
        st["F"] = F
        mbs_.SetObjectParameter(gen, "forceVector", F)
        return True

    def post_step(mbs_, t):
        k = int(round(t / step))
        if k <= st["k"]:
            return True
        st["k"] = k
        q = np.asarray(sd.GetODE2Coordinates())
        if loads.active:
            F = st["F"]
            st["work"] += float(F @ (q - st["q_prev"]))
            st["imp"] += loads.moment(F, disp(0.5 * (q + st["q_prev"]))) * step
            st["q_prev"] = q
        if loop is not None and k < n_steps:
            v = np.asarray(sd.GetODE2Coordinates_t())
            loop.sample(k, k * step, _HubMeasurement(k * step, apps, bus, disp(q), v), loads)
        if k % m_out == 0:
            j = k // m_out
            samples_q[j] = q
            samples_v[j] = sd.GetODE2Coordinates_t()
            samples_w[j], samples_i[j] = st["work"], st["imp"]
            if not np.all(np.isfinite(q)):
                st["status"], st["message"] = "diverged", f"non-finite state at t = {t:.6g} s"
                return False
            qa = disp(q)
            for ap in apps:
                Q = ap.rows(qa)
                d = Q[-2] - qa[bus:bus + 2]
                ph = qa[bus + 2] + ap.alpha
                v_ = -math.sin(ph) * d[0] + math.cos(ph) * d[1]
                if abs(v_) > DIVERGED_DEFLECTION * ap.L:
                    st["status"] = "diverged"
                    st["message"] = f"the tip of appendage {ap.app.label!r} left its axis by {v_:.3g} m at t = {t:.4g} s"
                    return False
            if progress is not None and time.monotonic() - last_prog[0] > 0.2:
                progress(float(t), t_final)
                last_prog[0] = time.monotonic()
        return True

    def guarded_step(fn):
        def wrapper(mbs_, t):
            try:
                return fn(mbs_, t)
            except BaseException as exc:  # noqa: BLE001 - re-raised below
                st["exc"] = exc
                return False
        return wrapper

    if loads.active:
        mbs.SetObjectParameter(gen, "forceVector", st["F"])
        mbs.SetPreStepUserFunction(guarded_step(pre_step))
    mbs.SetPostStepUserFunction(guarded_step(post_step))
    ss = _rk4_settings(exu, n_steps, step)
    ti = ss.timeIntegration
    ti.adaptiveStep = False
    ti.generalizedAlpha.spectralRadius = sr
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.newton.useModifiedNewton = True
    ti.newton.absoluteTolerance = HUB_NEWTON_ABS_TOL
    ti.newton.relativeTolerance = NEWTON_REL_TOL
    status, message = "success", f"reached t = {ts[-1]:g} s"
    if n_steps > 0:
        to_console = exu.config.printToConsole
        exu.config.printToConsole = False
        # the integration restarts at every controller sample (a zero-order hold's jump): the generalized-α
        # method then starts each segment from the accelerations of the new command (a jump inside its
        # pseudo-acceleration would cost a first-order error); a prescribed bus runs in one piece (the restart's
        # initial accelerations would miss the drive's θ̈)
        edges = {0, n_steps}
        if loop is not None and not scene.prescribed and RESTART_AT_SAMPLES:
            for n in loop.every:
                edges.update(range(n, n_steps, n))
        edges = sorted(edges)
        ok = True
        try:
            for ka, kb in zip(edges[:-1], edges[1:]):
                ti.startTime, ti.endTime, ti.numberOfSteps = ka * step, kb * step, kb - ka
                if ka > 0:
                    q = list(sd.GetODE2Coordinates())
                    v = list(sd.GetODE2Coordinates_t())
                    sd.SetODE2Coordinates(q, configuration=exu.ConfigurationType.Initial)
                    sd.SetODE2Coordinates_t(v, configuration=exu.ConfigurationType.Initial)
                    F = loads.vector(ka * step, disp(np.asarray(q)))
                    mbs.SetObjectParameter(gen, "forceVector", F)
                ok = exu.SolveDynamic(mbs, ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
                if not ok or st["status"] != "success" or st["exc"] is not None:
                    break
        except Exception as exc:  # noqa: BLE001 - Exudyn's errors
            ok, status, message = False, "failed", f"Exudyn failed: {exc}"
        finally:
            exu.config.printToConsole = to_console
        status, message = solve_outcome(st, ok, status, message, step, "the ANCF hub run")

    newton = _newton_iterations(mbs)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if progress is not None:
        progress(t_final if status == "success" else st["k"] * step, t_final)

    n_done = min(st["k"] // m_out + 1, n_samples)
    keep = np.all(np.isfinite(samples_q[:n_done]), axis=1) & np.all(np.isfinite(samples_v[:n_done]), axis=1)
    n_ok = int(np.argmin(keep)) if not keep.all() else n_done
    na = len(apps)
    busq, busv = np.empty((n_ok, 3)), np.empty((n_ok, 3))
    tips, local = np.empty((n_ok, na, 2)), np.empty((n_ok, na, 2))
    kin, strain, H = np.empty(n_ok), np.empty(n_ok), np.empty(n_ok)
    Qs = np.empty((n_ok, n_coord))
    mass, inertia = hub.mass, hub.inertia  # a prescribed bus's stand-in mass is not reported
    for i in range(n_ok):
        q, v = samples_q[i], samples_v[i]
        qa = disp(q)
        Qs[i] = qa
        busq[i], busv[i] = qa[bus:bus + 3], v[bus:bus + 3]
        kc, pc = exudyn_energies(mbs, cables, q, v)
        kin[i] = kc + 0.5 * mass * float(v[bus] ** 2 + v[bus + 1] ** 2) + 0.5 * inertia * float(v[bus + 2] ** 2)
        strain[i] = pc
        h = inertia * v[bus + 2] + mass * (qa[bus] * v[bus + 1] - qa[bus + 1] * v[bus])
        for ap in apps:
            Q = ap.rows(qa)
            V = v[ap.offset:ap.offset + ap.n].reshape(-1, 2)
            kin[i] += ap.mesh.body_kinetic_energy(V)
            MV = ap.mesh.Mk @ V
            h += float(Q[:, 0] @ MV[:, 1] - Q[:, 1] @ MV[:, 0])
            tips[i, ap.k] = Q[-2]
            d = Q[-2] - qa[bus:bus + 2]
            ph = qa[bus + 2] + ap.alpha
            c, s = math.cos(ph), math.sin(ph)
            local[i, ap.k] = (c * d[0] + s * d[1] - (ap.r + ap.L), -s * d[0] + c * d[1])
        H[i] = h
    control = {} if loop is None else {
        sp.label or f"controller[{i + 1}]": {k: np.array(v) for k, v in c.history.items()}
        for i, (sp, c) in enumerate(zip(scene.controllers, loop.ctrls))}
    return AncfHubResult(scene=scene, elements=apps[0].mesh.N, step=step, t=ts[:n_ok], bus=busq, bus_rate=busv,
                         tips=tips, tips_local=local, kinetic=kin, strain=strain, angular_momentum=H,
                         work=samples_w[:n_ok], angular_impulse=samples_i[:n_ok], status=status, message=message,
                         nsteps=int(st["k"]), cpu_time=cpu, wall_time=wall, newton_iterations=newton,
                         exudyn_version=exudyn_version() or "", control=control, Q=Qs)
