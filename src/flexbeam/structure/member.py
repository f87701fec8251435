"""Description of one beam member: sections, lumped bodies, damping, attachment (issue 21).

Coordinates
-----------
Everything in a :class:`Member` is given along the member, in the member coordinate
s ∈ [0, L] measured from the LEFT end (free-free) or from the ROOT (clamped-free).  The modes and
modal integrals (flexbeam.structure.integrals) use the frame coordinate of flexbeam.structure.modes:

* free-free: x = s − s_c, s_c the centroid of the whole member (sections AND lumped bodies), so the
  frame is at the centroid (x = 0) -- for a uniform member without bodies x ∈ [−L/2, L/2];
* clamped-free: x = r + s, r the root radius (the hub radius), x ∈ [r, r + L].

Section properties: mass per length m' [kg/m], axial stiffness EA [N], bending stiffness EI
[N m²], rotary inertia per length γI [kg m] (or a radius of gyration r_g, γI = m' r_g²).  Each is a
number (constant over the piece) or a pair (value at x0, value at x1): linear in between.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from flexbeam.errors import OptionError, ParameterError
from flexbeam.structure.modes import Beam

__all__ = ["Section", "LumpedBody", "Damping", "Member", "ATTACHMENTS"]

#: attachments of a member (the names of flexbeam.structure.modes.Basis families)
ATTACHMENTS = ("free-free", "clamped-free")

_REL_TOL = 1e-9  # relative (× L) tolerance of positions (section ends, stations)


def _is_real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v))


def _number(what: str, v, unit: str, positive: bool) -> float:
    bound = "> 0" if positive else ">= 0"
    if not _is_real(v) or (float(v) <= 0.0 if positive else float(v) < 0.0):
        raise ParameterError(f"{what} = {v!r} {unit} is not physical: it must be a finite number "
                             f"{bound}")
    return float(v)


def _linear(what: str, v, unit: str, positive: bool) -> tuple:
    """A property: a number or a pair (start, end); returned as the pair (start, end)."""
    if isinstance(v, (tuple, list)):
        if len(v) != 2:
            raise ParameterError(f"{what} = {v!r} must be a number or a pair (value at x0, value "
                                 f"at x1) in {unit}")
        return (_number(f"{what}[0]", v[0], unit, positive),
                _number(f"{what}[1]", v[1], unit, positive))
    x = _number(what, v, unit, positive)
    return (x, x)


@dataclass(frozen=True)
class Section:
    """One piece [x0, x1] (member coordinate s, m) of a member's section properties.

    ``mass_per_length`` [kg/m], ``EA`` [N], ``EI`` [N m²]: each a number or a pair (value at x0,
    value at x1), linear in between.  Rotary inertia per length ``rotary`` = γI [kg m] (>= 0, number
    or pair) or ``radius_of_gyration`` r_g [m] (γI = m' r_g²); default 0 (Euler–Bernoulli).
    Values are stored as pairs.
    """

    x0: float
    x1: float
    mass_per_length: object
    EA: object
    EI: object
    rotary: object = None
    radius_of_gyration: float | None = None

    def __post_init__(self) -> None:
        x0 = _number("section x0", self.x0, "m", positive=False) if _is_real(self.x0) else None
        if x0 is None or not _is_real(self.x1):
            raise ParameterError(f"section [x0, x1] = [{self.x0!r}, {self.x1!r}] m: both ends must "
                                 "be finite positions along the member (s >= 0 from its left end "
                                 "or root)")
        x1 = float(self.x1)
        if not x1 > x0:
            raise ParameterError(f"section [x0, x1] = [{x0!r}, {x1!r}] m is empty or reversed: it "
                                 "needs x1 > x0")
        where = f"section [{x0:g}, {x1:g}] m"
        m = _linear(f"{where}: mass_per_length", self.mass_per_length, "kg/m", True)
        ea = _linear(f"{where}: EA", self.EA, "N", True)
        ei = _linear(f"{where}: EI", self.EI, "N m^2", True)
        if self.rotary is not None and self.radius_of_gyration is not None:
            raise ParameterError(f"{where}: give the rotary inertia either as rotary = γI [kg m] "
                                 "or as radius_of_gyration [m], not both")
        if self.radius_of_gyration is not None:
            rg = _number(f"{where}: radius_of_gyration", self.radius_of_gyration, "m", False)
            rot = (m[0] * rg**2, m[1] * rg**2)
            object.__setattr__(self, "radius_of_gyration", rg)
        elif self.rotary is not None:
            rot = _linear(f"{where}: rotary (γI per length)", self.rotary, "kg m", False)
        else:
            rot = (0.0, 0.0)
        for name, v in (("x0", x0), ("x1", x1), ("mass_per_length", m), ("EA", ea), ("EI", ei),
                        ("rotary", rot)):
            object.__setattr__(self, name, v)

    @property
    def length(self) -> float:
        return self.x1 - self.x0

    @property
    def mass(self) -> float:
        """∫ m' ds over the piece [kg]."""
        return 0.5 * (self.mass_per_length[0] + self.mass_per_length[1]) * self.length

    @property
    def first_moment(self) -> float:
        """∫ m' s ds over the piece [kg m] (exact for the linear m')."""
        (a, b), h = self.mass_per_length, self.length
        # m'(s) = a + (b − a) t, s = x0 + h t:  ∫ = h ∫_0^1 (a + (b−a)t)(x0 + h t) dt
        return h * (a * self.x0 + 0.5 * (a * h + (b - a) * self.x0) + (b - a) * h / 3.0)

    def value(self, name: str, s):
        """Property ``name`` (mass_per_length, EA, EI, rotary) at s in [x0, x1] (array-friendly)."""
        a, b = getattr(self, name)
        t = (s - self.x0) / self.length
        return a + (b - a) * t


@dataclass(frozen=True)
class LumpedBody:
    """A rigid body at station ``x`` (member coordinate s, m): ``mass`` [kg] and rotary
    ``inertia`` about its own centre, an axis normal to the plane [kg m²]."""

    x: float
    mass: float = 0.0
    inertia: float = 0.0

    def __post_init__(self) -> None:
        if not _is_real(self.x):
            raise ParameterError(f"lumped body x = {self.x!r} m must be a finite position along "
                                 "the member (s from its left end or root)")
        m = _number(f"lumped body at s = {self.x!r} m: mass", self.mass, "kg", False)
        J = _number(f"lumped body at s = {self.x!r} m: inertia", self.inertia, "kg m^2", False)
        if m == 0.0 and J == 0.0:
            raise ParameterError(f"lumped body at s = {self.x!r} m has neither mass nor inertia: "
                                 "give mass [kg] and/or inertia [kg m^2] > 0, or remove it")
        object.__setattr__(self, "x", float(self.x) + 0.0)
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "inertia", J)


