"""Scenes: beam, loads, initial conditions, duration and output points of a simulation.

A :class:`Scene` is a frozen description consumed by the runtime (``flexbeam.simulate``).  Scenes
come from the built-in registry :data:`BUILTINS` (SPEC §6: ``transport``, ``spinup``,
``freespin``, ``endpulse``) or from a TOML file; :func:`load_scene` accepts either, plus the
``--set key=value`` overrides of the command line.  Every problem is reported, before any
integration, as a :class:`flexbeam.errors.SceneError` whose message names the field (as a dotted
path such as ``load[2].fy.t1``), the offending value and what is allowed; a scene with several
mistakes gets all of them in one message (``err.problems`` lists them).

One validation layer: the value rules are :class:`_Checks` (numbers, choices, positions on the
beam, mode lists), used by the dataclasses' ``__post_init__`` (and the profiles' own checks); the
TOML reader :class:`_Reader` checks the structure only and maps the dataclasses' problems back to
document paths.  (pydantic was considered: its discriminated unions would give the field paths,
but not today's messages -- the suggestions, the units, the --set attribution -- without a custom
error layer of the same size, and the dataclasses are the public API.)

Conventions
-----------
SI units.  Material coordinate x ∈ [−L/2, L/2] (centroid at 0, right end +L/2).  Point forces are
either *inertial* (dead forces: components along the inertial X, Y axes) or *body* (components
along the floating-frame axes A·(1,0), A·(0,1); they turn with the beam).  Generalized loads act
directly on one generalized coordinate: ``x``, ``y``, ``theta``, ``q1``.., ``eta1``...
Initial modal perturbations are given physically: the end deflection (bending) or end axial
displacement at x = +L/2 in metres, mode indices 1-based.

TOML schema (full reference and example in docs/scenes.md)
----------------------------------------------------------
Top level::

    name = "my_scene"            # optional, default: the file name without .toml
    description = "..."          # optional
    t_end = 60.0                 # required, s, > 0
    dt_out = 0.1                 # optional, s, 0 < dt_out <= t_end (default 0.1)
    window = [40.0, 60.0]        # optional plot window [t0, t1], 0 <= t0 < t1 (clipped to t_end)

    [beam]                       # optional overrides of the paper's beam (all > 0)
    length = 200.0               # m
    mass = 600.0                 # kg
    area = 1.0                   # m^2
    inertia = 0.0833333333       # m^4
    youngs_modulus = 181.72e6    # Pa

    [initial]                    # optional, all default 0 (straight beam at rest at the origin)
    x = 0.0, y = 0.0, theta = 0.0, vx = 0.0, vy = 0.0, omega = 0.0   # m, rad, m/s, rad/s
    bending = [{mode = 1, end_deflection = 0.1}]     # m at x = +L/2, mode >= 1
    axial = [{mode = 1, end_displacement = 0.001}]   # m at x = +L/2, mode >= 1

    [[load]]                     # any number of loads; type selects the other keys
    type = "point_force"         # x (m or "left"/"middle"/"right"), frame ("inertial" | "body",
    x = "right"                  # default "inertial"), fx, fy (profiles, default 0; at least one)
    frame = "inertial"
    fy = {kind = "pulse", value = 50.0, t0 = 0.0, t1 = 4.0}
    label = "thruster"           # optional, every load type

    [[load]]
    type = "couple"              # moment (profile, N·m): end forces ±M/L along the body y axis
    moment = {kind = "cosine_torque", amplitude = 1.0e5, T_e = 20.0}

    [[load]]
    type = "torque"              # profile (N·m): a generalized load on theta
    profile = 100.0

    [[load]]
    type = "generalized"         # dof ("x", "y", "theta", "q<k>", "eta<k>") and profile
    dof = "eta1"
    profile = {kind = "table", t = [0.0, 1.0, 2.0], value = [0.0, 5.0, 0.0]}

    [[load]]
    type = "point_moment"        # x (m or "left"/"middle"/"right"), moment (profile, N·m,
    x = 0.0                      # counter-clockwise) on the cross-section: a wheel or a CMG
    moment = 10.0

    [[point]]                    # extra output points (columns x<name>, y<name>)
    name = "q1"
    x = 50.0

Profiles are a number (a constant) or an inline table with ``kind``: ``constant`` (value),
``pulse`` (value, t0 = 0, t1), ``ramp_acceleration`` (V, tau, T_e), ``cosine_torque``
(amplitude, T_e), ``table`` (t, value), ``scaled`` (factor, profile), ``sum`` (terms); every kind
also takes an optional ``scale`` factor (default 1).  Array elements are numbered from 1 in
messages and in ``--set`` keys: ``load[1]`` is the first ``[[load]]`` table.

Overrides (``--set key=value``): for built-ins, the keys of the scene's parameters (see
:data:`BUILTINS`) and ``beam.length`` .. ``beam.youngs_modulus``; for TOML scenes, the dotted path
of any key of the document (``t_end``, ``beam.mass``, ``load[2].fy.t1``, ``initial.omega``),
applied before validation.  Values are TOML literals (``1.2``, ``true``, ``[0, 1]``, ``"body"``),
simple arithmetic with ``pi`` and ``e`` (``pi/2``, ``1.2*1.25667``) or a bare word (``body``).
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import math
import numbers
import operator
import os
import re
import tomllib
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, NamedTuple

from flexbeam.errors import OptionError, ParameterError, SceneError
from flexbeam.structure.modes import MAX_MODES, Beam, first_bending_frequency
from flexbeam.scenes.profiles import (
    ZERO,
    Constant,
    CosineTorque,
    Profile,
    Pulse,
    Slew,
    SmoothedRampAcceleration,
    Sum,
    Table,
    as_profile,
)

__all__ = [
    "Initial",
    "PointForce",
    "GeneralizedLoad",
    "AttitudeController",
    "Scene",
    "couple",
    "BUILTINS",
    "BEAM_PARAMETERS",
    "PARAMETER_HELP",
    "builtin_scene",
    "builtin_defaults",
    "load_scene",
    "parse_set_options",
    "parse_value",
    "scene_to_document",
    "scene_to_toml",
    "dumps_toml",
    "EXAMPLE_SCENE",
]

#: Frames of point forces.
FRAMES = ("inertial", "body")
#: Controller types, actuators, sensors and derivative sources of [[controller]] tables.
CONTROLLER_TYPES = ("pd", "pid")
ACTUATORS = ("torque", "couple", "point_moment")
SENSORS = ("frame", "tangent")
DERIVATIVES = ("rate", "difference")
_MAX_CONTROL_SAMPLES = 10_000_000
#: Beam parameters overridable in every scene (dotted key -> Beam field).
BEAM_PARAMETERS = ("length", "mass", "area", "inertia", "youngs_modulus")
_BEAM_UNITS = {"length": "m", "mass": "kg", "area": "m^2", "inertia": "m^4",
               "youngs_modulus": "Pa"}
#: The example user scene shipped with the package.
EXAMPLE_SCENE = Path(__file__).with_name("example_user.toml")

_DOF_RE = re.compile(r"^(x|y|theta|q[1-9][0-9]*|eta[1-9][0-9]*)$")
_POINT_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_RESERVED_POINTS = ("l", "m", "r", "c")
_X_TOL = 1e-9  # relative (× L) tolerance for points just outside the beam
_MAX_SAMPLES = 10_000_000
_NAMED_X = {"left": -0.5, "middle": 0.0, "right": 0.5}


# ============================================================================================
# small helpers
# ============================================================================================
def _show(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _suggest(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _scene_error(message: str, path: str | None = None, value: Any = None) -> SceneError:
    err = SceneError(message)
    err.path = path
    err.value = value
    return err


class _Problem(NamedTuple):
    path: str  #: dotted path of the field ("t_end", "load[2].fy.t1"), "" for the whole scene
    value: Any
    requirement: str | None  #: "it must be ..." (message: path = value is not allowed: ...)
    text: str | None = None  #: a complete message instead (unknown key, missing key)

    def line(self) -> str:
        if self.text is not None:
            return self.text
        return f"{self.path} = {_show(self.value)} is not allowed: {self.requirement}"

    def moved(self, prefix: str) -> "_Problem":
        """The problem with its path (and message) under ``prefix`` (``load[2]``)."""
        if not prefix:
            return self
        path = f"{prefix}.{self.path}" if self.path else prefix
        text = self.text
        if text is not None and self.path and text.startswith(self.path):
            text = path + text[len(self.path):]
        return self._replace(path=path, text=text)


class _Checks:
    """The value rules of scenes, in one place: each check records a problem instead of raising,
    so that every mistake of a scene is reported in one :class:`SceneError`."""

    def __init__(self) -> None:
        self.problems: list[_Problem] = []

    def __bool__(self) -> bool:
        return bool(self.problems)

    def fail(self, path: str, value: Any, requirement: str) -> None:
        self.problems.append(_Problem(path, value, requirement))

    def note(self, path: str, text: str, value: Any = None) -> None:
        self.problems.append(_Problem(path, value, None, text))

    def failed(self, path: str) -> bool:
        """Whether a problem was recorded at ``path`` or below it."""
        return any(p.path == path or p.path.startswith((path + ".", path + "["))
                   for p in self.problems)

    def absorb(self, exc: SceneError, prefix: str = "", fallback: str | None = None) -> None:
        """Record the problems of a SceneError (of a dataclass or a profile) under ``prefix``."""
        probs = getattr(exc, "problems", None)
        if probs:
            self.problems.extend(p.moved(prefix) for p in probs)
        elif getattr(exc, "field", None) is not None:  # a profile constructor's error
            self.problems.append(_Problem(exc.field, exc.value, exc.requirement).moved(prefix))
        else:
            self.note(prefix or (fallback or ""), f"{prefix}: {exc}" if prefix else str(exc),
                      getattr(exc, "value", None))

    def raise_if_any(self, what: str = "") -> None:
        if self.problems:
            raise self.error(what)

    def error(self, what: str = "", prefix_of=None) -> SceneError:
        """One SceneError with every problem (``what``: e.g. "scene file 'x.toml'";
        ``prefix_of(problem)``: a text put before a problem's line, e.g. its --set option)."""
        lines = [(prefix_of(p) if prefix_of else "") + p.line() for p in self.problems]
        head = f"{what}: " if what else ""
        if len(lines) == 1:
            pre = prefix_of(self.problems[0]) if prefix_of else ""
            msg = (pre + head + self.problems[0].line()) if pre else head + lines[0]
        else:
            msg = (f"{head}{len(lines)} problems:\n" + "\n".join(f"  - {ln}" for ln in lines))
        err = _scene_error(msg, self.problems[0].path, self.problems[0].value)
        err.problems = list(self.problems)
        return err

    # ---- the rules ---------------------------------------------------------------------------
    def number(self, path: str, value: Any, *, gt: float | None = None, ge: float | None = None,
               finite: bool = True, unit: str = "") -> float | None:
        """A real number (not a bool), finite unless ``finite=False``, > gt, >= ge."""
        u = f" ({unit})" if unit else ""
        su = f" {unit}" if unit else ""
        if not _is_real(value):
            kind = type(value).__name__
            kind = {"str": "a string", "bool": "a boolean", "dict": "a table", "list": "an array",
                    "tuple": "an array", "NoneType": "nothing"}.get(kind, kind)
            self.fail(path, value, f"it must be a number{u} (got {kind})")
            return None
        v = float(value)
        if math.isnan(v) or (finite and not math.isfinite(v)):
            self.fail(path, value, f"it must be a finite number{u}")
            return None
        if gt is not None and not v > gt:
            self.fail(path, value, f"it must be > {gt:g}{su}")
            return None
        if ge is not None and not v >= ge:
            self.fail(path, value, f"it must be >= {ge:g}{su}")
            return None
        return v

    def choice(self, path: str, value: Any, choices: Iterable[str]) -> str | None:
        choices = tuple(choices)
        if not isinstance(value, str) or value not in choices:
            self.fail(path, value, f"it must be one of {', '.join(map(repr, choices))}"
                      + (_suggest(value, choices) if isinstance(value, str) else ""))
            return None
        return value

    def position(self, path: str, value: Any, beam: Beam | None) -> float | None:
        """A material coordinate [m] on the beam, or 'left' / 'middle' / 'right'."""
        if isinstance(value, str):
            if value not in _NAMED_X:
                self.fail(path, value, "it must be a material coordinate in m or one of "
                          f"{', '.join(map(repr, _NAMED_X))}" + _suggest(value, _NAMED_X))
                return None
            return None if beam is None else _NAMED_X[value] * beam.length
        x = self.number(path, value, unit="m")
        if x is None or beam is None:
            return x
        half = 0.5 * beam.length
        if abs(x) > half * (1.0 + 2.0 * _X_TOL):
            self.fail(path, value, "the point is not on the beam: material points must lie in "
                      f"[-L/2, L/2] = [{-half:g}, {half:g}] m")
            return None
        return min(max(x, -half), half)

    def modes(self, path: str, items: Any, amp_key: str) -> tuple[tuple[int, float], ...]:
        """((mode, amplitude), ...) with distinct integer modes in 1..MAX_MODES."""
        try:
            entries = list(items)
        except TypeError:
            self.fail(path, items, "it must be a sequence of (mode, amplitude) pairs")
            return ()
        out: list[tuple[int, float]] = []
        seen: dict[int, int] = {}
        for i, entry in enumerate(entries):
            here = f"{path}[{i + 1}]"
            try:
                mode, amp = entry
            except (TypeError, ValueError):
                self.fail(here, entry, "it must be a (mode, amplitude) pair")
                continue
            if isinstance(mode, bool) or not isinstance(mode, numbers.Integral) \
                    or not 1 <= mode <= MAX_MODES:
                self.fail(f"{here}.mode", mode, f"it must be an integer mode index in 1..{MAX_MODES}")
                mode = None
            elif int(mode) in seen:
                self.fail(f"{here}.mode", mode,
                          f"mode {mode} is already given in {path}[{seen[int(mode)]}]")
                mode = None
            else:
                seen[int(mode)] = i + 1
            a = self.number(f"{here}.{amp_key}", amp, unit="m")
            if mode is not None and a is not None:
                out.append((int(mode), a))
        return tuple(out)

    def profile(self, path: str, p: Any) -> Profile | None:
        try:
            return as_profile(p)
        except SceneError:
            self.fail(path, p, "it must be a profile (flexbeam.scenes.profiles) or a number")
            return None


def _check_profile(what: str, p: Any) -> Profile:
    c = _Checks()
    prof = c.profile(what, p)
    c.raise_if_any()
    return prof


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
        new = _overrides_mapping(overrides)
        new.update(kwargs)
        if "source" in self.params:  # a TOML scene: params hold the whole document
            doc = _unflatten({k: v for k, v in self.params.items() if k != "source"})
            return _scene_from_document(doc, str(self.params["source"]), new)
        if self.name in BUILTINS:
            merged = dict(self.params)
            for key, value in new.items():
                merged[key] = parse_value(value) if isinstance(value, str) else value
            return builtin_scene(self.name, **merged)
        raise _scene_error(f"scene {self.name!r} was not built from a built-in or a TOML file; "
                           "use dataclasses.replace to change it")


def couple(moment_profile: Profile | float, beam: Beam, label: str = "couple"
           ) -> tuple[PointForce, PointForce]:
    """SPEC §6's end couple: body-frame forces ∓M/L along A·(0,1) at x = −L/2 / +L/2.

    Their moment about the centroid of the straight beam is M (+ at the right end).
    """
    m = _check_profile("couple moment", moment_profile)
    L = beam.length
    return (PointForce(-0.5 * L, "body", ZERO, m.scaled(-1.0 / L), f"{label} (left end)"),
            PointForce(0.5 * L, "body", ZERO, m.scaled(1.0 / L), f"{label} (right end)"))


# ============================================================================================
# built-in scenes (SPEC §6)
# ============================================================================================
class Builtin(NamedTuple):
    description: str
    defaults: Mapping[str, float]
    builder: Callable[[Mapping[str, float], Beam], Scene]


def _require(scene: str, p: Mapping[str, float], name: str, ok: bool, requirement: str) -> None:
    if not ok:
        raise _scene_error(f"scene {scene!r}: parameter {name} = {_show(p[name])} is not allowed: "
                           f"{requirement}", name, p[name])


def _build_transport(p: Mapping[str, float], beam: Beam) -> Scene:
    T_e, tau = p["T_e"], p["tau"]
    _require("transport", p, "T_e", T_e > 0.0, "the transport time must be > 0 s")
    _require("transport", p, "tau", tau > 0.0, "the smoothing time must be > 0 s")
    _require("transport", p, "tau", tau <= T_e, f"the smoothing time must be <= T_e = {T_e!r} s")
    ax = SmoothedRampAcceleration(p["X_m"] / T_e, tau, T_e)
    ay = SmoothedRampAcceleration(p["Y_m"] / T_e, tau, T_e)
    ath = SmoothedRampAcceleration(p["theta_m"] / T_e, tau, T_e)
    half_mass = 0.5 * beam.mass
    L = beam.length
    fx, fy = ax.scaled(half_mass), ay.scaled(half_mass)
    forces = (PointForce(-0.5 * L, "inertial", fx, fy, "left thruster, translation (M_b a/2)"),
              PointForce(0.5 * L, "inertial", fx, fy, "right thruster, translation (M_b a/2)"))
    forces += couple(ath.scaled(beam.J_s), beam, "thrusters, rotation (J_s theta_dd)")
    t_end = p["t_end"]
    w0 = T_e - 5.0
    window = (w0, t_end) if 0.0 <= w0 < t_end else None
    return Scene(
        name="transport",
        description=(f"paper case 1: transport by X_m = {p['X_m']:g} m, Y_m = {p['Y_m']:g} m, "
                     f"theta_m = {p['theta_m']:g} rad in T_e = {T_e:g} s along the ramp (27) "
                     f"smoothed over tau = {tau:g} s (rigid-body inverse dynamics, end thrusters)"),
        beam=beam, t_end=t_end, dt_out=p["dt_out"], point_forces=forces, window=window)


def _perturbation(p: Mapping[str, float], scene: str, beam: Beam) -> tuple[tuple[int, float], ...]:
    d = p["perturbation"]
    _require(scene, p, "perturbation", abs(d) < 0.5 * beam.length,
             f"the mode-1 end deflection must be smaller than L/2 = {0.5 * beam.length:g} m")
    return ((1, d),) if d != 0.0 else ()


def _build_spinup(p: Mapping[str, float], beam: Beam) -> Scene:
    T_e = p["T_e"]
    _require("spinup", p, "T_e", T_e > 0.0, "the spin-up time must be > 0 s")
    omega_c = first_bending_frequency(beam)
    torque = CosineTorque(p["fac"] * beam.J_s * omega_c / T_e, T_e)
    t_end = p["t_end"]
    return Scene(
        name="spinup",
        description=(f"paper case 2: spin-up by the torque (28) to fac·omega_c = {p['fac']:g} × "
                     f"{omega_c:.6g} rad/s in T_e = {T_e:g} s (end couple), mode-1 end "
                     f"deflection {p['perturbation']:g} m"),
        beam=beam, t_end=t_end, dt_out=p["dt_out"],
        initial=Initial(bending=_perturbation(p, "spinup", beam)),
        point_forces=couple(torque, beam, "spin-up torque (28)"),
        window=(T_e, t_end) if T_e < t_end else None)


def _build_freespin(p: Mapping[str, float], beam: Beam) -> Scene:
    omega_c = first_bending_frequency(beam)
    return Scene(
        name="freespin",
        description=(f"free spin at fac·omega_c = {p['fac']:g} × {omega_c:.6g} rad/s, no loads, "
                     f"mode-1 end deflection {p['perturbation']:g} m"),
        beam=beam, t_end=p["t_end"], dt_out=p["dt_out"],
        initial=Initial(omega=p["fac"] * omega_c, bending=_perturbation(p, "freespin", beam)))


def _build_endpulse(p: Mapping[str, float], beam: Beam) -> Scene:
    _require("endpulse", p, "duration", p["duration"] > 0.0, "the pulse duration must be > 0 s")
    force = PointForce(0.5 * beam.length, "inertial", ZERO, Pulse(p["force"], 0.0, p["duration"]),
                       "end pulse")
    return Scene(
        name="endpulse",
        description=(f"at rest; dead force F_Y = {p['force']:g} N on the right end for "
                     f"0 <= t < {p['duration']:g} s"),
        beam=beam, t_end=p["t_end"], dt_out=p["dt_out"], point_forces=(force,))


def _build_towed(p: Mapping[str, float], beam: Beam) -> Scene:
    """A constant force along the beam's axis at one end (issue 22: inertial relief)."""
    for flag in ("body", "push"):
        _require("towed", p, flag, p[flag] in (0.0, 1.0), "it must be 0 or 1")
    _require("towed", p, "t_end", p["t_end"] > 0.0, "the end time must be > 0 s")
    push = p["push"] == 1.0
    x = -0.5 * beam.length if push else 0.5 * beam.length
    frame = "body" if p["body"] == 1.0 else "inertial"
    how = "pushed from behind (left end)" if push else "towed by the right end"
    kind = "body-frame (follower) force along the axis" if frame == "body" else "dead force along X (the initial axis)"
    force = PointForce(x, frame, Constant(p["force"]), ZERO, f"{'push' if push else 'tow'} force")
    return Scene(
        name="towed",
        description=(f"{how}: {kind}, F = {p['force']:g} N from t = 0, mode-1 end deflection "
                     f"{p['perturbation']:g} m"),
        beam=beam, t_end=p["t_end"], dt_out=p["dt_out"],
        initial=Initial(bending=_perturbation(p, "towed", beam)), point_forces=(force,))


def _build_slew(p: Mapping[str, float], beam: Beam) -> Scene:
    t_slew, wc, zeta, rate = p["t_slew"], p["bandwidth"], p["damping"], p["sample_rate"]
    _require("slew", p, "t_slew", t_slew > 0.0, "the slew time must be > 0 s")
    _require("slew", p, "bandwidth", wc > 0.0, "the bandwidth must be > 0 rad/s")
    _require("slew", p, "damping", zeta >= 0.0, "the damping ratio must be >= 0")
    _require("slew", p, "sample_rate", rate > 0.0, "the sample rate must be > 0 Hz")
    _require("slew", p, "u_max", p["u_max"] > 0.0, "the torque limit must be > 0 N m")
    _require("slew", p, "tangent_sensor", p["tangent_sensor"] in (0.0, 1.0),
             "it must be 0 (frame angle) or 1 (tangent angle at sensor_x)")
    _require("slew", p, "notch", p["notch"] >= 0.0, "it must be 0 (no notch) or the notch frequency > 0 rad/s")
    J = beam.J_s
    tangent = p["tangent_sensor"] == 1.0
    ctrl = AttitudeController(
        Slew(p["angle"], 0.0, t_slew), kp=J * wc * wc, kd=2.0 * zeta * J * wc, sample_rate=rate,
        actuator="couple", sensor="tangent" if tangent else "frame",
        sensor_x=p["sensor_x"] if tangent else None, u_max=p["u_max"],
        notch=(p["notch"], p["notch_damping"]) if p["notch"] > 0.0 else None,
        label="attitude PD tuned on the rigid body")
    sensor = f"tangent angle at x = {p['sensor_x']:g} m" if tangent else "frame angle"
    return Scene(
        name="slew",
        description=(f"rest-to-rest slew by {p['angle']:g} rad in {t_slew:g} s (cycloidal reference): a PD "
                     f"tuned on the rigid body (J_s = {J:g} kg m^2, bandwidth {wc:g} rad/s, damping {zeta:g}; "
                     f"kp = J_s wc^2, kd = 2 zeta J_s wc) at {rate:g} Hz, end-couple actuator "
                     f"|u| <= {p['u_max']:g} N m, {sensor}"
                     + (f", notch at {p['notch']:g} rad/s" if p["notch"] > 0.0 else "")),
        beam=beam, t_end=p["t_end"], dt_out=p["dt_out"], controllers=(ctrl,),
        window=(t_slew, p["t_end"]) if t_slew < p["t_end"] else None)


def _build_kane(p: Mapping[str, float], beam: Beam):
    from flexbeam.scenes.hub import kane_scene

    _require("kane", p, "t_s", p["t_s"] > 0.0, "the spin-up time must be > 0 s")
    _require("kane", p, "hub_radius", p["hub_radius"] >= 0.0, "the hub radius must be >= 0 m")
    return kane_scene(p["omega_s"], p["t_s"], p["t_end"], p["dt_out"], beam, p["hub_radius"])


class _Prefixed:
    """A _Checks view that files problems under a path prefix (the beam of an appendage)."""

    def __init__(self, checks, prefix):
        self.c, self.prefix = checks, prefix

    def number(self, path, value, **kw):
        return self.c.number(f"{self.prefix}.{path.split('.', 1)[-1]}", value, **kw)


def _ro(d: dict) -> Mapping[str, float]:
    return types.MappingProxyType(d)


#: Built-in scenes: name -> (description, defaults, builder(params, beam) -> Scene).
#: Every scene also accepts the beam parameters ``beam.length`` ... ``beam.youngs_modulus``.
BUILTINS: Mapping[str, Builtin] = types.MappingProxyType({
    "transport": Builtin(
        "paper case 1: on-orbit transport along the smoothed ramp (27) by end thrusters",
        _ro({"X_m": 200.0, "Y_m": 200.0, "theta_m": math.pi / 2, "T_e": 200.0, "tau": 5.0,
             "t_end": 230.0, "dt_out": 0.1}),
        _build_transport),
    "spinup": Builtin(
        "paper case 2: spin-up by the torque (28) to fac times the critical rate omega_c",
        _ro({"fac": 0.8, "T_e": 20.0, "t_end": 60.0, "perturbation": 0.1, "dt_out": 0.1}),
        _build_spinup),
    "freespin": Builtin(
        "free spin at fac times omega_c from a mode-1 perturbation, no loads",
        _ro({"fac": 0.8, "t_end": 60.0, "perturbation": 0.1, "dt_out": 0.1}),
        _build_freespin),
    "endpulse": Builtin(
        "at rest; dead force F_Y on the right end for 0 <= t < duration",
        _ro({"force": 50.0, "duration": 4.0, "t_end": 20.0, "dt_out": 0.1}),
        _build_endpulse),
    "towed": Builtin(
        "a constant force along the axis at one end (towed or pushed), from a mode-1 perturbation",
        _ro({"force": 2000.0, "perturbation": 0.5, "body": 0.0, "push": 0.0, "t_end": 40.0, "dt_out": 0.1}),
        _build_towed),
    "slew": Builtin(
        "closed loop: rest-to-rest 90 deg slew in 60 s by a PD tuned on the rigid body (end couple)",
        _ro({"angle": math.pi / 2, "t_slew": 60.0, "bandwidth": 0.1, "damping": 0.7,
             "sample_rate": 10.0, "u_max": 2.0e4, "tangent_sensor": 0.0, "sensor_x": 0.0,
             "notch": 0.0, "notch_damping": 0.5, "t_end": 120.0, "dt_out": 0.1}),
        _build_slew),
    "kane": Builtin(
        "hub with a cantilever (Kane, Ryan & Banerjee 1987): prescribed spin-up to omega_s in t_s",
        _ro({"omega_s": 6.0, "t_s": 15.0, "hub_radius": 0.0, "t_end": 20.0, "dt_out": 0.05,
             "beam.length": 10.0, "beam.mass": 12.0, "beam.area": 4e-4, "beam.inertia": 2e-7,
             "beam.youngs_modulus": 7e10}),
        _build_kane),
})
#: Kane's beam: the default of an [[appendage]]'s beam parameters
_KANE = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)

