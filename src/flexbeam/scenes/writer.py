"""Scenes written as TOML (:func:`scene_to_document`, :func:`scene_to_toml`); duck-typed: it imports
no scene class.

Part of :mod:`flexbeam.scenes` (its docstring has the scene format and the conventions).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping


from flexbeam.scenes.checks import BEAM_PARAMETERS

if TYPE_CHECKING:  # (the writer reads scenes by their attributes: it imports no scene class)
    from flexbeam.scenes.model import Scene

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
