"""Scenes: beam, loads, initial conditions, duration and output points of a simulation.

A :class:`Scene` is a frozen description consumed by the runtime (``flexbeam.simulate``).  Scenes
come from the built-in registry :data:`BUILTINS` (SPEC §6: ``transport``, ``spinup``,
``freespin``, ``endpulse``) or from a TOML file; :func:`load_scene` accepts either, plus the
``--set key=value`` overrides of the command line.  Every problem is reported, before any
integration, as a :class:`flexbeam.errors.SceneError` whose message names the field (as a dotted
path such as ``load[2].fy.t1``), the offending value and what is allowed.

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

from flexbeam.errors import ParameterError, SceneError
from flexbeam.modes import MAX_MODES, Beam, first_bending_frequency
from flexbeam.profiles import (
    ZERO,
    Constant,
    CosineTorque,
    Profile,
    Pulse,
    SmoothedRampAcceleration,
    Sum,
    Table,
    as_profile,
)

__all__ = [
    "Initial",
    "PointForce",
    "GeneralizedLoad",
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
#: Beam parameters overridable in every scene (dotted key -> Beam field).
BEAM_PARAMETERS = ("length", "mass", "area", "inertia", "youngs_modulus")
_BEAM_UNITS = {"length": "m", "mass": "kg", "area": "m^2", "inertia": "m^4",
               "youngs_modulus": "Pa"}
#: The example user scene shipped with the package.
EXAMPLE_SCENE = Path(__file__).with_name("scenes") / "example_user.toml"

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


def _finite(what: str, value: Any) -> float:
    if not _is_real(value) or not math.isfinite(float(value)):
        raise _scene_error(f"{what} = {_show(value)} is not allowed: it must be a finite number",
                           what, value)
    return float(value)


def _on_beam(what: str, x: float, beam: Beam) -> float:
    half = 0.5 * beam.length
    if abs(x) > half * (1.0 + 2.0 * _X_TOL):
        raise _scene_error(
            f"{what} = {_show(x)} m is not on the beam: material points must lie in "
            f"[-L/2, L/2] = [{-half!r}, {half!r}] m", what, x)
    return min(max(x, -half), half)


# ============================================================================================
# scene dataclasses
# ============================================================================================
def _modal_list(what: str, items: Any) -> tuple[tuple[int, float], ...]:
    out: list[tuple[int, float]] = []
    seen: set[int] = set()
    try:
        entries = list(items)
    except TypeError:
        raise _scene_error(f"{what} = {_show(items)} is not allowed: it must be a sequence of "
                           "(mode, amplitude) pairs", what, items) from None
    for i, entry in enumerate(entries):
        try:
            mode, amp = entry
        except (TypeError, ValueError):
            raise _scene_error(f"{what}[{i + 1}] = {_show(entry)} is not allowed: it must be a "
                               "(mode, amplitude) pair", f"{what}[{i + 1}]", entry) from None
        if isinstance(mode, bool) or not isinstance(mode, numbers.Integral) \
                or not 1 <= mode <= MAX_MODES:
            raise _scene_error(f"{what}[{i + 1}] mode = {_show(mode)} is not allowed: it must be "
                               f"an integer in 1..{MAX_MODES}", f"{what}[{i + 1}].mode", mode)
        if int(mode) in seen:
            raise _scene_error(f"{what}[{i + 1}] mode = {mode} is given twice",
                               f"{what}[{i + 1}].mode", mode)
        seen.add(int(mode))
        out.append((int(mode), _finite(f"{what}[{i + 1}] amplitude", amp)))
    return tuple(out)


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
        for name in ("x", "y", "theta", "vx", "vy", "omega"):
            object.__setattr__(self, name, _finite(f"initial.{name}", getattr(self, name)))
        object.__setattr__(self, "bending", _modal_list("initial.bending", self.bending))
        object.__setattr__(self, "axial", _modal_list("initial.axial", self.axial))

    @property
    def at_rest(self) -> bool:
        return (self.vx, self.vy, self.omega) == (0.0, 0.0, 0.0)


def _check_profile(what: str, p: Any) -> Profile:
    try:
        return as_profile(p)
    except SceneError:
        raise _scene_error(f"{what} = {_show(p)} is not allowed: it must be a profile "
                           "(flexbeam.profiles) or a number", what, p) from None


@dataclass(frozen=True)
class PointForce:
    """A force at the material point ``x`` [m], with components ``fx(t)``, ``fy(t)`` [N].

    ``frame="inertial"``: components along the inertial X, Y axes (a dead force);
    ``frame="body"``: components along the floating-frame axes (a follower of the rotation).
    """

    x: float
    frame: str
    fx: Profile = ZERO
    fy: Profile = ZERO
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _finite("point force x", self.x))
        if self.frame not in FRAMES:
            raise _scene_error(f"point force frame = {_show(self.frame)} is not allowed: it must "
                               f"be one of {', '.join(map(repr, FRAMES))}"
                               + _suggest(self.frame, FRAMES), "frame", self.frame)
        object.__setattr__(self, "fx", _check_profile("point force fx", self.fx))
        object.__setattr__(self, "fy", _check_profile("point force fy", self.fy))
        object.__setattr__(self, "label", str(self.label))

    @property
    def profiles(self) -> tuple[Profile, Profile]:
        return (self.fx, self.fy)

    def __call__(self, t: float) -> tuple[float, float]:
        return (self.fx(t), self.fy(t))


@dataclass(frozen=True)
class GeneralizedLoad:
    """A load acting directly on one generalized coordinate (``x``, ``y`` [N], ``theta`` [N·m],
    ``q<k>``, ``eta<k>`` [generalized force of the mass-normalised mode k])."""

    dof: str
    profile: Profile
    label: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.dof, str) or not _DOF_RE.match(self.dof):
            raise _scene_error(f"generalized load dof = {_show(self.dof)} is not allowed: it must "
                               "be 'x', 'y', 'theta', 'q<k>' or 'eta<k>' (k >= 1)"
                               + _suggest(self.dof, ("x", "y", "theta", "q1", "eta1")),
                               "dof", self.dof)
        object.__setattr__(self, "profile", _check_profile("generalized load profile",
                                                           self.profile))
        object.__setattr__(self, "label", str(self.label))

    @property
    def profiles(self) -> tuple[Profile]:
        return (self.profile,)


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

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise _scene_error(f"name = {_show(self.name)} is not allowed: it must be a "
                               "non-empty string", "name", self.name)
        object.__setattr__(self, "description", str(self.description))
        if not isinstance(self.beam, Beam):
            raise _scene_error(f"beam = {_show(self.beam)} is not allowed: it must be a "
                               "flexbeam.modes.Beam", "beam", self.beam)
        t_end = _finite("t_end", self.t_end)
        if not t_end > 0.0:
            raise _scene_error(f"t_end = {_show(self.t_end)} s is not allowed: the duration must "
                               "be > 0 s", "t_end", self.t_end)
        dt = _finite("dt_out", self.dt_out)
        if not 0.0 < dt <= t_end:
            raise _scene_error(f"dt_out = {_show(self.dt_out)} s is not allowed: the output step "
                               f"must be > 0 and <= t_end = {t_end!r} s", "dt_out", self.dt_out)
        if t_end / dt > _MAX_SAMPLES:
            raise _scene_error(f"dt_out = {_show(self.dt_out)} s is not allowed: t_end/dt_out = "
                               f"{t_end / dt:.3g} output samples, at most {_MAX_SAMPLES:.0e}",
                               "dt_out", self.dt_out)
        object.__setattr__(self, "t_end", t_end)
        object.__setattr__(self, "dt_out", dt)
        if not isinstance(self.initial, Initial):
            raise _scene_error(f"initial = {_show(self.initial)} is not allowed: it must be an "
                               "Initial", "initial", self.initial)

        # output points: the standard three first, then the user's
        std = _standard_points(self.beam)
        names_std = {n for n, _ in std}
        extra: list[tuple[str, float]] = []
        seen: set[str] = set()
        for entry in tuple(self.points):
            try:
                name, x = entry
            except (TypeError, ValueError):
                raise _scene_error(f"points entry {_show(entry)} is not allowed: it must be a "
                                   "(name, x) pair", "points", entry) from None
            if name in names_std:
                continue  # recomputed from the beam
            if not isinstance(name, str) or not _POINT_NAME_RE.match(name) \
                    or name in _RESERVED_POINTS:
                raise _scene_error(
                    f"point name = {_show(name)} is not allowed: it must be a letter followed by "
                    f"letters, digits or '_', and not one of {', '.join(_RESERVED_POINTS)} "
                    "(reserved for the ends, midpoint and centroid)", "point.name", name)
            if name in seen:
                raise _scene_error(f"point name = {name!r} is given twice", "point.name", name)
            seen.add(name)
            extra.append((name, _on_beam(f"point {name!r} x", _finite(f"point {name!r} x", x),
                                         self.beam)))
        object.__setattr__(self, "points", std + tuple(extra))

        pfs = tuple(self.point_forces)
        for i, pf in enumerate(pfs):
            if not isinstance(pf, PointForce):
                raise _scene_error(f"point_forces[{i + 1}] = {_show(pf)} is not a PointForce",
                                   "point_forces", pf)
            _on_beam(f"point force {pf.label or i + 1} x", pf.x, self.beam)
        object.__setattr__(self, "point_forces", pfs)
        gls = tuple(self.generalized)
        for i, gl in enumerate(gls):
            if not isinstance(gl, GeneralizedLoad):
                raise _scene_error(f"generalized[{i + 1}] = {_show(gl)} is not a "
                                   "GeneralizedLoad", "generalized", gl)
        object.__setattr__(self, "generalized", gls)

        if self.window is not None:
            try:
                w0, w1 = self.window
            except (TypeError, ValueError):
                raise _scene_error(f"window = {_show(self.window)} is not allowed: it must be "
                                   "[t0, t1]", "window", self.window) from None
            w0, w1 = _finite("window[1]", w0), _finite("window[2]", w1)
            if not 0.0 <= w0 < w1 <= t_end:
                raise _scene_error(f"window = {_show(self.window)} is not allowed: it must be "
                                   f"[t0, t1] with 0 <= t0 < t1 <= t_end = {t_end!r} s",
                                   "window", self.window)
            object.__setattr__(self, "window", (w0, w1))
        object.__setattr__(self, "params", types.MappingProxyType(dict(self.params)))

    # --------------------------------------------------------------------------------------
    def profiles(self) -> tuple[Profile, ...]:
        """All load profiles of the scene."""
        out: list[Profile] = []
        for pf in self.point_forces:
            out.extend(pf.profiles)
        for gl in self.generalized:
            out.extend(gl.profiles)
        return tuple(out)

    def breakpoints(self) -> tuple[float, ...]:
        """Sorted unique times inside (0, t_end) where a load jumps or has a kink."""
        return tuple(sorted({float(b) for p in self.profiles() for b in p.breakpoints
                             if 0.0 < b < self.t_end}))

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
        if not self.point_forces and not self.generalized:
            lines.append("  no loads")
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
})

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
    "force": "F_Y on the right end [N]",
    "duration": "pulse duration [s]",
    "beam.length": "beam length L [m]",
    "beam.mass": "beam mass M_b [kg]",
    "beam.area": "section area F [m^2]",
    "beam.inertia": "section second moment I [m^4]",
    "beam.youngs_modulus": "Young's modulus E [Pa]",
})


def _beam_defaults() -> dict[str, float]:
    b = Beam.paper()
    return {f"beam.{k}": float(getattr(b, k)) for k in BEAM_PARAMETERS}


def builtin_defaults(name: str) -> dict[str, float]:
    """All parameters of a built-in scene with their defaults (scene parameters, then beam.*)."""
    _builtin_entry(name)
    return {**BUILTINS[name].defaults, **_beam_defaults()}


def _builtin_entry(name: str) -> Builtin:
    if name not in BUILTINS:
        raise _scene_error(
            f"unknown scene {name!r}: built-in scenes are {', '.join(BUILTINS)} (or give the path "
            "of a .toml scene file)" + _suggest(name, BUILTINS), "scene", name)
    return BUILTINS[name]


def _make_beam(values: Mapping[str, Any], where: str) -> Beam:
    kw = {}
    for k in BEAM_PARAMETERS:
        v = values[k]
        if not _is_real(v) or not math.isfinite(float(v)) or not float(v) > 0.0:
            raise _scene_error(f"{where}beam.{k} = {_show(v)} {_BEAM_UNITS[k]} is not allowed: it "
                               "must be a finite number > 0", f"beam.{k}", v)
        kw[k] = float(v)
    try:
        return Beam(**kw)
    except ParameterError as exc:  # pragma: no cover - validated above
        raise _scene_error(f"{where}{exc}") from None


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
    beam = _make_beam({k: values[f"beam.{k}"] for k in BEAM_PARAMETERS}, f"scene {name!r}: ")
    try:
        scene = entry.builder(values, beam)
    except SceneError as exc:
        msg = str(exc)
        if not msg.startswith("scene "):
            msg = f"scene {name!r}: parameter {msg}"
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
            "point")
INITIAL_KEYS = ("x", "y", "theta", "vx", "vy", "omega", "bending", "axial")
LOAD_TYPES = {
    "point_force": ("type", "x", "frame", "fx", "fy", "label"),
    "couple": ("type", "moment", "label"),
    "torque": ("type", "profile", "label"),
    "generalized": ("type", "dof", "profile", "label"),
}
PROFILE_KINDS = {
    "constant": ("kind", "value", "scale"),
    "pulse": ("kind", "value", "t0", "t1", "scale"),
    "ramp_acceleration": ("kind", "V", "tau", "T_e", "scale"),
    "cosine_torque": ("kind", "amplitude", "T_e", "scale"),
    "table": ("kind", "t", "value", "scale"),
    "scaled": ("kind", "factor", "profile", "scale"),
    "sum": ("kind", "terms", "scale"),
}
_UNITS = {"t_end": "s", "dt_out": "s"}


class _Validator:
    """Validation of a TOML scene document with dotted-path messages."""

    def __init__(self, source: str):
        self.source = source  # e.g. "scene file 'x.toml'"

    def fail(self, path: str, value: Any, requirement: str) -> SceneError:
        return _scene_error(f"{self.source}: {path} = {_show(value)} is not allowed: "
                            f"{requirement}", path, value)

    def keys(self, table: Any, path: str, allowed: Iterable[str], what: str) -> dict:
        allowed = tuple(allowed)
        if not isinstance(table, dict):
            raise self.fail(path or "document", table, f"{what} must be a table")
        for key in table:
            if key not in allowed:
                full = f"{path}.{key}" if path else key
                raise _scene_error(
                    f"{self.source}: unknown key {full} = {_show(table[key])}: allowed keys in "
                    f"{what} are {', '.join(allowed)}" + _suggest(key, allowed), full, table[key])
        return table

    def required(self, table: dict, key: str, path: str, what: str) -> Any:
        if key not in table:
            full = f"{path}.{key}" if path else key
            raise _scene_error(f"{self.source}: {full} is missing: {what}", full, None)
        return table[key]

    def number(self, value: Any, path: str, *, gt: float | None = None, ge: float | None = None,
               finite: bool = True, unit: str = "") -> float:
        u = f" ({unit})" if unit else ""
        su = f" {unit}" if unit else ""
        if not _is_real(value):
            kind = type(value).__name__
            kind = {"str": "a string", "bool": "a boolean", "dict": "a table",
                    "list": "an array"}.get(kind, kind)
            raise self.fail(path, value, f"it must be a number{u} (got {kind})")
        v = float(value)
        if math.isnan(v) or (finite and not math.isfinite(v)):
            raise self.fail(path, value, f"it must be a finite number{u}")
        if gt is not None and not v > gt:
            raise self.fail(path, value, f"it must be > {gt:g}{su}")
        if ge is not None and not v >= ge:
            raise self.fail(path, value, f"it must be >= {ge:g}{su}")
        return v

    def string(self, value: Any, path: str, choices: Iterable[str] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(path, value, "it must be a string"
                            + (f", one of {', '.join(map(repr, choices))}" if choices else ""))
        if choices is not None:
            choices = tuple(choices)
            if value not in choices:
                raise self.fail(path, value, f"it must be one of {', '.join(map(repr, choices))}"
                                + _suggest(value, choices))
        return value

    def array(self, value: Any, path: str, what: str) -> list:
        if not isinstance(value, list):
            raise self.fail(path, value, f"it must be an array ({what})")
        return value

    def position(self, value: Any, path: str, beam: Beam) -> float:
        L = beam.length
        if isinstance(value, str):
            if value not in _NAMED_X:
                raise self.fail(path, value, "it must be a material coordinate in m or one of "
                                f"{', '.join(map(repr, _NAMED_X))}" + _suggest(value, _NAMED_X))
            return _NAMED_X[value] * L
        x = self.number(value, path, unit="m")
        half = 0.5 * L
        if abs(x) > half * (1.0 + 2.0 * _X_TOL):
            raise self.fail(path, value, f"the point must lie on the beam, in [-L/2, L/2] = "
                            f"[{-half:g}, {half:g}] m")
        return min(max(x, -half), half)

    # ---- profiles ---------------------------------------------------------------------------
    def profile(self, value: Any, path: str) -> Profile:
        if _is_real(value):
            return Constant(self.number(value, path))
        if not isinstance(value, dict):
            raise self.fail(path, value, "a profile must be a number or a table like "
                            "{kind = \"pulse\", value = 50, t0 = 0, t1 = 4}")
        kind = self.string(self.required(value, "kind", path, "a profile table needs a kind, "
                                         f"one of {', '.join(PROFILE_KINDS)}"),
                           f"{path}.kind", PROFILE_KINDS)
        self.keys(value, path, PROFILE_KINDS[kind], f"{path} (a {kind!r} profile)")

        def num(key: str, default: Any = _MISSING, **kw: Any) -> float:
            if key not in value and default is not _MISSING:
                return default
            need = self.required(value, key, path, f"a {kind!r} profile needs "
                                 f"{', '.join(k for k in PROFILE_KINDS[kind] if k not in ('kind', 'scale'))}")
            return self.number(need, f"{path}.{key}", **kw)

        try:
            if kind == "constant":
                p: Profile = Constant(num("value"))
            elif kind == "pulse":
                v, t0 = num("value"), num("t0", 0.0)
                t1 = num("t1", finite=False)
                if not t1 > t0:
                    raise self.fail(f"{path}.t1", value["t1"], f"it must be > t0 = {t0:g} s")
                p = Pulse(v, t0, t1)
            elif kind == "ramp_acceleration":
                V = num("V")
                tau = num("tau", gt=0.0, unit="s")
                T_e = num("T_e", gt=0.0, unit="s")
                if tau > T_e:
                    raise self.fail(f"{path}.tau", value["tau"],
                                    f"the smoothing time must be <= T_e = {T_e:g} s")
                p = SmoothedRampAcceleration(V, tau, T_e)
            elif kind == "cosine_torque":
                p = CosineTorque(num("amplitude"), num("T_e", gt=0.0, unit="s"))
            elif kind == "table":
                need = "a 'table' profile needs t and value arrays"
                ts = self.array(self.required(value, "t", path, need), f"{path}.t", "of times")
                vs = self.array(self.required(value, "value", path, need), f"{path}.value",
                                "of numbers")
                tf = [self.number(x, f"{path}.t[{i + 1}]", unit="s") for i, x in enumerate(ts)]
                vf = [self.number(x, f"{path}.value[{i + 1}]") for i, x in enumerate(vs)]
                if len(tf) < 2:
                    raise self.fail(f"{path}.t", ts, "a table needs at least 2 points")
                if len(vf) != len(tf):
                    raise self.fail(f"{path}.value", vs, f"it must have as many entries as t "
                                    f"({len(tf)}), got {len(vf)}")
                for i in range(1, len(tf)):
                    if not tf[i] > tf[i - 1]:
                        raise self.fail(f"{path}.t[{i + 1}]", ts[i], "the times must be strictly "
                                        f"increasing (t[{i}] = {tf[i - 1]:g})")
                p = Table(tuple(tf), tuple(vf))
            elif kind == "scaled":
                factor = num("factor")
                inner = self.profile(self.required(value, "profile", path,
                                                   "a 'scaled' profile needs factor and profile"),
                                     f"{path}.profile")
                p = inner.scaled(factor)
            else:  # sum
                terms = self.array(self.required(value, "terms", path,
                                                 "a 'sum' profile needs an array of terms"),
                                   f"{path}.terms", "of profiles")
                if not terms:
                    raise self.fail(f"{path}.terms", terms, "it must contain at least one profile")
                p = Sum(tuple(self.profile(t, f"{path}.terms[{i + 1}]")
                              for i, t in enumerate(terms)))
            if "scale" in value:
                p = p.scaled(self.number(value["scale"], f"{path}.scale"))
        except SceneError as exc:
            if getattr(exc, "path", None) is not None or not hasattr(exc, "field"):
                raise
            # an error of a profile constructor: attach the path
            fld = exc.field.split("[")[0]
            raise self.fail(f"{path}.{exc.field}", value.get(fld, exc.value),
                            exc.requirement) from None
        return p

    # ---- sections ---------------------------------------------------------------------------
    def beam(self, doc: dict) -> Beam:
        table = self.keys(doc.get("beam", {}), "beam", BEAM_PARAMETERS, "[beam]")
        paper = Beam.paper()
        kw = {}
        for k in BEAM_PARAMETERS:
            kw[k] = (self.number(table[k], f"beam.{k}", gt=0.0, unit=_BEAM_UNITS[k])
                     if k in table else getattr(paper, k))
        return Beam(**kw)

    def initial(self, doc: dict, beam: Beam) -> Initial:
        table = self.keys(doc.get("initial", {}), "initial", INITIAL_KEYS, "[initial]")
        units = {"x": "m", "y": "m", "theta": "rad", "vx": "m/s", "vy": "m/s", "omega": "rad/s"}
        kw: dict[str, Any] = {k: self.number(table[k], f"initial.{k}", unit=units[k])
                              for k in units if k in table}
        for key, amp_key, what in (("bending", "end_deflection", "end deflection at x = +L/2"),
                                   ("axial", "end_displacement", "axial end displacement at "
                                                                 "x = +L/2")):
            entries = self.array(table.get(key, []), f"initial.{key}",
                                 f"of tables {{mode = 1, {amp_key} = ...}}")
            out: list[tuple[int, float]] = []
            seen: dict[int, int] = {}
            for i, e in enumerate(entries):
                path = f"initial.{key}[{i + 1}]"
                self.keys(e, path, ("mode", amp_key), f"{path}")
                mode = self.required(e, "mode", path, f"each entry needs mode and {amp_key}")
                if isinstance(mode, bool) or not isinstance(mode, int) \
                        or not 1 <= mode <= MAX_MODES:
                    raise self.fail(f"{path}.mode", mode,
                                    f"it must be an integer mode index in 1..{MAX_MODES}")
                if mode in seen:
                    raise self.fail(f"{path}.mode", mode,
                                    f"mode {mode} is already given in initial.{key}[{seen[mode]}]")
                seen[mode] = i + 1
                amp = self.number(self.required(e, amp_key, path,
                                                f"each entry needs mode and {amp_key}"),
                                  f"{path}.{amp_key}", unit="m")
                if abs(amp) >= 0.5 * beam.length:
                    raise self.fail(f"{path}.{amp_key}", amp, f"the {what} must be smaller than "
                                    f"L/2 = {0.5 * beam.length:g} m (small deformations)")
                out.append((mode, amp))
            kw[key] = tuple(out)
        return Initial(**kw)

    def loads(self, doc: dict, beam: Beam) -> tuple[tuple[PointForce, ...],
                                                   tuple[GeneralizedLoad, ...]]:
        entries = self.array(doc.get("load", []), "load", "of [[load]] tables")
        forces: list[PointForce] = []
        gen: list[GeneralizedLoad] = []
        for i, e in enumerate(entries):
            path = f"load[{i + 1}]"
            if not isinstance(e, dict):
                raise self.fail(path, e, "each load must be a table ([[load]])")
            typ = self.string(self.required(e, "type", path, "each [[load]] needs a type, one of "
                                            + ", ".join(map(repr, LOAD_TYPES))),
                              f"{path}.type", LOAD_TYPES)
            self.keys(e, path, LOAD_TYPES[typ], f"{path} (a {typ!r} load)")
            label = self.string(e.get("label", f"{path} ({typ})"), f"{path}.label")
            if typ == "point_force":
                x = self.position(self.required(e, "x", path, "a point_force needs x (m, or "
                                                "'left', 'middle', 'right')"), f"{path}.x", beam)
                frame = self.string(e.get("frame", "inertial"), f"{path}.frame", FRAMES)
                if "fx" not in e and "fy" not in e:
                    raise _scene_error(f"{self.source}: {path}.fx and {path}.fy are missing: a "
                                       "point_force needs fx and/or fy (profiles)", f"{path}.fy")
                fx = self.profile(e["fx"], f"{path}.fx") if "fx" in e else ZERO
                fy = self.profile(e["fy"], f"{path}.fy") if "fy" in e else ZERO
                forces.append(PointForce(x, frame, fx, fy, label))
            elif typ == "couple":
                m = self.profile(self.required(e, "moment", path, "a couple needs a moment "
                                               "profile (N m)"), f"{path}.moment")
                forces.extend(couple(m, beam, label))
            elif typ == "torque":
                prof = self.profile(self.required(e, "profile", path, "a torque needs a profile "
                                                  "(N m)"), f"{path}.profile")
                gen.append(GeneralizedLoad("theta", prof, label))
            else:
                dof = self.string(self.required(e, "dof", path, "a generalized load needs dof "
                                                "('x', 'y', 'theta', 'q<k>', 'eta<k>')"),
                                  f"{path}.dof")
                if not _DOF_RE.match(dof):
                    raise self.fail(f"{path}.dof", dof, "it must be 'x', 'y', 'theta', 'q<k>' or "
                                    "'eta<k>' with k >= 1"
                                    + _suggest(dof, ("x", "y", "theta", "q1", "eta1")))
                prof = self.profile(self.required(e, "profile", path, "a generalized load needs "
                                                  "a profile"), f"{path}.profile")
                gen.append(GeneralizedLoad(dof, prof, label))
        return tuple(forces), tuple(gen)

    def points(self, doc: dict, beam: Beam) -> tuple[tuple[str, float], ...]:
        entries = self.array(doc.get("point", []), "point", "of [[point]] tables")
        out: list[tuple[str, float]] = []
        seen: dict[str, int] = {}
        for i, e in enumerate(entries):
            path = f"point[{i + 1}]"
            self.keys(e, path, ("name", "x"), path)
            name = self.string(self.required(e, "name", path, "each [[point]] needs name and x"),
                               f"{path}.name")
            if not _POINT_NAME_RE.match(name) or name in _RESERVED_POINTS:
                raise self.fail(f"{path}.name", name, "it must be a letter followed by letters, "
                                "digits or '_', and not one of "
                                f"{', '.join(_RESERVED_POINTS)} (reserved)")
            if name in seen:
                raise self.fail(f"{path}.name", name, f"it is already used by point[{seen[name]}]")
            seen[name] = i + 1
            x = self.position(self.required(e, "x", path, "each [[point]] needs name and x"),
                              f"{path}.x", beam)
            out.append((name, x))
        return tuple(out)

    def scene(self, doc: dict, default_name: str, params: Mapping[str, Any]) -> Scene:
        self.keys(doc, "", TOP_KEYS, "the top level of the scene")
        name = self.string(doc.get("name", default_name), "name")
        if not name.strip():
            raise self.fail("name", name, "it must be a non-empty string")
        description = self.string(doc.get("description", ""), "description")
        t_end = self.number(self.required(doc, "t_end", "", "the scene needs t_end (s)"),
                            "t_end", gt=0.0, unit="s")
        dt_out = self.number(doc.get("dt_out", 0.1), "dt_out", gt=0.0, unit="s")
        if dt_out > t_end:
            raise self.fail("dt_out", dt_out, f"the output step must be <= t_end = {t_end:g} s")
        if t_end / dt_out > _MAX_SAMPLES:
            raise self.fail("dt_out", dt_out, f"t_end/dt_out = {t_end / dt_out:.3g} output "
                            f"samples; at most {_MAX_SAMPLES:.0e}")
        window = None
        if "window" in doc:
            w = self.array(doc["window"], "window", "[t0, t1]")
            if len(w) != 2:
                raise self.fail("window", w, "it must be [t0, t1]")
            w0 = self.number(w[0], "window[1]", ge=0.0, unit="s")
            w1 = self.number(w[1], "window[2]", unit="s")
            if not w0 < w1:
                raise self.fail("window", w, "it must be [t0, t1] with 0 <= t0 < t1")
            # a plot window, clipped to the run (so that --set t_end=... stays valid)
            window = (w0, min(w1, t_end)) if w0 < t_end else None
        beam = self.beam(doc)
        initial = self.initial(doc, beam)
        forces, gen = self.loads(doc, beam)
        points = self.points(doc, beam)
        try:
            return Scene(name=name, description=description, beam=beam, t_end=t_end,
                         dt_out=dt_out, points=points, initial=initial, point_forces=forces,
                         generalized=gen, params=params, window=window)
        except SceneError as exc:  # pragma: no cover - validated above
            raise _scene_error(f"{self.source}: {exc}", getattr(exc, "path", None)) from None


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


def _scene_from_document(doc: dict, source_path: str, overrides: Mapping[str, Any]) -> Scene:
    source = f"scene file {source_path!r}"
    applied: dict[str, str] = {}
    for key, raw in overrides.items():
        value = parse_value(raw) if isinstance(raw, str) else raw
        path = _apply_override(doc, key, value, source)
        applied[path] = f"{key}={raw}"
    params = {"source": source_path, **_flatten(doc)}
    default_name = Path(source_path).stem
    try:
        return _Validator(source).scene(doc, default_name, params)
    except SceneError as exc:
        path = getattr(exc, "path", None)
        if path:
            for opath, text in applied.items():
                if opath == path or opath.startswith(path + ".") or opath.startswith(path + "[") \
                        or path.startswith(opath + ".") or path.startswith(opath + "["):
                    raise _scene_error(f"--set {text}: {exc}", path,
                                       getattr(exc, "value", None)) from None
        raise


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
    if loads:
        doc["load"] = loads
    extra = scene.points[3:]
    if extra:
        doc["point"] = [{"name": n, "x": x} for n, x in extra]
    return doc


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_str(key)


def _toml_str(s: str) -> str:
    import json

    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        f = float(v)
        if math.isnan(f):
            return "nan"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return repr(f)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dumps_toml(doc: Mapping[str, Any]) -> str:
    """A small TOML writer for scene documents (tables and arrays of tables one level deep)."""
    def is_table_array(v: Any) -> bool:
        return isinstance(v, (list, tuple)) and bool(v) and all(isinstance(x, Mapping) for x in v)

    lines: list[str] = []
    for k, v in doc.items():
        if not isinstance(v, Mapping) and not is_table_array(v):
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in doc.items():
        if isinstance(v, Mapping):
            lines += ["", f"[{_toml_key(k)}]"]
            lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    for k, v in doc.items():
        if is_table_array(v):
            for item in v:
                lines += ["", f"[[{_toml_key(k)}]]"]
                lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def scene_to_toml(scene: Scene) -> str:
    """The scene as TOML text (see :func:`scene_to_document`)."""
    return dumps_toml(scene_to_document(scene))
