"""The scene dataclasses: :class:`Scene`, its loads (:class:`PointForce`, :class:`PointMoment`,
:class:`GeneralizedLoad`, :func:`couple`), :class:`Initial` and :class:`AttitudeController`.

Part of :mod:`flexbeam.scenes` (its docstring has the scene format and the conventions).
"""

from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from flexbeam.structure.modes import Beam
from flexbeam.scenes.profiles import (
    ZERO,
    Profile,
)

from flexbeam.scenes.checks import ACTUATORS, CONTROLLER_TYPES, DERIVATIVES, FRAMES, SENSORS, _Checks, _DOF_RE, _MAX_CONTROL_SAMPLES, _MAX_SAMPLES, _POINT_NAME_RE, _RESERVED_POINTS, _check_profile, _is_real, _suggest
from flexbeam.scenes.writer import scene_to_toml

# ============================================================================================
# scene dataclasses
# ============================================================================================
@dataclass(frozen=True)
class Initial:
    """Initial state: rigid-body position/velocity of the floating frame and modal perturbations.

    ``x, y`` [m], ``theta`` [rad] position of the centroid frame; ``vx, vy`` [m/s], ``omega``
    [rad/s] its velocity.  ``bending``: ((mode, end deflection at x = +L/2 [m]), ...);
    ``axial``: ((mode, axial end displacement at x = +L/2 [m]), ...); modes are 1-based.
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0
    bending: tuple[tuple[int, float], ...] = ()
    axial: tuple[tuple[int, float], ...] = ()

    def __post_init__(self) -> None:
        c = _Checks()
        units = {"x": "m", "y": "m", "theta": "rad", "vx": "m/s", "vy": "m/s", "omega": "rad/s"}
        for name, unit in units.items():
            v = c.number(f"initial.{name}", getattr(self, name), unit=unit)
            if v is not None:
                object.__setattr__(self, name, v)
        object.__setattr__(self, "bending", c.modes("initial.bending", self.bending,
                                                    "end_deflection"))
        object.__setattr__(self, "axial", c.modes("initial.axial", self.axial, "end_displacement"))
        c.raise_if_any()
    @property
    def at_rest(self) -> bool:
        return (self.vx, self.vy, self.omega) == (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PointForce:
    """A force at the material point ``x`` [m], with components ``fx(t)``, ``fy(t)`` [N].

    ``frame="inertial"``: components along the inertial X, Y axes (a dead force);
    ``frame="body"``: components along the floating-frame axes (a follower of the rotation).
    """

    x: float  #: or 'left' / 'middle' / 'right', resolved by the Scene from its beam
    frame: str
    fx: Profile = ZERO
    fy: Profile = ZERO
    label: str = ""
    #: the member it acts on: None on a free beam (x from the mid-span); on a hub scene the index of
    #: the appendage (x from its root, ``frame="body"`` components in the appendage's mount frame)
    member: int | None = None

    def __post_init__(self) -> None:
        c = _Checks()
        x = c.position("x", self.x, None)  # a name ('right') is resolved by the Scene (its beam)
        if x is not None:
            object.__setattr__(self, "x", x)
        c.choice("frame", self.frame, FRAMES)
        for name in ("fx", "fy"):
            p = c.profile(name, getattr(self, name))
            if p is not None:
                object.__setattr__(self, name, p)
        object.__setattr__(self, "label", str(self.label))
        c.raise_if_any("point force")
    @property
    def profiles(self) -> tuple[Profile, Profile]:
        return (self.fx, self.fy)

    def __call__(self, t: float) -> tuple[float, float]:
        return (self.fx(t), self.fy(t))


@dataclass(frozen=True)
class PointMoment:
    """A moment ``moment(t)`` [N m, counter-clockwise] on the cross-section at the material point
    ``x`` [m] (the reaction of a wheel or a CMG on the truss; issue 11 §1). Its virtual work is
    M·δ(θ + ∂u₂/∂x at x): F_θ = M, F_η = φ'(x)ᵀ M (docs/derivation.md)."""

    x: float  #: or 'left' / 'middle' / 'right', resolved by the Scene from its beam
    moment: Profile
    label: str = ""
    member: int | None = None  #: as PointForce.member (a hub scene: the appendage; x from its root)

    def __post_init__(self) -> None:
        c = _Checks()
        x = c.position("x", self.x, None)
        if x is not None:
            object.__setattr__(self, "x", x)
        p = c.profile("moment", self.moment)
        if p is not None:
            object.__setattr__(self, "moment", p)
        object.__setattr__(self, "label", str(self.label))
        c.raise_if_any("point moment")

    @property
    def profiles(self) -> tuple[Profile]:
        return (self.moment,)


