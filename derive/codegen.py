"""Code generation: one NumPy module per effect set from a :class:`derive.virtual_work.Derivation`.

For an effect set E the model keeps exactly the terms whose effects are a subset of E (SPEC §4),
collects them into the blocks of

    M(ν) ν̈ + K(θ̇) ν = Q(ν, ν̇) + F_ext

and prints them with a joint common-subexpression elimination per function. The modal integrals
stay symbols of symbolic size, so the code works for any number of modes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp
from sympy.matrices.expressions.matexpr import MatrixExpr

from . import axial as axred
from . import loops, modal
from .beam import FLOATING, RIGID
from .printer import ONE, ModalPrinter, ops_count
from .virtual_work import EFFECTS, Derivation
from .emit import (  # noqa: F401 (re-exported: derive.codegen is the generator's entry point)
    ROWS, SLICE, is_matrix, jac, _is_zero, add, Blocks, equation_blocks, _printer, pr, cse_lines, used_integrals, state_lines, indent, INTEGRAL_ARGS, HUB_ARGS, POINT_ARGS, POINT_FROM, RELIEF_POINT_ARGS, MOMENT_ARGS, MOMENT_CHECK, _function, SHAPE_CHECK, _state_check, block_target,
)

LETTERS = {"axial": "a", "inertial": "i", "centrifugal": "c", "coriolis": "k", "foreshortening": "f", "rotary": "r",
           "relief": "m"}
#: the paper's four models (Un, Z, Sz, F: exactly its equations, the mean of w_c neglected) and FR,
#: the first-order model with the mean of the foreshortening kept (effect `relief`, issue 22)
PRESETS = {
    "Un": frozenset({"axial", "rotary"}),
    "Z": frozenset({"axial", "inertial", "centrifugal", "coriolis", "rotary"}),
    "Sz": frozenset({"inertial", "centrifugal", "coriolis", "rotary"}),
    "F": frozenset(EFFECTS) - {"relief"},
    "FR": frozenset(EFFECTS),
}
def module_name(effects) -> str:
    letters = "".join(LETTERS[e] for e in EFFECTS if e in effects)
    return "eom_" + (letters or "0")


def all_effect_sets():
    """Every effect set with a model: `relief` only with `foreshortening` (it is the mean of w_c;
    without w_c it has no term, and a second copy of the module would be a duplicate)."""
    sets = []
    for mask in range(2 ** len(EFFECTS)):
        s = frozenset(e for i, e in enumerate(EFFECTS) if mask >> i & 1)
        if "relief" in s and "foreshortening" not in s:
            continue
        sets.append(s)
    return sorted(sets, key=lambda s: (len(s), module_name(s)))


def loop_kernels(effects) -> bool:
    """Whether a free-beam module carries the numba loop kernels of the compiled drivers: not with
    `relief` (its point kernels take C̄ too; the numba backend is being replaced by the C one, which
    has relief: :func:`c_kernels`)."""
    return "relief" not in effects


def c_kernels(effects) -> bool:
    """Whether a free-beam module has C kernels (generated/eom_<letters>.c): every effect set. With
    `relief` they are C only (no Python loop twin): the load and point kernels take C̄ as well."""
    return True


# -- helpers on modal expressions ------------------------------------------------------------------
def generate_module(deriv: Derivation, effects, source_hash: str, header: str, description=FLOATING, c_parts=None) -> tuple[str, dict]:
    """Text of the model module of one effect set of one beam description (and its op counts).

    The free beam's modules (derive.beam.FLOATING) also carry the numba loop kernels of the compiled
    drivers; a clamped description's (derive.beam.HUB) are NumPy models assembled per appendage by
    flexbeam.runtime.hub and take the hub integrals (HUB_ARGS) too.
    c_parts: a list that receives the C99 twins of the loop kernels (derive/loops.py c_kernel), the
    kernels of the C backend (derive/ckernels.py writes them into eom_<letters>.c).
    """
    effects = frozenset(effects)
    hub = description.clamped
    iargs = HUB_ARGS if hub else INTEGRAL_ARGS
    if hub and "relief" in effects:
        raise ValueError("relief is a term of the free beam only (the hub frame keeps ∫γ w_c dV as Cmean)")
    pargs = RELIEF_POINT_ARGS if "relief" in effects else POINT_ARGS
    loops_on = not hub and loop_kernels(effects)
    # relief: the C kernels alone (no numba twin), the point kernels with C̄ (RELIEF_POINT_ARGS)
    c_only = not hub and not loops_on and c_parts is not None
    function = functools.partial(_function, idata=iargs)
    axial = "axial" in effects
    B = equation_blocks(deriv, effects)
    rows = [r for r in ROWS if axial or r != "q"]
    preset = [k for k, v in PRESETS.items() if v == effects]
    title = f"preset {preset[0]}" if preset else "custom effect set"
    eff_list = ", ".join(e for e in EFFECTS if e in effects) or "none (rigid body + free-free bending, no coupling)"
    ops = {}
    parts = []

    what = ("Equations of motion of the free-free beam in the floating frame at its instantaneous centroid:" if not hub else
            "Equations of motion of one beam clamped at its root x = r to a rigid hub, in the hub frame\n"
            "(x_b, y_b the hub centre, theta the hub angle; for an appendage mounted at angle alpha, pass\n"
            "theta + alpha: flexbeam.runtime.hub assembles several). Rows x, y, theta include the hub's own Mh, Jh:")
    doc = f'''"""Generated flexbeam model: {title}. Effects: {eff_list}.

