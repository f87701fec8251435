"""Time profiles of loads: small immutable callables ``p(t) -> float``.

A profile is evaluated at every right-hand-side evaluation of the integrator, so ``__call__`` is
plain Python ``math`` on floats (no NumPy, no allocation).  Every profile carries

* ``breakpoints`` -- sorted tuple of the times where it jumps or has a kink (or where its
  smoothness changes); the runtime may stop and restart the integrator there;
* ``support`` -- ``(t0, t1)`` such that the profile is exactly zero for ``t < t0`` and ``t >= t1``
  (``t1`` may be ``math.inf``; an identically zero profile has the empty support ``(0.0, 0.0)``);
* ``scaled(c)`` -- the profile multiplied by ``c`` (a new object);
* ``describe()`` -- a one-line human-readable description;
* ``to_dict()`` -- the TOML profile table that rebuilds it (see :mod:`flexbeam.scenes`).

Kinds (SPEC §6):

=============================  ================================================================
``Constant(value)``            ``value`` for every t
``Pulse(value, t0, t1)``       ``value`` on ``[t0, t1)``, zero elsewhere
``SmoothedRampAcceleration``   ``(V/τ)(1 − cos 2πt/τ)`` on ``[0, τ)``,
``(V, tau, T_e)``              ``−(V/τ)(1 − cos 2π(t−T_e)/τ)`` on ``[T_e, T_e+τ)``, zero elsewhere
                               (τ ≤ T_e): the acceleration of the smoothed ramp (27); the
                               velocity goes 0 → V → 0 and the displacement is exactly V·T_e
``CosineTorque(amplitude, T_e)``  ``amplitude·(1 − cos 2πt/T_e)`` on ``[0, T_e]``, zero after
                               (eq. 28); its integral is ``amplitude·T_e``
``Table(times, values)``       linear interpolation on ``[times[0], times[-1]]``, zero outside
``Scaled(factor, profile)``    ``factor·profile(t)``
``Sum(terms)``                 ``Σ term(t)``
``Slew(value, t0, t1)``        rest-to-rest step: 0 before t0, ``value·(τ − sin 2πτ / 2π)`` with
                               τ = (t − t0)/(t1 − t0) on [t0, t1), ``value`` after (a cycloidal
                               slew: rate and acceleration 0 at both ends; ``rate(t)``,
                               ``acceleration(t)`` in closed form); a reference for controllers
=============================  ================================================================

Invalid arguments raise :class:`flexbeam.errors.SceneError`; the exception carries the offending
argument name in ``err.field`` and its value in ``err.value`` so that scene validation can report
the full dotted path (``load[2].fy.t1``).
"""

from __future__ import annotations

import bisect
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Iterable

from flexbeam.errors import SceneError

__all__ = [
    "Profile",
    "Constant",
    "Pulse",
    "SmoothedRampAcceleration",
    "CosineTorque",
    "Table",
    "Scaled",
    "Sum",
    "Slew",
    "ZERO",
    "as_profile",
]

_TWO_PI = 2.0 * math.pi
_EMPTY = (0.0, 0.0)


def _fail(kind: str, name: str, value: Any, requirement: str) -> SceneError:
    err = SceneError(f"{kind} profile: {name} = {value!r} is not allowed: {requirement}")
    err.field = name
    err.value = value
    err.requirement = requirement
    return err