@dataclass(frozen=True)
class GeneralizedLoad:
    """A load acting directly on one generalized coordinate (``x``, ``y`` [N], ``theta`` [N·m],
    ``q<k>``, ``eta<k>`` [generalized force of the mass-normalised mode k])."""

    dof: str
    profile: Profile
    label: str = ""

    def __post_init__(self) -> None:
        c = _Checks()
        if not isinstance(self.dof, str) or not _DOF_RE.match(self.dof):
            c.fail("dof", self.dof, "it must be 'x', 'y', 'theta', 'q<k>' or 'eta<k>' with k >= 1"
                   + _suggest(self.dof, ("x", "y", "theta", "q1", "eta1")))
        p = c.profile("profile", self.profile)
        if p is not None:
            object.__setattr__(self, "profile", p)
        object.__setattr__(self, "label", str(self.label))
        c.raise_if_any("generalized load")
    @property
    def profiles(self) -> tuple[Profile]:
        return (self.profile,)


@dataclass(frozen=True)
class AttitudeController:
    """A discrete PD/PID attitude controller (a ``[[controller]]`` table; docs/control.md).

    At each sample instant t_k = k / ``sample_rate`` [Hz] it measures the angle y_k of its
    ``sensor`` (``"frame"``: the frame angle θ; ``"tangent"``: the tangent angle θ + ∂u₂/∂x at the
    station ``sensor_x``, a star tracker on the truss), forms e_k = θ_ref(t_k) − y_k with the
    ``reference`` profile [rad], and holds (zero-order hold) until t_{k+1} the command

        u_k = sat(kp e_k + kd ė_k + ki Σ_{j<=k} T e_j),   |u| <= u_max,

    on its ``actuator``: ``"torque"`` (generalized torque on θ, N m) or ``"couple"`` (end forces
    ∓u/L along the body y axis, :func:`couple`) or ``"point_moment"`` (a moment u [N m] at the
    station ``actuator_x``: a wheel on the truss; virtual work u·δ(θ + ∂u₂/∂x)).
    ``derivative = "rate"``: ė_k = θ̇_ref(t_k) − ẏ_k with the sensor's rate from the same shapes
    (θ̇ + φ'(x)·η̇); ``"difference"``: ė_k = (e_k − e_{k−1}) / T (0 at k = 0).  ``notch``:
    ``(frequency [rad/s], damping)``, a notch (s² + ω²)/(s² + 2ζωs + ω²) applied to the measured
    angle and rate (Tustin, prewarped at ω).  The integral of a ``"pid"`` stops while the command
    saturates in the direction of the error (anti-windup).
    """

    reference: Profile
    kp: float
    kd: float
    sample_rate: float
    actuator: str = "torque"
    sensor: str = "frame"
    sensor_x: float | str | None = None
    ki: float = 0.0
    type: str = "pd"
    u_max: float = math.inf
    derivative: str = "rate"
    notch: tuple[float, float] | None = None
    actuator_x: float | str | None = None
    label: str = ""
    #: on a hub scene: the label of the appendage that carries the sensor / the point-moment actuator
    #: (x from its root); None on a free beam (and on a hub with one appendage)
    sensor_appendage: str | None = None
    actuator_appendage: str | None = None

    def __post_init__(self) -> None:
        c = _Checks()
        typ = c.choice("type", self.type, CONTROLLER_TYPES)
        for key in ("sensor_appendage", "actuator_appendage"):
            v = getattr(self, key)
            if v is not None and not isinstance(v, str):
                c.fail(key, v, "it must be the label of an [[appendage]] of a hub scene")
        p = c.profile("reference", self.reference)
        if p is not None:
            object.__setattr__(self, "reference", p)
        for name, unit in (("kp", "N m/rad"), ("kd", "N m s/rad"), ("ki", "N m/(rad s)")):
            v = c.number(name, getattr(self, name), ge=0.0, unit=unit)
            if v is not None:
                object.__setattr__(self, name, v)
        if typ == "pd" and _is_real(self.ki) and self.ki != 0.0:
            c.fail("ki", self.ki, "a 'pd' controller has no integral gain: use type = 'pid'")
        rate = c.number("sample_rate", self.sample_rate, gt=0.0, unit="Hz")
        if rate is not None:
            object.__setattr__(self, "sample_rate", rate)
        u_max = c.number("u_max", self.u_max, gt=0.0, finite=False, unit="N m")
        if u_max is not None:
            object.__setattr__(self, "u_max", u_max)
        act = c.choice("actuator", self.actuator, ACTUATORS)
        if act == "point_moment" and self.actuator_x is None:
            c.note("actuator_x", "actuator_x is missing: a 'point_moment' actuator needs its station actuator_x "
                   "(m, or 'left', 'middle', 'right')")
        elif act not in (None, "point_moment") and self.actuator_x is not None:
            c.fail("actuator_x", self.actuator_x, f"the actuator {act!r} has no station (only "
                   "'point_moment' takes actuator_x)")
        if self.actuator_x is not None:
            x = c.position("actuator_x", self.actuator_x, None)
            if x is not None:
                object.__setattr__(self, "actuator_x", x)
        sensor = c.choice("sensor", self.sensor, SENSORS)
        if sensor == "tangent" and self.sensor_x is None:
            c.note("sensor_x", "sensor_x is missing: a 'tangent' sensor needs its station sensor_x (m, or "
                   "'left', 'middle', 'right')")
        elif sensor == "frame" and self.sensor_x is not None:
            c.fail("sensor_x", self.sensor_x, "the 'frame' sensor measures the frame angle θ and has no "
                   "station: use sensor = 'tangent' for the tangent angle at sensor_x")
        elif self.sensor_x is not None:
            x = c.position("sensor_x", self.sensor_x, None)
            if x is not None:
                object.__setattr__(self, "sensor_x", x)
        c.choice("derivative", self.derivative, DERIVATIVES)
        if self.notch is not None:
            try:
                w, z = self.notch
            except (TypeError, ValueError):
                c.fail("notch", self.notch, "it must be (frequency [rad/s], damping)")
            else:
                w = c.number("notch.frequency", w, gt=0.0, unit="rad/s")
                z = c.number("notch.damping", z, gt=0.0)
                if w is not None and z is not None:
                    if rate is not None and w >= math.pi * rate:
                        c.fail("notch.frequency", w, f"it must be below the Nyquist frequency π·sample_rate = "
                               f"{math.pi * rate:g} rad/s")
                    object.__setattr__(self, "notch", (w, z))
        object.__setattr__(self, "label", str(self.label))
        c.raise_if_any("controller")

    @property
    def period(self) -> float:
        """The sample period T = 1 / sample_rate [s]."""
        return 1.0 / self.sample_rate

    def describe(self) -> str:
        sensor = "frame angle" if self.sensor == "frame" else f"tangent angle at x = {self.sensor_x:g} m"
        gains = f"kp = {self.kp:g}, kd = {self.kd:g}" + (f", ki = {self.ki:g}" if self.type == "pid" else "")
        return (f"{self.type.upper()} attitude controller ({self.label or 'unnamed'}): {gains}, "
                f"{self.sample_rate:g} Hz (zero-order hold), {self.actuator} actuator"
                + (f" at x = {self.actuator_x:g} m" if self.actuator_x is not None
                   and not isinstance(self.actuator_x, str) else "")
                + (f" |u| <= {self.u_max:g} N m" if math.isfinite(self.u_max) else "")
                + f", sensor {sensor}, D from the {self.derivative}"
                + (f", notch at {self.notch[0]:g} rad/s (damping {self.notch[1]:g})" if self.notch else "")
                + f"; reference {self.reference.describe()}")

    def to_dict(self) -> dict[str, Any]:
        """The [[controller]] table that rebuilds it."""
        d: dict[str, Any] = {"type": self.type, "reference": self.reference.to_dict(), "kp": self.kp,
                             "kd": self.kd}
        if self.type == "pid":
            d["ki"] = self.ki
        d.update(sample_rate=self.sample_rate, actuator=self.actuator, sensor=self.sensor)
        if self.actuator_x is not None:
            d["actuator_x"] = self.actuator_x
        if self.sensor_x is not None:
            d["sensor_x"] = self.sensor_x
        if math.isfinite(self.u_max):
            d["u_max"] = self.u_max
        d["derivative"] = self.derivative
        if self.notch is not None:
            d["notch"] = {"frequency": self.notch[0], "damping": self.notch[1]}
        if self.label:
            d["label"] = self.label
        for key in ("sensor_appendage", "actuator_appendage"):
            if getattr(self, key) is not None:
                d[key] = getattr(self, key)
        return d


