"""Linearised state-space models about the steady spin, and Campbell diagrams.

The relative equilibrium of a free, unloaded beam spinning at θ̇ = Ω is

    η = 0,  q = q*(Ω) (the centrifugal stretch: the q rows of M ν̈ + K(θ̇) ν = Q vanish),
    all other velocities 0, θ = θ0 + Ω t (cyclic), x_b, y_b constant.

:func:`linearize` expands the generated equations about it: with R = M ν̈ + K ν − Q − F_ext,

    M δν̈ + (∂R/∂ν) δν + (∂R/∂ν̇) δν̇ = (∂F_ext/∂u) δu,

where ∂R/∂ν and ∂R/∂ν̇ are the generated ``residual_jacobians`` at the equilibrium (ν̈ = 0 there,
so the ∂M/∂ν ν̈ terms vanish) and ∂F_ext/∂u the generated load projection of a unit input; the
load Jacobian ∂F_ext/∂ν multiplies the nominal input, which is 0, so it does not enter A.

Reduced coordinates.  x_b, y_b decouple (their rows are M_b ẍ = body loads rotated by θ) and are
left out; θ is cyclic (no row depends on it for body-frame inputs) and is left out unless the
output ``"theta"`` is asked for, in which case δθ = θ − (θ0 + Ω t) is added as an integrator
state (δθ' = δθ̇).  All states, inputs and outputs are *deviations* from the equilibrium:

    x = ([δθ], δq_1..δq_na, η_1..η_nb, δθ̇, δq̇_1.., η̇_1..),  y = C x + D u  (D = 0).

Inputs: ``"torque"`` (a generalized torque on θ [N m]), ``("force_x", x)`` / ``("force_y", x)``
(a body-frame point force [N] at the material station x, the generated ``load_projection_body``),
``("generalized", dof)`` (a generalized load on a coordinate), ``("point_moment", x)`` (a moment
[N m] on the cross-section at x, the generated ``load_projection_moment``: e_θ + φ'(x)ᵀ).  Outputs: ``("deflection", x)``
(transverse displacement v = φ(x)·η in the rotating frame [m]), ``("axial", x)`` (axial
displacement ψ(x)·δq [m]), ``"theta"``, ``"theta_dot"``, modal coordinates (``"eta1"``, ``"q2"``)
and their rates (``"eta1_dot"``).  Stations: a number in [−L/2, L/2] or 'left'/'middle'/'right';
the string forms ``"force_y@5"`` and ``"deflection@right"`` are accepted too.

:func:`campbell` computes the eigenvalues of A over a range of spin rates and follows each
bending branch by eigenvector continuity (not by sorting), :func:`write_campbell_csv` and
:func:`plot_campbell` write them, :func:`cmd_campbell` is ``flexbeam campbell``.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexbeam.errors import OptionError, SolverError
from flexbeam.runtime.model import Model, load_model

__all__ = ["LinearModel", "linearize", "relative_equilibrium", "campbell", "CampbellDiagram",
           "write_campbell_csv", "plot_campbell", "parse_spin_rates"]

_NAMED_X = {"left": -0.5, "middle": 0.0, "right": 0.5, "l": -0.5, "m": 0.0, "r": 0.5}
INPUT_KINDS = ("torque", "force_x", "force_y", "generalized", "point_moment")
OUTPUT_KINDS = ("deflection", "axial", "theta", "theta_dot", "<coordinate>", "<coordinate>_dot")


@dataclass(frozen=True, eq=False)
class LinearModel:
    """ẋ = A x + B u, y = C x + D u about the steady spin (deviations from the equilibrium)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple
    spin_rate: float
    model: Model = field(repr=False)
    nu0: np.ndarray = field(repr=False)
    nud0: np.ndarray = field(repr=False)

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def to_control(self):
        """The model as a python-control ``StateSpace`` (needs the optional extra ``[control]``)."""
        try:
            import control
        except ImportError:
            raise OptionError("to_control() needs python-control: python -m pip install -e '.[control]' "
                              "(or python -m pip install 'control>=0.10,<0.11')") from None
        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states),
                          inputs=list(self.inputs), outputs=list(self.outputs),
                          name=f"{self.model.name}@{self.spin_rate:g}rad/s")

    def __repr__(self) -> str:
        return (f"LinearModel({self.model.name}, spin_rate={self.spin_rate:g} rad/s, {len(self.states)} states, "
                f"inputs={list(self.inputs)}, outputs={list(self.outputs)})")