def _real(kind: str, name: str, value: Any, *, finite: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(kind, name, value, "it must be a number")
    v = float(value)
    if finite and not math.isfinite(v):
        raise _fail(kind, name, value, "it must be a finite number")
    if math.isnan(v):
        raise _fail(kind, name, value, "it must be a number, not NaN")
    return v


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _union_support(supports: Iterable[tuple[float, float]]) -> tuple[float, float]:
    live = [s for s in supports if s[0] < s[1]]
    if not live:
        return _EMPTY
    return (min(s[0] for s in live), max(s[1] for s in live))


class Profile:
    """Base class of time profiles (see the module docstring for the interface)."""

    __slots__ = ()
    kind: str = "profile"

    def __call__(self, t: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def breakpoints(self) -> tuple[float, ...]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def support(self) -> tuple[float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def is_zero(self) -> bool:
        """True for a profile that is identically zero."""
        t0, t1 = self.support
        return not t0 < t1

    def scaled(self, c: float) -> "Profile":
        c = _real("scaled", "factor", c)
        if c == 0.0:
            return ZERO
        if c == 1.0:
            return self
        return Scaled(c, self)

    def __add__(self, other: "Profile") -> "Profile":
        if not isinstance(other, Profile):
            return NotImplemented
        return Sum((self, other))

    def __neg__(self) -> "Profile":
        return self.scaled(-1.0)

    def describe(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True, slots=True)
class Constant(Profile):
    """``value`` at every time."""

    value: float
    kind = "constant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _real("constant", "value", self.value))

    def __call__(self, t: float) -> float:
        return self.value

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return ()

    @property
    def support(self) -> tuple[float, float]:
        return _EMPTY if self.value == 0.0 else (-math.inf, math.inf)

    def scaled(self, c: float) -> Profile:
        return Constant(self.value * _real("scaled", "factor", c))

    def describe(self) -> str:
        return f"constant {_fmt(self.value)}"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "constant", "value": self.value}


#: The identically zero profile.
ZERO = Constant(0.0)


@dataclass(frozen=True, slots=True)
class Pulse(Profile):
    """``value`` on ``[t0, t1)``, zero elsewhere (requires t0 < t1; t1 may be inf)."""

    value: float
    t0: float
    t1: float
    kind = "pulse"

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _real("pulse", "value", self.value))
        object.__setattr__(self, "t0", _real("pulse", "t0", self.t0))
        t1 = _real("pulse", "t1", self.t1, finite=False)
        if t1 == -math.inf:
            raise _fail("pulse", "t1", self.t1, "it must be a number > t0")
        if not t1 > self.t0:
            raise _fail("pulse", "t1", self.t1, f"it must be > t0 = {self.t0!r}")
        object.__setattr__(self, "t1", t1)

    def __call__(self, t: float) -> float:
        return self.value if self.t0 <= t < self.t1 else 0.0

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (self.t0,) if self.t1 == math.inf else (self.t0, self.t1)

    @property
    def support(self) -> tuple[float, float]:
        return _EMPTY if self.value == 0.0 else (self.t0, self.t1)

    def scaled(self, c: float) -> Profile:
        return Pulse(self.value * _real("scaled", "factor", c), self.t0, self.t1)

    def describe(self) -> str:
        return f"pulse {_fmt(self.value)} on [{_fmt(self.t0)}, {_fmt(self.t1)}) s"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "pulse", "value": self.value, "t0": self.t0, "t1": self.t1}


