"""Hand-written NumPy reference for the corrected equations (25)-(26) of SPEC §2.

This module is deliberately independent of the symbolic derivation: every term
below is typed in straight from SPEC §2 (equations of motion) and SPEC §5 (point
loads), so that tests can compare the generated code against it.

Conventions (docs/ARCHITECTURE.md):

    nu  = (x_b, y_b, theta, q_1..q_na, eta_1..eta_nb),   n = 3 + na + nb
    M(nu) nudd + K(theta_dot) nu = Q(nu, nud) + Q_ext

Effect rule: a term is included iff ALL the effects it is tagged with are in the
effect set.  The tags are written in the comment at the end of each line.  Terms
without a tag (M_b, J0, Mphiphi in M55, Kphi in K55) belong to every model.

Matrices are used exactly as printed, never assuming symmetry; the only
transposes are those of the SPEC itself: Mphipsi = Mpsiphi^T, m43 = m34^T,
m53 = m35^T.  Quadratic forms are evaluated in the printed order, e.g.
eta^T G etad (eta on the left, etad on the right), C_j eta (not C_j^T eta).

Only NumPy is imported.
"""

import numpy as np

EFFECTS = ("axial", "inertial", "centrifugal", "coriolis", "foreshortening", "rotary", "relief")

PRESETS = {
    "Un": {"axial", "rotary"},
    "Z": {"axial", "inertial", "centrifugal", "coriolis", "rotary"},
    "Sz": {"inertial", "centrifugal", "coriolis", "rotary"},
    "F": set(EFFECTS) - {"relief"},
    "FR": set(EFFECTS),
}


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------

def _effect_set(effects):
    """Normalise `effects` (iterable of names, or a preset name) to a frozenset."""
    if isinstance(effects, str):
        if effects not in PRESETS:
            raise ValueError(f"unknown preset {effects!r}; use one of {sorted(PRESETS)}")
        effects = PRESETS[effects]
    eff = frozenset(effects)
    unknown = eff - set(EFFECTS)
    if unknown:
        raise ValueError(f"unknown effects {sorted(unknown)}; known: {EFFECTS}")
    if "relief" in eff and "foreshortening" not in eff:
        raise ValueError("'relief' (the mean of w_c) needs 'foreshortening'")
    return eff


def _cbar(Cbar, eff, nb):
    """C̄ = (1/M_b) ∫γ C dV (nb, nb), needed with 'relief' only (issue 22)."""
    if "relief" not in eff:
        return None
    if Cbar is None:
        raise ValueError("effect 'relief' needs Cbar = (1/M_b) int(gamma C dV), shape (nb, nb)")
    return np.asarray(Cbar, dtype=float).reshape(nb, nb)


def _check_axial(eff, na):
    """Without 'axial' there are no q dofs: the caller must pass na = 0."""
    if "axial" not in eff and na > 0:
        raise ValueError(f"effect 'axial' is absent but na = {na} > 0; pass na = 0")


def _sizes(I, eff):
    na = I.Mpsipsi.shape[0]
    nb = I.Mphiphi.shape[0]
    _check_axial(eff, na)
    return na, nb


def _split(v, na, nb):
    """Split a generalized vector into (x_b, y_b, theta, q, eta)."""
    v = np.asarray(v, dtype=float)
    if v.shape != (3 + na + nb,):
        raise ValueError(f"expected a vector of length {3 + na + nb}, got shape {v.shape}")
    return v[0], v[1], v[2], v[3:3 + na], v[3 + na:3 + na + nb]