# -- argument checks ---------------------------------------------------------------------------
def _check_spin_rate(spin_rate) -> float:
    if isinstance(spin_rate, bool) or not isinstance(spin_rate, (int, float, np.integer, np.floating)):
        raise OptionError(f"spin_rate = {spin_rate!r} is not allowed: it must be a number [rad/s] >= 0")
    w = float(spin_rate)
    if not math.isfinite(w) or w < 0:
        raise OptionError(f"spin_rate = {spin_rate!r} is not allowed: it must be a finite number [rad/s] >= 0 "
                          "(the spin direction does not matter for the linearised dynamics)")
    return w


def _station(model: Model, value, what: str) -> tuple[float, str]:
    half = 0.5 * model.beam.length
    if isinstance(value, str):
        key = value.strip().lower()
        if key in _NAMED_X:
            return _NAMED_X[key] * model.beam.length, key if len(key) > 1 else {"l": "left", "m": "middle", "r": "right"}[key]
        try:
            value = float(key)
        except ValueError:
            raise OptionError(f"{what}: station {value!r} is not allowed: give x [m] in [-L/2, L/2] = "
                              f"[{-half:g}, {half:g}] or 'left', 'middle', 'right'") from None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not math.isfinite(float(value)):
        raise OptionError(f"{what}: station {value!r} is not allowed: give x [m] in [-L/2, L/2] = [{-half:g}, {half:g}]")
    x = float(value)
    if abs(x) > half * (1 + 1e-9):
        raise OptionError(f"{what}: station x = {x:g} m is off the beam: material stations lie in [-L/2, L/2] = "
                          f"[{-half:g}, {half:g}] m")
    return max(-half, min(half, x)), f"{x:g}"


def _split(spec, what: str):
    """(kind, argument or None) from 'kind', 'kind@arg' or (kind, arg)."""
    if isinstance(spec, str):
        if "@" in spec:
            k, a = spec.split("@", 1)
            return k.strip(), a.strip()
        return spec.strip(), None
    if isinstance(spec, (tuple, list)) and len(spec) == 2 and isinstance(spec[0], str):
        return spec[0].strip(), spec[1]
    raise OptionError(f"{what} {spec!r} is not allowed: give a name like 'torque' or a pair like ('force_y', 5.0)")


def _coordinate(model: Model, name: str, what: str) -> int | None:
    names = model.coordinate_names()
    return names.index(name) if name in names[3:] else None


