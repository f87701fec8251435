"""The value rules of scene fields (:class:`_Checks`: numbers, choices, positions on the beam, mode
lists), the constants of the scene format, and small helpers shared by the scene modules.

Part of :mod:`flexbeam.scenes` (its docstring has the scene format and the conventions).
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from pathlib import Path
from typing import Any, Iterable, NamedTuple

from flexbeam.errors import SceneError
from flexbeam.structure.modes import MAX_MODES, Beam
from flexbeam.scenes.profiles import (
    Profile,
    as_profile,
)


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
