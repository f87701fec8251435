"""The built-in scenes (SPEC §6): the registry :data:`BUILTINS` and :func:`builtin_scene`.

Part of :mod:`flexbeam.scenes` (its docstring has the scene format and the conventions).
"""

from __future__ import annotations

import dataclasses
import math
import types
from typing import Any, Callable, Mapping, NamedTuple

from flexbeam.errors import SceneError
from flexbeam.structure.modes import Beam, first_bending_frequency
from flexbeam.scenes.profiles import (
    ZERO,
    Constant,
    CosineTorque,
    Pulse,
    Slew,
    SmoothedRampAcceleration,
)

from flexbeam.scenes.checks import BEAM_PARAMETERS, _BEAM_UNITS, _Checks, _is_real, _scene_error, _show, _suggest
from flexbeam.scenes.model import AttitudeController, Initial, PointForce, Scene, couple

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