def _input_vector(model: Model, nu0: np.ndarray, spec) -> tuple[str, np.ndarray]:
    """(name, generalized-force vector of a unit input, shape (n,))."""
    kind, arg = _split(spec, "input")
    n = model.n
    if kind == "torque":
        if arg is not None:
            raise OptionError(f"input {spec!r}: 'torque' takes no station (it is the generalized torque on theta); "
                              "for a moment at a station see 'point_moment'")
        g = np.zeros(n)
        g[2] = 1.0
        return "torque", g
    if kind in ("force_x", "force_y"):
        if arg is None:
            raise OptionError(f"input {spec!r} needs a station: ('{kind}', x) or '{kind}@x' with x in [-L/2, L/2]")
        x, label = _station(model, arg, f"input {spec!r}")
        P = model.points([x])
        b = np.array([[1.0, 0.0]] if kind == "force_x" else [[0.0, 1.0]])
        return f"{kind}@{label}", np.asarray(model.module.load_projection_body(nu0, P, b), float)
    if kind == "generalized":
        if arg is None:
            raise OptionError(f"input {spec!r} needs a coordinate: ('generalized', 'eta1') or 'generalized@eta1'")
        dof = str(arg)
        if dof in ("x", "y", "x_b", "y_b"):
            raise OptionError(f"input {spec!r}: x_b, y_b are left out of the linearised model (they decouple); "
                              f"choose theta or a modal coordinate of {', '.join(model.coordinate_names()[2:])}")
        k = model.dof_index(dof)
        g = np.zeros(n)
        g[k] = 1.0
        return f"generalized@{model.coordinate_names()[k]}", g
    if kind == "point_moment":
        if arg is None:
            raise OptionError(f"input {spec!r} needs a station: ('point_moment', x) or 'point_moment@x' with x in [-L/2, L/2]")
        x, label = _station(model, arg, f"input {spec!r}")
        P = model.points([x])
        return f"point_moment@{label}", np.asarray(model.module.load_projection_moment(nu0, P, np.ones(1)), float)
    raise OptionError(f"unknown input {spec!r}: inputs are 'torque', ('force_x', x), ('force_y', x), "
                      "('point_moment', x), ('generalized', dof)")


# -- the equilibrium ---------------------------------------------------------------------------
def relative_equilibrium(model: Model, spin_rate: float) -> tuple[np.ndarray, np.ndarray]:
    """(ν0, ν̇0) of the steady spin: η = 0, θ̇ = Ω, q from the q rows of the generated equations
    (Newton on f_q = 0 with the generated Jacobian; the q rows are linear in q, so one step solves
    K44(Ω) q = Q_q(Ω), e.g. (Kψ − Ω² Mψψ) q = Ω² Sxψ for F)."""
    w = _check_spin_rate(spin_rate)
    n, na = model.n, model.n_axial
    nu = np.zeros(n)
    nud = np.zeros(n)
    nud[2] = w
    if na:
        from flexbeam.tools.linear_hub import stretch_at_spin

        stretch_at_spin(model, nu, nud, np.arange(3, 3 + na), f"spin_rate = {w:g} rad/s: the axial stiffness "
                        "K44(Ω) is singular there (an axial frequency equals the spin rate): no steady stretched "
                        "spin; choose another rate")
    M, f = model.rhs(nu, nud)
    nudd = np.linalg.solve(M, f)
    scale = max(1.0, w * w) * max(1.0, np.abs(nu).max())
    if np.abs(nudd).max() > 1e-8 * scale:
        raise SolverError(f"model {model.name} at spin_rate = {w:g} rad/s: the straight spin is not a relative "
                          f"equilibrium of the generated equations (residual acceleration {np.abs(nudd).max():.3g})")
    return nu, nud


# -- linearisation -----------------------------------------------------------------------------
def _is_hub(model) -> bool:
    return getattr(model, "description", "free") == "hub"


def _as_model(model, n_axial, n_bending, beam) -> Model:
    if isinstance(model, Model) or _is_hub(model):
        if n_axial is not None or n_bending is not None or beam is not None:
            raise OptionError("linearize: n_axial, n_bending and beam apply to a model name; "
                              "a Model already has them (use flexbeam.load_model to build another)")
        return model
    return load_model(model, n_axial=n_axial, n_bending=4 if n_bending is None else n_bending, beam=beam)


def _as_list(specs, station_kinds, what: str) -> list:
    """A list of specs; a lone spec ('torque', ('force_y', 5.0), ('deflection', 'right')) is one item."""
    if specs is None:
        return []
    if isinstance(specs, str):
        return [specs]
    if (isinstance(specs, tuple) and len(specs) == 2 and isinstance(specs[0], str) and specs[0] in station_kinds
            and not (isinstance(specs[1], (tuple, list)) or (isinstance(specs[1], str) and "@" in specs[1]))):
        return [specs]
    try:
        return list(specs)
    except TypeError:
        raise OptionError(f"{what} = {specs!r} is not allowed: give a list like ['torque', ('force_y', 5.0)]") from None