#: One-line help of every built-in parameter (units in brackets).
PARAMETER_HELP: Mapping[str, str] = types.MappingProxyType({
    "X_m": "X displacement of the centroid [m]",
    "Y_m": "Y displacement of the centroid [m]",
    "theta_m": "rotation [rad]",
    "T_e": "ramp / torque duration [s]",
    "tau": "smoothing time of each velocity jump [s], 0 < tau <= T_e",
    "t_end": "end time [s]",
    "dt_out": "output sampling step [s]",
    "fac": "final spin rate / critical rate omega_c (first bending frequency, computed)",
    "perturbation": "initial mode-1 end deflection at x = +L/2 [m]",
    "force": "end force [N]: F_Y on the right end (endpulse); along the axis (towed)",
    "body": "towed: 0 a dead force along X (the initial axis), 1 a body-frame force along the beam's axis",
    "push": "towed: 0 pull at the right end (towed), 1 push at the left end (pushed from behind)",
    "duration": "pulse duration [s]",
    "angle": "slew angle [rad]",
    "t_slew": "slew duration [s] (cycloidal rest-to-rest reference)",
    "bandwidth": "rigid-body bandwidth wc of the PD [rad/s]: kp = J_s wc^2, kd = 2 damping J_s wc",
    "damping": "damping ratio of the rigid-body PD tuning",
    "sample_rate": "controller sample rate [Hz] (zero-order hold)",
    "u_max": "actuator limit |u| <= u_max [N m]",
    "tangent_sensor": "0: measure the frame angle theta; 1: the tangent angle at sensor_x",
    "sensor_x": "station of the tangent sensor [m] (with tangent_sensor = 1)",
    "notch": "notch frequency on the measurement [rad/s] (0: no notch)",
    "notch_damping": "damping of the notch's poles (its width)",
    "omega_s": "final spin rate of the hub's prescribed spin-up [rad/s] (kane)",
    "t_s": "spin-up time T_s [s] (kane)",
    "hub_radius": "hub radius r: the beam's root is at x = r [m] (kane)",
    "beam.length": "beam length L [m]",
    "beam.mass": "beam mass M_b [kg]",
    "beam.area": "section area F [m^2]",
    "beam.inertia": "section second moment I [m^4]",
    "beam.youngs_modulus": "Young's modulus E [Pa]",
    "beam.damping": "Kelvin-Voigt structural damping beta [s]: mode k gets zeta_k = beta omega_k / 2 (0: undamped)",
})


