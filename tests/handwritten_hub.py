"""Hand-written NumPy reference for a beam clamped to a rigid hub (issue 13), independent of derive/.

Derived by hand from the kinematics r = r0 + A(θ) p, p = (x + w1 + w_c, w2) in the hub frame
(x ∈ [r, r + L], w_c = −½ηᵀC(x)η with C from the root), as the free beam's equations
(tests/handwritten.py, SPEC §2) PLUS the terms the centroid constraint removes there. With the
moments of the mass

    P = ∫γ p dV = (S0 + Spsi q − ½ ηᵀ Cmean η,  Sphi η),     S = [[0, −1], [1, 0]],

the acceleration a = r̈0 + A(p̈ + 2θ̇ S ṗ + θ̈ S p − θ̇² p) gives

    rows x, y:  (Mb + Mh) r̈0 + A (P̈ + 2θ̇ S Ṗ + θ̈ S P − θ̇² P)
    row θ:      the free beam's row + Jh θ̈ + (S P)ᵀ Aᵀ r̈0
    row q:      the free beam's row + Spsiᵀ (Aᵀ r̈0)_x
    row η:      the free beam's row + Sphiᵀ (Aᵀ r̈0)_y − Cmean η (Aᵀ r̈0)_x
    T:          the free beam's T + ½ Mh |ṙ0|² + ½ Jh θ̇² + ṙ0ᵀ A (Ṗ + θ̇ S P)

Effects (SPEC §4, same rule): S0 and the hub are rigid-body terms of every model; a deformation
part of P carries 'axial' (Spsi q) or 'foreshortening' (Cmean), and its factor carries the motion's
tag — P̈ and θ̈ S P and r̈0·(…): 'inertial', 2θ̇ S Ṗ: 'coriolis', θ̇² P: 'centrifugal'.
Only NumPy is imported.
"""

import numpy as np

import handwritten as hw

S = np.array([[0.0, -1.0], [1.0, 0.0]])


def _parts(q, eta, I, eff, extra):
    """Deformation parts of P (2-vectors) that the effect set keeps, each with its tags ⊆ eff ∪ extra."""
    keep = lambda tags: set(tags) <= (eff | extra)  # noqa: E731
    parts = []
    if keep({"axial"}) and q.size:
        parts.append(((I.Spsi @ q, 0.0), {"axial"}))
    if keep({"foreshortening"}):
        parts.append(((-0.5 * eta @ I.Cmean @ eta, 0.0), {"foreshortening"}))
    parts.append(((0.0, I.Sphi @ eta), set()))
    return parts


def _P(q, eta, I, eff, motion):
    """P with S0 and the deformation parts whose tags plus `motion` are in eff."""
    out = np.zeros(2)
    for v, tags in _parts(q, eta, I, eff, set()):
        if tags | {motion} <= eff:
            out += np.asarray(v)
    return out


def mass_matrix(nu, I, effects):
    eff = hw._effect_set(effects)
    na, nb = hw._sizes(I, eff)
    _, _, th, q, eta = hw._split(nu, na, nb)
    M = hw.mass_matrix(nu, I, eff)
    A = hw._rotation(th)
    iq, ie = slice(3, 3 + na), slice(3 + na, 3 + na + nb)
    M[0, 0] += I.Mh
    M[1, 1] += I.Mh
    M[2, 2] += I.Jh
    P = np.array([I.S0, 0.0]) + _P(q, eta, I, eff, "inertial")
    col = A @ S @ P  # ∂(rows x, y)/∂θ̈
    M[0:2, 2] += col
    M[2, 0:2] += col
    if {"axial", "inertial"} <= eff:
        M[0:2, iq] += np.outer(A[:, 0], I.Spsi)
        M[iq, 0:2] += np.outer(I.Spsi, A[:, 0])
    if "inertial" in eff:
        M[0:2, ie] += np.outer(A[:, 1], I.Sphi)
        M[ie, 0:2] += np.outer(I.Sphi, A[:, 1])
    if {"foreshortening", "inertial"} <= eff:
        c = -(I.Cmean @ eta)
        M[0:2, ie] += np.outer(A[:, 0], c)
        M[ie, 0:2] += np.outer(c, A[:, 0])
    return M


def rhs_f(nu, nud, I, effects):
    """f of M ν̈ = f (no loads): the free beam's Q − Kν plus −A(P̈|rest + 2θ̇SṖ − θ̇²P) in rows x, y."""
    eff = hw._effect_set(effects)
    na, nb = hw._sizes(I, eff)
    _, _, th, q, eta = hw._split(nu, na, nb)
    _, _, thd, qd, etad = hw._split(nud, na, nb)
    f = hw.forces(nu, nud, I, eff) - hw.stiffness(nud, I, eff) @ np.asarray(nu, float)
    A = hw._rotation(th)
    acc = np.zeros(2)
    if {"foreshortening", "inertial"} <= eff:
        acc[0] += -(etad @ I.Cmean @ etad)  # P̈ without the accelerations
    Pd = np.zeros(2)  # Ṗ, the parts kept with 'coriolis'
    if {"axial", "coriolis"} <= eff:
        Pd[0] += I.Spsi @ qd
    if {"foreshortening", "coriolis"} <= eff:
        Pd[0] += -(eta @ I.Cmean @ etad)
    if "coriolis" in eff:
        Pd[1] += I.Sphi @ etad
    Pc = np.array([I.S0, 0.0]) + _P(q, eta, I, eff, "centrifugal")
    f[0:2] -= A @ (acc + 2.0 * thd * (S @ Pd) - thd * thd * Pc)
    return f


def energy(nu, nud, I, effects):
    """T + U, T = the free beam's + ½Mh|ṙ0|² + ½Jhθ̇² + ṙ0ᵀA(Ṗ + θ̇ S P) (deformation parts 'inertial')."""
    eff = hw._effect_set(effects)
    na, nb = hw._sizes(I, eff)
    _, _, th, q, eta = hw._split(nu, na, nb)
    xd, yd, thd, qd, etad = hw._split(nud, na, nb)
    E = hw.energy(nu, nud, I, eff)
    # hw.energy uses ½ν̇ᵀMν̇ with the free M: add the hub's own and the coupling of ṙ0 with P
    E += 0.5 * I.Mh * (xd * xd + yd * yd) + 0.5 * I.Jh * thd * thd
    A = hw._rotation(th)
    v0 = np.array([xd, yd])
    Pd = np.zeros(2)
    if {"axial", "inertial"} <= eff:
        Pd[0] += I.Spsi @ qd
    if {"foreshortening", "inertial"} <= eff:
        Pd[0] += -(eta @ I.Cmean @ etad)
    if "inertial" in eff:
        Pd[1] += I.Sphi @ etad
    P = np.array([I.S0, 0.0]) + _P(q, eta, I, eff, "inertial")
    E += v0 @ A @ (Pd + thd * (S @ P))
    return E
