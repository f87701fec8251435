"""Baseline (b): a straightforward hand-written NumPy implementation of (25)–(26).

Written as a typical user would after reading the paper (and SPEC §2, §5): the modes of (20)–(21)
in the printed form, the modal integrals by Gauss–Legendre quadrature, and a right-hand side that
builds M, K and Q with NumPy at every call, adds the scene's point loads evaluated in Python
(the scene's own load profiles), solves for ν̈ and is integrated with ``scipy.integrate.solve_ivp``
(DOP853, one call over the whole horizon, output at the scene's sampling times).

Nothing of flexbeam's generated code is used: only the scene description (loads as Python
callables, initial state) and the beam data.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


class HandwrittenBeam:
    """Modal model with the flags of SPEC §4 (axial dofs and foreshortening optional)."""

    def __init__(self, beam, n_bending, n_axial=0, foreshortening=False, n_quad=400):
        self.L, self.Mb = beam.length, beam.mass
        self.gamma = beam.mass / (beam.length * beam.area)
        self.EI, self.EA = beam.youngs_modulus * beam.inertia, beam.youngs_modulus * beam.area
        self.gI, self.gF = self.gamma * beam.inertia, self.gamma * beam.area
        self.nb, self.na = n_bending, n_axial
        self.fs = foreshortening
        self.n = 3 + n_axial + n_bending
        L = self.L
        # roots of cos(b) cosh(b) = 1
        self.beta = np.array([brentq(lambda b: math.cos(b) * math.cosh(b) - 1.0, (i + 0.5) * math.pi - 0.5,
                                     (i + 0.5) * math.pi + 0.5) for i in range(1, n_bending + 1)])
        self.lam = -(np.cosh(self.beta) - np.cos(self.beta)) / (np.sinh(self.beta) - np.sin(self.beta))
        xg, wg = np.polynomial.legendre.leggauss(n_quad)
        x = 0.5 * L * xg
        w = 0.5 * L * wg
        phi, dphi, ddphi = self._bending(x, raw=True)
        self.scale = 1.0 / np.sqrt(self.gF * (w @ (phi ** 2)))  # mass normalisation
        phi, dphi, ddphi = self._bending(x)
        psi, dpsi = self._axial(x)
        g = self.gF
        self.J0 = g * w @ x ** 2
        self.Mphiphi = g * (phi.T * w) @ phi
        self.Rphiphi = self.gI * (dphi.T * w) @ dphi
        self.Kphi = self.EI * (ddphi.T * w) @ ddphi
        self.Sxphi = g * (w * x) @ phi
        self.Mpsipsi = g * (psi.T * w) @ psi
        self.Kpsi = self.EA * (dpsi.T * w) @ dpsi
        self.Sxpsi = g * (w * x) @ psi
        self.Mpsiphi = g * (psi.T * w) @ phi
        # G = int gamma x C(x) dV = int T(x) phi'^T phi' dx with the tension profile T = gF (L^2/4 - x^2)/2
        T = 0.5 * g * (L ** 2 / 4 - x ** 2)
        self.G = (dphi.T * (w * T)) @ dphi

    def _bending(self, x, raw=False):
        k = self.beta / self.L
        xb = (np.asarray(x, float) + 0.5 * self.L)[:, None] * k
        lam = self.lam
        phi = 0.5 * (np.cosh(xb) + np.cos(xb)) + 0.5 * lam * (np.sinh(xb) + np.sin(xb))
        dphi = k * (0.5 * (np.sinh(xb) - np.sin(xb)) + 0.5 * lam * (np.cosh(xb) + np.cos(xb)))
        ddphi = k ** 2 * (0.5 * (np.cosh(xb) - np.cos(xb)) + 0.5 * lam * (np.sinh(xb) - np.sin(xb)))
        if raw:
            return phi, dphi, ddphi
        return phi * self.scale, dphi * self.scale, ddphi * self.scale

    def _axial(self, x):
        i = np.arange(1, self.na + 1)
        a = math.sqrt(2.0 / self.Mb)
        xb = (np.asarray(x, float) + 0.5 * self.L)[:, None] * (i * math.pi / self.L)
        return a * np.cos(xb), -a * (i * math.pi / self.L) * np.sin(xb)

    def C(self, xj):
        """C(x) = int_{-L/2}^{x} phi'^T phi' dxi by Gauss quadrature."""
        xg, wg = np.polynomial.legendre.leggauss(200)
        a = -0.5 * self.L
        s = a + 0.5 * (xj - a) * (xg + 1)
        _, d, _ = self._bending(s)
        return (d.T * (0.5 * (xj - a) * wg)) @ d

    # -- equations (25)-(26), built at every call ------------------------------------------------
    def prepare_points(self, xs):
        xs = np.asarray(xs, float)
        phi, _, _ = self._bending(xs)
        psi, _ = self._axial(xs)
        Cs = [self.C(x) for x in xs] if self.fs else [np.zeros((self.nb, self.nb)) for _ in xs]
        return xs, phi, psi, Cs

    def rhs(self, t, y, forces, pts):
        n, na = self.n, self.na
        nu, nud = y[:n], y[n:]
        th, thd = nu[2], nud[2]
        q, eta = nu[3:3 + na], nu[3 + na:]
        qd, etad = nud[3:3 + na], nud[3 + na:]
        Mee = self.Mphiphi + self.Rphiphi
        M = np.zeros((n, n))
        M[0, 0] = M[1, 1] = self.Mb
        m33 = self.J0 + eta @ Mee @ eta
        if na:
            m33 += 2 * self.Sxpsi @ q + q @ self.Mpsipsi @ q
        if self.fs:
            m33 -= eta @ self.G @ eta
        M[2, 2] = m33
        m35 = self.Sxphi + (q @ self.Mpsiphi if na else 0.0)
        M[2, 3 + na:] = m35
        M[3 + na:, 2] = m35
        M[3 + na:, 3 + na:] = Mee
        K = np.zeros((n, n))
        K55 = self.Kphi - thd ** 2 * Mee
        if self.fs:
            K55 = K55 + thd ** 2 * self.G
        K[3 + na:, 3 + na:] = K55
        Q = np.zeros(n)
        Qth = eta @ Mee @ etad
        if na:
            m34 = -eta @ self.Mpsiphi.T
            M[2, 3:3 + na] = m34
            M[3:3 + na, 2] = m34
            M[3:3 + na, 3:3 + na] = self.Mpsipsi
            K[3:3 + na, 3:3 + na] = self.Kpsi - thd ** 2 * self.Mpsipsi
            Qth += self.Sxpsi @ qd + q @ self.Mpsipsi @ qd
            Q[3:3 + na] = thd ** 2 * self.Sxpsi + 2 * thd * self.Mpsiphi @ etad
            Q[3 + na:] = -2 * thd * self.Mpsiphi.T @ qd
        if self.fs:
            Qth -= eta @ self.G @ etad
        Q[2] = -2 * thd * Qth
        # point loads (inertial components), SPEC §5
        xs, phiP, psiP, Cs = pts
        c, s = math.cos(th), math.sin(th)
        for j, f in enumerate(forces):
            fx, fy = f.fx(t), f.fy(t)
            if f.frame == "body":
                bx, by = fx, fy
                fx, fy = c * bx - s * by, s * bx + c * by
            else:
                bx, by = c * fx + s * fy, -s * fx + c * fy
            Q[0] += fx
            Q[1] += fy
            u2 = phiP[j] @ eta
            u1 = psiP[j] @ q if na else 0.0
            if self.fs:
                u1 -= 0.5 * eta @ Cs[j] @ eta
            Q[2] += (xs[j] + u1) * by - u2 * bx
            if na:
                Q[3:3 + na] += psiP[j] * bx
            Q[3 + na:] += phiP[j] * by
            if self.fs:
                Q[3 + na:] -= (Cs[j] @ eta) * bx
        nudd = np.linalg.solve(M, Q - K @ nu)
        return np.concatenate([nud, nudd])

    def end_points(self, Y, pts):
        n, na = self.n, self.na
        xs, phiP, psiP, Cs = pts
        out = []
        for j in range(len(xs)):
            eta = Y[:, 3 + na:n]
            u2 = eta @ phiP[j]
            u1 = Y[:, 3:3 + na] @ psiP[j] if na else 0.0
            if self.fs:
                u1 = u1 - 0.5 * np.einsum("ki,ij,kj->k", eta, Cs[j], eta)
            c, s = np.cos(Y[:, 2]), np.sin(Y[:, 2])
            u = xs[j] + u1
            out.append(np.stack([Y[:, 0] + c * u - s * u2, Y[:, 1] + s * u + c * u2], axis=1))
        return out


def simulate_handwritten(scene, n_bending=4, n_axial=0, foreshortening=False, rtol=1e-8):
    """Integrate the hand-written model on a scene with solve_ivp(DOP853). Returns a dict with
    t, l, r (end trajectories), cpu_s (solve_ivp only), nfev, status, setup_s."""
    c0 = time.process_time()
    hb = HandwrittenBeam(scene.beam, n_bending, n_axial, foreshortening)
    forces = list(scene.point_forces)
    if scene.generalized:
        raise ValueError("the hand-written baseline handles point forces only")
    pts = hb.prepare_points([f.x for f in forces]) if forces else hb.prepare_points([])
    ic = scene.initial
    n = hb.n
    y0 = np.zeros(2 * n)
    y0[:3] = ic.x, ic.y, ic.theta
    y0[n:n + 3] = ic.vx, ic.vy, ic.omega
    tip, _, _ = hb._bending(np.array([0.5 * hb.L]))
    for mode, d in ic.bending:
        y0[3 + n_axial + mode - 1] = d / tip[0, mode - 1]
    setup = time.process_time() - c0
    ts = np.asarray(scene.output_times(), float)
    c0 = time.process_time()
    sol = solve_ivp(hb.rhs, (0.0, float(ts[-1])), y0, method="DOP853", rtol=rtol, atol=rtol, t_eval=ts,
                    args=(forces, pts))
    cpu = time.process_time() - c0
    Y = sol.y.T
    endp = hb.end_points(Y, hb.prepare_points([-0.5 * hb.L, 0.5 * hb.L]))
    return {"t": sol.t, "l": endp[0], "r": endp[1], "cpu_s": cpu, "nfev": int(sol.nfev),
            "status": "success" if sol.status == 0 else f"failed: {sol.message}", "setup_s": setup, "model": hb}