def _beam_defaults() -> dict[str, float]:
    b = Beam.paper()
    return {**{f"beam.{k}": float(getattr(b, k)) for k in BEAM_PARAMETERS}, "beam.damping": 0.0}


def builtin_defaults(name: str) -> dict[str, float]:
    """All parameters of a built-in scene with their defaults (scene parameters, then beam.*)."""
    _builtin_entry(name)
    own = BUILTINS[name].defaults  # a scene may set its own beam defaults (kane)
    return {**own, **_beam_defaults(), **{k: v for k, v in own.items() if k.startswith("beam.")}}


def _builtin_entry(name: str) -> Builtin:
    if name not in BUILTINS:
        raise _scene_error(
            f"unknown scene {name!r}: built-in scenes are {', '.join(BUILTINS)} (or give the path "
            "of a .toml scene file)" + _suggest(name, BUILTINS), "scene", name)
    return BUILTINS[name]


_PAPER = Beam.paper()


def _make_beam(values: Mapping[str, Any], checks: "_Checks") -> Beam | None:
    """The beam of the given parameters (each a finite number > 0; ``damping`` >= 0 [s] and
    ``modal_damping`` a list of ratios in [0, 1) when given), None if one is not."""
    kw = {k: checks.number(f"beam.{k}", values[k], gt=0.0, unit=_BEAM_UNITS[k])
          for k in BEAM_PARAMETERS}
    if "damping" in values:
        kw["damping"] = checks.number("beam.damping", values["damping"], ge=0.0, unit="s")
    if "modal_damping" in values:
        z = values["modal_damping"]
        if not isinstance(z, list):
            checks.fail("beam.modal_damping", z, "it must be an array of damping ratios, one per "
                        "bending mode (e.g. [0.005, 0.01])")
            kw["modal_damping"] = None
        else:
            vals = [checks.number(f"beam.modal_damping[{i}]", v, ge=0.0) for i, v in enumerate(z, 1)]
            for i, v in enumerate(vals, 1):
                if v is not None and not v < 1.0:
                    checks.fail(f"beam.modal_damping[{i}]", v, "a damping ratio must be < 1 (critical "
                                "damping is 1; structures have 0.001 to 0.05)")
                    vals[i - 1] = None
            kw["modal_damping"] = None if any(v is None for v in vals) else tuple(vals)
    return None if any(v is None for v in kw.values()) else Beam(**kw)