_DEFAULT_IN, _DEFAULT_OUT = ("torque",), ("theta_dot", ("deflection", "right"))


def linearize(model="Sz", spin_rate: float = 0.0, inputs=_DEFAULT_IN, outputs=_DEFAULT_OUT,
              *, n_axial=None, n_bending=None, beam=None, prescribed=None) -> LinearModel:
    """Linearise a generated model about the steady spin at `spin_rate` Ω [rad/s].

    model: a :class:`flexbeam.Model` or a preset name / effect set (then n_axial, n_bending, beam
    as in :func:`flexbeam.load_model`), or a hub model (flexbeam.runtime.hub.HubModel: every
    appendage's modes, the hub's rows; ``prescribed`` True (default: the drive holds the spin) or False
    (a free hub: at rest, or about a free spin in the hub's rotating frame), flexbeam.tools.linear_hub);
    inputs, outputs: see the module docstring.
    Returns a :class:`LinearModel` whose A, B come from the generated ``residual_jacobians`` and load
    projection (no finite differences; a free hub about a spin: central differences of the generated
    right-hand side in the rotating frame) and C from the mode shapes at the stations.
    """
    mdl = _as_model(model, n_axial, n_bending, beam)
    w = _check_spin_rate(spin_rate)
    if _is_hub(mdl):
        from flexbeam.tools.linear_hub import linearize_hub

        pres = True if prescribed is None else bool(prescribed)
        if inputs is _DEFAULT_IN:
            inputs = [] if pres else ["torque"]
        if outputs is _DEFAULT_OUT:
            outputs = ["tip"] + ([] if pres else ["theta_dot"])
        return LinearModel(*linearize_hub(mdl, w, inputs, outputs, prescribed=pres))
    if prescribed is not None:
        raise OptionError("prescribed applies to hub models (a free beam's spin is free)")
    inputs = _as_list(inputs, ("force_x", "force_y", "generalized", "point_moment"), "inputs")
    outputs = _as_list(outputs, ("deflection", "axial"), "outputs")
    nu0, nud0 = relative_equilibrium(mdl, w)
    n, na = mdl.n, mdl.n_axial
    names = mdl.coordinate_names()

    # inputs first: they are checked before any work
    in_names, G = [], []
    for spec in inputs:
        nm, g = _input_vector(mdl, nu0, spec)
        if nm in in_names:
            raise OptionError(f"input {spec!r} is given twice")
        in_names.append(nm)
        G.append(g)

    # outputs: parse, and find whether theta is needed as a state
    parsed = []
    for spec in outputs:
        kind, arg = _split(spec, "output")
        if kind in ("deflection", "axial"):
            if arg is None:
                raise OptionError(f"output {spec!r} needs a station: ('{kind}', x) or '{kind}@x' with x in [-L/2, L/2]")
            x, label = _station(mdl, arg, f"output {spec!r}")
            if kind == "axial" and na == 0:
                raise OptionError(f"output {spec!r}: model {mdl.name} has no axial dofs (axial displacement is 0)")
            parsed.append((kind, x, f"{kind}@{label}"))
        elif arg is not None:
            raise OptionError(f"output {spec!r}: only 'deflection' and 'axial' take a station")
        elif kind in ("theta", "theta_dot"):
            parsed.append((kind, None, kind))
        elif kind.endswith("_dot") and _coordinate(mdl, kind[:-4], "output") is not None:
            parsed.append(("rate", _coordinate(mdl, kind[:-4], "output"), kind))
        elif _coordinate(mdl, kind, "output") is not None:
            parsed.append(("coord", _coordinate(mdl, kind, "output"), kind))
        else:
            raise OptionError(
                f"unknown output {spec!r}: outputs are ('deflection', x), ('axial', x), 'theta', 'theta_dot' and the "
                f"modal coordinates {', '.join(names[3:]) or '(none: n = 3)'} (with '_dot' for their rates)")
    out_names = [p[2] for p in parsed]
    if len(set(out_names)) != len(out_names):
        raise OptionError(f"an output is given twice: {out_names}")
    with_theta = any(p[0] == "theta" for p in parsed)

    # the generated Jacobians at the equilibrium
    M, f = mdl.rhs(nu0, nud0)
    nudd0 = np.linalg.solve(M, f)
    Jp, Jv = mdl.residual_jacobians(nu0, nud0, nudd0)
    r = np.arange(2, n)          # rows and velocity coordinates kept: theta, q, eta
    p = np.arange(3, n)          # position coordinates kept: q, eta (theta is cyclic)
    scale = max(1.0, np.abs(Jp).max(), np.abs(Jv).max())
    if np.abs(Jp[np.ix_(r, [0, 1, 2])]).max() > 1e-9 * scale or np.abs(Jv[np.ix_(r, [0, 1])]).max() > 1e-9 * scale:
        raise SolverError(f"model {mdl.name}: the reduced rows depend on x_b, y_b or theta at the steady spin; "
                          "the cyclic reduction does not apply")
    Mr = M[np.ix_(r, r)]
    Kp = np.linalg.solve(Mr, Jp[np.ix_(r, p)])
    Kv = np.linalg.solve(Mr, Jv[np.ix_(r, r)])
    Bg = np.linalg.solve(Mr, np.array(G).T[r]) if G else np.zeros((len(r), 0))

    npos = len(p) + (1 if with_theta else 0)
    nx = npos + len(r)
    o = 1 if with_theta else 0
    A = np.zeros((nx, nx))
    if with_theta:
        A[0, npos] = 1.0                               # δθ' = δθ̇
    A[o:npos, npos + 1:] = np.eye(len(p))              # (q, η)' = (q̇, η̇)
    A[npos:, o:npos] = -Kp
    A[npos:, npos:] = -Kv
    B = np.zeros((nx, len(G)))
    B[npos:] = Bg
    states = (["theta"] if with_theta else []) + names[3:] + ["theta_dot"] + [nm + "_dot" for nm in names[3:]]

    C = np.zeros((len(parsed), nx))
    pos_of = {i: o + k for k, i in enumerate(p)}       # coordinate index -> state index
    vel_of = {i: npos + k for k, i in enumerate(r)}
    if any(q[0] in ("deflection", "axial") for q in parsed):
        P = mdl.points([q[1] for q in parsed if q[0] in ("deflection", "axial")])
    j = 0
    for row, (kind, arg, _) in enumerate(parsed):
        if kind == "deflection":
            C[row, o + na:npos] = P.phi[j]
            j += 1
        elif kind == "axial":
            C[row, o:o + na] = P.psi[j]
            j += 1
        elif kind == "theta":
            C[row, 0] = 1.0
        elif kind == "theta_dot":
            C[row, npos] = 1.0
        elif kind == "coord":
            C[row, pos_of[arg]] = 1.0
        else:
            C[row, vel_of[arg]] = 1.0
    D = np.zeros((len(parsed), len(G)))
    return LinearModel(A, B, C, D, tuple(states), tuple(in_names), tuple(out_names), w, mdl, nu0, nud0)


