"""Hub scenes (issue 13): a rigid hub with beam appendages clamped to it, its prescribed motion
or its torque (the description; flexbeam.runtime.hub integrates it)."""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from flexbeam.errors import OptionError, ParameterError
from flexbeam.structure.modes import Beam

__all__ = ["Hub", "Appendage", "HubScene", "KaneSpinUp", "ConstantRate", "kane_beam", "kane_scene",
           "free_beam_only", "uniform_beam_only"]


def _real(name: str, value, *, ge: float | None = None, gt: float | None = None, unit: str = "") -> float:
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))
    if ok and ge is not None:
        ok = float(value) >= ge
    if ok and gt is not None:
        ok = float(value) > gt
    if not ok:
        need = "a finite number" + (f" >= {ge:g}" if ge is not None else "") + (f" > {gt:g}" if gt is not None else "")
        raise ParameterError(f"{name} = {value!r}{' ' + unit if unit else ''} is not physical: it must be {need}")
    return float(value)


# --------------------------------------------------------------------------------------------
# prescribed hub angle
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class KaneSpinUp:
    """Kane, Ryan & Banerjee (1987)'s spin-up: θ(t) = (Ω_s/T_s)(t²/2 + (T_s/2π)²(cos(2πt/T_s) − 1))
    for t < T_s, then Ω_s (t − T_s/2); θ̇ rises smoothly from 0 to Ω_s, θ̈ = (Ω_s/T_s)(1 − cos 2πt/T_s)."""

    omega_s: float = 6.0  #: final spin rate Ω_s [rad/s]
    t_s: float = 15.0  #: spin-up time T_s [s]

    def __post_init__(self):
        object.__setattr__(self, "omega_s", _real("omega_s", self.omega_s, unit="rad/s"))
        object.__setattr__(self, "t_s", _real("t_s", self.t_s, gt=0.0, unit="s"))

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(θ, θ̇, θ̈) at time t."""
        W, T = self.omega_s, self.t_s
        if t < T:
            a = 2.0 * math.pi / T
            th = (W / T) * (0.5 * t * t + (math.cos(a * t) - 1.0) / (a * a))
            thd = (W / T) * (t - math.sin(a * t) / a)
            thdd = (W / T) * (1.0 - math.cos(a * t))
            return th, thd, thdd
        return W * (t - 0.5 * T), W, 0.0

    def edges(self):
        return (self.t_s,)

    def describe(self) -> str:
        return f"Kane's spin-up to {self.omega_s:g} rad/s in {self.t_s:g} s"


@dataclass(frozen=True)
class ConstantRate:
    """θ(t) = θ0 + Ω t (a hub turning at a constant rate)."""

    omega: float
    theta0: float = 0.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        return self.theta0 + self.omega * t, self.omega, 0.0

    def edges(self):
        return ()

    def describe(self) -> str:
        return f"constant rate {self.omega:g} rad/s"


# --------------------------------------------------------------------------------------------
# scene
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Hub:
    """The rigid hub: radius r (the appendages' roots), mass and inertia about its centre."""

    radius: float = 0.0  #: r [m]
    mass: float = 0.0  #: [kg]
    inertia: float = 0.0  #: about the hub centre [kg m²]

    def __post_init__(self):
        for name, unit in (("radius", "m"), ("mass", "kg"), ("inertia", "kg m^2")):
            object.__setattr__(self, name, _real(f"hub.{name}", getattr(self, name), ge=0.0, unit=unit))


@dataclass(frozen=True)
class Appendage:
    """One beam clamped to the hub at radius r, pointing along the hub axis turned by ``angle``."""

    beam: Beam
    angle: float = 0.0  #: mount angle α [rad] from the hub's x axis
    label: str = ""
    #: lumped bodies on the boom (flexbeam.structure.LumpedBody, x = s measured from the root): a tip
    #: mass, a payload; the appendage's modes are then the clamped member's finite-element modes
    bodies: tuple = ()
    #: the boom's section pieces (flexbeam.structure.Section, x from the root; () = the uniform ``beam``):
    #: a boom whose section changes; ``beam`` is then its uniform equivalent (length, mass), for estimates
    sections: tuple = ()

    def __post_init__(self):
        if not isinstance(self.beam, Beam):
            raise OptionError(f"appendage beam must be a flexbeam.structure.modes.Beam, got {type(self.beam).__name__}")
        object.__setattr__(self, "angle", _real("appendage angle", self.angle, unit="rad"))
        from flexbeam.structure.member import LumpedBody

        bodies = tuple(self.bodies)
        for b in bodies:
            if not isinstance(b, LumpedBody):
                raise OptionError(f"appendage bodies must be flexbeam.structure.LumpedBody, got {b!r}")
            if not -1e-9 * self.beam.length <= b.x <= self.beam.length * (1 + 1e-9):
                raise ParameterError(f"appendage {self.label!r}: a lumped body at x = {b.x:g} m is off the boom: "
                                     f"x is measured from the root, 0 <= x <= L = {self.beam.length:g} m")
        object.__setattr__(self, "bodies", bodies)
        from flexbeam.structure.member import Section

        secs = tuple(self.sections)
        for p in secs:
            if not isinstance(p, Section):
                raise OptionError(f"appendage sections must be flexbeam.structure.Section pieces, got {p!r}")
        object.__setattr__(self, "sections", secs)

    @property
    def is_uniform(self) -> bool:
        """True for a uniform boom without lumped bodies (its modes are the analytic clamped-free ones)."""
        return not self.bodies and not self.sections

    def member(self, root: float):
        """The clamped-free flexbeam.structure.Member of this boom (its sections, bodies and damping) at
        radius ``root``."""
        from flexbeam.structure.member import Damping, Member

        damping = Damping(beta=self.beam.damping, bending=self.beam.modal_damping)
        if self.sections:
            return Member(self.beam.length, self.sections, self.bodies, damping, "clamped-free", root)
        return Member.uniform(self.beam, attachment="clamped-free", root=root, bodies=self.bodies, damping=damping)


@dataclass(frozen=True)
class HubScene:
    """A hub with appendages, its motion (prescribed angle, or free with a hub torque) and outputs."""

    name: str
    description: str
    hub: Hub
    appendages: tuple
    t_end: float
    dt_out: float
    motion: object = None  #: prescribed angle (KaneSpinUp, ConstantRate, any callable t -> (θ, θ̇, θ̈)); None: free hub
    torque: object = None  #: free hub: a torque profile on the hub (flexbeam.scenes.profiles), N m
    params: dict = field(default_factory=dict)
    #: loads at (appendage, x): flexbeam.scenes.PointForce / PointMoment with ``member`` = the
    #: appendage's index and x from its root; ``frame="body"`` components in the appendage's mount frame
    point_forces: tuple = ()
    point_moments: tuple = ()
    #: generalized loads on the hub's coordinates ('x', 'y' [N] on the hub centre, 'theta' [N m])
    generalized: tuple = ()
    #: closed loop ([[controller]] tables: flexbeam.scenes.AttitudeController): sensors 'frame' (the hub
    #: angle) or 'tangent' at (sensor_appendage, sensor_x); actuators 'torque' (the hub) or 'point_moment'
    #: at (actuator_appendage, actuator_x)
    controllers: tuple = ()

    def __post_init__(self):
        if not isinstance(self.hub, Hub):
            raise OptionError(f"hub must be a flexbeam.scenes.hub.Hub, got {type(self.hub).__name__}")
        apps = tuple(self.appendages)
        if not apps:
            raise OptionError("a hub scene needs at least one [[appendage]]")
        for a in apps:
            if not isinstance(a, Appendage):
                raise OptionError(f"appendages must be flexbeam.scenes.hub.Appendage, got {type(a).__name__}")
        object.__setattr__(self, "appendages", apps)
        object.__setattr__(self, "t_end", _real("t_end", self.t_end, gt=0.0, unit="s"))
        dt = _real("dt_out", self.dt_out, gt=0.0, unit="s")
        if dt > self.t_end:
            raise ParameterError(f"dt_out = {dt:g} s is longer than t_end = {self.t_end:g} s: choose dt_out <= t_end")
        object.__setattr__(self, "dt_out", dt)
        if self.motion is not None and self.torque is not None:
            raise OptionError("a hub is either prescribed (motion) or free with a torque, not both: drop one")
        if self.motion is not None and not callable(self.motion):
            raise OptionError("hub motion must be a prescribed angle: callable t -> (theta, theta_dot, theta_ddot)")
        self._check_loads(apps)

    def _check_loads(self, apps) -> None:
        from flexbeam.scenes import AttitudeController, GeneralizedLoad, PointForce, PointMoment

        for key, cls in (("point_forces", PointForce), ("point_moments", PointMoment)):
            items = tuple(getattr(self, key))
            for i, p in enumerate(items, start=1):
                if not isinstance(p, cls):
                    raise OptionError(f"{key}[{i}] must be a flexbeam.scenes.{cls.__name__}, got {p!r}")
                k = p.member
                if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(apps):
                    raise OptionError(f"{key}[{i}] ({p.label or cls.__name__}): member = {k!r} must be the index of an "
                                      f"appendage, 0 to {len(apps) - 1} (in a scene file: appendage = its label)")
                L = apps[k].beam.length
                if isinstance(p.x, str) or not -1e-9 * L <= float(p.x) <= L * (1 + 1e-9):
                    raise ParameterError(f"{key}[{i}] ({p.label or cls.__name__}): x = {p.x!r} is off appendage "
                                         f"{apps[k].label!r}: x is measured from its root, 0 <= x <= L = {L:g} m")
            object.__setattr__(self, key, items)
        gls = tuple(self.generalized)
        for i, g in enumerate(gls, start=1):
            if not isinstance(g, GeneralizedLoad):
                raise OptionError(f"generalized[{i}] must be a flexbeam.scenes.GeneralizedLoad, got {g!r}")
            if g.dof not in ("x", "y", "theta"):
                raise OptionError(f"generalized[{i}] ({g.label or 'generalized load'}): dof {g.dof!r} on a hub scene: "
                                  "choose 'x', 'y' (a force on the hub centre, N) or 'theta' (a hub torque, N m)")
        object.__setattr__(self, "generalized", gls)
        cts = tuple(self.controllers)
        labels = [a.label for a in apps]
        for i, ct in enumerate(cts, start=1):
            if not isinstance(ct, AttitudeController):
                raise OptionError(f"controllers[{i}] must be a flexbeam.scenes.AttitudeController, got {ct!r}")
            what = f"controller {ct.label or i!r}"
            if ct.actuator == "couple":
                raise OptionError(f"{what}: a couple (end thrusters of a free beam) has no meaning on a hub scene: use "
                                  "actuator = 'torque' (the hub) or 'point_moment' at a station of an appendage")
            for kind, used in (("sensor", ct.sensor == "tangent"), ("actuator", ct.actuator == "point_moment")):
                lab, x = getattr(ct, f"{kind}_appendage"), getattr(ct, f"{kind}_x")
                if not used:
                    if lab is not None:
                        raise OptionError(f"{what}: {kind}_appendage is for a station ({'sensor = tangent' if kind == 'sensor' else 'actuator = point_moment'}): leave it out")
                    continue
                if lab is None and len(apps) > 1:
                    raise OptionError(f"{what}: {kind}_appendage is missing: the scene has {len(apps)} appendages "
                                      f"({', '.join(map(repr, labels))}); say which one carries the {kind}")
                if lab is not None and lab not in labels:
                    raise OptionError(f"{what}: {kind}_appendage = {lab!r} is not the label of an [[appendage]]: "
                                      + ", ".join(map(repr, labels)))
                k = 0 if lab is None else labels.index(lab)
                L = apps[k].beam.length
                if isinstance(x, str) or not -1e-9 * L <= float(x) <= L * (1 + 1e-9):
                    raise ParameterError(f"{what}: {kind}_x = {x!r} is off appendage {labels[k]!r}: x is measured "
                                         f"from its root, 0 <= x <= L = {L:g} m")
        object.__setattr__(self, "controllers", cts)
        if (gls or cts) and self.prescribed:
            raise OptionError("a prescribed hub (hub.motion) takes no hub torque, generalized load or controller: its "
                              "angle is given; drop hub.motion to fly it free")

    # the parts of the runtime's scene interface a hub scene has ---------------------------------
    member = None  #: the appendages are the members (flexbeam.runtime.hub.HubModel)
    points = ()  #: the outputs are each appendage's tip (columns tip_u, tip_v; xtip, ytip: point_names)

    @property
    def point_names(self) -> tuple:
        """The tracked points: each appendage's tip, 'tip', 'tip_2', … (inertial columns xtip, ytip, …)."""
        return tuple("tip" if k == 0 else f"tip_{k + 1}" for k in range(len(self.appendages)))

    @property
    def initial(self):
        """At rest, undeformed (a prescribed hub starts at its motion's θ(0), θ̇(0))."""
        from flexbeam.scenes import Initial

        return Initial()

    def profiles(self) -> tuple:
        from flexbeam.scenes import load_profiles

        return ((self.torque,) if self.torque is not None else ()) + load_profiles(self)

    def breakpoints(self) -> tuple:
        """Times inside (0, t_end) where a load or the prescribed motion jumps or has a kink."""
        from flexbeam.scenes import breakpoints_of

        edges = self.motion.edges() if hasattr(self.motion, "edges") else ()
        return breakpoints_of(self.profiles(), self.t_end, edges)

    def appendage_index(self, label: str) -> int:
        labels = [a.label for a in self.appendages]
        if label not in labels:
            raise OptionError(f"appendage {label!r} is not in scene {self.name!r}: its appendages are "
                              + ", ".join(map(repr, labels)))
        return labels.index(label)

    @property
    def prescribed(self) -> bool:
        return self.motion is not None

    window = None  #: no plot window (flexbeam plot shows the whole run)

    def describe(self) -> str:
        h = self.hub
        lines = [f"hub scene {self.name!r}: {self.description}".rstrip(": "),
                 f"  t_end = {self.t_end:g} s, dt_out = {self.dt_out:g} s",
                 f"  hub: radius {h.radius:g} m, mass {h.mass:g} kg, inertia {h.inertia:g} kg m^2; "
                 + (f"prescribed: {self.motion.describe()}" if self.prescribed and hasattr(self.motion, "describe")
                    else "prescribed angle" if self.prescribed else
                    "free" + (", torque profile on the hub" if self.torque is not None else ", no loads"))]
        for i, a in enumerate(self.appendages, start=1):
            b = a.beam
            lines.append(f"  appendage {i} {a.label!r}: angle {a.angle:g} rad, L = {b.length:g} m, M = {b.mass:g} kg, "
                         f"EI = {b.EI:g} N m^2, EA = {b.EA:g} N")
        return "\n".join(lines)

    def to_toml(self) -> str:

        h = self.hub
        hub = {"radius": h.radius, "mass": h.mass, "inertia": h.inertia}
        if isinstance(self.motion, KaneSpinUp):
            hub["motion"] = {"kind": "kane", "omega_s": self.motion.omega_s, "t_s": self.motion.t_s}
        elif isinstance(self.motion, ConstantRate):
            hub["motion"] = {"kind": "constant_rate", "omega": self.motion.omega}
        elif self.motion is not None:
            raise OptionError("this hub scene's motion has no TOML form yet (a Python callable)")
        if self.torque is not None:
            hub["torque"] = self.torque.to_dict()
        doc = {"name": self.name, "description": self.description, "t_end": self.t_end, "dt_out": self.dt_out,
               "hub": hub, "appendage": [{"angle": a.angle, "label": a.label, **{k: v for k, v in dataclasses.asdict(
                                             a.beam).items() if v not in ((), 0.0) or k not in ("damping", "modal_damping")}}
                                         for a in self.appendages]}
        bodies = [{"appendage": a.label, "x": b.x, "mass": b.mass, "inertia": b.inertia}
                  for a in self.appendages for b in a.bodies]
        if bodies:
            doc["mass"] = bodies
        sections = []
        for k, a in enumerate(self.appendages):
            if a.sections:
                for key in ("mass", "area", "inertia", "youngs_modulus"):
                    doc["appendage"][k].pop(key, None)
            for p in a.sections:
                e = {"appendage": a.label, "x0": p.x0, "x1": p.x1}
                for key in ("mass_per_length", "EA", "EI", "rotary"):
                    v = getattr(p, key)
                    if key == "rotary" and v == (0.0, 0.0):
                        continue
                    e[key] = v[0] if v[0] == v[1] else list(v)
                sections.append(e)
        if sections:
            doc["section"] = sections
        loads = []
        for p in self.point_forces:
            e = {"type": "point_force", "appendage": self.appendages[p.member].label, "x": p.x, "frame": p.frame}
            e |= {k: getattr(p, k).to_dict() for k in ("fx", "fy") if not getattr(p, k).is_zero}
            loads.append(e | ({"label": p.label} if p.label else {}))
        for p in self.point_moments:
            loads.append({"type": "point_moment", "appendage": self.appendages[p.member].label, "x": p.x,
                          "moment": p.moment.to_dict()} | ({"label": p.label} if p.label else {}))
        for g in self.generalized:
            loads.append({"type": "generalized", "dof": g.dof, "profile": g.profile.to_dict()}
                         | ({"label": g.label} if g.label else {}))
        if loads:
            doc["load"] = loads
        if self.controllers:
            doc["controller"] = [ct.to_dict() for ct in self.controllers]
        from flexbeam.scenes import dumps_toml

        return dumps_toml(doc)

    def output_times(self) -> np.ndarray:
        n = int(math.floor(self.t_end / self.dt_out + 1e-9))
        t = np.arange(n + 1) * self.dt_out
        return t if abs(t[-1] - self.t_end) < 1e-9 * self.t_end else np.append(t, self.t_end)


def free_beam_only(scene, what: str) -> None:
    """Refuse a hub scene in a tool that knows the free-free beam only, with a clear message."""
    if isinstance(scene, HubScene):
        raise OptionError(f"{what} works on the free-free beam only; scene {scene.name!r} is a hub with appendages "
                          "(docs/hub.md: for the hub, `flexbeam simulate`, `flexbeam plot`, and the Exudyn "
                          "reference `python -m flexbeam.references.ancf_hub`)")


def uniform_beam_only(scene, what: str) -> None:
    """Refuse a scene with [[section]] / [[mass]] tables (a flexbeam.structure.Member) in a tool that
    does not know members yet (issues 24, 25), with a clear message: not silently the uniform beam."""
    if getattr(scene, "member", None) is not None:
        raise OptionError(f"{what} does not know non-uniform beams or lumped bodies yet; scene {scene.name!r} has "
                          "[[section]] or [[mass]] tables (docs/ARCHITECTURE.md: `flexbeam simulate`, `flexbeam "
                          "plot`, `flexbeam animate` and `flexbeam campbell` take them)")


def kane_beam() -> Beam:
    """Kane et al. (1987)'s beam: L = 10 m, ρA = 1.2 kg/m, EA = 2.8e7 N, EI = 1.4e4 N m²."""
    return Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)


def kane_scene(omega_s: float = 6.0, t_s: float = 15.0, t_end: float = 20.0, dt_out: float = 0.05,
               beam: Beam | None = None, radius: float = 0.0) -> HubScene:
    """Kane's spin-up benchmark: one cantilever on a hub of radius 0 with the prescribed angle
    :class:`KaneSpinUp`."""
    beam = beam or kane_beam()
    return HubScene(
        name="kane",
        description=(f"Kane, Ryan & Banerjee (1987): cantilever (L = {beam.length:g} m) clamped to a hub of radius "
                     f"{radius:g} m, prescribed spin-up to Omega_s = {omega_s:g} rad/s in T_s = {t_s:g} s"),
        hub=Hub(radius=radius), appendages=(Appendage(beam, 0.0, "beam"),), t_end=t_end, dt_out=dt_out,
        motion=KaneSpinUp(omega_s, t_s))


