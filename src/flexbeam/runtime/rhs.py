"""Right-hand sides of a run: the scene's loads on a model, the initial state, the full, quasi-static,
reduced-axial and compiled right-hand sides with their Jacobians."""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate

from flexbeam.errors import OptionError, SolverError
from flexbeam.runtime.model import EFFECTS, Model, ModelWarning, load_model
from flexbeam.structure.modes import Basis



def _station(load):
    """Where a point load acts, as the model takes it: x (the free beam), (member, x) on a hub."""
    return load.x if getattr(load, "member", None) is None else (load.member, load.x)


class _Loads:
    """The scene's loads, prepared once: point sets, profiles, generalized-load indices."""

    def __init__(self, scene, model: Model):
        pf = list(scene.point_forces)
        self.model = model
        self.n = model.n
        self.P = model.points([_station(p) for p in pf]) if pf else None
        self.body = [i for i, p in enumerate(pf) if p.frame == "body"]
        self.inertial = [i for i, p in enumerate(pf) if p.frame != "body"]
        self.forces = pf
        self.np = len(pf)
        self.gen = [(model.dof_index(g.dof), g.profile) for g in scene.generalized]
        if getattr(scene, "torque", None) is not None:  # a free hub's torque ([hub] torque)
            self.gen.append((2, scene.torque))
        pm = list(getattr(scene, "point_moments", ()))
        self.moments = [p.moment for p in pm]
        self.Pm = model.points([_station(p) for p in pm]) if pm else None
        self.act = None  # held controller commands (flexbeam.runtime.control.Actuation), closed loop only

    def evaluate(self, t):
        """(fb, fi, generalized vector) at time t."""
        fb = np.zeros((self.np, 2))
        fi = np.zeros((self.np, 2))
        for i, p in enumerate(self.forces):
            v = (p.fx(t), p.fy(t))
            if p.frame == "body":
                fb[i] = v
            else:
                fi[i] = v
        g = np.zeros(self.n)
        for k, prof in self.gen:
            g[k] += prof(t)
        if self.moments:  # point moments: state-independent generalized forces (generated projection)
            g += self.model.load_projection_moment(np.zeros(self.n), self.Pm, [m(t) for m in self.moments])
        return fb, fi, g

    def __call__(self, t, nu):
        if self.np == 0 and not self.gen and not self.moments and self.act is None:
            return None
        fb, fi, g = self.evaluate(t)
        if self.np:
            g = g + self.model.load_projection(nu, self.P, fb, fi)
        if self.act is not None:
            g = g + self.act.generalized(nu)
        return g

    def jacobian(self, t, nu):
        JA = self.act.jacobian(nu) if self.act is not None else None
        if self.np == 0:
            return JA
        fb, fi, _ = self.evaluate(t)
        J = self.model.load_jacobian(nu, self.P, fb, fi)
        return J if JA is None else J + JA


def initial_state(scene, model: Model) -> np.ndarray:
    """y0 = (ν0, ν̇0) from the scene's initial conditions (modal amplitudes from end values; a hub
    scene starts at rest and undeformed, a prescribed hub at its motion's θ(0), θ̇(0))."""
    ic = scene.initial
    n = model.n
    nu = np.zeros(n)
    nud = np.zeros(n)
    if getattr(model, "description", "free") == "hub":
        if scene.motion is not None:
            nu[2], nud[2], _ = scene.motion(0.0)
        return np.concatenate([nu, nud])
    nu[:3] = ic.x, ic.y, ic.theta
    nud[:3] = ic.vx, ic.vy, ic.omega
    tip = model.points([0.5 * model.beam.length])
    for mode, d in ic.bending:
        if mode > model.n_bending:
            raise OptionError(
                f"the scene perturbs bending mode {mode} but the model has n_bending={model.n_bending}: "
                f"use n_bending >= {mode}"
            )
        nu[3 + model.n_axial + mode - 1] = d / tip.phi[0, mode - 1]
    for mode, d in ic.axial:
        if mode > model.n_axial:
            raise OptionError(
                f"the scene perturbs axial mode {mode} but the model has n_axial={model.n_axial}"
                + (" (its effects have no axial dofs: add 'axial' or remove the perturbation)" if "axial" not in model.effects else f": use n_axial >= {mode}")
            )
        nu[3 + mode - 1] = d / tip.psi[0, mode - 1]
    return np.concatenate([nu, nud])