# -- Campbell diagram --------------------------------------------------------------------------
@dataclass
class CampbellDiagram:
    """Eigenvalue branches of the linearised model against the spin rate.

    spin_rates (ns,); frequency, growth_rate (ns, n_bending): branch k (column k-1) is the one that
    starts at bending mode k at Ω = 0, followed by eigenvector continuity."""

    model: Model
    spin_rates: np.ndarray
    frequency: np.ndarray
    growth_rate: np.ndarray

    def rows(self):
        for i, w in enumerate(self.spin_rates):
            for k in range(self.frequency.shape[1]):
                yield float(w), k + 1, float(self.frequency[i, k]), float(self.growth_rate[i, k])


def parse_spin_rates(text: str) -> np.ndarray:
    """'start:stop:count' (inclusive, like numpy.linspace) or a comma-separated list [rad/s]."""
    what = f"--spin-rates {text!r}"
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, c = float(parts[0]), float(parts[1]), int(parts[2])
            if c < 1:
                raise OptionError(f"{what}: the count must be a whole number >= 1")
            rates = np.linspace(a, b, c)
        else:
            rates = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError:
        raise OptionError(f"{what} is not allowed: give START:STOP:COUNT (e.g. 0:2.5:51) or a list 0,0.5,1 [rad/s]") from None
    if rates.size == 0 or not np.all(np.isfinite(rates)) or np.any(rates < 0):
        raise OptionError(f"{what} is not allowed: the spin rates must be finite and >= 0 rad/s")
    return rates


