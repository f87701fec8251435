"""Linearisation of a hub with appendages (flexbeam.runtime.hub.HubModel) about its steady spin.

Two hub motions, as in a hub scene:

- ``prescribed=True`` (the drive holds θ̇ = Ω; the hub centre fixed): the states are the appendages'
  deformation coordinates and their rates, x = (δq⁽¹⁾, η⁽¹⁾, …, δq̇⁽¹⁾, η̇⁽¹⁾, …). The equilibrium is
  η = 0 with each appendage's axial dofs at their centrifugal stretch (the q rows of the generated
  equations vanish: one Newton step, they are linear in q). This is the rotating cantilever of the
  Southwell and Kane literature.
- ``prescribed=False`` (a free hub): the hub's velocities ẋ_b, ẏ_b, θ̇ are states too (the positions
  x_b, y_b, θ are cyclic and left out, θ kept as an integrator state when the output ``"theta"`` is
  asked for). At rest (Ω = 0) in the inertial coordinates of the hub centre. About a free spin
  (Ω ≠ 0) those coordinates make the rows depend on θ (time-periodic), so the hub centre is taken in
  the rotating frame, r_b = R(θ) ξ with θ = Ω t + φ: the free structure is invariant under rotations,
  so its equations in (ξ, φ, deformation) are autonomous (φ cyclic). The relative equilibrium — the
  structure spinning about its centre of mass, ξ* the hub centre's offset from it, each appendage at
  its stretch and, off its axis, its static bending — is found by Newton, and the equations are
  linearised about it by central differences of the generated right-hand side
  (:func:`_linearize_free_spin`; states ξ, deformation, their rates and φ̇; tested against the
  free-free member description spinning freely, tests/test_hub_linear.py).

Inputs (free hub): ``"torque"`` (a torque on the hub [N m]). Outputs: ``("tip", k)`` (the transverse
tip deflection of appendage k [m] in its mount frame; ``"tip"`` alone is appendage 0), ``"theta"``,
``"theta_dot"`` (free hub), and the modal coordinates by name (``"eta1_2"``: appendage 2's first
bending mode; with one appendage ``"eta1"``) with ``_dot`` for their rates.
"""

from __future__ import annotations

import numpy as np

from flexbeam.errors import OptionError, SolverError

__all__ = ["linearize_hub", "hub_equilibrium"]


def stretch_at_spin(model, nu, nud, ia, singular: str) -> None:
    """Set the axial dofs ``ia`` of ``nu`` (in place) to the centrifugal stretch of the spin in ``nud``:
    Newton on their rows of the generated equations with the generated Jacobian (the rows are linear
    in q, so one step solves them). ``singular``: the message when their stiffness is singular (an
    axial frequency at the spin rate). Serves the free beam (flexbeam.tools.linear) and the hub."""
    n = model.n
    for _ in range(4):
        _, f = model.rhs(nu, nud)
        Jp, _ = model.residual_jacobians(nu, nud, np.zeros(n))
        K = Jp[np.ix_(ia, ia)]
        if np.linalg.cond(K) > 1e12:
            raise OptionError(singular)
        dq = np.linalg.solve(K, f[ia])
        nu[ia] += dq
        if np.abs(dq).max() <= 1e-14 * max(1.0, np.abs(nu[ia]).max()):
            break


def hub_equilibrium(mdl, spin_rate: float):
    """(ν0, ν̇0) of the steady spin at θ̇ = Ω: η = 0, every appendage's axial dofs at their stretch."""
    n = mdl.n
    nu, nud = np.zeros(n), np.zeros(n)
    nud[2] = spin_rate
    na = mdl.n_axial
    if na:
        ia = np.concatenate([mdl.index[k][3:3 + na] for k in range(len(mdl.appendages))])
        stretch_at_spin(mdl, nu, nud, ia, f"spin_rate = {spin_rate:g} rad/s: the appendages' axial stiffness is "
                        "singular there (an axial frequency equals the spin rate): choose another rate")
    return nu, nud