@dataclass(frozen=True)
class Damping:
    """Structural damping of a member (off by default).

    ``beta`` [s]: stiffness-proportional (Kelvin–Voigt), mode k gets ζ_k = β ω_k / 2.
    ``bending``, ``axial``: modal damping ratios ζ_1, ζ_2, ... of the first bending / axial modes
    (added to β's; modes beyond the list get none from it).
    """

    beta: float = 0.0
    bending: tuple = ()
    axial: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "beta", _number("damping beta", self.beta, "s", False))
        for name in ("bending", "axial"):
            raw = getattr(self, name)
            if _is_real(raw):
                raise ParameterError(f"damping {name} = {raw!r} must be a list of ratios, one per "
                                     f"mode, e.g. [{raw!r}]")
            try:
                vals = tuple(raw)
            except TypeError:
                raise ParameterError(f"damping {name} = {raw!r} must be a list of modal damping "
                                     "ratios ζ_1, ζ_2, ...") from None
            out = tuple(_number(f"damping {name}[{k}] (ratio ζ_{k + 1})", v, "", False)
                        for k, v in enumerate(vals))
            object.__setattr__(self, name, out)

    @property
    def is_zero(self) -> bool:
        return self.beta == 0.0 and not any(self.bending) and not any(self.axial)


_NO_DAMPING = Damping()