def _pos_part(V: np.ndarray, lin: LinearModel) -> np.ndarray:
    """Normalised (q, η) part of eigenvectors (columns)."""
    o = 1 if lin.states[0] == "theta" else 0
    Vp = V[o:o + lin.model.n - 3]
    nrm = np.linalg.norm(Vp, axis=0)
    return Vp / np.where(nrm > 1e-300, nrm, 1.0)


def _candidates(lin: LinearModel):
    lam, V = np.linalg.eig(lin.A)
    keep = lam.imag >= 0
    return lam[keep], _pos_part(V[:, keep], lin)


def campbell(model, spin_rates, *, n_axial=None, n_bending=None, beam=None) -> CampbellDiagram:
    """Eigenvalues of the linearised model at each spin rate, branch k starting at bending mode k."""
    from scipy.optimize import linear_sum_assignment

    mdl = _as_model(model, n_axial, n_bending, beam)
    rates = np.asarray(spin_rates, float).ravel()
    if rates.size == 0 or not np.all(np.isfinite(rates)) or np.any(rates < 0):
        raise OptionError("spin_rates must be a non-empty list of finite spin rates >= 0 rad/s")
    nb = mdl.n_bending
    if nb == 0:
        raise OptionError(f"model {mdl.name} has no bending modes: a Campbell diagram needs n_bending >= 1")
    hub = _is_hub(mdl)
    if hub:  # every appendage's bending modes (the spin held by the drive), in the order of ν
        ie = np.asarray(mdl.bending_index) - 3
        nb = len(ie)
        w0 = np.sort(np.abs(np.linalg.eigvals(linearize(mdl, 0.0, inputs=[], outputs=[]).A).imag))
        w0 = w0[w0 > 1e-9 * max(w0.max(), 1.0)]  # the lowest sets the path's step
    else:
        w0 = mdl.frequencies["bending"]
        ie = np.arange(mdl.n_axial, mdl.n_axial + nb)
    order = np.argsort(rates, kind="stable")
    # a fine path from 0 through the sorted rates, so that branches are followed by continuity
    step = w0[0] / 50.0
    path = [0.0]
    for w in rates[order]:
        while w - path[-1] > step * (1 + 1e-12):
            path.append(path[-1] + step)
        if w > path[-1]:
            path.append(float(w))
    lam0, V0 = _candidates(linearize(mdl, 0.0, inputs=[], outputs=[]))
    # at rest: the branch of bending mode k is the eigenvector dominated by eta_k
    S = np.abs(V0[ie])                                 # (nb, ncand)
    _, cols = linear_sum_assignment(-S)
    prev = V0[:, cols]
    if hub:
        w0 = np.abs(lam0[cols])  # the branches' frequencies at rest
    freq = {}
    for w in path:
        lin = linearize(mdl, w, inputs=[], outputs=[])
        lam, V = _candidates(lin)
        sim = np.maximum(np.abs(prev.conj().T @ V), np.abs(prev.T @ V))
        sim = sim + 1e-6 * (lam.real > 0)[None, :]      # a real pair ±σ: follow the growing one
        _, cols = linear_sum_assignment(-sim)
        prev = V[:, cols]
        freq[w] = lam[cols]
    F = np.zeros((rates.size, nb))
    Gr = np.zeros((rates.size, nb))
    for i, w in enumerate(rates):
        lam = freq[float(w)]
        F[i] = np.abs(lam.imag)
        g = lam.real.copy()
        g[np.abs(g) <= 1e-9 * np.maximum(np.abs(lam), w0)] = 0.0
        Gr[i] = g
    return CampbellDiagram(mdl, rates, F, Gr)