def linearize_hub(mdl, spin_rate: float, inputs, outputs, prescribed: bool = True) -> tuple:
    """The fields (A, B, C, D, states, inputs, outputs, spin rate, model, ν0, ν̇0) of the
    flexbeam.tools.linear.LinearModel of the hub model ``mdl`` about its steady spin (module docstring)."""
    w = float(spin_rate)
    if not prescribed and w != 0.0:
        return _linearize_free_spin(mdl, w, inputs, outputs)
    n = mdl.n
    names = mdl.coordinate_names()
    nu0, nud0 = hub_equilibrium(mdl, w)
    d = np.arange(3, n)
    M, f = mdl.rhs(nu0, nud0)
    nudd0 = np.zeros(n)
    if prescribed:
        nudd0[d] = np.linalg.solve(M[np.ix_(d, d)], f[d])
    else:
        nudd0 = np.linalg.solve(M, f)
    scale = max(1.0, w * w)
    if np.abs(nudd0).max() > 1e-8 * scale:
        raise SolverError(f"hub model {mdl.name} at spin_rate = {w:g} rad/s: the straight spin is not a relative "
                          f"equilibrium of the generated equations (residual acceleration {np.abs(nudd0).max():.3g})")
    Jp, Jv = mdl.residual_jacobians(nu0, nud0, nudd0)
    r = d if prescribed else np.arange(n)  # rows and velocity states
    if not prescribed:
        sc = max(1.0, np.abs(Jp).max())
        if np.abs(Jp[:, :3]).max() > 1e-9 * sc:
            raise SolverError("the free hub's rows depend on x_b, y_b or θ at rest: the cyclic reduction does not apply")
    Mr = M[np.ix_(r, r)]
    Kp = np.linalg.solve(Mr, Jp[np.ix_(r, d)])
    Kv = np.linalg.solve(Mr, Jv[np.ix_(r, r)])

    ins = [] if inputs is None else ([inputs] if isinstance(inputs, str) else list(inputs))
    G = []
    for spec in ins:
        if spec != "torque" or prescribed:
            raise OptionError(f"input {spec!r} on a hub model: the input is 'torque' on a free hub (prescribed=False); "
                              "a prescribed hub's motion is given, and point loads on appendages are not linearised yet")
        g = np.zeros(n)
        g[2] = 1.0
        G.append(g)
    outs = [] if outputs is None else ([outputs] if isinstance(outputs, str) else list(outputs))
    with_theta = "theta" in outs
    if with_theta and prescribed:
        raise OptionError("output 'theta' on a prescribed hub: its angle is given, not a state")
    npos = len(d) + (1 if with_theta else 0)
    o = 1 if with_theta else 0
    nx = npos + len(r)
    A = np.zeros((nx, nx))
    if with_theta:
        A[0, npos + 2] = 1.0
    vel_of = {int(i): npos + k for k, i in enumerate(r)}
    for k, i in enumerate(d):
        A[o + k, vel_of[int(i)]] = 1.0
    A[npos:, o:npos] = -Kp
    A[npos:, npos:] = -Kv
    B = np.zeros((nx, len(G)))
    if G:
        B[npos:] = np.linalg.solve(Mr, np.array(G).T[r])
    states = (["theta"] if with_theta else []) + [names[i] for i in d] + [names[i] + "_dot" for i in r]
    pos_col = {int(i): o + k for k, i in enumerate(d)}
    if with_theta:
        pos_col[2] = 0
    C, out_names = _output_matrix(mdl, outs, nx, pos_col, vel_of if not prescribed else
                                  {i: c for i, c in vel_of.items() if i >= 3})
    D = np.zeros((len(outs), len(G)))
    return A, B, C, D, tuple(states), tuple(ins), tuple(out_names), w, mdl, nu0, nud0


# --------------------------------------------------------------------------------------------
# a free hub about a spin: the hub centre in the rotating frame
# --------------------------------------------------------------------------------------------
_J = np.array([[0.0, -1.0], [1.0, 0.0]])


