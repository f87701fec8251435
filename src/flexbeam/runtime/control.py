"""Closed loop: discrete controllers that measure the beam and command actuators (issue 11 §3).

A *controller* is a callable ``f(t, measurement) -> commands`` called at its sample instants
t_k = k / sample_rate (k = 0, 1, ...): ``measurement`` is a :class:`Measurement` of the state at
t_k, ``commands`` a mapping ``{actuator: value}`` with the actuators of :data:`ACTUATORS`:

=========== =====================================================================================
``torque``  a generalized torque on θ [N m] (what a reaction wheel at the frame would give)
``couple``  an end couple of moment u [N m]: body-frame forces ∓u/L along A·(0,1) at x = ∓L/2
            (:func:`flexbeam.scenes.couple`, end thrusters)
``("point_moment", x)``  a moment u [N m] at the station x [m] (a wheel or CMG on the truss):
            virtual work u·δ(θ + ∂u₂/∂x at x), state-independent generalized forces (the generated
            ``load_projection_moment``); the key names its station
=========== =====================================================================================

Every call must return the same actuators.  The command is *held* (zero-order hold) until the next sample
instant: the runtime integrates between the instants with the command as a constant load and
restarts the integrator at each instant (they are edges of the integration, like the load
breakpoints), so the discrete update is exact, not approximated by a continuous law.

:class:`PDController` is the runtime form of a scene's ``[[controller]]`` table
(:class:`flexbeam.scenes.AttitudeController`): PD/PID on the frame angle or the tangent angle at a
station, with saturation, an optional notch and a record of its signals.
"""

from __future__ import annotations

import bisect
import math
import numbers
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from flexbeam.errors import OptionError
from flexbeam.scenes.profiles import Constant, rate as profile_rate

__all__ = ["ACTUATORS", "Measurement", "PDController", "ControlRecord"]

#: actuators a controller may command (runtime); a point moment is keyed ("point_moment", x)
ACTUATORS = ("torque", "couple", "point_moment")
_POINT_MOMENT = ("a point-moment actuator needs its station: return the key ('point_moment', x) with x in m "
                 "(in a [[controller]] table: actuator = 'point_moment' with actuator_x)")


def _is_point_moment(k) -> bool:
    """('point_moment', x) on a free beam; ('point_moment', x, k) at x of appendage k on a hub."""
    return isinstance(k, tuple) and len(k) in (2, 3) and k[0] == "point_moment"


def _station(k):
    """The model's station of a point-moment key: x, or (appendage, x) on a hub."""
    return k[1] if len(k) == 2 else (k[2], k[1])


def actuator_name(k) -> str:
    """The record/CSV name of an actuator key: 'torque', 'couple', 'point_moment@<x>' (x in m; on a hub
    '_<k+1>' is added for appendage k > 0, as the tip columns)."""
    if not _is_point_moment(k):
        return str(k)
    return f"point_moment@{k[1]:g}" + (f"_{k[2] + 1}" if len(k) == 3 and k[2] > 0 else "")


@dataclass(frozen=True, eq=False)
class Measurement:
    """The state of the beam at a sample instant, as a controller sees it.

    ``t`` [s]; ``theta`` [rad] (unwrapped) and ``theta_dot`` [rad/s] of the floating frame;
    ``x``, ``y`` [m], ``vx``, ``vy`` [m/s] of the centroid; ``eta``, ``eta_dot`` the bending modal
    coordinates and rates.  Sensors on the truss: :meth:`tangent` (a star tracker),
    :meth:`tangent_rate` (a gyro), :meth:`deflection` at a material station x [m].
    """

    t: float
    theta: float
    theta_dot: float
    x: float
    y: float
    vx: float
    vy: float
    eta: np.ndarray
    eta_dot: np.ndarray
    _shapes: Callable = field(repr=False, default=None)

    def _at(self, x):
        return self._shapes(x)

    def tangent(self, x) -> float:
        """Tangent angle θ + ∂u₂/∂x = θ + φ'(x)·η at the station x [rad] (small slopes)."""
        return self.theta + float(self._at(x)[1] @ self.eta)

    def tangent_rate(self, x) -> float:
        """Its rate θ̇ + φ'(x)·η̇ [rad/s] (a gyro at x; from the same mode slopes)."""
        return self.theta_dot + float(self._at(x)[1] @ self.eta_dot)

    def deflection(self, x) -> float:
        """Transverse displacement v = φ(x)·η in the rotating frame [m]."""
        return float(self._at(x)[0] @ self.eta)