@dataclass(frozen=True, slots=True)
class SmoothedRampAcceleration(Profile):
    """Acceleration of the ramp (27) to velocity ``V`` with each velocity jump smoothed over ``tau``.

    a(t) = (V/τ)(1 − cos 2πt/τ) on [0, τ), −(V/τ)(1 − cos 2π(t − T_e)/τ) on [T_e, T_e + τ),
    0 elsewhere; requires 0 < τ ≤ T_e.  The velocity rises from 0 to V over [0, τ], stays V
    and falls back to 0 over [T_e, T_e + τ]; the displacement is exactly V·T_e.
    """

    V: float
    tau: float
    T_e: float
    _a: float = field(init=False, repr=False, compare=False)
    _w: float = field(init=False, repr=False, compare=False)
    _t2: float = field(init=False, repr=False, compare=False)
    _t3: float = field(init=False, repr=False, compare=False)
    kind = "ramp_acceleration"

    def __post_init__(self) -> None:
        k = "ramp_acceleration"
        V = _real(k, "V", self.V)
        tau = _real(k, "tau", self.tau)
        T_e = _real(k, "T_e", self.T_e)
        if not tau > 0.0:
            raise _fail(k, "tau", self.tau, "the smoothing time must be > 0 s")
        if not T_e > 0.0:
            raise _fail(k, "T_e", self.T_e, "the ramp duration must be > 0 s")
        if tau > T_e:
            raise _fail(k, "tau", self.tau, f"the smoothing time must be <= T_e = {T_e!r} s")
        object.__setattr__(self, "V", V)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "T_e", T_e)
        object.__setattr__(self, "_a", V / tau)
        object.__setattr__(self, "_w", _TWO_PI / tau)
        object.__setattr__(self, "_t2", T_e)
        object.__setattr__(self, "_t3", T_e + tau)

    def __call__(self, t: float) -> float:
        if t < 0.0 or t >= self._t3:
            return 0.0
        if t < self.tau:
            return self._a * (1.0 - math.cos(self._w * t))
        if t >= self._t2:
            return -self._a * (1.0 - math.cos(self._w * (t - self._t2)))
        return 0.0

    def velocity(self, t: float) -> float:
        """∫₀ᵗ a (closed form)."""
        V, tau, w = self.V, self.tau, self._w

        def ramp(s: float) -> float:  # ∫₀ˢ (V/τ)(1 − cos wξ) dξ for 0 <= s <= τ
            return V / tau * (s - math.sin(w * s) / w)

        if t <= 0.0:
            return 0.0
        v = ramp(min(t, tau))
        if t > self._t2:
            v -= ramp(min(t - self._t2, tau))
        return v

    def displacement(self, t: float) -> float:
        """∫₀ᵗ velocity (closed form); equals V·T_e for t >= T_e + τ."""
        V, tau, w = self.V, self.tau, self._w

        def ramp2(s: float) -> float:  # ∫₀ˢ ramp(ξ) dξ for 0 <= s <= τ
            return V / tau * (0.5 * s * s - (1.0 - math.cos(w * s)) / (w * w))

        if t <= 0.0:
            return 0.0
        s1 = min(t, tau)
        x = ramp2(s1) + (t - s1) * self.velocity(s1)
        if t > self._t2:
            s2 = min(t - self._t2, tau)
            x -= ramp2(s2) + (t - self._t2 - s2) * V
        return x

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({0.0, self.tau, self._t2, self._t3}))

    @property
    def support(self) -> tuple[float, float]:
        return _EMPTY if self.V == 0.0 else (0.0, self._t3)

    def describe(self) -> str:
        return (f"smoothed ramp acceleration to V = {_fmt(self.V)} (tau = {_fmt(self.tau)} s, "
                f"T_e = {_fmt(self.T_e)} s)")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "ramp_acceleration", "V": self.V, "tau": self.tau, "T_e": self.T_e}


@dataclass(frozen=True, slots=True)
class CosineTorque(Profile):
    """Eq. (28): ``amplitude·(1 − cos 2πt/T_e)`` for 0 <= t <= T_e, zero otherwise."""

    amplitude: float
    T_e: float
    _w: float = field(init=False, repr=False, compare=False)
    kind = "cosine_torque"

    def __post_init__(self) -> None:
        k = "cosine_torque"
        object.__setattr__(self, "amplitude", _real(k, "amplitude", self.amplitude))
        T_e = _real(k, "T_e", self.T_e)
        if not T_e > 0.0:
            raise _fail(k, "T_e", self.T_e, "the duration must be > 0 s")
        object.__setattr__(self, "T_e", T_e)
        object.__setattr__(self, "_w", _TWO_PI / T_e)

    def __call__(self, t: float) -> float:
        if t < 0.0 or t > self.T_e:
            return 0.0
        return self.amplitude * (1.0 - math.cos(self._w * t))

    def integral(self, t: float) -> float:
        """∫₀ᵗ p (closed form); amplitude·T_e for t >= T_e."""
        s = min(max(t, 0.0), self.T_e)
        return self.amplitude * (s - math.sin(self._w * s) / self._w)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (0.0, self.T_e)

    @property
    def support(self) -> tuple[float, float]:
        # zero for t >= T_e as well (1 − cos 2π = 0 there), so the half-open convention holds
        return _EMPTY if self.amplitude == 0.0 else (0.0, self.T_e)

    def scaled(self, c: float) -> Profile:
        return CosineTorque(self.amplitude * _real("scaled", "factor", c), self.T_e)

    def describe(self) -> str:
        return f"cosine torque {_fmt(self.amplitude)}·(1 − cos 2πt/{_fmt(self.T_e)}) on [0, {_fmt(self.T_e)}] s"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "cosine_torque", "amplitude": self.amplitude, "T_e": self.T_e}