def _rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _rotating_field(mdl, w, z, tau=0.0):
    """ż of the free hub in rotating coordinates z = (ξ (2), φ, d, ξ̇ (2), φ̇, ḋ), θ = Ω t + φ evaluated
    at t = 0 (the equations do not depend on t: rotational invariance), a hub torque ``tau``."""
    n = mdl.n
    nd = n - 3
    xi, phi, d = z[0:2], z[2], z[3:n]
    xid, phid, dd = z[n:n + 2], z[n + 2], z[n + 3:]
    th, thd = phi, w + phid
    R = _rot(th)
    nu = np.concatenate([R @ xi, [th], d])
    nud = np.concatenate([R @ (xid + thd * (_J @ xi)), [thd], dd])
    M, f = mdl.rhs(nu, nud)
    f = f.copy()
    f[2] += tau
    a = np.linalg.solve(M, f)
    thdd = a[2]
    xidd = R.T @ a[:2] - 2.0 * thd * (_J @ xid) - thdd * (_J @ xi) + thd * thd * xi
    out = np.empty(2 * n)
    out[:n] = z[n:]
    out[n:n + 2] = xidd
    out[n + 2] = thdd
    out[n + 3:] = a[3:3 + nd]
    return out


def free_spin_equilibrium(mdl, spin_rate: float):
    """The relative equilibrium of a free hub spinning at Ω: z* = (ξ*, 0, d*, 0, 0, 0) with ξ̈ = 0 and
    d̈ = 0 (Newton with a finite-difference Jacobian, from the prescribed spin's stretch and the rigid
    centre of mass); returns (z*, residual)."""
    n = mdl.n
    w = float(spin_rate)
    nu0, _ = hub_equilibrium(mdl, w)  # the stretch about the hub centre: the start
    z = np.zeros(2 * n)
    z[3:n] = nu0[3:]
    # the rigid centre of mass of the structure, from the mass matrix's translation-rotation block
    M0, _ = mdl.rhs(np.zeros(n), np.zeros(n))
    mt = M0[0, 0]
    # M[0:2, 2] = m_t J r_c at θ = 0 (r_c the centre of mass in the hub frame): the hub centre sits at −r_c
    z[0:2] = np.array([-M0[1, 2], M0[0, 2]]) / mt
    unknown = np.r_[0:2, 3:n]
    rows = np.r_[n:n + 2, n + 3:2 * n]
    scale = max(1.0, w * w)
    for _ in range(30):
        g = _rotating_field(mdl, w, z)[rows]
        if np.abs(g).max() <= 1e-12 * scale * max(1.0, np.abs(z).max()):
            break
        Jm = np.empty((len(rows), len(unknown)))
        for j, k in enumerate(unknown):
            h = 1e-7 * max(1.0, abs(z[k]))
            zp, zm = z.copy(), z.copy()
            zp[k] += h
            zm[k] -= h
            Jm[:, j] = (_rotating_field(mdl, w, zp)[rows] - _rotating_field(mdl, w, zm)[rows]) / (2 * h)
        try:
            dz = np.linalg.solve(Jm, g)
        except np.linalg.LinAlgError:
            raise SolverError(f"free hub at spin_rate = {w:g} rad/s: the relative equilibrium's Jacobian is singular "
                              "(a deformation frequency at a multiple of the spin rate): choose another rate") from None
        z[unknown] -= dz
    res = _rotating_field(mdl, w, z)
    return z, float(np.abs(res[n:]).max())