class _Notch:
    """Discrete notch (s² + ω²)/(s² + 2ζωs + ω²) by Tustin prewarped at ω, started in steady state."""

    def __init__(self, w: float, zeta: float, T: float):
        K = w / math.tan(0.5 * w * T)
        a0 = K * K + 2 * zeta * w * K + w * w
        self.b = ((K * K + w * w) / a0, 2 * (w * w - K * K) / a0, (K * K + w * w) / a0)
        self.a = (2 * (w * w - K * K) / a0, (K * K - 2 * zeta * w * K + w * w) / a0)
        self.s = None

    def __call__(self, x: float) -> float:
        b0, b1, b2 = self.b
        a1, a2 = self.a
        if self.s is None:  # steady state at the first input (DC gain 1): no start-up transient
            s2 = (b2 - a2) * x
            self.s = [(b1 - a1) * x + s2, s2]
        y = b0 * x + self.s[0]
        self.s = [b1 * x - a1 * y + self.s[1], b2 * x - a2 * y]
        return y


class PDController:
    """The runtime of a :class:`flexbeam.scenes.AttitudeController`: ``f(t, measurement)``.

    u_k = sat(kp e_k + kd ė_k + ki I_k), e_k = θ_ref(t_k) − y_k; ė_k = θ̇_ref(t_k) − ẏ_k with the
    sensor's rate (``derivative = "rate"``) or (e_k − e_{k−1})/T (``"difference"``, 0 at the first
    sample); I_k = I_{k−1} + T e_k, not accumulated while the command saturates in the direction
    of the error.  The notch (if any) filters y and ẏ.  ``history`` records, per sample,
    t, reference, measured (filtered) angle, error and command.
    """

    def __init__(self, spec, appendages=None):
        """appendages: on a hub scene, the appendage labels (the sensor's and the actuator's stations are
        then (k, x) on appendage k)."""
        self.spec = spec
        self.sample_rate = spec.sample_rate
        self.sensor_station = spec.sensor_x
        if appendages is not None and spec.sensor == "tangent":
            k = 0 if spec.sensor_appendage is None else list(appendages).index(spec.sensor_appendage)
            self.sensor_station = (k, float(spec.sensor_x))
        self.actuator = spec.actuator
        if spec.actuator not in ACTUATORS:
            raise OptionError(f"controller {spec.label!r}: actuator {spec.actuator!r} is unknown: choose one of "
                              + ", ".join(map(repr, ACTUATORS)))
        if spec.actuator == "point_moment":
            if spec.actuator_x is None or isinstance(spec.actuator_x, str):
                raise OptionError(f"controller {spec.label!r}: actuator 'point_moment' needs a numeric station "
                                  f"actuator_x (got {spec.actuator_x!r}); put the controller in a Scene (which "
                                  "resolves 'left'/'middle'/'right') or give x in m")
            self.key = ("point_moment", float(spec.actuator_x))
            if appendages is not None:
                k = 0 if spec.actuator_appendage is None else list(appendages).index(spec.actuator_appendage)
                self.key = ("point_moment", float(spec.actuator_x), k)
        else:
            self.key = spec.actuator
        T = 1.0 / spec.sample_rate
        self.T = T
        self.notch = (_Notch(*spec.notch, T), _Notch(*spec.notch, T)) if spec.notch else None
        self.e_prev = None
        self.integral = 0.0
        self.history = {"t": [], "reference": [], "measured": [], "error": [], "command": []}

    def __call__(self, t: float, m: Measurement) -> dict:
        sp = self.spec
        if sp.sensor == "frame":
            y, yd = m.theta, m.theta_dot
        else:
            y, yd = m.tangent(self.sensor_station), m.tangent_rate(self.sensor_station)
        if self.notch is not None:
            y, yd = self.notch[0](y), self.notch[1](yd)
        r = sp.reference(t)
        e = r - y
        if sp.derivative == "rate":
            ed = profile_rate(sp.reference, t) - yd
        else:
            ed = 0.0 if self.e_prev is None else (e - self.e_prev) / self.T
        self.e_prev = e
        v = sp.kp * e + sp.kd * ed
        if sp.ki:
            trial = v + sp.ki * (self.integral + self.T * e)
            if abs(trial) <= sp.u_max or e * trial < 0.0:  # anti-windup: no integration into saturation
                self.integral += self.T * e
            v += sp.ki * self.integral
        u = max(-sp.u_max, min(sp.u_max, v))
        h = self.history
        h["t"].append(t)
        h["reference"].append(r)
        h["measured"].append(y)
        h["error"].append(e)
        h["command"].append(u)
        return {self.key: u}