@dataclass(frozen=True, slots=True)
class Table(Profile):
    """Linear interpolation of ``values`` at ``times`` (strictly increasing), zero outside."""

    times: tuple[float, ...]
    values: tuple[float, ...]
    kind = "table"

    def __post_init__(self) -> None:
        k = "table"
        try:
            times = list(self.times)
        except TypeError:
            raise _fail(k, "t", self.times, "it must be an array of times") from None
        try:
            values = list(self.values)
        except TypeError:
            raise _fail(k, "value", self.values, "it must be an array of numbers") from None
        if len(times) < 2:
            raise _fail(k, "t", self.times, "a table needs at least 2 points")
        if len(values) != len(times):
            raise _fail(k, "value", self.values,
                        f"it must have as many entries as t ({len(times)}), got {len(values)}")
        ts = [_real(k, f"t[{i + 1}]", v) for i, v in enumerate(times)]
        vs = [_real(k, f"value[{i + 1}]", v) for i, v in enumerate(values)]
        for i in range(1, len(ts)):
            if not ts[i] > ts[i - 1]:
                raise _fail(k, f"t[{i + 1}]", times[i],
                            f"times must be strictly increasing (t[{i}] = {ts[i - 1]!r})")
        object.__setattr__(self, "times", tuple(ts))
        object.__setattr__(self, "values", tuple(vs))

    def __call__(self, t: float) -> float:
        ts = self.times
        if t < ts[0] or t > ts[-1]:
            return 0.0
        i = bisect.bisect_right(ts, t)
        if i >= len(ts):
            return self.values[-1]
        t0, t1 = ts[i - 1], ts[i]
        v0, v1 = self.values[i - 1], self.values[i]
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return self.times

    @property
    def support(self) -> tuple[float, float]:
        if all(v == 0.0 for v in self.values):
            return _EMPTY
        # zero for t > times[-1]; at times[-1] itself it is values[-1]: the half-open support
        # ends just after it
        return (self.times[0], math.nextafter(self.times[-1], math.inf))

    def scaled(self, c: float) -> Profile:
        c = _real("scaled", "factor", c)
        return Table(self.times, tuple(c * v for v in self.values))

    def describe(self) -> str:
        return (f"table of {len(self.times)} points on [{_fmt(self.times[0])}, "
                f"{_fmt(self.times[-1])}] s (linear, zero outside)")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "table", "t": list(self.times), "value": list(self.values)}


@dataclass(frozen=True, slots=True)
class Scaled(Profile):
    """``factor·profile(t)``."""

    factor: float
    profile: Profile
    kind = "scaled"

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", _real("scaled", "factor", self.factor))
        if not isinstance(self.profile, Profile):
            raise _fail("scaled", "profile", self.profile, "it must be a profile")
        if isinstance(self.profile, Scaled):  # collapse nested scalings
            object.__setattr__(self, "factor", self.factor * self.profile.factor)
            object.__setattr__(self, "profile", self.profile.profile)

    def __call__(self, t: float) -> float:
        return self.factor * self.profile(t)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return self.profile.breakpoints

    @property
    def support(self) -> tuple[float, float]:
        return _EMPTY if self.factor == 0.0 else self.profile.support

    def scaled(self, c: float) -> Profile:
        c = _real("scaled", "factor", c)
        return Scaled(self.factor * c, self.profile) if c != 0.0 else ZERO

    def describe(self) -> str:
        return f"{_fmt(self.factor)} × {self.profile.describe()}"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "scaled", "factor": self.factor, "profile": self.profile.to_dict()}


@dataclass(frozen=True, slots=True)
class Sum(Profile):
    """``Σ term(t)`` over a tuple of profiles."""

    terms: tuple[Profile, ...]
    kind = "sum"

    def __post_init__(self) -> None:
        try:
            terms = tuple(self.terms)
        except TypeError:
            raise _fail("sum", "terms", self.terms, "it must be an array of profiles") from None
        if not terms:
            raise _fail("sum", "terms", self.terms, "it must contain at least one profile")
        for i, p in enumerate(terms):
            if not isinstance(p, Profile):
                raise _fail("sum", f"terms[{i + 1}]", p, "it must be a profile")
        object.__setattr__(self, "terms", terms)

    def __call__(self, t: float) -> float:
        s = 0.0
        for p in self.terms:
            s += p(t)
        return s

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for p in self.terms for b in p.breakpoints}))

    @property
    def support(self) -> tuple[float, float]:
        return _union_support(p.support for p in self.terms)

    def scaled(self, c: float) -> Profile:
        c = _real("scaled", "factor", c)
        return Sum(tuple(p.scaled(c) for p in self.terms)) if c != 0.0 else ZERO

    def describe(self) -> str:
        return " + ".join(f"({p.describe()})" for p in self.terms)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "sum", "terms": [p.to_dict() for p in self.terms]}