def _linearize_free_spin(mdl, w, inputs, outputs) -> tuple:
    """LinearModel fields of a free hub about its free spin at Ω (module docstring): states ξ (2), the
    deformation d, their rates, φ̇ (and φ with the output 'theta'); input 'torque'."""
    n = mdl.n
    names = mdl.coordinate_names()
    z0, res = free_spin_equilibrium(mdl, w)
    if res > 1e-8 * max(1.0, w * w):
        raise SolverError(f"free hub at spin_rate = {w:g} rad/s: no relative equilibrium found (residual "
                          f"acceleration {res:.3g}): the structure may not have a steady free spin there")
    outs = [] if outputs is None else ([outputs] if isinstance(outputs, str) else list(outputs))
    with_theta = "theta" in outs
    keep = [0, 1] + ([2] if with_theta else []) + list(range(3, n)) + list(range(n, 2 * n))
    Af = np.empty((2 * n, len(keep)))
    for j, k in enumerate(keep):
        h = 1e-6 * max(1.0, abs(z0[k]))
        zp, zm = z0.copy(), z0.copy()
        zp[k] += h
        zm[k] -= h
        Af[:, j] = (_rotating_field(mdl, w, zp) - _rotating_field(mdl, w, zm)) / (2 * h)
    A = Af[keep]
    ins = [] if inputs is None else ([inputs] if isinstance(inputs, str) else list(inputs))
    cols = []
    for spec in ins:
        if spec != "torque":
            raise OptionError(f"input {spec!r} on a free hub: the input is 'torque' on the hub (point loads on "
                              "appendages are not linearised yet)")
        h = 1e-3
        cols.append((_rotating_field(mdl, w, z0, h) - _rotating_field(mdl, w, z0, -h))[keep] / (2 * h))
    B = np.array(cols).T if cols else np.zeros((len(keep), 0))
    sname = {0: "xi_x", 1: "xi_y", 2: "phi"}
    state_names = [sname.get(k, names[k] if k < n else None) for k in keep[:len(keep) - n]]
    state_names += ["xi_x_dot", "xi_y_dot", "theta_dot"] + [nm + "_dot" for nm in names[3:]]
    pos = {k: j for j, k in enumerate(keep)}
    pos_col = ({2: pos[2]} if 2 in pos else {}) | {i: pos[i] for i in range(3, n)}
    C, out_names = _output_matrix(mdl, outs, len(keep), pos_col, {i: pos[n + i] for i in range(2, n)})
    D = np.zeros((len(outs), len(ins)))
    R = _rot(0.0)
    nu0 = np.concatenate([R @ z0[0:2], [0.0], z0[3:n]])
    nud0 = np.concatenate([w * (_J @ z0[0:2]), [w], np.zeros(n - 3)])
    return A, B, C, D, tuple(state_names), tuple(ins), tuple(out_names), w, mdl, nu0, nud0


def _output_matrix(mdl, outs, nx: int, pos_col: dict, vel_col: dict) -> tuple:
    """(C, names) of the outputs ``outs`` of a hub model's linearisation: ``pos_col`` / ``vel_col`` map a
    coordinate index of ν to the column of its position / rate state (absent: not a state): ('tip', k)
    (appendage k's transverse tip deflection, from the tip matrix), 'theta', 'theta_dot', and the
    deformation coordinates by name, with '_dot' for their rates."""
    names = mdl.coordinate_names()
    T = mdl.tip_matrix()
    C = np.zeros((len(outs), nx))
    out_names = []
    for row, spec in enumerate(outs):
        if spec == "tip" or (isinstance(spec, tuple) and len(spec) == 2 and spec[0] == "tip"):
            k = 0 if spec == "tip" else spec[1]
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < len(mdl.appendages):
                raise OptionError(f"output {spec!r}: the hub has appendages 0 to {len(mdl.appendages) - 1}")
            for i in range(3, mdl.n):
                C[row, pos_col[i]] = T[k, i]
            out_names.append(f"tip@{int(k)}")
        elif spec == "theta" and 2 in pos_col:
            C[row, pos_col[2]] = 1.0
            out_names.append("theta")
        elif spec == "theta_dot" and 2 in vel_col:
            C[row, vel_col[2]] = 1.0
            out_names.append("theta_dot")
        elif isinstance(spec, str) and spec in names[3:]:
            C[row, pos_col[names.index(spec)]] = 1.0
            out_names.append(spec)
        elif isinstance(spec, str) and spec.endswith("_dot") and spec[:-4] in names[3:]:
            C[row, vel_col[names.index(spec[:-4])]] = 1.0
            out_names.append(spec)
        else:
            raise OptionError(f"unknown output {spec!r} on a hub model: outputs are ('tip', k), 'theta' and 'theta_dot' "
                              f"(free hub), and the coordinates {', '.join(names[3:])} (with '_dot' for rates)")
    if len(set(out_names)) != len(out_names):
        raise OptionError(f"an output is given twice: {out_names}")
    return C, out_names
