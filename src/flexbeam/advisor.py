"""Pick the effects a scene needs, with the reasons (``flexbeam simulate SCENE --model auto``).

The advice comes from cheap, explicit estimates, each stated in the reasons:

- the peak spin rate θ̇_max of the rigid-body motion under the scene's loads (a 2-dof rigid
  integration with undeformed moment arms), compared with the first bending frequency ω_1;
- the zero-order softening of mode 1, (θ̇/ω_1)², and the first-order stiffening G₁₁θ̇², whose
  neglect changes the mode-1 stiffness by about 3 (θ̇/ω_1)²;
- the static axial stretch from centrifugal and axial loads against the bending deflection.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .modes import axial_frequencies, first_bending_frequency, modal_integrals

#: relative change of the mode-1 stiffness above which an effect is kept
STIFFNESS_TOL = 1e-2
#: axial stretch (m) below which the axial dofs are left out
AXIAL_TOL = 1e-3


def rigid_spin_history(scene, n=2001):
    """(t, θ̇(t)) of the rigid body under the scene's loads (moment arms undeformed)."""
    beam = scene.beam
    J = beam.J_s
    forces = list(scene.point_forces)
    torques = [g.profile for g in scene.generalized if g.dof == "theta"]

    def rhs(t, y):
        th = y[0]
        c, s = math.cos(th), math.sin(th)
        m = sum(p(t) for p in torques)
        for f in forces:
            fx, fy = f.fx(t), f.fy(t)
            if f.frame == "body":
                by = fy
            else:
                by = -s * fx + c * fy
            m += f.x * by
        return [y[1], m / J]

    ic = scene.initial
    ts = np.linspace(0.0, scene.t_end, n)
    if not forces and not torques:
        return ts, np.full(n, ic.omega)
    sol = solve_ivp(rhs, (0.0, scene.t_end), [ic.theta, ic.omega], t_eval=ts, rtol=1e-8, atol=1e-10, max_step=max(scene.t_end / 200, 1e-3))
    return sol.t, sol.y[1]


def advise(scene):
    """(effects, reasons) for a scene."""
    beam = scene.beam
    w1 = first_bending_frequency(beam)
    wa1 = axial_frequencies(beam, 1)[0]
    t, om = rigid_spin_history(scene)
    om_max = float(np.max(np.abs(om)))
    r = om_max / w1
    reasons = [f"peak spin rate of the rigid motion {om_max:.4g} rad/s = {r:.3g} ω_1 (ω_1 = {w1:.5g} rad/s, first bending frequency)"]
    effects = {"rotary"}
    reasons.append("rotary: rotary inertia of the section is kept (cheap, in every preset)")
    moving = om_max > 0 or scene.point_forces or scene.generalized
    if moving:
        effects |= {"inertial", "centrifugal", "coriolis"}
        reasons.append(
            "inertial + centrifugal + coriolis: the beam rotates or is loaded, and the uncoupled model misses the "
            "coupling of rotation and bending (the paper's case 1); the three come from the same kinetic-energy terms, "
            "so they are kept together (energy-consistent)"
        )
    soft = r * r
    I = modal_integrals(beam, 0, 1)
    stiff = I.G[0, 0] * om_max**2 / I.Kphi[0, 0]
    if stiff > STIFFNESS_TOL or soft > 1.0 - 1e-9:
        effects.add("foreshortening")
        reasons.append(
            f"foreshortening: dynamic stiffening changes the mode-1 stiffness by {stiff:.2%} (> {STIFFNESS_TOL:.0%}); "
            f"the zero-order softening (θ̇/ω_1)² = {soft:.3g}" + (" reaches the critical rate: Z/Sz diverge" if soft >= 1 else "")
        )
    else:
        reasons.append(f"no foreshortening: dynamic stiffening changes the mode-1 stiffness by only {stiff:.2%} (< {STIFFNESS_TOL:.0%})")
    # axial stretch: centrifugal tension γFθ̇²(L²/4 − x²)/2 and the axial components of the loads
    stretch_c = beam.density * om_max**2 * beam.length**3 / (12.0 * beam.youngs_modulus)
    f_ax = 0.0
    for f in scene.point_forces:
        vals = [max(abs(f.fx(tt)), abs(f.fy(tt))) for tt in np.linspace(0.0, scene.t_end, 201)]
        f_ax = max(f_ax, max(vals))
    stretch_l = f_ax * beam.length / beam.EA
    stretch = stretch_c + stretch_l
    if stretch > AXIAL_TOL or om_max > 0.3 * wa1 or any(g.dof.startswith("q") for g in scene.generalized):
        effects.add("axial")
        reasons.append(f"axial: estimated axial stretch {stretch:.3g} m (> {AXIAL_TOL:g} m) or spin near the first axial frequency {wa1:.4g} rad/s")
    else:
        reasons.append(
            f"no axial dofs: estimated axial stretch {stretch:.2g} m (< {AXIAL_TOL:g} m); they are stiff "
            f"(first axial frequency {wa1:.4g} rad/s) and would only cost time"
        )
    return frozenset(effects), reasons