@dataclass(frozen=True, slots=True)
class Slew(Profile):
    """Rest-to-rest cycloidal step from 0 to ``value`` over ``[t0, t1)`` (requires t0 < t1 < inf):
    ``value·(τ − sin(2πτ)/2π)``, τ = (t − t0)/(t1 − t0); 0 before t0, ``value`` from t1 on.
    Its rate ``value·(1 − cos 2πτ)/(t1 − t0)`` and acceleration are 0 at both ends."""

    value: float
    t0: float
    t1: float
    kind = "slew"

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _real("slew", "value", self.value))
        object.__setattr__(self, "t0", _real("slew", "t0", self.t0))
        t1 = _real("slew", "t1", self.t1)
        if not t1 > self.t0:
            raise _fail("slew", "t1", self.t1, f"it must be > t0 = {self.t0!r} (the end of the slew)")
        object.__setattr__(self, "t1", t1)

    def __call__(self, t: float) -> float:
        if t < self.t0:
            return 0.0
        if t >= self.t1:
            return self.value
        tau = (t - self.t0) / (self.t1 - self.t0)
        return self.value * (tau - math.sin(_TWO_PI * tau) / _TWO_PI)

    def rate(self, t: float) -> float:
        """d/dt of the profile (closed form)."""
        if t < self.t0 or t >= self.t1:
            return 0.0
        d = self.t1 - self.t0
        return self.value * (1.0 - math.cos(_TWO_PI * (t - self.t0) / d)) / d

    def acceleration(self, t: float) -> float:
        """d²/dt² of the profile (closed form)."""
        if t < self.t0 or t >= self.t1:
            return 0.0
        d = self.t1 - self.t0
        return self.value * _TWO_PI * math.sin(_TWO_PI * (t - self.t0) / d) / (d * d)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (self.t0, self.t1)

    @property
    def support(self) -> tuple[float, float]:
        return _EMPTY if self.value == 0.0 else (self.t0, math.inf)

    def scaled(self, c: float) -> Profile:
        return Slew(self.value * _real("scaled", "factor", c), self.t0, self.t1)

    def describe(self) -> str:
        return f"slew 0 -> {_fmt(self.value)} on [{_fmt(self.t0)}, {_fmt(self.t1)}) s (cycloidal, rest to rest)"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "slew", "value": self.value, "t0": self.t0, "t1": self.t1}


def rate(profile: Profile, t: float) -> float:
    """d/dt of a profile at t: closed form for Slew, Constant, Scaled, Sum and Table (the slope of
    the segment, right-sided at a table point), a central difference (h = 1e-6·max(1, |t|)) for
    the other kinds."""
    if isinstance(profile, Slew):
        return profile.rate(t)
    if isinstance(profile, Constant):
        return 0.0
    if isinstance(profile, Scaled):
        return profile.factor * rate(profile.profile, t)
    if isinstance(profile, Sum):
        return sum(rate(p, t) for p in profile.terms)
    if isinstance(profile, Table):
        ts = profile.times
        if t < ts[0] or t >= ts[-1]:
            return 0.0
        i = bisect.bisect_right(ts, t)
        return (profile.values[i] - profile.values[i - 1]) / (ts[i] - ts[i - 1])
    h = 1e-6 * max(1.0, abs(t))
    return (profile(t + h) - profile(t - h)) / (2.0 * h)


def as_profile(value: Any) -> Profile:
    """A profile from a Profile (returned as is) or a number (a :class:`Constant`)."""
    if isinstance(value, Profile):
        return value
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return Constant(float(value))
    raise _fail("profile", "value", value, "it must be a profile or a number")