def load_profiles(scene) -> tuple:
    """The profiles of a scene's point forces, generalized loads and point moments (a Scene's or a hub
    scene's)."""
    out: list = []
    for group in (scene.point_forces, scene.generalized, scene.point_moments):
        for load in group:
            out.extend(load.profiles)
    return tuple(out)


def breakpoints_of(profiles, t_end: float, extra=()) -> tuple:
    """Sorted unique times inside (0, t_end) where a profile (or an ``extra`` edge) jumps or has a kink."""
    return tuple(sorted({float(b) for p in profiles for b in p.breakpoints if 0.0 < b < t_end}
                        | {float(b) for b in extra if 0.0 < b < t_end}))


def _standard_points(beam: Beam) -> tuple[tuple[str, float], ...]:
    half = 0.5 * beam.length
    return (("l", -half), ("m", 0.0), ("r", half))


@dataclass(frozen=True)
class Scene:
    """Everything a simulation needs besides the model and the numerical options.

    ``points`` always starts with ``("l", −L/2), ("m", 0), ("r", +L/2)`` (added if missing);
    extra output points follow.  ``params`` is a read-only mapping of the parameter values the
    scene was built with (JSON-serialisable); ``window`` an optional ``(t0, t1)`` for plots.
    """

    name: str
    description: str
    beam: Beam
    t_end: float
    dt_out: float = 0.1
    points: tuple[tuple[str, float], ...] = ()
    initial: Initial = Initial()
    point_forces: tuple[PointForce, ...] = ()
    generalized: tuple[GeneralizedLoad, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict, hash=False)
    window: tuple[float, float] | None = None
    controllers: tuple[AttitudeController, ...] = ()
    point_moments: tuple[PointMoment, ...] = ()
    #: a non-uniform beam or one with lumped bodies ([[section]], [[mass]] tables): a free-free
    #: flexbeam.structure.Member whose finite-element modes the model uses; ``beam`` is then the
    #: uniform beam as written in [beam] (or the sections' averages), for estimates only. None: uniform
    member: Any = None

    def __post_init__(self) -> None:
        c = _Checks()
        if not isinstance(self.name, str) or not self.name.strip():
            c.fail("name", self.name, "it must be a non-empty string")
        object.__setattr__(self, "description", str(self.description))
        beam = self.beam if isinstance(self.beam, Beam) else None
        if beam is None:
            c.fail("beam", self.beam, "it must be a flexbeam.structure.modes.Beam")
        t_end = c.number("t_end", self.t_end, gt=0.0, unit="s")
        dt = c.number("dt_out", self.dt_out, gt=0.0, unit="s")
        if t_end is not None and dt is not None:
            if dt > t_end:
                c.fail("dt_out", self.dt_out, f"the output step must be <= t_end = {t_end:g} s")
            elif t_end / dt > _MAX_SAMPLES:
                c.fail("dt_out", self.dt_out, f"t_end/dt_out = {t_end / dt:.3g} output samples; "
                       f"at most {_MAX_SAMPLES:.0e}")
        if t_end is not None:
            object.__setattr__(self, "t_end", t_end)
        if dt is not None:
            object.__setattr__(self, "dt_out", dt)
        if not isinstance(self.initial, Initial):
            c.fail("initial", self.initial, "it must be an Initial")
        elif beam is not None:
            half = 0.5 * beam.length
            for key, amp, what in (("bending", "end_deflection", "end deflection"),
                                   ("axial", "end_displacement", "axial end displacement")):
                for i, (_, a) in enumerate(getattr(self.initial, key)):
                    if abs(a) >= half:
                        c.fail(f"initial.{key}[{i + 1}].{amp}", a, f"the {what} at x = +L/2 must "
                               f"be smaller than L/2 = {half:g} m (small deformations)")

        # output points: the standard three first (recomputed from the beam), then the user's
        std = _standard_points(beam) if beam is not None else ()
        given = tuple(self.points)
        if len(given) >= 3 and all(isinstance(e, tuple) and len(e) == 2 and e[0] == n
                                   for e, n in zip(given[:3], ("l", "m", "r"))):
            given = given[3:]  # a Scene's own points (dataclasses.replace)
        extra: list[tuple[str, float]] = []
        seen: dict[str, int] = {}
        for k, entry in enumerate(given, start=1):
            here = f"points[{k}]"
            try:
                name, x = entry
            except (TypeError, ValueError):
                c.fail(here, entry, "it must be a (name, x) pair")
                continue
            if not isinstance(name, str) or not _POINT_NAME_RE.match(name) \
                    or name in _RESERVED_POINTS:
                c.fail(f"{here}.name", name, "it must be a letter followed by letters, digits or "
                       f"'_', and not one of {', '.join(_RESERVED_POINTS)} (reserved for the "
                       "ends, midpoint and centroid)")
                name = None
            elif name in seen:
                c.fail(f"{here}.name", name, f"it is already used by points[{seen[name]}]")
                name = None
            else:
                seen[name] = k
            xv = c.position(f"{here}.x", x, beam)
            if name is not None and xv is not None:
                extra.append((name, xv))
        object.__setattr__(self, "points", tuple(std) + tuple(extra))

        pfs = []
        for i, pf in enumerate(tuple(self.point_forces), start=1):
            if not isinstance(pf, PointForce):
                c.fail(f"point_forces[{i}]", pf, "it must be a PointForce")
                continue
            if pf.member is not None:
                c.fail(f"point_forces[{i}].member", pf.member, "a free beam has one member: leave member None "
                       "(a member index is for the appendages of a hub scene)")
            x = c.position(f"point_forces[{i}].x", pf.x, beam)
            pfs.append(pf if x is None or x == pf.x else dataclasses.replace(pf, x=x))
        object.__setattr__(self, "point_forces", tuple(pfs))
        gls = tuple(self.generalized)
        for i, gl in enumerate(gls, start=1):
            if not isinstance(gl, GeneralizedLoad):
                c.fail(f"generalized[{i}]", gl, "it must be a GeneralizedLoad")
        object.__setattr__(self, "generalized", gls)
        pms = []
        for i, pm in enumerate(tuple(self.point_moments), start=1):
            if not isinstance(pm, PointMoment):
                c.fail(f"point_moments[{i}]", pm, "it must be a PointMoment")
                continue
            if pm.member is not None:
                c.fail(f"point_moments[{i}].member", pm.member, "a free beam has one member: leave member None "
                       "(a member index is for the appendages of a hub scene)")
            x = c.position(f"point_moments[{i}].x", pm.x, beam)
            pms.append(pm if x is None or x == pm.x else dataclasses.replace(pm, x=x))
        object.__setattr__(self, "point_moments", tuple(pms))
        ctrls = []
        for i, ct in enumerate(tuple(self.controllers), start=1):
            if not isinstance(ct, AttitudeController):
                c.fail(f"controllers[{i}]", ct, "it must be an AttitudeController")
                continue
            kw = {}
            for key in ("sensor_appendage", "actuator_appendage"):
                if getattr(ct, key) is not None:
                    c.fail(f"controllers[{i}].{key}", getattr(ct, key), "a free beam has no appendages: leave it "
                           "out (it names the appendage of a hub scene)")
            for key in ("sensor_x", "actuator_x"):
                v = getattr(ct, key)
                if v is not None:
                    x = c.position(f"controllers[{i}].{key}", v, beam)
                    if x is not None and x != v:
                        kw[key] = x
            if t_end is not None and t_end * ct.sample_rate > _MAX_CONTROL_SAMPLES:
                c.fail(f"controllers[{i}].sample_rate", ct.sample_rate, f"t_end·sample_rate = "
                       f"{t_end * ct.sample_rate:.3g} samples; at most {_MAX_CONTROL_SAMPLES:.0e}")
            ctrls.append(dataclasses.replace(ct, **kw) if kw else ct)
        object.__setattr__(self, "controllers", tuple(ctrls))

        if self.window is not None:
            try:
                w0, w1 = self.window
            except (TypeError, ValueError):
                c.fail("window", self.window, "it must be [t0, t1]")
            else:
                w0 = c.number("window[1]", w0, unit="s")
                w1 = c.number("window[2]", w1, unit="s")
                if w0 is not None and w1 is not None:
                    if not (0.0 <= w0 < w1 and (t_end is None or w1 <= t_end)):
                        c.fail("window", self.window, "it must be [t0, t1] with 0 <= t0 < t1 "
                               + (f"<= t_end = {t_end:g} s" if t_end is not None else ""))
                    object.__setattr__(self, "window", (w0, w1))
        object.__setattr__(self, "params", types.MappingProxyType(dict(self.params)))
        c.raise_if_any()
    # --------------------------------------------------------------------------------------
    def profiles(self) -> tuple[Profile, ...]:
        """All load profiles of the scene."""
        return load_profiles(self)

    def breakpoints(self) -> tuple[float, ...]:
        """Sorted unique times inside (0, t_end) where a load jumps or has a kink."""
        return breakpoints_of(self.profiles(), self.t_end)

    def load_end_time(self) -> float:
        """Time after which every load is exactly zero (0 without loads, inf if never)."""
        ends = [p.support[1] for p in self.profiles() if not p.is_zero]
        return max(ends, default=0.0)

    @property
    def point_names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.points)

    @property
    def n_samples(self) -> int:
        """Number of output samples 0, dt_out, ..., up to t_end (inclusive within rounding)."""
        return int(math.floor(self.t_end / self.dt_out * (1.0 + 1e-12))) + 1

    def output_times(self):
        """The output sampling times (NumPy array)."""
        import numpy as np

        k = np.arange(self.n_samples, dtype=float)
        inv = 1.0 / self.dt_out
        if abs(inv - round(inv)) <= 1e-9 * inv:  # dt_out = 1/n: t = k/n exactly rounded (0.3)
            t = k / round(inv)
        else:
            t = k * self.dt_out
        return np.minimum(t, self.t_end)

    def describe(self) -> str:
        """A multi-line human-readable summary."""
        b = self.beam
        lines = [f"scene {self.name!r}: {self.description}".rstrip(": "),
                 f"  beam: L = {b.length:g} m, M_b = {b.mass:g} kg, F = {b.area:g} m^2, "
                 f"I = {b.inertia:g} m^4, E = {b.youngs_modulus:g} Pa",
                 f"  t_end = {self.t_end:g} s, dt_out = {self.dt_out:g} s"
                 + (f", window = {self.window[0]:g}..{self.window[1]:g} s" if self.window else "")]
        ini = self.initial
        state = [f"{k} = {getattr(ini, k):g}" for k in ("x", "y", "theta", "vx", "vy", "omega")
                 if getattr(ini, k) != 0.0]
        state += [f"bending mode {m}: {d:g} m end deflection" for m, d in ini.bending]
        state += [f"axial mode {m}: {d:g} m end displacement" for m, d in ini.axial]
        lines.append("  initial: " + (", ".join(state) if state else "straight, at rest"))
        for pf in self.point_forces:
            lines.append(f"  {pf.frame} force at x = {pf.x:g} m ({pf.label or 'unnamed'}): "
                         f"fx = {pf.fx.describe()}; fy = {pf.fy.describe()}")
        for gl in self.generalized:
            lines.append(f"  generalized load on {gl.dof} ({gl.label or 'unnamed'}): "
                         f"{gl.profile.describe()}")
        for pm in self.point_moments:
            lines.append(f"  point moment at x = {pm.x:g} m ({pm.label or 'unnamed'}): "
                         f"{pm.moment.describe()}")
        if not self.point_forces and not self.generalized and not self.point_moments:
            lines.append("  no loads")
        for ct in self.controllers:
            lines.append("  " + ct.describe())
        extra = self.points[3:]
        if extra:
            lines.append("  extra output points: "
                         + ", ".join(f"{n} (x = {x:g} m)" for n, x in extra))
        return "\n".join(lines)

    def to_toml(self) -> str:
        """The scene as a TOML document that :func:`load_scene` reads back to an equal scene."""
        return scene_to_toml(self)

    def with_overrides(self, overrides: Mapping[str, Any] | Iterable[str] | None = None,
                       **kwargs: Any) -> "Scene":
        """The scene rebuilt with some parameters changed (same keys as ``--set``).

        Works for built-in scenes (parameters of :data:`BUILTINS` and ``beam.*``) and for TOML
        scenes (dotted document keys; the document is rebuilt from :attr:`params`).
        """
        # rebuilding needs the reader and the built-ins, which sit above this module: through the
        # package (flexbeam.scenes.files.scene_with_overrides)
        from flexbeam.scenes import scene_with_overrides

        return scene_with_overrides(self, overrides, **kwargs)


def couple(moment_profile: Profile | float, beam: Beam, label: str = "couple"
           ) -> tuple[PointForce, PointForce]:
    """SPEC §6's end couple: body-frame forces ∓M/L along A·(0,1) at x = −L/2 / +L/2.

    Their moment about the centroid of the straight beam is M (+ at the right end).
    """
    m = _check_profile("couple moment", moment_profile)
    L = beam.length
    return (PointForce(-0.5 * L, "body", ZERO, m.scaled(-1.0 / L), f"{label} (left end)"),
            PointForce(0.5 * L, "body", ZERO, m.scaled(1.0 / L), f"{label} (right end)"))
