"""Scene files: the TOML reader (:class:`_Reader`: structure, paths in messages), :func:`load_scene`
and :func:`scene_from_toml`.

Part of :mod:`flexbeam.scenes` (its docstring has the scene format and the conventions).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from flexbeam.errors import OptionError, ParameterError, SceneError
from flexbeam.structure.modes import Beam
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
)

from flexbeam.scenes.checks import BEAM_PARAMETERS, _Checks, _Problem, _is_real, _scene_error, _show, _suggest
from flexbeam.scenes.model import AttitudeController, GeneralizedLoad, Initial, PointForce, PointMoment, Scene, couple
from flexbeam.scenes.builtin import BUILTINS, _KANE, _PAPER, _Prefixed, _make_beam, builtin_defaults, builtin_scene
from flexbeam.scenes.overrides import _apply_override, _overrides_mapping, _split_key, parse_value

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


def scene_with_overrides(scene, overrides: Mapping[str, Any] | Iterable[str] | None = None, **kwargs: Any):
    """``scene`` rebuilt with some parameters changed (same keys as ``--set``): :meth:`Scene.with_overrides`.

    Works for built-in scenes (parameters of :data:`BUILTINS` and ``beam.*``) and for TOML scenes
    (dotted document keys; the document is rebuilt from ``scene.params``).
    """
    new = _overrides_mapping(overrides)
    new.update(kwargs)
    if "source" in scene.params:  # a TOML scene: params hold the whole document
        doc = _unflatten({k: v for k, v in scene.params.items() if k != "source"})
        return _scene_from_document(doc, str(scene.params["source"]), new)
    if scene.name in BUILTINS:
        merged = dict(scene.params)
        for key, value in new.items():
            merged[key] = parse_value(value) if isinstance(value, str) else value
        return builtin_scene(scene.name, **merged)
    raise _scene_error(f"scene {scene.name!r} was not built from a built-in or a TOML file; "
                       "use dataclasses.replace to change it")