@dataclass
class ControlRecord:
    """What the controllers did: sample instants ``t`` [s], the total held command of each
    actuator from each instant on (``commands[name]``, N m; names by :func:`actuator_name`), and the signals of the scene's
    PD controllers (``signals[label]``: dict of arrays t, reference, measured, error, command)."""

    t: np.ndarray
    commands: dict
    signals: dict
    controllers: list

    def held(self, times) -> dict:
        """The held commands at the given times (zero-order hold, right-continuous at the instants)."""
        times = np.asarray(times, float)
        i = np.searchsorted(self.t, times, side="right") - 1
        i = np.clip(i, 0, len(self.t) - 1)
        return {nm: np.where(times >= self.t[0], v[i], 0.0) for nm, v in self.commands.items()}


# -- the runtime side: actuation as loads, sample instants --------------------------------------------
class Actuation:
    """The held commands as loads: a generalized vector (torque) and body forces at the ends (couple),
    for the NumPy path; placeholder unit loads whose table entries are rewritten per segment for the
    compiled path."""

    def __init__(self, names, model):
        self.names = tuple(names)
        self.model = model
        self.n = model.n
        self.u = np.zeros(len(self.names))
        L = model.beam.length if model.beam is not None else math.nan  # a hub: no couple, no stations
        self.L = L
        self.has_couple = "couple" in self.names
        self.P = model.points([-0.5 * L, 0.5 * L]) if self.has_couple else None
        # point moments: their generalized forces u (e_θ + φ'(x)ᵀ) do not depend on the state
        self.pm = [j for j, k in enumerate(self.names) if _is_point_moment(k)]
        self.pm_x = [_station(self.names[j]) for j in self.pm]
        self.U = (np.stack([model.load_projection_moment(np.zeros(self.n), model.points([x]), [1.0])
                            for x in self.pm_x], axis=1) if self.pm else None)
        self._fi = np.zeros((2, 2))
        self._compiled = []  # (term_par array, row, base value, command index)

    def set(self, u) -> None:
        self.u[:] = u
        for par, row, base, j in self._compiled:
            par[row, 0] = base * self.u[j]

    def _fb(self):
        fb = np.zeros((2, 2))
        m = self.u[self.names.index("couple")]
        fb[0, 1], fb[1, 1] = -m / self.L, m / self.L
        return fb

    def generalized(self, nu):
        g = np.zeros(self.n)
        if "torque" in self.names:
            g[2] += self.u[self.names.index("torque")]
        if self.has_couple:
            g += self.model.load_projection(nu, self.P, self._fb(), self._fi)
        if self.pm:
            g += self.U @ self.u[self.pm]
        return g

    def jacobian(self, nu):
        if not self.has_couple:
            return None
        return self.model.load_jacobian(nu, self.P, self._fb(), self._fi)

    # compiled backend
    def augmented_scene(self, scene):
        """The scene with the actuators as unit placeholder loads (their table entries are set per segment)."""
        import dataclasses

        from flexbeam.scenes import GeneralizedLoad, PointForce, PointMoment

        forces, gen = list(scene.point_forces), list(scene.generalized)
        moments = list(getattr(scene, "point_moments", ()))
        self._nf0, self._ng0 = len(forces), len(gen)
        self._pm0 = [pm.x for pm in moments]  # the scene's own point moments (before the placeholders)
        moments += [PointMoment(x, Constant(1.0), "controller point moment") if not isinstance(x, tuple) else
                    PointMoment(x[1], Constant(1.0), "controller point moment", member=x[0]) for x in self.pm_x]
        L = self.L
        if self.has_couple:
            forces += [PointForce(-0.5 * L, "body", Constant(0.0), Constant(-1.0 / L), "controller couple (left)"),
                       PointForce(0.5 * L, "body", Constant(0.0), Constant(1.0 / L), "controller couple (right)")]
        if "torque" in self.names:
            gen.append(GeneralizedLoad("theta", Constant(1.0), "controller torque"))
        self._ng = len(gen)
        return dataclasses.replace(scene, point_forces=tuple(forces), generalized=tuple(gen),
                                   point_moments=tuple(moments), controllers=())

    def _nonzero(self, x):
        """The dofs of the unit moment's projection at x: its channels in fast.compile_loads."""
        unit = self.model.load_projection_moment(np.zeros(self.n), self.model.points([x]), [1.0])
        return np.flatnonzero(unit)

    def bind_compiled(self, LD) -> None:
        """Find the placeholder terms in the compiled load tuple (fast.load_tuple order)."""
        nf = LD[0]
        ch_start, term_par = LD[6], LD[8]
        self._compiled = []
        if self.has_couple:
            j = self.names.index("couple")
            for k in (0, 1):
                row = int(ch_start[2 * (self._nf0 + k) + 1])
                self._compiled.append((term_par, row, float(term_par[row, 0]), j))
        if "torque" in self.names:
            j = self.names.index("torque")
            row = int(ch_start[2 * nf + self._ng0])
            self._compiled.append((term_par, row, float(term_par[row, 0]), j))
        if self.pm:
            # channels: 2 per point force, the generalized loads, then per point moment its nonzero dofs
            c = 2 * nf + self._ng + sum(len(self._nonzero(x)) for x in self._pm0)
            for j, x in zip(self.pm, self.pm_x):
                for _ in self._nonzero(x):
                    row = int(ch_start[c])
                    self._compiled.append((term_par, row, float(term_par[row, 0]), j))
                    c += 1
        self.set(self.u)