{header}

{what}

    M(nu) nu'' + K(theta') nu = Q(nu, nu') + F_ext

State order: nu = (x_b [m], y_b [m], theta [rad], q_1..q_na, eta_1..eta_nb); q, eta are the
modal coordinates of the mass-normalised axial and bending modes [m*sqrt(kg)]; nud = d(nu)/dt.
n = 3 + na + nb with na = I.Mpsipsi.shape[0] (must be 0 without the axial effect) and
nb = I.Mphiphi.shape[0]. I: flexbeam.structure.modes.ModalIntegrals{' (+ hub Mh, Jh: flexbeam.runtime.hub)' if hub else ''}, P: flexbeam.structure.modes.PointEval.
Only terms whose effects are all in EFFECTS are in this file (SPEC §4).
Each function `name` checks shapes and calls its kernel `_name`, which takes plain arrays and
uses only NumPy operations numba can compile (flexbeam's optional compiled backend).
"""
import numpy as np

EFFECTS = frozenset({sorted(effects)!r})
CONTENT_HASH = "{source_hash}"  # sha256 of this file with both stamps replaced by the placeholder (derive/__main__.py)
SYMPY_VERSION = "{sp.__version__}"
'''
    parts.append(doc)

    # -- mass matrix ----------------------------------------------------------------------------
    outs = [(block_target(r, c), e) for (r, c), e in sorted(B.M.items(), key=lambda kv: (ROWS.index(kv[0][0]), ROWS.index(kv[0][1])))]
    src, ops["mass_matrix"] = function(
        "mass_matrix", ["nu"], "Mass matrix M(nu), shape (n, n).",
        lambda ex: state_lines(ex, ["nu"]) + ["M = np.zeros((n, n))"],
        outs, lambda t, c: f"{t} = {c}", "M", axial,
    )
    parts.append(src)

    # -- stiffness ------------------------------------------------------------------------------
    outs = [(block_target(r, c), e) for (r, c), e in sorted(B.K.items(), key=lambda kv: ROWS.index(kv[0][0]))]
    src, ops["stiffness"] = function(
        "stiffness", ["nud"], "Stiffness K(theta'), shape (n, n): only the K44 (q) and K55 (eta) blocks.",
        lambda ex: state_lines(ex, ["nud"]) + ["K = np.zeros((n, n))"],
        [(t.replace("M[", "K["), e) for t, e in outs], lambda t, c: f"{t} = {c}", "K", axial,
    )
    parts.append(src)

    # -- forces -----------------------------------------------------------------------------------
    outs = [(f"Q[{SLICE[r]}]", B.Q[r]) for r in rows if r in B.Q]
    src, ops["forces"] = function(
        "forces", ["nu", "nud"], "Velocity-dependent generalized forces Q(nu, nud) without external loads, shape (n,).",
        lambda ex: state_lines(ex, ["nu", "nud"]) + ["Q = np.zeros(n)"],
        outs, lambda t, c: f"{t} = {c}", "Q", axial,
    )
    parts.append(src)

    # -- fused right-hand side: M and f = Q - K nu --------------------------------------------------
    fK = {}
    for (r, c), e in B.K.items():
        vec = modal.q if c == "q" else modal.eta
        fK.setdefault(r, []).append(-(e * vec))
    f_rows = {r: add([B.Q.get(r, 0)] + fK.get(r, []), None) for r in rows}
    outs = [(block_target(r, c), e) for (r, c), e in sorted(B.M.items(), key=lambda kv: (ROWS.index(kv[0][0]), ROWS.index(kv[0][1])))]
    outs += [(f"f[{SLICE[r]}]", e) for r, e in f_rows.items() if not _is_zero(e)]
    src, ops["rhs"] = function(
        "rhs", ["nu", "nud"], "Mass matrix and force vector of M nu'' = f, f = Q - K nu (no external loads).",
        lambda ex: state_lines(ex, ["nu", "nud"]) + ["M = np.zeros((n, n))", "f = np.zeros(n)"],
        outs, lambda t, c: f"{t} = {c}", "M, f", axial,
    )
    parts.append(src)
    blocks = [("M", r, c, e) for (r, c), e in sorted(B.M.items(), key=lambda kv: (ROWS.index(kv[0][0]), ROWS.index(kv[0][1])))]
    blocks += [("f", r, None, e) for r, e in f_rows.items() if not _is_zero(e)]
    if loops_on:
        parts.append(loops.loop_kernel("rhs", ["nu", "nud", *INTEGRAL_ARGS], "I", "M and f of M nu'' = f.", blocks, ["M", "f"], c_parts))
    elif c_only:
        c_parts.append(loops.c_only_kernel("rhs", ["nu", "nud", *INTEGRAL_ARGS], "I", "M and f of M nu'' = f.",
                                           blocks, ["M", "f"]))
    elif hub and c_parts is not None:  # the hub's appendage kernel in C (flexbeam.runtime.hub, backend "c"): no Python twin
        c_parts.append(loops.c_only_kernel("rhs", ["nu", "nud", *HUB_ARGS], "I", "M and f of M nu'' = f (one appendage).",
                                           blocks, ["M", "f"]))

    # -- residual Jacobians --------------------------------------------------------------------------
    pos = {"x": sp.Symbol("x_b", real=True), "y": sp.Symbol("y_b", real=True), "theta": sp.Symbol("theta", real=True), "q": modal.q, "eta": modal.eta}
    vel = {"x": sp.Symbol("x_b_t", real=True), "y": sp.Symbol("y_b_t", real=True), "theta": sp.Symbol("theta_t", real=True), "q": modal.qd, "eta": modal.etad}
    outs = []
    for name, vars_ in (("Jp", pos), ("Jv", vel)):
        for r in rows:
            if r not in B.R:
                continue
            for c in rows:
                d = jac(B.R[r], vars_[c])
                if not _is_zero(d):
                    outs.append((f"{name}[{SLICE[r]}, {SLICE[c]}]", d))
    src, ops["residual_jacobians"] = function(
        "residual_jacobians", ["nu", "nud", "nudd"],
        "Jacobians of the residual R = M nu'' + K nu - Q: (dR/dnu, dR/dnud) at given nu''. Shapes (n, n).",
        lambda ex: state_lines(ex, ["nu", "nud", "nudd"]) + ["Jp = np.zeros((n, n))", "Jv = np.zeros((n, n))"],
        outs, lambda t, c: f"{t} = {c}", "Jp, Jv", axial,
    )
    parts.append(src)

    # -- energies ------------------------------------------------------------------------------------
    kin = [t.coeff * t.form for t in deriv.select(effects, source="kinetic")]
    src, ops["kinetic_energy"] = function(
        "kinetic_energy", ["nu", "nud"], "Kinetic energy T = 1/2 int(gamma v.v dV), derived from the velocity field directly [J].",
        lambda ex: state_lines(ex, ["nu", "nud"]),
        [("T", add(kin, None))], lambda t, c: f"{t} = {c}", "T", axial,
    )
    parts.append(src)
    pot = [t.coeff * t.form for t in deriv.select(effects, source="potential")]
    src, ops["potential_energy"] = function(
        "potential_energy", ["nu"], "Strain energy U = 1/2 q.Kpsi.q + 1/2 eta.Kphi.eta [J].",
        lambda ex: state_lines(ex, ["nu"]),
        [("U", add(pot, None))], lambda t, c: f"{t} = {c}", "U", axial,
    )
    parts.append(src)
    # the damping rows D v̇ (derive.virtual_work.integrate_damping) give the dissipated power v̇ᵀ D v̇
    rates = {"q": modal.qd, "eta": modal.etad}
    diss = [rates[t.row].T * t.form for t in deriv.select(effects, source="strain") if t.monomial.startswith("damping")]
    src, ops["dissipation"] = function(
        "dissipation", ["nud"], "Power dissipated by the structural damping, qd.Dpsi.qd + etad.Dphi.etad [W] (>= 0).",
        lambda ex: state_lines(ex, ["nud"]),
        [("Pd", add(diss, None))], lambda t, c: f"{t} = {c}", "Pd", axial,
    )
    parts.append(src)

    # -- point loads ------------------------------------------------------------------------------------
    loads = {}
    for t in deriv.select(effects, source="load"):
        if t.row == "q" and not axial:
            continue
        loads.setdefault(t.row, []).append(t.coeff * t.form)
    Lrows = {r: add(v, None) for r, v in loads.items()}
    load_extra = (("bx", "@b=np.ascontiguousarray(b[:, 0])"), ("by", "np.ascontiguousarray(b[:, 1])"))

    def load_pre(ex):
        lines = state_lines(ex, ["nu"])
        names = {a.name for e in ex if hasattr(e, "atoms") for a in e.atoms(sp.MatrixSymbol)}
        if "Cbx" in names:
            lines.append("Cbx = (bx @ C.reshape(C.shape[0], nb * nb)).reshape(nb, nb)  # sum_j bx_j C(x_j)")
        if "Cby" in names:
            lines.append("Cby = (by @ C.reshape(C.shape[0], nb * nb)).reshape(nb, nb)  # sum_j by_j C(x_j)")
        syms = {a.name for e in ex if hasattr(e, "free_symbols") for a in e.free_symbols}
        for tot, b in (("sum_bx", "bx"), ("sum_by", "by")):
            if tot in syms:
                lines.append(f"{tot} = np.sum({b})  # sum_j {b}_j (relief: C̄ multiplies the total load)")
        return lines

    outs = [(f"F[{SLICE[r]}]", Lrows[r]) for r in rows if r in Lrows]
    src, ops["load_projection_body"] = function(
        "load_projection_body", ["nu"],
        "Generalized forces of point forces with BODY components b (n_points, 2) at the points of P, shape (n,).",
        lambda ex: load_pre(ex) + ["F = np.zeros(n)"], outs, lambda t, c: f"{t} = {c}", "F", axial, "P", load_extra,
        data=pargs,
    )
    parts.append(src)
    blocks = [("F", r, None, Lrows[r]) for r in rows if r in Lrows]
    if loops_on:
        parts.append(loops.loop_kernel("load_projection_body", ["nu", *POINT_ARGS, "bx", "by"], "P",
                                   "generalized forces of point forces with body components (bx, by).", blocks, ["F"], c_parts))
    elif c_only:
        c_parts.append(loops.c_only_kernel("load_projection_body", ["nu", *RELIEF_POINT_ARGS, "bx", "by"], "P",
                                           "generalized forces of point forces with body components (bx, by).",
                                           blocks, ["F"]))
    outs = []
    for r in rows:
        if r not in Lrows:
            continue
        for c in rows:
            d = jac(Lrows[r], pos[c])
            if not _is_zero(d):
                outs.append((f"J[{SLICE[r]}, {SLICE[c]}]", d))
    src, ops["load_jacobian_body"] = function(
        "load_jacobian_body", ["nu"],
        "d(load_projection_body)/dnu at fixed body components b, shape (n, n).",
        lambda ex: load_pre(ex) + ["J = np.zeros((n, n))"], outs, lambda t, c: f"{t} = {c}", "J", axial, "P", load_extra,
        data=pargs,
    )
    parts.append(src)
    parts.append(LOAD_WRAPPERS)

    # -- point moments -----------------------------------------------------------------------------------
    mom = {}
    for t in deriv.select(effects, source="moment"):
        mom.setdefault(t.row, []).append(t.coeff * t.form)
    Mrows = {r: add(v, None) for r, v in mom.items()}
    outs = [(f"F[{SLICE[r]}]", Mrows[r]) for r in rows if r in Mrows]
    src, ops["load_projection_moment"] = function(
        "load_projection_moment", ["nu"],
        "Generalized forces of point moments m (n_points,) [N m, counter-clockwise] at the points of P, shape (n,).",
        lambda ex: state_lines(ex, ["nu"]) + ["F = np.zeros(n)"], outs, lambda t, c: f"{t} = {c}", "F", axial, "P",
        (("m", "@m=m"),), data=MOMENT_ARGS, checks=MOMENT_CHECK,
    )
    parts.append(src)
    blocks = [("F", r, None, Mrows[r]) for r in rows if r in Mrows]
    if loops_on:
        parts.append(loops.loop_kernel("load_projection_moment", ["nu", *MOMENT_ARGS, "m"], "P",
                                   "generalized forces of point moments m.", blocks, ["F"], c_parts))
    elif c_only:
        c_parts.append(loops.c_only_kernel("load_projection_moment", ["nu", *MOMENT_ARGS, "m"], "P",
                                           "generalized forces of point moments m.", blocks, ["F"]))

    # -- point kinematics ------------------------------------------------------------------------------
    pk = {}
    for t in deriv.select(effects, source="position"):
        pk.setdefault(t.row, []).append(t.coeff * t.form)
    bxe, bye = add(pk["bx"], None), add(pk["by"], None)

    def pos_pre(ex):
        lines = state_lines(ex, ["nu"])
        names = {a.name for e in ex if hasattr(e, "atoms") for a in e.atoms(sp.MatrixSymbol)}
        if "etaCeta_P" in names:
            lines.append("etaCeta_P = (C.reshape(C.shape[0] * nb, nb) @ eta).reshape(C.shape[0], nb) @ eta  # eta.C(x_j).eta")
        if "onesP" in names:
            lines.append("onesP = np.ones(xP.shape[0])")
        syms = {a.name for e in ex if hasattr(e, "free_symbols") for a in e.free_symbols}
        if "etaCbar_eta" in syms:
            lines.append("etaCbar_eta = eta @ Cbar @ eta  # relief: eta.Cbar.eta = -2 w̄_c (the same at every point)")
        return lines + ["c, s = np.cos(nu[2]), np.sin(nu[2])", "r = np.empty((xP.shape[0], 2))"]

    src, ops["point_positions"] = function(
        "point_positions", ["nu"],
        "Inertial positions r_j = r0 + A(theta) (x_j + u1_j, u2_j) of the points of P, shape (n_points, 2).",
        lambda ex: pos_pre(ex), [("u", bxe), ("v", bye)], lambda t, c: f"{t} = {c}",
        "r", axial, "P", post=["r[:, 0] = nu[0] + c * u - s * v", "r[:, 1] = nu[1] + s * u + c * v"], data=pargs,
    )
    parts.append(src)
    if c_parts is not None and (loops_on or c_only):  # the output kernels of the C backend (no Python twin)
        c_parts.append(loops.c_only_kernel("point_uv", ["nu", *pargs], "P",
                                           "body-frame displacements-plus-positions (u, v) of the points of P.",
                                           [("u", "p", None, bxe), ("v", "p", None, bye)], ["u", "v"]))
        c_parts.append(loops.c_only_kernel("energy", ["nu", "nud", *INTEGRAL_ARGS], "I",
                                           "kinetic energy T in E[0], strain energy U in E[1].",
                                           [("E", "x", None, add(kin, None)), ("E", "y", None, add(pot, None))], ["E"]))
    if not hub:  # the free beam only: the hub runtime integrates its axial dofs
        parts += axred.parts(B, axial, ops, c_parts)  # issue 14: reduced axial dofs (derive/axial.py)
    parts.append(f"OPS = {dict(sorted(ops.items()))!r}\n")
    return "\n\n".join(p.rstrip("\n") + "\n" for p in parts).replace("\n\n\n\n", "\n\n\n"), ops


LOAD_WRAPPERS = '''def _body_components(nu, fb, fi):
    """Body components b = fb + A(theta)^T fi and db/dtheta."""
    c, s = np.cos(nu[2]), np.sin(nu[2])
    bi = np.stack((c * fi[:, 0] + s * fi[:, 1], -s * fi[:, 0] + c * fi[:, 1]), axis=1)
    dbi = np.stack((bi[:, 1], -bi[:, 0]), axis=1)
    return fb + bi, dbi


def load_projection(nu, P, fb, fi):
    """Generalized forces of point forces: fb body components, fi inertial (dead) components, (n_points, 2) each."""
    b, _ = _body_components(nu, fb, fi)
    return load_projection_body(nu, P, b)


def load_jacobian(nu, P, fb, fi):
    """d(load_projection)/dnu including the rotation of dead loads into the body frame."""
    b, db = _body_components(nu, fb, fi)
    J = load_jacobian_body(nu, P, b)
    J[:, 2] += load_projection_body(nu, P, db)
    return J
'''