@dataclass(frozen=True)
class Member:
    """A slender beam member: ``length`` L [m], ``sections`` covering [0, L] (pieces in order,
    contiguous), lumped ``bodies``, ``damping``, ``attachment`` ("free-free": frame at the
    centroid of the whole member; "clamped-free": clamped at the root radius ``root`` = r)."""

    length: float
    sections: tuple
    bodies: tuple = ()
    damping: Damping = _NO_DAMPING
    attachment: str = "free-free"
    root: float = 0.0

    def __post_init__(self) -> None:
        L = _number("member length", self.length, "m", True)
        object.__setattr__(self, "length", L)
        if self.attachment not in ATTACHMENTS:
            raise OptionError(f"member attachment {self.attachment!r} is unknown: choose one of "
                              f"{', '.join(repr(a) for a in ATTACHMENTS)}")
        root = _number("member root", self.root, "m", False)
        if self.attachment == "free-free" and root != 0.0:
            raise OptionError(f"member root = {root!r} m is only for attachment 'clamped-free' "
                              "(the hub radius); a free-free member's frame is at its centroid: "
                              "leave root at 0")
        object.__setattr__(self, "root", root)
        secs = (self.sections,) if isinstance(self.sections, Section) else self.sections
        try:
            secs = tuple(secs)
        except TypeError:
            raise ParameterError(f"member sections = {self.sections!r} must be a list of Section "
                                 "pieces") from None
        if not secs or not all(isinstance(s, Section) for s in secs):
            raise ParameterError("member sections must be a non-empty list of "
                                 "flexbeam.structure.Section pieces (a uniform member is one piece "
                                 "[0, L]; or use Member.uniform / Member.tabulated)")
        secs = tuple(sorted(secs, key=lambda s: s.x0))
        tol = _REL_TOL * L
        edge = 0.0
        for s in secs:
            if abs(s.x0 - edge) > tol:
                what = "gap" if s.x0 > edge else "overlap"
                raise ParameterError(f"member sections do not cover [0, L] = [0, {L:g}] m: {what} "
                                     f"between s = {edge:g} and {s.x0:g} m; the pieces must be "
                                     "contiguous (each x0 = the previous x1, the first x0 = 0)")
            edge = s.x1
        if abs(edge - L) > tol:
            raise ParameterError(f"member sections end at s = {edge:g} m but the member length is "
                                 f"L = {L:g} m: the last piece must end at x1 = L")
        object.__setattr__(self, "sections", secs)
        bods = (self.bodies,) if isinstance(self.bodies, LumpedBody) else tuple(self.bodies)
        for b in bods:
            if not isinstance(b, LumpedBody):
                raise ParameterError(f"member bodies must be flexbeam.structure.LumpedBody "
                                     f"objects, got {b!r}")
            if b.x < -tol or b.x > L + tol:
                raise ParameterError(f"lumped body at s = {b.x:g} m is off the member: stations "
                                     f"must lie in [0, L] = [0, {L:g}] m (s from the left end or "
                                     "root)")
        object.__setattr__(self, "bodies", tuple(
            LumpedBody(min(max(b.x, 0.0), L), b.mass, b.inertia) for b in bods))
        if not isinstance(self.damping, Damping):
            raise ParameterError(f"member damping must be a flexbeam.structure.Damping, got "
                                 f"{self.damping!r}")

    # constructors ---------------------------------------------------------------------------
    @classmethod
    def uniform(cls, beam: Beam, attachment: str = "free-free", root: float = 0.0,
                bodies=(), damping: Damping | None = None) -> "Member":
        """Today's uniform :class:`flexbeam.structure.modes.Beam` as one section piece (γI = density × I)."""
        if not isinstance(beam, Beam):
            raise ParameterError(f"Member.uniform needs a flexbeam.structure.modes.Beam, got {beam!r}")
        sec = Section(0.0, beam.length, beam.mass / beam.length, beam.EA, beam.EI,
                      rotary=beam.density * beam.inertia)
        return cls(beam.length, (sec,), tuple(bodies), damping or _NO_DAMPING, attachment, root)

    @classmethod
    def tabulated(cls, s, mass_per_length, EA, EI, rotary=None, bodies=(),
                  damping: Damping | None = None, attachment: str = "free-free",
                  root: float = 0.0) -> "Member":
        """Properties tabulated at stations ``s`` (increasing, s[0] = 0, s[-1] = L), linear in
        between (each list as long as ``s``; ``rotary`` optional)."""
        try:
            s = [float(v) for v in s]
        except (TypeError, ValueError):
            raise ParameterError(f"tabulated stations s = {s!r} must be a list of positions in "
                                 "m") from None
        if len(s) < 2:
            raise ParameterError("a tabulated member needs at least two stations s = [0, ..., L]")
        cols = {"mass_per_length": mass_per_length, "EA": EA, "EI": EI}
        if rotary is not None:
            cols["rotary"] = rotary
        for name, col in cols.items():
            try:
                n = len(col)
            except TypeError:
                n = None
            if n != len(s):
                raise ParameterError(f"tabulated {name} must have one value per station "
                                     f"({len(s)}), got {col!r}")
        if abs(s[0]) > 0.0:
            raise ParameterError(f"tabulated stations must start at s = 0 (the left end or root), "
                                 f"got s[0] = {s[0]!r} m")
        pieces = []
        for k in range(len(s) - 1):
            kw = {name: (col[k], col[k + 1]) for name, col in cols.items()}
            pieces.append(Section(s[k], s[k + 1], **kw))
        return cls(s[-1], tuple(pieces), tuple(bodies), damping or _NO_DAMPING, attachment, root)

    # plain data (a run's meta file) -------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-serialisable description (member coordinates s); :meth:`from_dict` rebuilds it."""
        return {"length": self.length, "attachment": self.attachment, "root": self.root,
                "sections": [{"x0": p.x0, "x1": p.x1, "mass_per_length": list(p.mass_per_length),
                              "EA": list(p.EA), "EI": list(p.EI), "rotary": list(p.rotary)} for p in self.sections],
                "bodies": [{"x": b.x, "mass": b.mass, "inertia": b.inertia} for b in self.bodies],
                "damping": {"beta": self.damping.beta, "bending": list(self.damping.bending),
                            "axial": list(self.damping.axial)}}

    @classmethod
    def from_dict(cls, d: dict) -> "Member":
        try:
            return cls(float(d["length"]),
                       tuple(Section(p["x0"], p["x1"], tuple(p["mass_per_length"]), tuple(p["EA"]), tuple(p["EI"]),
                                     rotary=tuple(p["rotary"])) for p in d["sections"]),
                       tuple(LumpedBody(b["x"], b["mass"], b["inertia"]) for b in d.get("bodies", ())),
                       Damping(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.get("damping", {}).items()}),
                       d.get("attachment", "free-free"), d.get("root", 0.0))
        except (KeyError, TypeError) as exc:
            raise ParameterError(f"not a member description ({exc}): expected the keys of Member.to_dict") from None

    # derived quantities ---------------------------------------------------------------------
    @property
    def mass(self) -> float:
        """Total mass: sections and lumped bodies [kg]."""
        return sum(s.mass for s in self.sections) + sum(b.mass for b in self.bodies)

    @property
    def centroid(self) -> float:
        """Member coordinate s_c of the centroid of the whole member (bodies included) [m]."""
        first = sum(s.first_moment for s in self.sections) + sum(b.mass * b.x for b in self.bodies)
        return first / self.mass

    @property
    def offset(self) -> float:
        """x = s + offset: −s_c (free-free, frame at the centroid) or r (clamped-free)."""
        return -self.centroid if self.attachment == "free-free" else self.root

    def domain(self) -> tuple:
        """Frame-coordinate interval (lo, hi) of the material points [m]."""
        return self.offset, self.offset + self.length

    def breaks(self) -> tuple:
        """Member coordinates that must be nodes: ends, section breaks, lumped bodies."""
        pts = {0.0, self.length}
        pts.update(s.x0 for s in self.sections)
        pts.update(b.x for b in self.bodies)
        out = sorted(pts)
        tol = _REL_TOL * self.length
        merged = [out[0]]
        for p in out[1:]:
            if p - merged[-1] > tol:
                merged.append(p)
        merged[-1] = self.length
        return tuple(merged)