class _RHS:
    """f(t, y) and its Jacobian, with counters.

    prescribed: a rheonomic motion t -> (θ, θ̇, θ̈) of a hub whose centre is fixed: x_b, y_b, θ and
    their rates are taken from it (not from y), ν̈ of those rows is (0, 0, θ̈) and the deformation rows
    solve M_dd ν̈_d = f_d − M_dθ θ̈. kernel: the model's rhs evaluated by another kernel (a hub's C one)."""

    def __init__(self, model: Model, loads: _Loads, prescribed=None, kernel=None):
        self.model, self.loads = model, loads
        self.n = model.n
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf
        self.prescribed = prescribed
        self.kernel = kernel

    def _accelerations(self, t, y):
        """(nu, nud, M, nudd, t_loads): the loads use the left limit at the end of a segment."""
        n = self.n
        nu, nud = y[:n], y[n:]
        if self.prescribed is not None:
            th, thd, thdd = self.prescribed(t)
            nu, nud = nu.copy(), nud.copy()
            nu[:3], nud[:3] = (0.0, 0.0, th), (0.0, 0.0, thd)
        M, f = self.model.rhs(nu, nud) if self.kernel is None else self.model.rhs(nu, nud, self.kernel)
        tl = min(t, self.t_hi)
        F = self.loads(tl, nu)
        if F is not None:
            f = f + F
        if self.prescribed is None:
            return nu, nud, M, np.linalg.solve(M, f), tl
        nudd = np.zeros(n)
        nudd[2] = thdd
        nudd[3:] = np.linalg.solve(M[3:, 3:], f[3:] - M[3:, 2] * thdd)
        return nu, nud, M, nudd, tl

    def __call__(self, t, y):
        self.nfev += 1
        _, nud, _, nudd, _ = self._accelerations(t, y)
        return np.concatenate([nud, nudd])

    def jac(self, t, y):
        self.njev += 1
        n = self.n
        nu, nud, M, nudd, tl = self._accelerations(t, y)
        Jp, Jv = self.model.residual_jacobians(nu, nud, nudd)
        JL = self.loads.jacobian(tl, nu)
        if JL is not None:
            Jp = Jp - JL
        J = np.zeros((2 * n, 2 * n))
        if self.prescribed is not None:  # the hub's rows follow t only
            d = slice(3, n)
            J[3:n, n + 3:] = np.eye(n - 3)
            J[n + 3:, d] = -np.linalg.solve(M[d, d], Jp[d, d])
            J[n + 3:, n + 3:] = -np.linalg.solve(M[d, d], Jv[d, d])
            return J
        J[:n, n:] = np.eye(n)
        J[n:, :n] = -np.linalg.solve(M, Jp)
        J[n:, n:] = -np.linalg.solve(M, Jv)
        return J


class _QSRHS:
    """Right-hand side with statically condensed (quasi-static) axial dofs, NumPy path.

    The q rows with q̈ = q̇ = 0 give K44(θ̇) q = Q_q + F_q − M_qr ν̈_r; q enters M and f of the
    other rows weakly, so a fixed-point iteration (3 passes) resolves the coupling.
    """

    def __init__(self, model: Model, loads: _Loads, na: int):
        self.model, self.loads, self.na = model, loads, na
        n = model.n
        self.n, self.nr = n, n - na
        self.r = np.array([i for i in range(n) if not 3 <= i < 3 + na])
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def condense(self, t, yr):
        n, na, nr, r = self.n, self.na, self.nr, self.r
        nu = np.zeros(n)
        nud = np.zeros(n)
        nu[r], nud[r] = yr[:nr], yr[nr:]
        K44 = self.model.stiffness(nud)[3:3 + na, 3:3 + na]
        tl = min(t, self.t_hi)
        for _ in range(3):
            M, f = self.model.rhs(nu, nud)
            F = self.loads(tl, nu)
            if F is not None:
                f = f + F
            nudd_r = np.linalg.solve(M[np.ix_(r, r)], f[r])
            rhs_q = f[3:3 + na] + K44 @ nu[3:3 + na] - M[3:3 + na][:, r] @ nudd_r
            nu[3:3 + na] = np.linalg.solve(K44, rhs_q)
        return nu, nud, nudd_r

    def condense_full(self, t, yr):
        nu, nud, _ = self.condense(t, yr)
        return nu, nud

    def __call__(self, t, y):
        self.nfev += 1
        _, _, nudd_r = self.condense(t, y)
        return np.concatenate([y[self.nr:], nudd_r])