def builtin_scene(name: str, **params: Any) -> Scene:
    """Build a built-in scene (SPEC §6) with some parameters overridden.

    ``params`` use the names of :func:`builtin_defaults` (beam parameters with their dotted
    names, e.g. ``builtin_scene("spinup", fac=1.2, **{"beam.mass": 700})``).
    """
    entry = _builtin_entry(name)
    allowed = builtin_defaults(name)
    values: dict[str, float] = dict(allowed)
    for key, value in params.items():
        if key not in allowed:
            raise _scene_error(
                f"scene {name!r}: unknown parameter {key!r} (= {_show(value)}); allowed: "
                f"{', '.join(allowed)}" + _suggest(key, allowed), key, value)
        if not _is_real(value) or not math.isfinite(float(value)):
            raise _scene_error(f"scene {name!r}: parameter {key} = {_show(value)} is not allowed: "
                               "it must be a finite number", key, value)
        values[key] = float(value)
    checks = _Checks()
    beam = _make_beam({**{k: values[f"beam.{k}"] for k in BEAM_PARAMETERS}, "damping": values["beam.damping"]},
                      checks)
    checks.raise_if_any(f"scene {name!r}")
    try:
        scene = entry.builder(values, beam)
    except SceneError as exc:
        msg = str(exc)
        if not msg.startswith("scene "):
            many = len(getattr(exc, "problems", ())) > 1
            msg = f"scene {name!r}: " + ("" if many else "parameter ") + msg
        raise _scene_error(msg, getattr(exc, "path", None), getattr(exc, "value", None)) from None
    return dataclasses.replace(scene, params=values)


# ============================================================================================
# --set values and keys
# ============================================================================================
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_NAMES = {"pi": math.pi, "e": math.e, "inf": math.inf}


def _eval_expr(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _eval_expr(node.body)
    if isinstance(node, ast.Constant) and _is_real(node.value):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
        return _UNOPS[type(node.op)](_eval_expr(node.operand))
    raise ValueError("not an arithmetic expression")


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value: a TOML literal, arithmetic with pi/e, or else the bare string."""
    s = text.strip()
    if not s:
        return s
    try:
        return tomllib.loads(f"v = {s}")["v"]
    except tomllib.TOMLDecodeError:
        pass
    try:
        value = _eval_expr(ast.parse(s, mode="eval"))
    except (SyntaxError, ValueError, TypeError, ZeroDivisionError, OverflowError, RecursionError):
        return s
    return value


def parse_set_options(items: Iterable[str]) -> dict[str, str]:
    """Split ``--set`` strings ``key=value`` into a dict (later keys win)."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise _scene_error(f"--set {item!r} is not allowed: expected key=value "
                               "(e.g. --set fac=1.2, --set beam.mass=700, --set load[1].fy.t1=4)",
                               "--set", item)
        _split_key(key, item)  # syntax check
        out[key] = value.strip()
    return out


def _overrides_mapping(overrides: Mapping[str, Any] | Iterable[str] | None) -> dict[str, Any]:
    if overrides is None:
        return {}
    if isinstance(overrides, Mapping):
        return dict(overrides)
    if isinstance(overrides, str):
        return dict(parse_set_options([overrides]))
    return dict(parse_set_options(overrides))


_SEG_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\s*[0-9]+\s*\])*)$")


def _split_key(key: str, original: str | None = None) -> list[str | int]:
    """'load[2].fy.t1' or 'load.2.fy.t1' -> ['load', 2, 'fy', 't1'] (indices 1-based)."""
    parts: list[str | int] = []
    for seg in key.strip().split("."):
        seg = seg.strip()
        if seg.isdigit():
            parts.append(int(seg))
            continue
        m = _SEG_RE.match(seg)
        if not m:
            raise _scene_error(
                f"--set {original or key!r} is not allowed: {key!r} is not a key path (use "
                "dotted names with 1-based [index] for arrays, e.g. load[2].fy.t1)", "--set", key)
        parts.append(m.group(1))
        parts.extend(int(i.strip()) for i in re.findall(r"\[\s*([0-9]+)\s*\]", m.group(2)))
    if any(isinstance(p, int) and p < 1 for p in parts):
        raise _scene_error(f"--set {original or key!r} is not allowed: array indices start at 1",
                           "--set", key)
    if isinstance(parts[0], int):
        raise _scene_error(f"--set {original or key!r} is not allowed: a key path must start "
                           "with a name", "--set", key)
    return parts