class _Digital:
    def __init__(self, f, rate, label, spec=None):
        self.f, self.rate, self.label, self.spec = f, rate, label, spec


def _rate(value, what) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)) \
            or float(value) <= 0.0:
        raise OptionError(f"{what} = {value!r} is not allowed: it must be a sample rate > 0 Hz "
                          "(the controller is called at t_k = k / sample_rate)")
    return float(value)


class ClosedLoop:
    """Sample instants, the controllers due at each, the held commands and their record."""

    def __init__(self, digitals, model, t_final, layout):
        self.digitals = digitals
        self.model = model
        self.t_final = t_final
        self.nr, self.ie = layout
        n_each = [int(math.floor(t_final * d.rate * (1 + 1e-12))) for d in digitals]
        inst: dict[float, list[int]] = {}
        for i, (d, nk) in enumerate(zip(digitals, n_each)):
            for k in range(1, nk + 1):
                t = k / d.rate
                if t < t_final * (1 - 1e-12):
                    inst.setdefault(t, []).append(i)
        self.instants = sorted(inst)
        self.due = inst
        self.shapes = {}
        self.last = [None] * len(digitals)  # each controller's last commands
        self.names = None
        self.act = None
        self.times, self.rows = [], []

    @classmethod
    def build(cls, scene, model, controller, sample_rate, t_final, layout):
        digitals = []
        from flexbeam.scenes import AttitudeController

        if controller is None:
            specs = list(scene.controllers)
        elif controller is False:
            specs = []
        elif isinstance(controller, AttitudeController):
            specs = [controller]
        elif isinstance(controller, (list, tuple)) and controller and all(isinstance(c, AttitudeController)
                                                                           for c in controller):
            specs = list(controller)
        elif callable(controller):
            specs = []
            rate = sample_rate if sample_rate is not None else getattr(controller, "sample_rate", None)
            if rate is None:
                raise OptionError("controller=f needs sample_rate=... [Hz] (or an attribute f.sample_rate): f is "
                                  "called at t_k = k / sample_rate and its commands are held until t_{k+1}")
            digitals.append(_Digital(controller, _rate(rate, "sample_rate"), getattr(controller, "__name__", "f")))
        else:
            raise OptionError(f"controller = {controller!r} is not allowed: give a callable f(t, measurement) -> "
                              "{actuator: command} (with sample_rate=...), a flexbeam.scenes.AttitudeController, "
                              "None (the scene's [[controller]] tables) or False (open loop)")
        if sample_rate is not None and not digitals:
            raise OptionError("sample_rate applies to controller=f only (a [[controller]] table has its own "
                              "sample_rate)")
        for i, sp in enumerate(specs):
            if sp.actuator not in ACTUATORS:
                raise OptionError(f"controller {sp.label or i + 1!r}: actuator {sp.actuator!r} is unknown: choose "
                                  "one of " + ", ".join(map(repr, ACTUATORS)))
            if model.beam is None:  # a hub: the scene checked the stations on the appendages
                pd = PDController(sp, [a.label for a in model.appendages])
                digitals.append(_Digital(pd, sp.sample_rate, sp.label or f"controller[{i + 1}]", sp))
                continue
            half = 0.5 * model.beam.length
            if sp.actuator_x is not None and not isinstance(sp.actuator_x, str) \
                    and abs(float(sp.actuator_x)) > half * (1 + 1e-9):
                raise OptionError(f"controller {sp.label!r}: actuator_x = {sp.actuator_x!r} is off the beam: "
                                  f"stations lie in [-L/2, L/2] = [{-half:g}, {half:g}] m")
            if sp.sensor_x is not None and abs(float(sp.sensor_x)) > half * (1 + 1e-9):
                raise OptionError(f"controller {sp.label!r}: sensor_x = {sp.sensor_x!r} is off the beam: "
                                  f"stations lie in [-L/2, L/2] = [{-half:g}, {half:g}] m")
            pd = PDController(sp)
            digitals.append(_Digital(pd, sp.sample_rate, sp.label or f"controller[{i + 1}]", sp))
        if not digitals:
            return None
        return cls(digitals, model, t_final, layout)

    # measurements ------------------------------------------------------------------------------
    def _shape(self, x):
        if self.model.beam is None:
            return self._hub_shape(x)
        if isinstance(x, str):
            from flexbeam.scenes import _NAMED_X

            if x not in _NAMED_X:
                raise OptionError(f"station {x!r}: give x [m] or 'left', 'middle', 'right'")
            x = _NAMED_X[x] * self.model.beam.length
        x = float(x)
        if x not in self.shapes:
            half = 0.5 * self.model.beam.length
            if abs(x) > half * (1 + 1e-9):
                raise OptionError(f"station x = {x:g} m is off the beam: stations lie in [-L/2, L/2] = "
                                  f"[{-half:g}, {half:g}] m")
            P = self.model.points([x])
            self.shapes[x] = (np.array(P.phi[0]), np.array(P.dphi[0]))
        return self.shapes[x]

    def _hub_shape(self, st):
        """(φ, φ') at the station (k, x) of appendage k (x from its root), over every appendage's η (the
        Measurement's eta): its tangent is θ + φ'·η, the section's rotation from its mount direction."""
        try:
            k, x = st
            k, x = int(k), float(x)
        except (TypeError, ValueError):
            raise OptionError(f"station {st!r} on a hub scene: give (appendage index, x from its root [m])") from None
        mdl = self.model
        if not 0 <= k < len(mdl.appendages) or not 0.0 <= x <= mdl.appendages[k].beam.length * (1 + 1e-9):
            raise OptionError(f"station {st!r} is off the hub's appendages (0 to {len(mdl.appendages) - 1}, x from 0 "
                              "to the appendage's length)")
        if (k, x) not in self.shapes:
            P = mdl.points([(k, x)]).entries[0][1]
            nb = mdl.n_bending
            phi, dphi = np.zeros(nb * len(mdl.appendages)), np.zeros(nb * len(mdl.appendages))
            phi[k * nb:(k + 1) * nb], dphi[k * nb:(k + 1) * nb] = P.phi[0], P.dphi[0]
            self.shapes[(k, x)] = (phi, dphi)
        return self.shapes[(k, x)]

    def measure(self, t, y) -> Measurement:
        nr, ie = self.nr, self.ie
        bi = getattr(self.model, "bending_index", None)  # a hub: every appendage's η, in order
        eta, etad = (np.array(y[ie:nr]), np.array(y[nr + ie:2 * nr])) if bi is None else (
            np.array(y[bi]), np.array(y[nr + bi]))
        return Measurement(float(t), float(y[2]), float(y[nr + 2]), float(y[0]), float(y[1]), float(y[nr]),
                           float(y[nr + 1]), eta, etad, self._shape)

    def _call(self, i, t, meas):
        d = self.digitals[i]
        out = d.f(t, meas)
        if not isinstance(out, Mapping):
            raise OptionError(f"controller {d.label!r} returned {out!r} at t = {t:g} s: it must return a mapping "
                              "{actuator: command}, e.g. {'torque': 12.0} (actuators: " + ", ".join(ACTUATORS) + ")")
        norm = {}
        for k, v in out.items():
            if self.model.beam is None and k != "torque":  # a hub scene: the hub torque, point moments at (x, k)
                apps = self.model.appendages
                if isinstance(k, tuple) and len(k) == 2 and k[0] == "point_moment" and len(apps) == 1:
                    k = ("point_moment", k[1], 0)
                ok = (isinstance(k, tuple) and len(k) == 3 and k[0] == "point_moment"
                      and isinstance(k[2], (int, np.integer)) and not isinstance(k[2], bool) and 0 <= k[2] < len(apps)
                      and isinstance(k[1], numbers.Real) and 0.0 <= float(k[1]) <= apps[k[2]].beam.length * (1 + 1e-9))
                if not ok:
                    raise OptionError(f"controller {d.label!r} returned actuator {k!r}: on a hub scene the actuators are "
                                      "'torque' (the hub) and ('point_moment', x, k): a moment at x [m] from the root of "
                                      f"appendage k (0 to {len(apps) - 1})")
                if isinstance(v, bool) or not isinstance(v, (numbers.Real, np.floating, np.integer)):
                    raise OptionError(f"controller {d.label!r}: command {k!r} = {v!r} at t = {t:g} s is not a number")
                key = ("point_moment", float(k[1]), int(k[2]))
                norm[key] = norm.get(key, 0.0) + float(v)
                continue
            if k == "point_moment" or (isinstance(k, tuple) and k and k[0] == "point_moment"
                                       and not _is_point_moment(k)):
                raise OptionError(f"controller {d.label!r}: actuator {k!r}: " + _POINT_MOMENT)
            if _is_point_moment(k):
                x = k[1]
                if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(float(x)):
                    raise OptionError(f"controller {d.label!r}: actuator {k!r}: the station must be a position "
                                      "in m, e.g. ('point_moment', 0.0)")
                half = 0.5 * self.model.beam.length
                if abs(float(x)) > half * (1 + 1e-9):
                    raise OptionError(f"controller {d.label!r}: actuator {k!r} is off the beam: stations lie in "
                                      f"[-L/2, L/2] = [{-half:g}, {half:g}] m")
                k = ("point_moment", float(x))
            elif k not in ACTUATORS or k == "point_moment":
                import difflib

                close = difflib.get_close_matches(str(k), ACTUATORS, n=1)
                raise OptionError(f"controller {d.label!r} returned an unknown actuator {k!r}: actuators are "
                                  + ", ".join(map(repr, ACTUATORS)) + (f"; did you mean {close[0]!r}?" if close else ""))
            if isinstance(v, bool) or not isinstance(v, (numbers.Real, np.floating, np.integer)):
                raise OptionError(f"controller {d.label!r}: command {k!r} = {v!r} at t = {t:g} s is not a number")
            norm[k] = norm.get(k, 0.0) + float(v)
        out = norm
        if self.last[i] is not None and set(out) != set(self.last[i]):
            raise OptionError(f"controller {d.label!r} returned the actuators {sorted(map(str, out))} at t = {t:g} s but "
                              f"{sorted(map(str, self.last[i]))} before: return the same actuators at every sample")
        self.last[i] = {k: float(v) for k, v in out.items()}

    def _total(self):
        u = np.zeros(len(self.names))
        for cmd in self.last:
            for k, v in (cmd or {}).items():
                u[self.names.index(k)] += v
        return u

    def start(self, y0):
        """The first sample (t = 0): every controller; fixes the actuators."""
        meas = self.measure(0.0, y0)
        for i in range(len(self.digitals)):
            self._call(i, 0.0, meas)
        keys = set().union(*[set(c or {}) for c in self.last])
        self.names = tuple(a for a in ("torque", "couple") if a in keys) + tuple(
            sorted((k for k in keys if _is_point_moment(k)), key=lambda k: (k[2] if len(k) == 3 else 0, k[1])))
        self.act = Actuation(self.names, self.model)
        return self._record(0.0)

    def _record(self, t):
        u = self._total()
        self.times.append(float(t))
        self.rows.append(u.copy())
        if not np.all(np.isfinite(u)):
            return f"the controllers commanded a non-finite value {dict(zip(self.names, u))} at t = {t:g} s"
        self.act.set(u)
        return None

    def at(self, t, y):
        """At an edge of the integration: sample the controllers due at t. Returns an error text or None."""
        due = self.due.get(t)
        if not due:
            return None
        meas = self.measure(t, y)
        for i in due:
            self._call(i, t, meas)
        return self._record(t)

    def hold_at(self, t):
        """Set the actuation to the command held just before t (the left limit; the first at t = 0)."""
        k = max(bisect.bisect_left(self.times, t) - 1, 0)
        self.act.set(self.rows[k])

    def restore(self):
        self.act.set(self.rows[-1])

    def record(self) -> ControlRecord:
        R = np.array(self.rows).reshape(len(self.rows), len(self.names))
        signals = {}
        for d in self.digitals:
            if isinstance(d.f, PDController):
                signals[d.label] = {k: np.array(v) for k, v in d.f.history.items()}
        return ControlRecord(np.array(self.times), {actuator_name(nm): R[:, j] for j, nm in enumerate(self.names)},
                             signals,
                             [d.spec.describe() if d.spec is not None else
                              f"user controller {d.label!r} at {d.rate:g} Hz (zero-order hold)"
                              for d in self.digitals])