class _ReducedRHS:
    """Right-hand side with reduced axial dofs (axial='reduced'), NumPy path: the generated
    `stretch` and `reduced_system` (derive/axial.py), the same steps as the compiled driver."""

    LOAD_RATE_DT = 1e-5

    def __init__(self, model: Model, loads: _Loads, na: int):
        self.model, self.loads, self.na = model, loads, na
        n = model.n
        self.n, self.nr = n, n - na
        self.r = np.array([i for i in range(n) if not 3 <= i < 3 + na])
        self.iq = slice(3, 3 + na)
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def solve(self, t, yr):
        """(nu, nud, nudd) of the full model on the slow manifold (q̈ dropped; the stretch at ν̈_r = 0
        in its M_qr ν̈_r term, as the compiled driver: derive/axial.py, reduced_solve)."""
        n, nr, r, iq, mod, I = self.n, self.nr, self.r, self.iq, self.model.module, self.model.integrals
        nu, nud, nudd = np.zeros(n), np.zeros(n), np.zeros(n)
        nu[r], nud[r] = yr[:nr], yr[nr:]
        tl = min(t, self.t_hi)
        A, b = mod.stretch(nu, nud, nudd, I)
        F = self.loads(tl, nu)
        if F is not None:
            b = b + F
        nu[iq] = np.linalg.solve(A[iq, iq], b[iq])
        S, g = mod.reduced_system(nu, nud, I)
        F = self.loads(tl, nu)
        if F is not None:
            dt = self.LOAD_RATE_DT * max(1.0, abs(tl))
            t2 = tl + dt if tl + dt <= self.t_hi else tl - dt
            F2 = self.loads(t2, nu + (t2 - tl) * nud)
            g = g + F
            g[iq] += (F2[iq] - F[iq]) / (t2 - tl) - F[iq]
        z = np.linalg.solve(S, g)
        nud[iq] = z[iq]
        nudd[r] = z[r]
        return nu, nud, nudd

    def full(self, t, yr):
        nu, nud, _ = self.solve(t, yr)
        return nu, nud

    def project(self, t, y_full, yr):
        """The reduced initial state at the angular momentum of the full initial state y_full.

        A scene that starts spinning with unstretched axial dofs has H0 = J(q = 0) θ̇0; integrated,
        the axial dofs breathe about the stretch q_s and the slow rotation keeps H0, so it turns at
        H0 / J(q_s), not θ̇0 (the initial layer of the singular perturbation). The reduced state
        starts on the slow manifold with the θ̇ that has that angular momentum (Newton on θ̇).
        Returns (yr, θ̇0 of the reduced start)."""
        n, nr = self.n, self.nr
        mod, I = self.model.module, self.model.integrals
        H0 = float(mod.mass_matrix(y_full[:n], I)[2] @ y_full[n:])
        yr = np.array(yr, float)
        for _ in range(30):
            nu, nud, _ = self.solve(t, yr)
            M = mod.mass_matrix(nu, I)
            dH = H0 - float(M[2] @ nud)
            yr[nr + 2] += dH / M[2, 2]
            if abs(dH) <= 1e-15 * max(abs(H0), 1e-300):
                break
        return yr, float(yr[nr + 2])

    def __call__(self, t, y):
        self.nfev += 1
        _, _, nudd = self.solve(t, y)
        return np.concatenate([y[self.nr:], nudd[self.r]])


class _CRHS:
    """f(t, y) from the C kernels (flexbeam.runtime.cbackend, fb_deriv) for SciPy's solvers, with the
    analytic Jacobian of the NumPy model (the generated residual Jacobians and load Jacobians)."""

    def __init__(self, scene, model: Model, loads, qs: int = 0, reduced: bool = False):
        from flexbeam.runtime import cbackend, fast

        self.f = cbackend.library(model.module.__name__).deriv_fn(model, fast.loads(scene, model), reduced)
        self.np_rhs = None if qs else _RHS(model, loads)
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def __call__(self, t, y):
        self.nfev += 1
        return self.f(t, y, min(self.t_hi, 1e300))

    def jac(self, t, y):
        self.njev += 1
        self.np_rhs.t_hi = self.t_hi
        return self.np_rhs.jac(t, y)


class _CompiledRHS:
    """f(t, y) and its analytic Jacobian from the numba-compiled kernels (for SciPy's solvers)."""

    def __init__(self, scene, model: Model, qs: int = 0, reduced: bool = False):
        from flexbeam.runtime import fast
        self.drv = fast.driver(model.module.__name__)
        self.reduced = reduced
        self.n = model.n
        self.I = fast.integral_tuple(model.integrals)
        self.LD = fast.loads(scene, model)
        self.qs = qs
        self.nfev = 0
        self.njev = 0
        self.t_hi = math.inf

    def __call__(self, t, y):
        self.nfev += 1
        f = self.drv.deriv_reduced if self.reduced else self.drv.deriv
        return f(t, y, self.n, self.qs, self.I, self.LD, min(self.t_hi, 1e300))

    def jac(self, t, y):
        self.njev += 1
        return self.drv.jacobian(t, y, self.n, self.I, self.LD, min(self.t_hi, 1e300))