def _join(parts: Iterable[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _apply_override(doc: dict, key: str, value: Any, source: str) -> str:
    parts = _split_key(key)
    node: Any = doc
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        here = _join(parts[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or not 1 <= part <= len(node):
                count = len(node) if isinstance(node, list) else 0
                raise _scene_error(f"--set {key}: {here} does not exist in {source} (it has "
                                   f"{count} entr{'y' if count == 1 else 'ies'})", here, value)
            node = node[part - 1]
        else:
            if not isinstance(node, dict):
                raise _scene_error(f"--set {key}: {_join(parts[:i]) or 'the document'} is not a "
                                   "table", here, value)
            if part not in node:
                if isinstance(nxt, int):
                    raise _scene_error(f"--set {key}: {source} has no {part!r} array", here, value)
                node[part] = {}
            node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not 1 <= last <= len(node):
            raise _scene_error(f"--set {key}: {_join(parts)} does not exist in {source}",
                               _join(parts), value)
        node[last - 1] = value
    else:
        if not isinstance(node, dict):
            raise _scene_error(f"--set {key}: {_join(parts[:-1])} is not a table", _join(parts),
                               value)
        node[last] = value
    return _join(parts)


# ============================================================================================
# TOML scenes
# ============================================================================================
_MISSING = object()
TOP_KEYS = ("name", "description", "t_end", "dt_out", "window", "beam", "initial", "load",
            "point", "controller", "section", "mass")
#: [[section]]: a piece [x0, x1] of the beam (x from the mid-span) with its own properties (each a
#: number or [value at x0, value at x1]); [[mass]]: a lumped body at x
SECTION_KEYS = ("x0", "x1", "mass_per_length", "EA", "EI", "rotary", "label")
MASS_KEYS = ("x", "mass", "inertia", "label")
#: a hub with appendages (issue 13): [hub] and [[appendage]] instead of [beam] and the loads
HUB_TOP_KEYS = ("name", "description", "t_end", "dt_out", "hub", "appendage", "mass", "section", "load",
                "controller")
#: [[load]] on a hub scene: at (appendage, x from its root), or on the hub's coordinates
HUB_LOAD_TYPES = {
    "point_force": ("type", "appendage", "x", "frame", "fx", "fy", "label"),
    "point_moment": ("type", "appendage", "x", "moment", "label"),
    "torque": ("type", "profile", "label"),
    "generalized": ("type", "dof", "profile", "label"),
}
#: [[mass]] on a hub scene: a lumped body on the appendage ``appendage`` (its label), x from the root
HUB_MASS_KEYS = ("appendage", "x", "mass", "inertia", "label")
HUB_KEYS = ("radius", "mass", "inertia", "motion", "torque")
HUB_MOTIONS = {"kane": ("kind", "omega_s", "t_s"), "constant_rate": ("kind", "omega")}
#: structural damping of a member: Kelvin–Voigt β [s] and modal damping ratios of the bending modes
DAMPING_KEYS = ("damping", "modal_damping")
APPENDAGE_KEYS = BEAM_PARAMETERS + DAMPING_KEYS + ("angle", "label")
CONTROLLER_KEYS = ("type", "reference", "kp", "kd", "ki", "sample_rate", "actuator", "actuator_x",
                   "sensor", "sensor_x", "u_max", "derivative", "notch", "label", "sensor_appendage",
                   "actuator_appendage")
INITIAL_KEYS = ("x", "y", "theta", "vx", "vy", "omega", "bending", "axial")
LOAD_TYPES = {
    "point_force": ("type", "x", "frame", "fx", "fy", "label"),
    "couple": ("type", "moment", "label"),
    "torque": ("type", "profile", "label"),
    "generalized": ("type", "dof", "profile", "label"),
    "point_moment": ("type", "x", "moment", "label"),
}
PROFILE_KINDS = {
    "constant": ("kind", "value", "scale"),
    "pulse": ("kind", "value", "t0", "t1", "scale"),
    "ramp_acceleration": ("kind", "V", "tau", "T_e", "scale"),
    "cosine_torque": ("kind", "amplitude", "T_e", "scale"),
    "table": ("kind", "t", "value", "scale"),
    "scaled": ("kind", "factor", "profile", "scale"),
    "sum": ("kind", "terms", "scale"),
    "slew": ("kind", "value", "t0", "t1", "scale"),
}
_UNITS = {"t_end": "s", "dt_out": "s"}


_INDEXED = re.compile(r"^(point_forces|generalized|point_moments|points|controllers|initial\.bending|initial\.axial)"
                      r"\[(\d+)\](.*)$", re.S)


class _Reader:
    """A TOML scene document -> Scene.  Structure only (tables, known and required keys, load
    types and profile kinds, 'left'/'middle'/'right'); the value rules are the dataclasses' and
    the profiles' own (one layer), whose problems are mapped back to document paths.  Every
    problem is collected; :meth:`scene` returns None when there was any (see ``self.c``)."""

    def __init__(self, source: str):
        self.source = source  # e.g. "scene file 'x.toml'"
        self.c = _Checks()

    # ---- structure ----------------------------------------------------------------------------
    def keys(self, table: Any, path: str, allowed: Iterable[str], what: str) -> dict | None:
        allowed = tuple(allowed)
        if not isinstance(table, dict):
            self.c.fail(path or "document", table, f"{what} must be a table")
            return None
        for key in table:
            if key not in allowed:
                full = f"{path}.{key}" if path else key
                self.c.note(full, f"unknown key {full} = {_show(table[key])}: allowed keys in "
                            f"{what} are {', '.join(allowed)}" + _suggest(key, allowed), table[key])
        return table

    def required(self, table: dict, key: str, path: str, what: str) -> Any:
        if key not in table:
            full = f"{path}.{key}" if path else key
            self.c.note(full, f"{full} is missing: {what}")
            return _MISSING
        return table[key]

    def array(self, value: Any, path: str, what: str) -> list | None:
        if not isinstance(value, list):
            self.c.fail(path, value, f"it must be an array ({what})")
            return None
        return value

    def build(self, make: Callable[[], Any], prefix: str = "", renumber=None) -> Any:
        """``make()`` (a dataclass or profile constructor), its problems recorded under prefix."""
        try:
            return make()
        except SceneError as exc:
            before = len(self.c.problems)
            self.c.absorb(exc, prefix)
            if renumber is not None:
                self.c.problems[before:] = [renumber(p) for p in self.c.problems[before:]]
            return None

    # ---- profiles -----------------------------------------------------------------------------
    def profile(self, value: Any, path: str) -> Profile | None:
        if not isinstance(value, dict):
            if _is_real(value):
                return self.build(lambda: Constant(value), path, lambda p: p._replace(path=path))
            self.c.fail(path, value, "a profile must be a number or a table like "
                        "{kind = \"pulse\", value = 50, t0 = 0, t1 = 4}")
            return None
        kind = self.required(value, "kind", path, "a profile table needs a kind, one of "
                             + ", ".join(PROFILE_KINDS))
        if kind is _MISSING or self.c.choice(f"{path}.kind", kind, PROFILE_KINDS) is None:
            return None
        self.keys(value, path, PROFILE_KINDS[kind], f"{path} (a {kind!r} profile)")
        needs = [k for k in PROFILE_KINDS[kind] if k not in ("kind", "scale", "t0")]
        missing = [k for k in needs if k not in value]
        for k in missing:
            self.c.note(f"{path}.{k}", f"{path}.{k} is missing: a {kind!r} profile needs "
                        f"{', '.join(needs)}")
        if missing:
            return None
        v = value
        if kind == "scaled":
            inner = self.profile(v["profile"], f"{path}.profile")
            p = None if inner is None else self.build(lambda: inner.scaled(v["factor"]), path)
        elif kind == "sum":
            terms = self.array(v["terms"], f"{path}.terms", "of profiles")
            if terms is None:
                return None
            if not terms:
                self.c.fail(f"{path}.terms", terms, "it must contain at least one profile")
                return None
            parts = [self.profile(t, f"{path}.terms[{i + 1}]") for i, t in enumerate(terms)]
            p = None if any(q is None for q in parts) else Sum(tuple(parts))
        else:
            make = {"constant": lambda: Constant(v["value"]),
                    "pulse": lambda: Pulse(v["value"], v.get("t0", 0.0), v["t1"]),
                    "ramp_acceleration": lambda: SmoothedRampAcceleration(v["V"], v["tau"], v["T_e"]),
                    "cosine_torque": lambda: CosineTorque(v["amplitude"], v["T_e"]),
                    "table": lambda: Table(v["t"], v["value"]),
                    "slew": lambda: Slew(v["value"], v.get("t0", 0.0), v["t1"])}[kind]
            p = self.build(make, path)
        if p is not None and "scale" in v:
            p = self.build(lambda: p.scaled(v["scale"]), path,
                           lambda q: q._replace(path=f"{path}.scale", value=v["scale"]))
        return p

    # ---- sections -----------------------------------------------------------------------------
    def beam(self, doc: dict) -> Beam | None:
        table = self.keys(doc.get("beam", {}), "beam", BEAM_PARAMETERS + DAMPING_KEYS, "[beam]")
        if table is None:
            return None
        return _make_beam({**{k: table.get(k, getattr(_PAPER, k)) for k in BEAM_PARAMETERS},
                           **{k: table[k] for k in DAMPING_KEYS if k in table}}, self.c)

    def member(self, doc: dict, beam: Beam | None):
        """(member, beam) of the [[section]] and [[mass]] tables: (None, beam) without them. With
        sections, [beam] gives only the length (and damping); the returned beam is the uniform one of
        the sections' mean mass per length, EA and EI (for estimates)."""
        secs_doc, mass_doc = doc.get("section"), doc.get("mass")
        if secs_doc is None and mass_doc is None:
            return None, beam
        from flexbeam.structure import Damping, LumpedBody, Member

        c = self.c
        bt = doc.get("beam", {}) if isinstance(doc.get("beam", {}), dict) else {}
        L = beam.length if beam is not None else None
        pieces, bodies = [], []
        if secs_doc is not None and self.array(secs_doc, "section", "of [[section]] tables") is not None:
            for k in ("mass", "area", "inertia", "youngs_modulus"):
                if k in bt:
                    c.note(f"beam.{k}", f"beam.{k} = {_show(bt[k])} and [[section]] tables both define the "
                           f"section: give mass_per_length, EA, EI in the [[section]] tables only (and "
                           f"beam.length)", bt[k])
            for i, t in enumerate(secs_doc, start=1):
                piece = self.section_piece(t, f"section[{i}]", L, "mid-span")
                if piece is not None:
                    pieces.append(piece)
        if mass_doc is not None and self.array(mass_doc, "mass", "of [[mass]] tables") is not None:
            for i, t in enumerate(mass_doc, start=1):
                path = f"mass[{i}]"
                t = self.keys(t, path, MASS_KEYS, f"[[mass]] {i}")
                if t is None:
                    continue
                x = self.required(t, "x", path, "where the body sits (m from the mid-span)")
                if x is _MISSING:
                    continue
                x = c.number(f"{path}.x", x, unit="m")
                m = c.number(f"{path}.mass", t.get("mass", 0.0), ge=0.0, unit="kg")
                J = c.number(f"{path}.inertia", t.get("inertia", 0.0), ge=0.0, unit="kg m^2")
                if None in (x, m, J) or L is None:
                    continue
                if abs(x) > 0.5 * L * (1 + 1e-9):
                    c.fail(f"{path}.x", x, f"the body must sit on the beam, |x| <= L/2 = {0.5 * L:g} m "
                           "(x from the mid-span)")
                    continue
                if m == 0.0 and J == 0.0:
                    c.fail(f"{path}.mass", m, "the body has neither mass nor inertia: give mass [kg] and/or "
                           "inertia [kg m^2] > 0, or remove the table")
                    continue
                bodies.append(LumpedBody(x + 0.5 * L, m, J))
        if c or beam is None:
            return None, beam
        damping = Damping(beta=beam.damping, bending=beam.modal_damping)
        try:
            if secs_doc is None:
                member = Member.uniform(beam, bodies=tuple(bodies), damping=damping)
            else:
                member = Member(L, tuple(pieces), tuple(bodies), damping)
        except (ParameterError, ValueError) as exc:
            c.fail("section" if secs_doc is not None else "mass", None, str(exc))
            return None, beam
        if secs_doc is not None:  # the uniform equivalent, for estimates (same length and mass)
            ei = sum(p_.value("EI", 0.5 * (p_.x0 + p_.x1)) * p_.length for p_ in member.sections) / L
            ea = sum(p_.value("EA", 0.5 * (p_.x0 + p_.x1)) * p_.length for p_ in member.sections) / L
            mass = sum(p_.mass for p_ in member.sections)
            beam = Beam(length=L, mass=mass, area=1.0, inertia=ei / ea, youngs_modulus=ea,
                        damping=beam.damping, modal_damping=beam.modal_damping)
        return member, beam

    def section_piece(self, t, path: str, L: float | None, origin: str, keys=None):
        """One [[section]] table -> a flexbeam.structure.Section in member coordinates (s from the left
        end), or None (reported). origin 'mid-span': x0, x1 from the mid-span of a free beam (|x| <= L/2);
        'root': from an appendage's root (0 <= x <= L)."""
        from flexbeam.structure import Section

        c = self.c
        i = path
        t = self.keys(t, path, keys or SECTION_KEYS, f"[[section]] {i}")
        if t is None:
            return None
        vals = {}
        for key in ("x0", "x1", "mass_per_length", "EA", "EI"):
            v = self.required(t, key, path, {"x0": f"where the piece starts (m from the {origin})",
                                             "x1": f"where the piece ends (m from the {origin})"}
                              .get(key, f"the piece's {key} (a number, or [at x0, at x1])"))
            vals[key] = v
        if "rotary" in t:
            vals["rotary"] = t["rotary"]
        if any(v is _MISSING for v in vals.values()):
            return None
        ok = True
        for key in ("x0", "x1"):
            if c.number(f"{path}.{key}", vals[key], unit="m") is None:
                ok = False
        for key in ("mass_per_length", "EA", "EI", "rotary"):
            if key not in vals:
                continue
            v = vals[key]
            items = v if isinstance(v, list) and len(v) == 2 else [v]
            if isinstance(v, list) and len(v) != 2:
                c.fail(f"{path}.{key}", v, "it must be a number or a pair [value at x0, value at x1]")
                ok = False
                continue
            for j, item in enumerate(items):
                where = f"{path}.{key}" + (f"[{j + 1}]" if len(items) == 2 else "")
                bound = {"ge": 0.0} if key == "rotary" else {"gt": 0.0}
                if c.number(where, item, **bound) is None:
                    ok = False
            vals[key] = tuple(float(x) for x in items) if len(items) == 2 and ok else (
                float(items[0]) if ok else None)
        if not ok or L is None:
            return None
        x0, x1 = float(vals.pop("x0")), float(vals.pop("x1"))
        if origin == "mid-span":
            half = 0.5 * L
            if not (-half - 1e-9 * L <= x0 < x1 <= half + 1e-9 * L):
                c.fail(f"{path}.x1", x1, f"the piece [x0, x1] = [{x0:g}, {x1:g}] m must lie on the "
                       f"beam, -L/2 <= x0 < x1 <= L/2 = {half:g} m (x from the mid-span)")
                return None
            x0, x1 = x0 + half, x1 + half
        elif not (-1e-9 * L <= x0 < x1 <= L * (1 + 1e-9)):
            c.fail(f"{path}.x1", x1, f"the piece [x0, x1] = [{x0:g}, {x1:g}] m must lie on the boom, "
                   f"0 <= x0 < x1 <= L = {L:g} m (x from the root)")
            return None
        try:
            return Section(x0, x1, **vals)
        except ParameterError as exc:
            c.fail(path, t, str(exc))
            return None

    def initial(self, doc: dict) -> Initial | None:
        table = self.keys(doc.get("initial", {}), "initial", INITIAL_KEYS, "[initial]")
        if table is None:
            return None
        kw: dict[str, Any] = {k: table[k] for k in ("x", "y", "theta", "vx", "vy", "omega")
                              if k in table}
        index: dict[str, list[int]] = {}
        for key, amp_key in (("bending", "end_deflection"), ("axial", "end_displacement")):
            if key not in table:
                continue
            entries = self.array(table[key], f"initial.{key}",
                                 f"of tables {{mode = 1, {amp_key} = ...}}")
            pairs, index[key] = [], []
            for i, e in enumerate(entries or []):
                path = f"initial.{key}[{i + 1}]"
                if self.keys(e, path, ("mode", amp_key), path) is None:
                    continue
                need = f"each entry needs mode and {amp_key}"
                mode, amp = (self.required(e, "mode", path, need),
                             self.required(e, amp_key, path, need))
                if mode is not _MISSING and amp is not _MISSING:
                    pairs.append((mode, amp))
                    index[key].append(i + 1)
            kw[key] = tuple(pairs)

        def renumber(p: _Problem) -> _Problem:  # entries left out above shift the indices
            m = _INDEXED.match(p.path)
            if m and m.group(1).startswith("initial."):
                k = index[m.group(1).split(".")[1]][int(m.group(2)) - 1]
                return p._replace(path=f"{m.group(1)}[{k}]{m.group(3)}")
            return p

        return self.build(lambda: Initial(**kw), "", renumber)

    def loads(self, doc: dict, beam: Beam):
        entries = self.array(doc.get("load", []), "load", "of [[load]] tables") or []
        forces: list[PointForce] = []
        gen: list[GeneralizedLoad] = []
        force_paths: list[str] = []
        gen_paths: list[str] = []
        self.moments: list[PointMoment] = []
        self.moment_paths: list[str] = []
        for i, e in enumerate(entries):
            path = f"load[{i + 1}]"
            if not isinstance(e, dict):
                self.c.fail(path, e, "each load must be a table ([[load]])")
                continue
            typ = self.required(e, "type", path, "each [[load]] needs a type, one of "
                                + ", ".join(map(repr, LOAD_TYPES)))
            if typ is _MISSING or self.c.choice(f"{path}.type", typ, LOAD_TYPES) is None:
                continue
            self.keys(e, path, LOAD_TYPES[typ], f"{path} (a {typ!r} load)")
            label = e.get("label", f"{path} ({typ})")
            if not isinstance(label, str):
                self.c.fail(f"{path}.label", label, "it must be a string")
            if typ == "point_force":
                x = self.required(e, "x", path, "a point_force needs x (m, or 'left', 'middle', "
                                  "'right')")
                if "fx" not in e and "fy" not in e:
                    self.c.note(f"{path}.fy", f"{path}.fx and {path}.fy are missing: a "
                                "point_force needs fx and/or fy (profiles)")
                fx = self.profile(e["fx"], f"{path}.fx") if "fx" in e else ZERO
                fy = self.profile(e["fy"], f"{path}.fy") if "fy" in e else ZERO
                if x is _MISSING:
                    continue
                # a failed profile (already reported) is replaced by zero so that x and frame
                # are still checked; the scene is not built then anyway
                pf = self.build(lambda: PointForce(x, e.get("frame", "inertial"), fx or ZERO,
                                                   fy or ZERO, str(label)), path)
                if pf is None and not self.c.failed(f"{path}.x"):  # still check x on the beam
                    try:
                        pf = PointForce(x, "inertial", ZERO, ZERO)
                    except SceneError:
                        pass
                if pf is not None:
                    forces.append(pf)
                    force_paths.append(path)
            elif typ == "point_moment":
                x = self.required(e, "x", path, "a point_moment needs x (m, or 'left', 'middle', "
                                  "'right')")
                m = self.required(e, "moment", path, "a point_moment needs a moment profile (N m)")
                m = None if m is _MISSING else self.profile(m, f"{path}.moment")
                if x is _MISSING:
                    continue
                pm = self.build(lambda: PointMoment(x, m or ZERO, str(label)), path)
                if pm is not None:
                    self.moments.append(pm)
                    self.moment_paths.append(path)
            elif typ == "couple":
                m = self.required(e, "moment", path, "a couple needs a moment profile (N m)")
                m = None if m is _MISSING else self.profile(m, f"{path}.moment")
                if m is not None:
                    forces.extend(couple(m, beam, str(label)))
                    force_paths += [path, path]
            else:
                dof = "theta" if typ == "torque" else self.required(
                    e, "dof", path, "a generalized load needs dof ('x', 'y', 'theta', 'q<k>', "
                    "'eta<k>')")
                prof = self.required(e, "profile", path, f"a {'torque' if typ == 'torque' else 'generalized load'} "
                                     "needs a profile" + (" (N m)" if typ == "torque" else ""))
                prof = None if prof is _MISSING else self.profile(prof, f"{path}.profile")
                if dof is _MISSING:
                    continue
                gl = self.build(lambda: GeneralizedLoad(dof, prof or ZERO, str(label)), path)
                if gl is not None:
                    gen.append(gl)
                    gen_paths.append(path)
        return tuple(forces), tuple(gen), force_paths, gen_paths

    def controllers(self, doc: dict, beam: Beam):
        entries = self.array(doc.get("controller", []), "controller", "of [[controller]] tables") or []
        out, paths = [], []
        for i, e in enumerate(entries):
            path = f"controller[{i + 1}]"
            if self.keys(e, path, CONTROLLER_KEYS, f"{path} (a controller)") is None:
                continue
            need = ("a controller needs reference (a profile, rad), kp, kd and sample_rate (Hz); "
                    "see docs/scenes.md")
            got = {k: self.required(e, k, path, need) for k in ("reference", "kp", "kd", "sample_rate")}
            if any(v is _MISSING for v in got.values()):
                continue
            ref = self.profile(got["reference"], f"{path}.reference")
            kw = {k: e[k] for k in ("type", "ki", "actuator", "actuator_x", "sensor", "sensor_x", "u_max",
                                    "derivative", "label", "sensor_appendage", "actuator_appendage") if k in e}
            if "notch" in e:
                n = e["notch"]
                if self.keys(n, f"{path}.notch", ("frequency", "damping"), f"{path}.notch") is None:
                    continue
                if "frequency" not in n:
                    self.c.note(f"{path}.notch.frequency", f"{path}.notch.frequency is missing: a notch needs "
                                "frequency (rad/s) and optionally damping (default 0.5)")
                    continue
                kw["notch"] = (n["frequency"], n.get("damping", 0.5))
            if isinstance(kw.get("label", ""), str) is False:
                self.c.fail(f"{path}.label", kw["label"], "it must be a string")
                kw.pop("label")
            kw.setdefault("label", f"{path}")
            ct = self.build(lambda: AttitudeController(ref or ZERO, got["kp"], got["kd"], got["sample_rate"],
                                                       **kw), path)
            if ct is None:  # still check the stations on the beam (the Scene would, had it been built)
                for key in ("sensor_x", "actuator_x"):
                    if key in e and not self.c.failed(f"{path}.{key}"):
                        self.c.position(f"{path}.{key}", e[key], beam)
            elif ref is not None:
                out.append(ct)
                paths.append(path)
        return tuple(out), paths

    def points(self, doc: dict):
        entries = self.array(doc.get("point", []), "point", "of [[point]] tables") or []
        out, paths = [], []
        for i, e in enumerate(entries):
            path = f"point[{i + 1}]"
            if self.keys(e, path, ("name", "x"), path) is None:
                continue
            name = self.required(e, "name", path, "each [[point]] needs name and x")
            x = self.required(e, "x", path, "each [[point]] needs name and x")
            if name is not _MISSING and x is not _MISSING:
                out.append((name, x))
                paths.append(path)
        return tuple(out), paths

    def hub_scene(self, doc: dict, default_name: str, params: Mapping[str, Any]):
        """A hub with appendages ([hub], [[appendage]]; issue 13) -> flexbeam.scenes.hub.HubScene."""
        from flexbeam.scenes.hub import Appendage, ConstantRate, Hub, HubScene, KaneSpinUp

        c = self.c
        self.keys(doc, "", HUB_TOP_KEYS, "the top level of a hub scene")
        name = doc.get("name", default_name)
        description = doc.get("description", "")
        if not isinstance(description, str):
            c.fail("description", description, "it must be a string")
        t_end = self.required(doc, "t_end", "", "the scene needs t_end (s)")
        t_end = None if t_end is _MISSING else c.number("t_end", t_end, gt=0.0, unit="s")
        dt_out = c.number("dt_out", doc.get("dt_out", 0.1), gt=0.0, unit="s")
        hub = self.keys(doc.get("hub", {}), "hub", HUB_KEYS, "[hub]")
        hub = hub if hub is not None else {}
        hvals = {k: c.number(f"hub.{k}", hub.get(k, 0.0), ge=0.0, unit=u)
                 for k, u in (("radius", "m"), ("mass", "kg"), ("inertia", "kg m^2"))}
        motion = torque = None
        if "motion" in hub and "torque" in hub:
            c.note("hub.torque", "hub.motion and hub.torque are both given: a prescribed hub (motion) takes no "
                   "torque; drop one")
        elif "motion" in hub:
            mt = hub["motion"]
            if not isinstance(mt, dict):
                c.fail("hub.motion", mt, "it must be a table like {kind = \"kane\", omega_s = 6.0, t_s = 15.0}")
            else:
                kind = self.required(mt, "kind", "hub.motion", "one of " + ", ".join(HUB_MOTIONS))
                if kind is not _MISSING and c.choice("hub.motion.kind", kind, HUB_MOTIONS) is not None:
                    self.keys(mt, "hub.motion", HUB_MOTIONS[kind], f"hub.motion (a {kind!r} motion)")
                    if kind == "kane":
                        ws = c.number("hub.motion.omega_s", mt.get("omega_s", 6.0), unit="rad/s")
                        ts = c.number("hub.motion.t_s", mt.get("t_s", 15.0), gt=0.0, unit="s")
                        motion = None if ws is None or ts is None else KaneSpinUp(ws, ts)
                    else:
                        om = c.number("hub.motion.omega", self.required(mt, "omega", "hub.motion",
                                      "a constant_rate motion needs omega (rad/s)"), unit="rad/s") \
                            if "omega" in mt else None
                        motion = None if om is None else ConstantRate(om, 0.0)
        elif "torque" in hub:
            torque = self.profile(hub["torque"], "hub.torque")
        apps_doc = doc.get("appendage", _MISSING)
        apps = []
        if apps_doc is _MISSING:
            c.note("appendage", "a hub scene needs at least one [[appendage]] (a beam clamped to the hub)")
        elif self.array(apps_doc, "appendage", "of [[appendage]] tables") is not None:
            for i, a in enumerate(apps_doc, start=1):
                path = f"appendage[{i}]"
                t = self.keys(a, path, APPENDAGE_KEYS, f"[[appendage]] {i}")
                if t is None:
                    continue
                beam = _make_beam({**{k: t.get(k, getattr(_KANE, k)) for k in BEAM_PARAMETERS},
                                   **{k: t[k] for k in DAMPING_KEYS if k in t}}, _Prefixed(c, path))
                ang = c.number(f"{path}.angle", t.get("angle", 0.0), unit="rad")
                label = t.get("label", f"appendage {i}")
                if beam is not None and ang is not None:
                    apps.append(Appendage(beam, ang, str(label)))
        apps = self.hub_sections(doc, apps, apps_doc if isinstance(apps_doc, list) else [])
        apps = self.hub_bodies(doc, apps)
        forces, moments, gen = self.hub_loads(doc, apps)
        ctrls, _ = self.controllers(doc, None)
        if c:
            return None
        try:
            return HubScene(name=name, description=str(description), hub=Hub(**hvals), appendages=tuple(apps),
                            t_end=t_end, dt_out=dt_out, motion=motion, torque=torque, params=params,
                            point_forces=forces, point_moments=moments, generalized=gen, controllers=ctrls)
        except (OptionError, ParameterError) as exc:
            c.note("controller" if "controller" in str(exc) else "load" if "load" in doc else "hub", str(exc))
            return None

    def _appendage_of(self, t: dict, path: str, apps: list, what: str) -> int | None:
        """The index of the appendage a [[mass]] / [[load]] table names (``appendage = label``; optional
        with one appendage), or None (reported)."""
        labels = [a.label for a in apps]
        if "appendage" in t:
            lab = t["appendage"]
            if lab not in labels:
                self.c.fail(f"{path}.appendage", lab, "it must be the label of an [[appendage]]: "
                            + ", ".join(repr(x) for x in labels) + _suggest(str(lab), labels))
                return None
            return labels.index(lab)
        if len(apps) == 1:
            return 0
        self.c.note(f"{path}.appendage", f"{path}.appendage is missing: the scene has {len(apps)} appendages "
                    f"({', '.join(repr(x) for x in labels)}); say which one carries the {what}")
        return None

    def hub_sections(self, doc: dict, apps: list, apps_doc: list) -> list:
        """The appendages with the pieces of the [[section]] tables (appendage = its label, x0, x1 from the
        root): each such boom is then the clamped member of its pieces, and its ``beam`` the uniform
        equivalent (the same length and mass; mean EA and EI), for estimates."""
        secs_doc = doc.get("section")
        if secs_doc is None or self.array(secs_doc, "section", "of [[section]] tables") is None:
            return apps
        import dataclasses

        from flexbeam.structure import Damping, Member

        c = self.c
        pieces: dict[int, list] = {}
        for i, t in enumerate(secs_doc, start=1):
            path = f"section[{i}]"
            if not isinstance(t, dict):
                c.fail(path, t, "each [[section]] must be a table")
                continue
            k = self._appendage_of(t, path, apps, "section")
            if k is None:
                continue
            piece = self.section_piece(t, path, apps[k].beam.length, "root", SECTION_KEYS + ("appendage",))
            if piece is not None:
                pieces.setdefault(k, []).append(piece)
        out = list(apps)
        for k, ps in pieces.items():
            a = apps[k]
            given = apps_doc[k] if k < len(apps_doc) and isinstance(apps_doc[k], dict) else {}
            both = [key for key in ("mass", "area", "inertia", "youngs_modulus") if key in given]
            if both:
                c.note(f"appendage[{k + 1}].{both[0]}", f"appendage[{k + 1}].{both[0]} and [[section]] tables of "
                       f"appendage {a.label!r} both define its section: give mass_per_length, EA, EI in the [[section]] "
                       "tables only (and the appendage's length)")
                continue
            L = a.beam.length
            try:
                mem = Member(L, tuple(ps), (), Damping(beta=a.beam.damping, bending=a.beam.modal_damping),
                             "clamped-free", 0.0)
            except (ParameterError, ValueError) as exc:
                c.fail("section", None, f"appendage {a.label!r}: {exc}")
                continue
            ei = sum(p_.value("EI", 0.5 * (p_.x0 + p_.x1)) * p_.length for p_ in mem.sections) / L
            ea = sum(p_.value("EA", 0.5 * (p_.x0 + p_.x1)) * p_.length for p_ in mem.sections) / L
            mass = sum(p_.mass for p_ in mem.sections)
            beam = Beam(length=L, mass=mass, area=1.0, inertia=ei / ea, youngs_modulus=ea,
                        damping=a.beam.damping, modal_damping=a.beam.modal_damping)
            out[k] = dataclasses.replace(a, beam=beam, sections=mem.sections)
        return out

    def hub_loads(self, doc: dict, apps: list):
        """The [[load]] tables of a hub scene: point forces and moments at (appendage, x from the root;
        x may be 'root' or 'tip'), torques and generalized loads on the hub (x, y, theta)."""
        entries = self.array(doc.get("load", []), "load", "of [[load]] tables") or []
        c = self.c
        forces, moments, gen = [], [], []
        for i, e in enumerate(entries, start=1):
            path = f"load[{i}]"
            if not isinstance(e, dict):
                c.fail(path, e, "each load must be a table ([[load]])")
                continue
            typ = self.required(e, "type", path, "each [[load]] needs a type; on a hub scene one of "
                                + ", ".join(map(repr, HUB_LOAD_TYPES)))
            if typ is _MISSING:
                continue
            if typ == "couple":
                c.fail(f"{path}.type", typ, "a couple (end thrusters of a free beam) has no meaning on a hub scene: "
                       "use a 'torque' on the hub or 'point_force' loads at stations of an appendage")
                continue
            if c.choice(f"{path}.type", typ, HUB_LOAD_TYPES) is None:
                continue
            self.keys(e, path, HUB_LOAD_TYPES[typ], f"{path} (a {typ!r} load on a hub scene)")
            label = str(e.get("label", f"{path} ({typ})"))
            if typ in ("torque", "generalized"):
                dof = "theta" if typ == "torque" else self.required(e, "dof", path, "a generalized load on a hub "
                                                                    "needs dof ('x', 'y' or 'theta')")
                prof = self.required(e, "profile", path, f"a {typ} needs a profile")
                prof = None if prof is _MISSING else self.profile(prof, f"{path}.profile")
                if dof is _MISSING or prof is None:
                    continue
                if dof not in ("x", "y", "theta"):
                    c.fail(f"{path}.dof", dof, "on a hub scene a generalized load acts on 'x', 'y' (the hub centre, "
                           "N) or 'theta' (N m)" + _suggest(str(dof), ("x", "y", "theta")))
                    continue
                gen.append(GeneralizedLoad(dof, prof, label))
                continue
            k = self._appendage_of(e, path, apps, "load")
            x = self.required(e, "x", path, f"a {typ} on an appendage needs x (m from its root, or 'root', 'tip')")
            if k is None or x is _MISSING:
                continue
            L = apps[k].beam.length
            x = {"root": 0.0, "tip": L}.get(x, x) if isinstance(x, str) else x
            x = c.number(f"{path}.x", x, ge=0.0, unit="m")
            if x is None:
                continue
            if x > L * (1 + 1e-9):
                c.fail(f"{path}.x", x, f"the load must act on the boom: 0 <= x <= L = {L:g} m (from the root)")
                continue
            if typ == "point_force":
                if "fx" not in e and "fy" not in e:
                    c.note(f"{path}.fy", f"{path}.fx and {path}.fy are missing: a point_force needs fx and/or fy")
                    continue
                fx = self.profile(e["fx"], f"{path}.fx") if "fx" in e else ZERO
                fy = self.profile(e["fy"], f"{path}.fy") if "fy" in e else ZERO
                pf = self.build(lambda: PointForce(x, e.get("frame", "inertial"), fx or ZERO, fy or ZERO, label,
                                                   member=k), path)
                if pf is not None and fx is not None and fy is not None:
                    forces.append(pf)
            else:
                m = self.required(e, "moment", path, "a point_moment needs a moment profile (N m)")
                m = None if m is _MISSING else self.profile(m, f"{path}.moment")
                if m is not None:
                    moments.append(PointMoment(x, m, label, member=k))
        return tuple(forces), tuple(moments), tuple(gen)

    def hub_bodies(self, doc: dict, apps: list) -> list:
        """The appendages with the lumped bodies of the [[mass]] tables (appendage = its label, x from
        the root, 0 <= x <= L)."""
        from flexbeam.structure.member import LumpedBody

        mass_doc = doc.get("mass")
        if mass_doc is None or self.array(mass_doc, "mass", "of [[mass]] tables") is None:
            return apps
        c = self.c
        extra: dict[int, list] = {}
        for i, t in enumerate(mass_doc, start=1):
            path = f"mass[{i}]"
            t = self.keys(t, path, HUB_MASS_KEYS, f"[[mass]] {i}")
            if t is None:
                continue
            k = self._appendage_of(t, path, apps, "body")
            if k is None:
                continue
            x = self.required(t, "x", path, "where the body sits (m from the appendage's root)")
            if x is _MISSING:
                continue
            x = c.number(f"{path}.x", x, ge=0.0, unit="m")
            m = c.number(f"{path}.mass", t.get("mass", 0.0), ge=0.0, unit="kg")
            J = c.number(f"{path}.inertia", t.get("inertia", 0.0), ge=0.0, unit="kg m^2")
            if None in (x, m, J):
                continue
            L = apps[k].beam.length
            if x > L * (1 + 1e-9):
                c.fail(f"{path}.x", x, f"the body must sit on the boom: 0 <= x <= L = {L:g} m (from the root)")
                continue
            if m == 0.0 and J == 0.0:
                c.fail(f"{path}.mass", m, "the body has neither mass nor inertia: give mass [kg] and/or inertia "
                       "[kg m^2] > 0, or remove the table")
                continue
            extra.setdefault(k, []).append(LumpedBody(min(x, L), m, J))
        return [dataclasses.replace(a, bodies=a.bodies + tuple(extra.get(k, ()))) for k, a in enumerate(apps)]

    def scene(self, doc: dict, default_name: str, params: Mapping[str, Any]) -> Scene | None:
        c = self.c
        self.keys(doc, "", TOP_KEYS, "the top level of the scene")
        name = doc.get("name", default_name)
        description = doc.get("description", "")
        if not isinstance(description, str):
            c.fail("description", description, "it must be a string")
        t_end = self.required(doc, "t_end", "", "the scene needs t_end (s)")
        dt_out = doc.get("dt_out", 0.1)
        window = doc.get("window")
        if isinstance(window, list) and len(window) == 2 and all(map(_is_real, window)) \
                and _is_real(t_end) and 0 <= window[0] < window[1]:
            # a plot window, clipped to the run (so that --set t_end=... stays valid)
            window = (window[0], min(window[1], t_end)) if window[0] < t_end else None
        beam = self.beam(doc)
        member, beam = self.member(doc, beam)
        initial = self.initial(doc)
        forces, gen, force_paths, gen_paths = self.loads(doc, beam or _PAPER)
        points, point_paths = self.points(doc)
        ctrls, ctrl_paths = self.controllers(doc, beam or _PAPER)
        paths = {"point_forces": force_paths, "generalized": gen_paths, "points": point_paths,
                 "controllers": ctrl_paths, "point_moments": self.moment_paths}
        t_end_bad = t_end is _MISSING

        def where(p: _Problem) -> _Problem:
            m = _INDEXED.match(p.path)
            if m and m.group(1) in paths:
                return p._replace(path=paths[m.group(1)][int(m.group(2)) - 1] + m.group(3))
            return p

        try:
            scene = Scene(name=name, description=str(description), beam=beam or _PAPER,
                          t_end=1.0 if t_end_bad else t_end, dt_out=dt_out, points=points,
                          initial=initial or Initial(), point_forces=forces, generalized=gen,
                          params=params, window=window, controllers=ctrls,
                          point_moments=tuple(self.moments), member=member)
        except SceneError as exc:
            for p in map(where, getattr(exc, "problems", ())):
                if c.failed(p.path) or (t_end_bad and p.path.split("[")[0] in ("dt_out", "window")) \
                        or (beam is None and "L/2" in (p.requirement or "")):
                    continue  # already reported, or a consequence of a reported problem
                c.problems.append(p)
            return None
        return None if c else scene


def _flatten(doc: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(doc, list) and any(isinstance(v, (dict, list)) for v in doc):
        for i, v in enumerate(doc):
            out.update(_flatten(v, f"{prefix}[{i + 1}]"))
    elif isinstance(doc, list):
        out[prefix] = tuple(doc)
    else:
        out[prefix] = doc
    return out


def _unflatten(flat: Mapping[str, Any]) -> dict:
    doc: dict = {}
    for key in sorted(flat, key=lambda k: [(p if isinstance(p, int) else -1, str(p))
                                           for p in _split_key(k)]):
        value = flat[key]
        parts = _split_key(key)
        node: Any = doc
        for part, nxt in zip(parts[:-1], parts[1:]):
            empty: Any = [] if isinstance(nxt, int) else {}
            if isinstance(part, int):
                while len(node) < part:
                    node.append(None)
                if node[part - 1] is None:
                    node[part - 1] = empty
                node = node[part - 1]
            else:
                node = node.setdefault(part, empty)
        last = parts[-1]
        value = list(value) if isinstance(value, tuple) else value
        if isinstance(last, int):
            while len(node) < last:
                node.append(None)
            node[last - 1] = value
        else:
            node[last] = value
    return doc


def scene_from_toml(text: str, source: str = "<toml text>"):
    """A scene (a Scene or a hub scene) from TOML text, validated as a scene file is."""
    import tomllib

    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: not valid TOML: {exc}") from None
    return _scene_from_document(doc, source, {})


def _scene_from_document(doc: dict, source_path: str, overrides: Mapping[str, Any]) -> Scene:
    source = f"scene file {source_path!r}"
    applied: dict[str, str] = {}
    for key, raw in overrides.items():
        value = parse_value(raw) if isinstance(raw, str) else raw
        path = _apply_override(doc, key, value, source)
        applied[path] = f"{key}={raw}"
    params = {"source": source_path, **_flatten(doc)}
    default_name = Path(source_path).stem
    reader = _Reader(source)
    if "hub" in doc or "appendage" in doc:
        scene = reader.hub_scene(doc, default_name, params)
    else:
        scene = reader.scene(doc, default_name, params)
    if scene is not None:
        return scene

    def set_option(problem: "_Problem") -> str:  # the --set that put a bad value there
        path = problem.path
        for opath, text in applied.items():
            if opath == path or opath.startswith((path + ".", path + "[")) \
                    or path.startswith((opath + ".", opath + "[")):
                return f"--set {text}: "
        return ""

    raise reader.c.error(source, set_option)


def _read_toml(path: Path) -> dict:
    shown = str(path)
    if not path.exists():
        raise _scene_error(f"scene file {shown!r} not found (no such file; working directory "
                           f"{os.getcwd()!r}; built-in scenes: {', '.join(BUILTINS)})",
                           "scene", shown)
    if path.is_dir():
        raise _scene_error(f"scene file {shown!r} is a directory, not a TOML file", "scene", shown)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise _scene_error(f"scene file {shown!r} cannot be read: {exc.strerror}",
                           "scene", shown) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _scene_error(f"scene file {shown!r} is not UTF-8 text (byte {exc.start})",
                           "scene", shown) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _scene_error(f"scene file {shown!r}: TOML syntax error: {exc}", "scene",
                           shown) from None


def load_scene(spec: str | os.PathLike, overrides: Mapping[str, Any] | Iterable[str] | None = None
               ) -> Scene:
    """A scene from a built-in name or the path of a TOML file, with ``--set`` overrides applied.

    ``overrides`` maps keys to value strings (parsed by :func:`parse_value`) or to values; a list
    of ``"key=value"`` strings is accepted too.  Raises :class:`SceneError` on any problem.
    """
    ov = _overrides_mapping(overrides)
    text = os.fspath(spec) if isinstance(spec, os.PathLike) else spec
    if not isinstance(text, str) or not text.strip():
        raise _scene_error(f"scene = {_show(spec)} is not allowed: give a built-in name "
                           f"({', '.join(BUILTINS)}) or the path of a .toml file", "scene", spec)
    if not isinstance(spec, os.PathLike) and text in BUILTINS:
        defaults = builtin_defaults(text)
        values: dict[str, Any] = {}
        for key, raw in ov.items():
            if key not in defaults:
                raise _scene_error(
                    f"--set {key}={raw}: unknown parameter {key!r} of scene {text!r}; allowed: "
                    f"{', '.join(defaults)}" + _suggest(key, defaults), key, raw)
            value = parse_value(raw) if isinstance(raw, str) else raw
            if not _is_real(value) or not math.isfinite(float(value)):
                raise _scene_error(f"--set {key}={raw}: parameter {key} = {_show(value)} of scene "
                                   f"{text!r} is not allowed: it must be a finite number",
                                   key, value)
            values[key] = value
        try:
            return builtin_scene(text, **values)
        except SceneError as exc:
            path = getattr(exc, "path", None)
            if path in ov:
                raise _scene_error(f"--set {path}={ov[path]}: {exc}", path,
                                   getattr(exc, "value", None)) from None
            raise
    path = Path(text)
    looks_like_file = isinstance(spec, os.PathLike) or path.suffix.lower() == ".toml" \
        or os.sep in text or (os.altsep is not None and os.altsep in text) or path.exists()
    if not looks_like_file:
        raise _scene_error(
            f"unknown scene {text!r}: built-in scenes are {', '.join(BUILTINS)} (or give the path "
            "of a .toml scene file)" + _suggest(text, BUILTINS), "scene", text)
    doc = _read_toml(path)
    return _scene_from_document(doc, text, ov)


# ============================================================================================
# writing scenes as TOML
# ============================================================================================
def scene_to_document(scene: Scene) -> dict[str, Any]:
    """The TOML document (nested dicts) of a scene; couples appear as their two point forces."""
    doc: dict[str, Any] = {"name": scene.name}
    if scene.description:
        doc["description"] = scene.description
    doc["t_end"] = scene.t_end
    doc["dt_out"] = scene.dt_out
    if scene.window is not None:
        doc["window"] = list(scene.window)
    doc["beam"] = {k: getattr(scene.beam, k) for k in BEAM_PARAMETERS}
    if scene.beam.damping:
        doc["beam"]["damping"] = scene.beam.damping
    if scene.beam.modal_damping:
        doc["beam"]["modal_damping"] = list(scene.beam.modal_damping)
    member = getattr(scene, "member", None)
    if member is not None:
        half = 0.5 * member.length
        from flexbeam.structure import Member

        if member.sections != Member.uniform(scene.beam).sections:  # [[section]] tables, not [beam]'s
            doc["beam"] = {k: v for k, v in doc["beam"].items() if k not in ("mass", "area", "inertia", "youngs_modulus")}

            def val(pair):
                return pair[0] if pair[0] == pair[1] else list(pair)

            doc["section"] = [{"x0": p_.x0 - half, "x1": p_.x1 - half, "mass_per_length": val(p_.mass_per_length),
                               "EA": val(p_.EA), "EI": val(p_.EI), **({"rotary": val(p_.rotary)} if any(p_.rotary) else {})}
                              for p_ in member.sections]
        if member.bodies:
            doc["mass"] = [{"x": b.x - half, "mass": b.mass, "inertia": b.inertia} for b in member.bodies]
    ini = scene.initial
    initial: dict[str, Any] = {k: getattr(ini, k)
                               for k in ("x", "y", "theta", "vx", "vy", "omega")
                               if getattr(ini, k) != 0.0}
    if ini.bending:
        initial["bending"] = [{"mode": m, "end_deflection": d} for m, d in ini.bending]
    if ini.axial:
        initial["axial"] = [{"mode": m, "end_displacement": d} for m, d in ini.axial]
    if initial:
        doc["initial"] = initial
    loads: list[dict[str, Any]] = []
    for pf in scene.point_forces:
        entry: dict[str, Any] = {"type": "point_force", "x": pf.x, "frame": pf.frame}
        if not pf.fx.is_zero or pf.fy.is_zero:
            entry["fx"] = pf.fx.to_dict()
        if not pf.fy.is_zero:
            entry["fy"] = pf.fy.to_dict()
        if pf.label:
            entry["label"] = pf.label
        loads.append(entry)
    for gl in scene.generalized:
        entry = {"type": "generalized", "dof": gl.dof, "profile": gl.profile.to_dict()}
        if gl.label:
            entry["label"] = gl.label
        loads.append(entry)
    for pm in scene.point_moments:
        entry = {"type": "point_moment", "x": pm.x, "moment": pm.moment.to_dict()}
        if pm.label:
            entry["label"] = pm.label
        loads.append(entry)
    if loads:
        doc["load"] = loads
    extra = scene.points[3:]
    if extra:
        doc["point"] = [{"name": n, "x": x} for n, x in extra]
    if scene.controllers:
        doc["controller"] = [ct.to_dict() for ct in scene.controllers]
    return doc


def dumps_toml(doc: Mapping[str, Any]) -> str:
    """TOML text of a scene document (``tomli_w``; tuples are written as arrays)."""
    import tomli_w

    def plain(v: Any) -> Any:
        if isinstance(v, Mapping):
            return {str(k): plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return tomli_w.dumps(plain(doc))


def scene_to_toml(scene: Scene) -> str:
    """The scene as TOML text (see :func:`scene_to_document`)."""
    return dumps_toml(scene_to_document(scene))