def _ratio(frequency: float, growth: float) -> float:
    mod = math.hypot(frequency, growth)
    return -growth / mod if mod > 0.0 else 0.0


def write_campbell_csv(diagram: CampbellDiagram, path) -> Path:
    """CSV spin_rate, mode, frequency, growth_rate, damping_ratio [rad/s, -, rad/s, 1/s, -], written
    atomically. The damping ratio of a branch λ = g ± iω is ζ = −g/|λ| (0 undamped; negative: unstable)."""
    path = Path(path)
    lines = ["spin_rate,mode,frequency,growth_rate,damping_ratio"]
    lines += [f"{w:.17g},{k},{fr:.17g},{g:.17g},{_ratio(fr, g):.17g}" for w, k, fr, g in diagram.rows()]
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write("\n".join(lines) + "\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def plot_campbell(diagram: CampbellDiagram, path, *, reference: CampbellDiagram | None = None,
                  critical_rate: float | None = None) -> Path:
    """Frequencies and growth rates against the spin rate, with ω_1, the critical rate of Z/Sz
    and (`reference`) F's stiffened mode-1 branch; written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    m = diagram.model
    w1 = float(diagram.frequency[0, 0]) if _is_hub(m) else float(m.frequencies["bending"][0])
    fig, (ax, ag) = plt.subplots(2, 1, figsize=(7, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    W = diagram.spin_rates
    for k in range(diagram.frequency.shape[1]):
        ax.plot(W, diagram.frequency[:, k], "-", lw=1.4, label=f"{m.name}: mode {k + 1}")
        ag.plot(W, diagram.growth_rate[:, k], "-", lw=1.4)
    if reference is not None:
        ax.plot(reference.spin_rates, reference.frequency[:, 0], "k--", lw=1.2,
                label=f"{reference.model.name}: mode 1 (stiffened by foreshortening)")
        ag.plot(reference.spin_rates, reference.growth_rate[:, 0], "k--", lw=1.2)
    ax.axhline(w1, color="0.5", ls=":", lw=1)
    ax.annotate(f"ω₁ = {w1:.4g} rad/s", (W.max(), w1), textcoords="offset points", xytext=(-4, 3), ha="right", fontsize=8)
    ax.plot(W, W, color="0.8", lw=0.8, label="frequency = spin rate")
    if critical_rate is not None and math.isfinite(critical_rate):
        for a in (ax, ag):
            a.axvline(critical_rate, color="r", ls="--", lw=1)
        ax.annotate(f"Z/Sz critical rate {critical_rate:.4g} rad/s", (critical_rate, ax.get_ylim()[1]),
                    textcoords="offset points", xytext=(4, -12), color="r", fontsize=8)
    ax.set_ylabel("frequency |Im λ| [rad/s]")
    ag.set_ylabel("growth rate Re λ [1/s]")
    ag.set_xlabel("spin rate Ω [rad/s]")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"Campbell diagram, {m.name}, n_axial={m.n_axial}, n_bending={m.n_bending}")
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


# -- the CLI command ---------------------------------------------------------------------------