def _rotation(theta):
    """A(theta) = [[cos, -sin], [sin, cos]] (body -> inertial)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


# ----------------------------------------------------------------------------
# M(nu), K(theta_dot), Q(nu, nud) of SPEC §2
# ----------------------------------------------------------------------------

def mass_matrix(nu, I, effects):
    """M(nu), shape (n, n)."""
    eff = _effect_set(effects)
    na, nb = _sizes(I, eff)
    _, _, _, q, eta = _split(nu, na, nb)
    n = 3 + na + nb
    th = 2                          # index of theta
    iq = slice(3, 3 + na)           # indices of q
    ie = slice(3 + na, n)           # indices of eta
    Mphipsi = I.Mpsiphi.T           # Mphipsi = Mpsiphi^T (SPEC §2)

    M = np.zeros((n, n))

    # m11 = m22 = M_b  (rigid-body translation, every model)
    M[0, 0] = I.Mb
    M[1, 1] = I.Mb

    # m33 = J0 + 2 Sxpsi q + q^T Mpsipsi q + eta^T (Mphiphi + Rphiphi) eta - eta^T G eta
    m33 = I.J0                                            # rigid body (every model)
    if {"axial", "inertial"} <= eff:
        m33 += 2.0 * (I.Sxpsi @ q)                        # axial, inertial
        m33 += q @ I.Mpsipsi @ q                          # axial, inertial
    if {"inertial"} <= eff:
        m33 += eta @ I.Mphiphi @ eta                      # inertial
    if {"inertial", "rotary"} <= eff:
        m33 += eta @ I.Rphiphi @ eta                      # inertial, rotary
    if {"inertial", "foreshortening"} <= eff:
        m33 -= eta @ I.G @ eta                            # inertial, foreshortening
    M[th, th] = m33

    # m34 = -eta^T Mphipsi  (row, length na);  m43 = m34^T
    m34 = np.zeros(na)
    if {"inertial", "axial"} <= eff:
        m34 -= eta @ Mphipsi                              # inertial, axial
    M[th, iq] = m34
    M[iq, th] = m34

    # m35 = Sxphi + q^T Mpsiphi  (row, length nb);  m53 = m35^T
    m35 = np.zeros(nb)
    if {"inertial"} <= eff:
        m35 += I.Sxphi                                    # inertial
    if {"inertial", "axial"} <= eff:
        m35 += q @ I.Mpsiphi                              # inertial, axial
    if {"inertial"} <= eff:
        m35 += _row(I, "Jphi", nb)                        # inertial: the lumped bodies' J_j phi'(x_j)
    M[th, ie] = m35
    M[ie, th] = m35

    # M44 = Mpsipsi
    if {"axial"} <= eff:
        M[iq, iq] = I.Mpsipsi                             # axial

    # M55 = Mphiphi + Rphiphi + Jphiphi
    M55 = np.array(I.Mphiphi, dtype=float)                # bending (every model)
    if {"rotary"} <= eff:
        M55 = M55 + I.Rphiphi                             # rotary
    J = getattr(I, "Jphiphi", None)
    if J is not None:
        M55 = M55 + np.asarray(J, dtype=float)            # the lumped bodies' rotary inertia (every model)
    M[ie, ie] = M55

    return M


def stiffness(nud, I, effects):
    """K(theta_dot), shape (n, n); only the K44 and K55 blocks are non-zero."""
    eff = _effect_set(effects)
    na, nb = _sizes(I, eff)
    _, _, thd, _, _ = _split(nud, na, nb)
    n = 3 + na + nb
    iq = slice(3, 3 + na)
    ie = slice(3 + na, n)
    thd2 = thd * thd

    K = np.zeros((n, n))

    # K44 = Kpsi - thd^2 Mpsipsi
    K44 = np.zeros((na, na))
    if {"axial"} <= eff:
        K44 = K44 + I.Kpsi                                # axial
    if {"axial", "centrifugal"} <= eff:
        K44 = K44 - thd2 * I.Mpsipsi                      # axial, centrifugal
    K[iq, iq] = K44

    # K55 = Kphi + thd^2 (G - Mphiphi - Rphiphi)
    K55 = np.array(I.Kphi, dtype=float)                   # bending stiffness (every model)
    if {"centrifugal", "foreshortening"} <= eff:
        K55 = K55 + thd2 * I.G                            # centrifugal, foreshortening (dynamic stiffening)
    if {"centrifugal"} <= eff:
        K55 = K55 - thd2 * I.Mphiphi                      # centrifugal (softening)
    if {"centrifugal", "rotary"} <= eff:
        K55 = K55 - thd2 * I.Rphiphi                      # centrifugal, rotary
    K[ie, ie] = K55

    return K


def forces(nu, nud, I, effects):
    """Q(nu, nud) with F_X = F_Y = F_theta = F_q = F_eta = 0, shape (n,)."""
    eff = _effect_set(effects)
    na, nb = _sizes(I, eff)
    _, _, _, q, eta = _split(nu, na, nb)
    _, _, thd, qd, etad = _split(nud, na, nb)
    n = 3 + na + nb
    iq = slice(3, 3 + na)
    ie = slice(3 + na, n)
    Mphipsi = I.Mpsiphi.T           # Mphipsi = Mpsiphi^T (SPEC §2)

    Q = np.zeros(n)

    # Qx = F_X = 0,  Qy = F_Y = 0

    # Qtheta = F_theta - 2 thd [Sxpsi qd + q^T Mpsipsi qd
    #                           + eta^T (Mphiphi + Rphiphi) etad - eta^T G etad]
    Qth = 0.0
    if {"coriolis", "axial"} <= eff:
        Qth -= 2.0 * thd * (I.Sxpsi @ qd)                 # coriolis, axial
        Qth -= 2.0 * thd * (q @ I.Mpsipsi @ qd)           # coriolis, axial
    if {"coriolis"} <= eff:
        Qth -= 2.0 * thd * (eta @ I.Mphiphi @ etad)       # coriolis
    if {"coriolis", "rotary"} <= eff:
        Qth -= 2.0 * thd * (eta @ I.Rphiphi @ etad)       # coriolis, rotary
    if {"coriolis", "foreshortening"} <= eff:
        Qth += 2.0 * thd * (eta @ I.G @ etad)             # coriolis, foreshortening
    Q[2] = Qth

    # Qq = F_q + thd^2 Sxpsi^T + 2 thd Mpsiphi etad
    Qq = np.zeros(na)
    if {"centrifugal", "axial"} <= eff:
        Qq = Qq + thd * thd * I.Sxpsi                     # centrifugal, axial
    if {"coriolis", "axial"} <= eff:
        Qq = Qq + 2.0 * thd * (I.Mpsiphi @ etad)          # coriolis, axial
    if {"axial"} <= eff:
        Qq = Qq - _damping(I, "Dpsi", na) @ qd            # structural damping (axial)
    Q[iq] = Qq

    # Qeta = F_eta - 2 thd Mphipsi qd - Dphi etad
    Qeta = np.zeros(nb)
    if {"coriolis", "axial"} <= eff:
        Qeta = Qeta - 2.0 * thd * (Mphipsi @ qd)          # coriolis, axial
    Qeta = Qeta - _damping(I, "Dphi", nb) @ etad          # structural damping (every model)
    Q[ie] = Qeta

    return Q


def _row(I, name, n):
    """A lumped-body integral (Jphi: the bodies' Σ J_j φ'(x_j)); zeros when the integrals have none."""
    v = getattr(I, name, None)
    return np.zeros(n) if v is None else np.asarray(v, dtype=float)


def _damping(I, name, n):
    """Damping matrix D (Kelvin–Voigt β K + modal ratios): the virtual work of the damping stress
    is −ν̇ᵀ D δν (issue 21); integrals without it are undamped."""
    D = getattr(I, name, None)
    return np.zeros((n, n)) if D is None else np.asarray(D, dtype=float)


def dissipation(nud, I, effects):
    """Power dissipated by the damping, qd.Dpsi.qd + etad.Dphi.etad [W]."""
    eff = _effect_set(effects)
    na, nb = _sizes(I, eff)
    _, _, _, qd, etad = _split(nud, na, nb)
    P = etad @ _damping(I, "Dphi", nb) @ etad
    if "axial" in eff:
        P += qd @ _damping(I, "Dpsi", na) @ qd
    return float(P)


def residual(nu, nud, nudd, I, effects):
    """M(nu) nudd + K(theta_dot) nu - Q(nu, nud)  (zero along a load-free solution)."""
    nu = np.asarray(nu, dtype=float)
    nudd = np.asarray(nudd, dtype=float)
    return (mass_matrix(nu, I, effects) @ nudd
            + stiffness(nud, I, effects) @ nu
            - forces(nu, nud, I, effects))


# ----------------------------------------------------------------------------
# conserved quantities (SPEC §2, "consistency facts")
# ----------------------------------------------------------------------------

def energy(nu, nud, I, effects):
    """1/2 nud^T M nud + 1/2 q^T Kpsi q + 1/2 eta^T Kphi eta."""
    eff = _effect_set(effects)
    na, nb = _sizes(I, eff)
    _, _, _, q, eta = _split(nu, na, nb)
    nud = np.asarray(nud, dtype=float)
    T = 0.5 * nud @ mass_matrix(nu, I, eff) @ nud         # kinetic energy
    V = 0.5 * eta @ I.Kphi @ eta                          # bending strain energy
    if {"axial"} <= eff:
        V += 0.5 * q @ I.Kpsi @ q                         # axial strain energy
    return T + V


def angular_momentum(nu, nud, I, effects):
    """Angular momentum about the centroid: row 3 of M(nu) times nud."""
    nud = np.asarray(nud, dtype=float)
    return mass_matrix(nu, I, effects)[2, :] @ nud


# ----------------------------------------------------------------------------
# point loads and point kinematics (SPEC §5)
# ----------------------------------------------------------------------------

def _point_data(nu, x_j, psi_j, phi_j, C_j, eff):
    x_j = np.asarray(x_j, dtype=float)
    psi_j = np.asarray(psi_j, dtype=float)
    phi_j = np.asarray(phi_j, dtype=float)
    C_j = np.asarray(C_j, dtype=float)
    n_pts = x_j.shape[0]
    na = psi_j.shape[1] if psi_j.ndim == 2 else 0
    nb = phi_j.shape[1] if phi_j.ndim == 2 else 0
    psi_j = psi_j.reshape(n_pts, na)
    phi_j = phi_j.reshape(n_pts, nb)
    C_j = C_j.reshape(n_pts, nb, nb)
    _check_axial(eff, na)
    xb, yb, theta, q, eta = _split(nu, na, nb)
    return x_j, psi_j, phi_j, C_j, na, nb, xb, yb, theta, q, eta


def _deflections(x_j, psi_j, phi_j, C_j, q, eta, eff, Cbar=None):
    """The model's own u1_j, u2_j at the material points (SPEC §1, §5).

    With 'relief' the frame sits at the deformed centroid: u1 carries w_c - mean(w_c), the mean
    over the beam's mass w̄_c = -1/2 eta^T Cbar eta, the same number at every point (issue 22).
    """
    u1 = np.zeros(x_j.shape[0])
    if {"axial"} <= eff:
        u1 = u1 + psi_j @ q                               # axial: w1 = psi q
    if {"foreshortening"} <= eff:
        u1 = u1 - 0.5 * np.einsum("i,jik,k->j", eta, C_j, eta)   # foreshortening: w_c = -1/2 eta^T C eta
    if {"foreshortening", "relief"} <= eff:
        u1 = u1 + 0.5 * (eta @ Cbar @ eta)                # foreshortening, relief: - w̄_c
    u2 = phi_j @ eta                                      # bending: w2 = phi eta
    return u1, u2


def load_projection(nu, x_j, psi_j, phi_j, C_j, b, effects, Cbar=None):
    """Generalized forces of point forces with BODY components b (np, 2), shape (n,).

    x_j (np,), psi_j (np, na), phi_j (np, nb), C_j (np, nb, nb); Cbar (nb, nb) with 'relief'.
    """
    eff = _effect_set(effects)
    x_j, psi_j, phi_j, C_j, na, nb, _, _, theta, q, eta = _point_data(
        nu, x_j, psi_j, phi_j, C_j, eff)
    Cbar = _cbar(Cbar, eff, nb)
    b = np.asarray(b, dtype=float).reshape(x_j.shape[0], 2)
    bx, by = b[:, 0], b[:, 1]
    n = 3 + na + nb

    # moment arm: deformed in models with inertial coupling, undeformed otherwise
    if {"inertial"} <= eff:
        u1, u2 = _deflections(x_j, psi_j, phi_j, C_j, q, eta, eff, Cbar)
    else:
        u1, u2 = np.zeros_like(x_j), np.zeros_like(x_j)

    Fv = np.zeros(n)

    # F_X, F_Y = sum A b  (inertial components of the forces)
    Fv[0:2] = _rotation(theta) @ b.sum(axis=0)

    # F_theta = sum [(x_j + u1_j) b_y - u2_j b_x]  (moment about the centroid)
    Fv[2] = np.sum((x_j + u1) * by - u2 * bx)

    # F_q = sum psi_j^T b_x
    if {"axial"} <= eff:
        Fv[3:3 + na] = psi_j.T @ bx                       # axial

    # F_eta = sum [phi_j^T b_y - (C_j eta) b_x]
    F_eta = phi_j.T @ by                                  # bending (every model)
    if {"foreshortening"} <= eff:
        F_eta = F_eta - np.einsum("jik,k,j->i", C_j, eta, bx)    # foreshortening
    if {"foreshortening", "relief"} <= eff:
        # d(-w̄_c)/d eta = +Cbar eta at every point, times the total axial load (virtual work b_x delta u1)
        F_eta = F_eta + (Cbar @ eta) * bx.sum()           # foreshortening, relief
    Fv[3 + na:n] = F_eta

    return Fv


def load_projection_moment(nu, dphi_j, m, effects):
    """Generalized forces of point moments m (np,) [N m] at stations with slopes dphi_j (np, nb).

    Virtual work m_j (delta theta + delta u2'(x_j)) = m_j (delta theta + phi'(x_j) delta eta):
    the moment turns the cross-section, whose angle is theta + u2' in every model (foreshortening
    changes u1 along the axis only, not the section's direction; no axial term).
    """
    eff = _effect_set(effects)
    dphi_j = np.asarray(dphi_j, dtype=float)
    m = np.asarray(m, dtype=float)
    nb = dphi_j.shape[1]
    na = (len(nu) - 3 - nb)
    _check_axial(eff, na)
    Fv = np.zeros(len(nu))
    Fv[2] = m.sum()                                       # F_theta = sum m_j (no arm)
    Fv[3 + na:] = dphi_j.T @ m                            # F_eta = sum phi'(x_j)^T m_j
    return Fv


def point_positions(nu, x_j, psi_j, phi_j, C_j, effects, Cbar=None):
    """Inertial positions r_j = r0 + A (x_j + u1_j, u2_j), shape (np, 2)."""
    eff = _effect_set(effects)
    x_j, psi_j, phi_j, C_j, _, nb, xb, yb, theta, q, eta = _point_data(
        nu, x_j, psi_j, phi_j, C_j, eff)
    u1, u2 = _deflections(x_j, psi_j, phi_j, C_j, q, eta, eff, _cbar(Cbar, eff, nb))
    rho = np.stack([x_j + u1, u2], axis=1)                # body-frame position rho0 + u
    return np.array([xb, yb]) + rho @ _rotation(theta).T


# ----------------------------------------------------------------------------
# self-check
# ----------------------------------------------------------------------------

if __name__ == "__main__":
    from types import SimpleNamespace

    rng = np.random.default_rng(12345)
    na, nb = 2, 3
    I = SimpleNamespace(
        L=200.0, Mb=6.0, J0=20.0,
        Sxpsi=rng.standard_normal(na), Sxphi=rng.standard_normal(nb),
        Mpsipsi=rng.standard_normal((na, na)), Mphiphi=rng.standard_normal((nb, nb)),
        Rphiphi=rng.standard_normal((nb, nb)), Mpsiphi=rng.standard_normal((na, nb)),
        G=rng.standard_normal((nb, nb)),
        Kpsi=rng.standard_normal((na, na)), Kphi=rng.standard_normal((nb, nb)),
    )
    n = 3 + na + nb
    nu, nud, nudd = rng.standard_normal((3, n))
    n_pts = 4
    x_j = rng.uniform(-100.0, 100.0, n_pts)
    psi_j = rng.standard_normal((n_pts, na))
    phi_j = rng.standard_normal((n_pts, nb))
    C_j = rng.standard_normal((n_pts, nb, nb))
    b = rng.standard_normal((n_pts, 2))

    for name, eff in PRESETS.items():
        if "axial" in eff:
            Ic, nuc, nudc, nuddc, psic = I, nu, nud, nudd, psi_j
        else:   # no q dofs: na = 0
            Ic = SimpleNamespace(**vars(I))
            Ic.Sxpsi, Ic.Mpsipsi, Ic.Kpsi = np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0))
            Ic.Mpsiphi = np.zeros((0, nb))
            keep = np.r_[0:3, 3 + na:n]
            nuc, nudc, nuddc, psic = nu[keep], nud[keep], nudd[keep], np.zeros((n_pts, 0))
        M = mass_matrix(nuc, Ic, eff)
        K = stiffness(nudc, Ic, eff)
        Q = forces(nuc, nudc, Ic, eff)
        R = residual(nuc, nudc, nuddc, Ic, eff)
        Fl = load_projection(nuc, x_j, psic, phi_j, C_j, b, eff)
        r = point_positions(nuc, x_j, psic, phi_j, C_j, eff)
        assert np.array_equal(M[2, :], M[:, 2]), "m43 = m34^T, m53 = m35^T"
        print(f"{name:2s}: M {M.shape}  K {K.shape}  Q {Q.shape}  residual {R.shape}  "
              f"load {Fl.shape}  points {r.shape}  "
              f"E = {energy(nuc, nudc, Ic, eff):+.4e}  "
              f"H = {angular_momentum(nuc, nudc, Ic, eff):+.4e}")

    try:
        mass_matrix(np.zeros(n), I, PRESETS["Sz"])
    except ValueError as exc:
        print("ok, Sz with na > 0 rejected:", exc)
