"""The method: principle of virtual work applied to a :class:`derive.beam.FloatingBeam`.

    δU = δW_e + δW_in,   δW_in = −∫γ aᵀ δr dV               (paper eq. 12, 24)

For every generalized coordinate s ∈ (x_b, y_b, θ, q, η) the coefficient of δs gives one row

    L_s = ∫γ aᵀ ∂r/∂s dV + ∂U/∂s  =  F_s                    (F_s: external loads, eq. 15)

and collecting the accelerations, the terms linear in the deformation and the rest brings it to
the target form (paper eq. 25)

    M(ν) ν̈ + K(θ̇) ν = Q(ν, ν̇) + F.

Consistent truncation. The deformation amplitude ε orders the terms: w1, w2, w2' ~ ε and
w_c ~ ε²; a variation counts like the field it varies (δw ~ ε, δw_c ~ ε²). The virtual work is
kept to O(ε²) (the paper keeps w_c to first order and drops w1 w_c, w2 w_c, w_c², ...). This
is exactly the variation of the kinetic energy truncated at O(ε²), so the equations are
Lagrange's equations of that energy: energy and angular momentum are conserved (tested).

Effect `relief` (issue 22): the free beam's u1 carries the mean-free foreshortening w_c − w̄_c,
w̄_c = (1/M_b)∫γ w_c dV, so that the frame stays at the deformed centroid. Its terms cancel in every
body integral (VirtualWork.cancel_relief) and remain where w_c is evaluated at a point: the
loads' generalized forces (Σ b_j (C(x_j) − C̄)) and the point positions (an along-axis shift).

Every resulting term is a :class:`Term` carrying the set of physical effects it belongs to
(SPEC §4), decided from its structure, not typed in: a model is a selection of terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from . import modal
from .beam import FIELD_ORDER, FIELDS, FLOATING, RIGID, Description, FloatingBeam, x, y

EFFECTS = ("axial", "inertial", "centrifugal", "coriolis", "foreshortening", "rotary", "relief")
ORDER = 2  # truncation order in ε

ROW_OF_VARIATION = {"x_b": "x", "y_b": "y", "theta": "theta", "w1": "q", "w2": "eta", "w2p": "eta", "wc": "eta",
                    "wm": "eta"}
WEIGHT_OF_VARIATION = {"w1": "psi", "w2": "phi", "w2p": "dphi", "wc": "C", "wm": "Cbar"}


@dataclass(frozen=True)
class Term:
    """One term of a row: ``coeff · form`` with its effects.

    row:    'x', 'y', 'theta', 'q' or 'eta'
    coeff:  scalar SymPy expression in the rigid-body quantities (θ̇, θ̈, ẍ_b, ...)
    form:   modal expression (a scalar, a 1×1 or column matrix expression)
    source: 'inertia', 'strain', 'load' (point forces), 'moment' (point moments), 'kinetic', 'position'
    monomial: the field monomial it came from, for documentation
    """

    row: str
    coeff: sp.Expr
    form: object
    effects: frozenset
    source: str
    monomial: str = ""

    def expr(self):
        return self.coeff * self.form


@dataclass
class Derivation:
    """All terms of the equations of motion (and of energy, loads and point kinematics)."""

    terms: list = field(default_factory=list)

    def select(self, effects, source=None, row=None):
        effects = frozenset(effects)
        return [
            t
            for t in self.terms
            if t.effects <= effects and (source is None or t.source == source) and (row is None or t.row == row)
        ]


class VirtualWork:
    """Forms and integrates the virtual work of a :class:`FloatingBeam` with a
    :class:`derive.beam.Description` (default: the free beam at its centroid, the paper's model)."""

    def __init__(self, beam: FloatingBeam | None = None, description: Description = FLOATING):
        self.beam = beam or FloatingBeam(mean_free=not description.clamped)
        self.description = description
        self.clamped = description.clamped
        self.eps = sp.Symbol("epsilon", positive=True)
        b = self.beam
        self.field_symbols = {}  # symbol -> (field, time-derivative order)
        for n in FIELDS:
            for k in range(3):
                self.field_symbols[b.jets[n][k]] = (n, k)
        self.variation_symbols = {v: n for n, v in b.variations.items()}
        self.rigid = {n: b.jets[n] for n in RIGID}

    # -- truncation --------------------------------------------------------------------------
    def truncate(self, expr, order: int = ORDER):
        """Keep the terms of total order ≤ `order` in ε (fields and their variations)."""
        e = self.eps
        rep = {s: e ** FIELD_ORDER[n] * s for s, (n, _) in self.field_symbols.items()}
        rep.update({v: e ** FIELD_ORDER[n] * v for v, n in self.variation_symbols.items() if n in FIELD_ORDER})
        expanded = sp.expand(expr.xreplace(rep))
        kept = [tm for tm in sp.Add.make_args(expanded) if sp.degree(tm, e) <= order]
        return sp.Add(*kept).subs(e, 1)

    @staticmethod
    def _trig(expr):
        """Simplify cos²θ + sin²θ = 1 (the rotation is orthogonal), term by term."""
        return sp.expand(sp.trigsimp(sp.expand(expr)))

    # -- densities ---------------------------------------------------------------------------
    def inertia_density(self):
        """aᵀ δr at the material point (so that −∫γ(...)dV = δW_in), truncated."""
        b = self.beam
        a = b.acceleration()
        dr = b.virtual_displacement()
        A = b.rotation(b.jets["theta"][0])
        # body-frame components: aᵀδr = (Aᵀa)ᵀ(Aᵀδr)
        ab = (A.T * a).applyfunc(self._trig)
        drb = (A.T * dr).applyfunc(self._trig)
        return self.truncate(self._trig((ab.T * drb)[0, 0]))

    def kinetic_density(self):
        """½ vᵀv at the material point, truncated (independent of the virtual work)."""
        b = self.beam
        v = b.velocity()
        A = b.rotation(b.jets["theta"][0])
        vb = (A.T * v).applyfunc(self._trig)
        return self.truncate(self._trig(sp.Rational(1, 2) * (vb.T * vb)[0, 0]))

    def point_load_density(self):
        """fᵀ δr at a material point on the axis (y = 0), with f = A b, b the body components."""
        b = self.beam
        bxs, bys = sp.symbols("b_x b_y", real=True)
        dr = b.virtual_displacement().subs(y, 0)
        A = b.rotation(b.jets["theta"][0])
        drb = (A.T * dr).applyfunc(self._trig)
        return self.truncate(bxs * drb[0] + bys * drb[1]), (bxs, bys)

    def point_moment_density(self):
        """m δφ at a material point on the axis: the virtual work of a point moment m.

        A moment acts on the cross-section. Its rotation φ is the angle of the material line
        a = ∂r/∂y (the section, normal to the axis in Euler-Bernoulli kinematics), so that
        δφ = (a × δa)/|a|² with δa = Σ_s ∂a/∂s δs, the variations of every coordinate and
        field. Foreshortening does not enter: w_c does not depend on y, so a = A(θ)(−w2', 1).
        |a|² = 1 + w2'² and 1/|a|² = 1 − (|a|² − 1) + O(ε⁴); truncated at O(ε²) this leaves
        δφ = δθ + δw2' (the higher terms, −w2'² δw2', are O(ε³)).
        """
        b = self.beam
        ms = sp.Symbol("m_z", real=True)
        # ∂r/∂y of the position (ρ0 = (x, 0) there: the section's thickness enters through u1 only)
        # plus the reference direction A(θ) e_y of the material line
        a = b.to_symbols(b.position().diff(y) + b.rotation(b.functions["theta"]) * sp.Matrix([0, 1]))
        da = sp.Matrix([sum(sp.diff(comp, b.jets[n][0]) * b.variations[n] for n in RIGID + FIELDS) for comp in a])
        cross = self._trig(a[0] * da[1] - a[1] * da[0])
        d2 = self._trig((a.T * a)[0, 0])
        if self.truncate(d2 - 1, 1) != 0:
            raise modal.IntegrationError(f"|a|^2 - 1 has terms below O(eps^2): {d2 - 1}")
        return self.truncate(ms * cross * (2 - d2)), ms

    def point_position(self):
        """Body-frame position ρ0 + u of a material point on the axis (y = 0), truncated."""
        b = self.beam
        rb = (sp.Matrix([x, 0]) + b.to_symbols(b.displacement())).subs(y, 0)
        return rb.applyfunc(self.truncate)

    # -- analysis of a monomial --------------------------------------------------------------
    def split(self, term):
        """term → (coefficient, k, m, field factors, variation name or None)."""
        coeff, k, m, factors, var = sp.Integer(1), 0, 0, [], None
        for f in sp.Mul.make_args(term):
            base, exp = f.as_base_exp()
            if base == x:
                k += int(exp)
            elif base == y:
                m += int(exp)
            elif base in self.field_symbols:
                n, order = self.field_symbols[base]
                factors += [modal.Factor(n, order)] * int(exp)
            elif base in self.variation_symbols:
                if var is not None or exp != 1:
                    raise modal.IntegrationError(f"term not linear in the variations: {term}")
                var = self.variation_symbols[base]
            else:
                coeff *= f
        # canonical order: positions before rates before accelerations (accelerations rightmost)
        factors.sort(key=lambda fc: (fc.order, FIELDS.index(fc.field)))
        return coeff, k, m, tuple(factors), var

    def relief_of(self, k, factors, var):
        """The mean of the foreshortening (effect `relief`, issue 22): the uniform field w̄_c
        anywhere, and the zeroth moment ∫γ w_c dV of the free beam (neglected in the paper)."""
        fields = {f.field for f in factors} | {var}
        return "wm" in fields or (not self.clamped and k == 0 and "wc" in fields)

    def effects_of(self, row, coeff, m, factors, var, source, k=None):
        th = self.rigid["theta"]
        tags = set()
        fields = {f.field for f in factors}
        if row == "q" or "w1" in fields:
            tags.add("axial")
        if fields & {"wc", "wm"} or var in ("wc", "wm"):
            tags.add("foreshortening")
        if k is not None and self.relief_of(k, factors, var):
            tags.add("relief")
        if m == 2:
            tags.add("rotary")
        if source == "inertia":
            deg_rate = sp.degree(coeff, th[1]) if coeff.has(th[1]) else 0
            if row in ("x", "y", "theta") and not factors:
                deg_rate = 0  # rigid-body terms (a hub appendage's centripetal S0 θ̇²) belong to every model
            if deg_rate >= 2:
                tags.add("centrifugal")
            elif deg_rate == 1:
                tags.add("coriolis")
            rigid_accel = any(coeff.has(self.rigid[n][2]) for n in RIGID)  # ẍ_b, ÿ_b: clamped root only
            if rigid_accel and (row in ("q", "eta") or factors):
                tags.add("inertial")
            accel = [f for f in factors if f.order == 2]
            if row in ("x", "y", "theta") and accel:  # x, y: only with a clamped root (Sphi, Spsi)
                tags.add("inertial")
            if row in ("q", "eta") and any(ROW_OF_VARIATION[f.field] != row for f in accel):
                tags.add("inertial")
        if source == "load" and row == "theta" and factors:
            tags.add("inertial")  # the moment arm of a point force follows the deformation
        return frozenset(tags)

    # -- integration -------------------------------------------------------------------------
    def integrate_inertia(self):
        terms = []
        for tm in sp.Add.make_args(self.inertia_density()):
            coeff, k, m, factors, var = self.split(tm)
            if var is None:
                raise modal.IntegrationError(f"inertia term without a variation: {tm}")
            row = ROW_OF_VARIATION[var]
            weight = WEIGHT_OF_VARIATION.get(var)
            form = modal.integrate(k, m, factors, weight, self.clamped)
            if form == 0:
                continue
            tags = self.effects_of(row, coeff, m, factors, var, "inertia", k)
            # one Term per summand: d²w_c/dt² gives −η̇ᵀCη̇ − ηᵀCη̈, and the equation blocks file a
            # term by whether it holds an acceleration (M) or not (Q)
            for part in (form.args if isinstance(form, sp.MatAdd) else (form,)):
                terms.append(Term(row, coeff, part, tags, "inertia", str(tm)))
        return self.cancel_relief(terms) + self.hub_inertia()

    @staticmethod
    def cancel_relief(terms):
        """Sum the `relief` terms of equal row and form (the rest is left as it is).

        With u1 ∋ w_c − w̄_c every body integral of the mean pairs ∫γ w_c dV = M_b w̄_c with
        −∫γ w̄_c dV = −M_b w̄_c: the sums vanish, which is the centroid constraint (6) holding for
        the whole u1 (translation decoupled, G unchanged since ∫γ x dV = 0). A relief term left
        over would mean the frame is not at the deformed centroid: the derivation refuses it.
        """
        kept, groups = [], {}
        for t in terms:
            if "relief" in t.effects:
                groups.setdefault((t.row, t.source, t.effects, t.form), []).append(t)
            else:
                kept.append(t)
        for (row, source, effects, form), ts in groups.items():
            c = sp.expand(sum(t.coeff for t in ts))
            if c != 0:
                raise modal.IntegrationError(f"relief term of row {row!r} does not cancel: ({c}) {form}")
        return kept

    def hub_inertia(self):
        """The rigid hub of a clamped description: its d'Alembert forces Mh r̈0 and moment Jh θ̈
        about its centre (r0 is the hub centre), in the rigid rows; none for the free beam."""
        if not self.clamped:
            return []
        r = self.rigid
        return [Term("x", r["x_b"][2], modal.Mh, frozenset(), "inertia", "hub: Mh x_b_tt"),
                Term("y", r["y_b"][2], modal.Mh, frozenset(), "inertia", "hub: Mh y_b_tt"),
                Term("theta", r["theta"][2], modal.Jh, frozenset(), "inertia", "hub: Jh theta_tt")]

    def hub_kinetic(self):
        if not self.clamped:
            return []
        r = self.rigid
        half = sp.Rational(1, 2)
        return [Term("", half * (r["x_b"][1] ** 2 + r["y_b"][1] ** 2), modal.Mh, frozenset(), "kinetic", "hub: Mh v0^2/2"),
                Term("", half * r["theta"][1] ** 2, modal.Jh, frozenset(), "kinetic", "hub: Jh theta_t^2/2")]

    def integrate_kinetic(self):
        """Kinetic energy T = ½∫γ vᵀv dV as terms (row '')."""
        terms = []
        for tm in sp.Add.make_args(self.kinetic_density()):
            coeff, k, m, factors, var = self.split(tm)
            form = modal.integrate(k, m, factors, None, self.clamped)
            if form == 0:
                continue
            tags = self.kinetic_effects(coeff, m, factors)
            if self.relief_of(k, factors, None):
                tags = tags | {"relief"}
            terms.append(Term("", coeff, form, tags, "kinetic", str(tm)))
        return self.cancel_relief(terms) + self.hub_kinetic()

    def kinetic_effects(self, coeff, m, factors):
        """Effects of a kinetic-energy term: the term whose variation produces them."""
        th = self.rigid["theta"]
        fields = {f.field for f in factors}
        tags = set()
        if "w1" in fields:
            tags.add("axial")
        if fields & {"wc", "wm"}:
            tags.add("foreshortening")
        if m == 2:
            tags.add("rotary")
        deg = sp.degree(coeff, th[1]) if coeff.has(th[1]) else 0
        moving = deg or coeff.has(self.rigid["x_b"][1]) or coeff.has(self.rigid["y_b"][1])  # ẋ_b, ÿ_b: clamped root
        if moving and factors:
            # θ̇-dependent deformation terms of T are those of m33, m34, m35
            tags.add("inertial")
        return frozenset(tags)

    def integrate_strain(self):
        """δU = ∫ E ε_x δε_x dV truncated at O(ε²): EF w1' δw1' + EI w2'' δw2'' (eq. 18)."""
        dens, E, (w1x, w2x, w2xx) = self.beam.strain_energy_density()
        e = self.eps
        d1, d2, d3 = sp.symbols("delta_w1x delta_w2x delta_w2xx", real=True)
        # variation of the density: Σ ∂U/∂s δs (δ of the x-derivative fields)
        var = sum(sp.diff(dens, s) * d for s, d in ((w1x, d1), (w2x, d2), (w2xx, d3)))
        rep = {w1x: e * w1x, w2x: e * w2x, w2xx: e * w2xx, d1: e * d1, d2: e * d2, d3: e * d3}
        expanded = sp.expand(var.xreplace(rep))
        kept = sp.Add(*[tm for tm in sp.Add.make_args(expanded) if sp.degree(tm, e) <= ORDER]).subs(e, 1)
        terms, potential = [], []
        dvar = {d1: "w1x", d2: "w2x", d3: "w2xx"}
        for tm in sp.Add.make_args(kept):
            coeff, mpow, fields, dv = sp.Integer(1), 0, [], None
            for f in sp.Mul.make_args(tm):
                base, exp = f.as_base_exp()
                if base == y:
                    mpow += int(exp)
                elif base in (w1x, w2x, w2xx):
                    fields += [base.name] * int(exp)
                elif base in dvar:
                    dv = dvar[base]
                else:
                    coeff *= f
            if mpow % 2:
                continue  # ∫ y dA = 0
            if len(fields) != 1 or fields[0] != dv or (dv, mpow) not in modal.STRAIN_PAIR:
                raise modal.IntegrationError(f"no stiffness integral for strain term {tm}")
            K, vec = modal.STRAIN_PAIR[(dv, mpow)]
            if coeff != E:
                raise modal.IntegrationError(f"unexpected strain coefficient {coeff} in {tm}")
            v = modal.VECTORS[vec][0]
            row = vec
            tags = frozenset({"axial"}) if vec == "q" else frozenset()
            terms.append(Term(row, sp.Integer(1), K * v, tags, "strain", str(tm)))
            potential.append(Term("", sp.Rational(1, 2), v.T * K * v, tags, "potential", str(tm)))
        return terms + self.integrate_damping(), potential

    def integrate_damping(self):
        """Structural damping (issue 21): the Kelvin–Voigt stress σ_d = E β ε̇ does the virtual work
        −∫ E β ε̇ δε_x dV; truncated at O(ε²) like the strain, its terms pair the same fields as the
        stiffness (STRAIN_PAIR), now with a rate: E β ẇ1' δw1' + E β y² ẇ2'' δw2'' → β Kψ q̇, β Kφ η̇.
        Modal damping ratios ζ_k add diag(2 ζ_k ω_k) in the same modal coordinates, so the generated
        rows carry D ν̇ with D = βK + diag(2ζω) (Dpsi, Dphi: numbers at run time, zero by default)."""
        eps, E, (w1x, w2x, w2xx) = self.beam.axial_strain()
        e, beta = self.eps, sp.Symbol("beta", positive=True)
        rates = {s: sp.Symbol(s.name + "_t", real=True) for s in (w1x, w2x, w2xx)}
        deltas = {s: sp.Symbol("delta_" + s.name, real=True) for s in (w1x, w2x, w2xx)}
        eps_t = sum(sp.diff(eps, s) * rates[s] for s in rates)
        d_eps = sum(sp.diff(eps, s) * deltas[s] for s in deltas)
        rep = {s: e * s for s in (*rates, *rates.values(), *deltas.values())}
        expanded = sp.expand((E * beta * eps_t * d_eps).xreplace(rep))
        kept = sp.Add(*[tm for tm in sp.Add.make_args(expanded) if sp.degree(tm, e) <= ORDER]).subs(e, 1)
        field_of = {v: k.name for k, v in rates.items()}
        var_of = {v: k.name for k, v in deltas.items()}
        terms = []
        for tm in sp.Add.make_args(kept):
            coeff, mpow, rate, dv = sp.Integer(1), 0, [], None
            for f in sp.Mul.make_args(tm):
                base, exp = f.as_base_exp()
                if base == y:
                    mpow += int(exp)
                elif base in field_of:
                    rate += [field_of[base]] * int(exp)
                elif base in var_of:
                    dv = var_of[base]
                else:
                    coeff *= f
            if mpow % 2:
                continue  # ∫ y dA = 0
            if rate != [dv] or (dv, mpow) not in modal.STRAIN_PAIR or coeff != E * beta:
                raise modal.IntegrationError(f"no damping integral for the dissipation term {tm}")
            K, vec = modal.STRAIN_PAIR[(dv, mpow)]
            D = modal.DAMPING_OF[K]  # β K (+ the modal ratios' diag(2ζω))
            tags = frozenset({"axial"}) if vec == "q" else frozenset()
            terms.append(Term(vec, sp.Integer(1), D * modal.VECTORS[vec][1], tags, "strain", "damping: " + str(tm)))
        return terms


    def integrate_point_loads(self):
        """Generalized forces of point forces (SPEC §5), summed over a point set."""
        dens, (bxs, bys) = self.point_load_density()
        terms = []
        for tm in sp.Add.make_args(dens):
            coeff, k, m, factors, var = self.split(tm)
            if m:
                continue
            bsym = [s for s in (bxs, bys) if coeff.has(s)]
            if len(bsym) != 1 or var is None:
                raise modal.IntegrationError(f"unexpected load term {tm}")
            coeff = coeff.subs(bsym[0], 1)
            bvec, Cb = (modal.bx, modal.Cbx) if bsym[0] == bxs else (modal.by, modal.Cby)
            row = ROW_OF_VARIATION[var]
            weight = WEIGHT_OF_VARIATION.get(var)
            form = sum_points(k, factors, weight, bvec, Cb)
            if form == 0:
                continue
            tags = self.effects_of(row, coeff, m, factors, var, "load", None)
            if any(f.field == "wm" for f in factors) or var == "wm":
                tags = tags | {"relief"}
            terms.append(Term(row, coeff, form, tags, "load", str(tm)))
        return terms

    def integrate_point_moments(self):
        """Generalized forces of point moments m_j at stations x_j, summed over a point set."""
        dens, ms = self.point_moment_density()
        terms = []
        for tm in sp.Add.make_args(dens):
            coeff, k, m, factors, var = self.split(tm)
            if k or m or factors or var is None or not coeff.has(ms):
                raise modal.IntegrationError(f"unexpected point-moment term {tm}")
            coeff = coeff.subs(ms, 1)
            row = ROW_OF_VARIATION[var]
            weight = WEIGHT_OF_VARIATION.get(var)
            if weight is None and row == "theta":
                form = modal.ones.T * modal.mP  # Σ_j m_j
            elif weight == "dphi":
                form = modal.dphiP.T * modal.mP  # Σ_j φ'(x_j)ᵀ m_j
            else:
                raise modal.IntegrationError(f"unexpected point-moment term {tm} (variation {var})")
            terms.append(Term(row, coeff, form, frozenset(), "moment", str(tm)))
        return terms

    def point_kinematics(self):
        """Body-frame coordinates (x_j + u1, u2) of a point set, as terms of rows 'u1', 'u2'."""
        rb = self.point_position()
        terms = []
        for row, comp in zip(("bx", "by"), rb):
            for tm in sp.Add.make_args(sp.expand(comp)):
                coeff, k, m, factors, var = self.split(tm)
                form = point_field(k, factors)
                tags = set()
                if any(f.field == "w1" for f in factors):
                    tags.add("axial")
                if any(f.field in ("wc", "wm") for f in factors):
                    tags.add("foreshortening")
                if any(f.field == "wm" for f in factors):
                    tags.add("relief")
                terms.append(Term(row, coeff, form, frozenset(tags), "position", str(tm)))
        return terms

    def integrate_lumped_rotary(self):
        """Rigid bodies at stations x_j (issue 21: a payload, a tip mass, a central bus on a truss).

        Their masses are part of γ dV (every mass integral sums them, flexbeam.structure). Their
        rotary inertia J_j about their own centre: the body turns with the section, by the angle φ_j
        whose variation is δφ = δθ + δw2'(x_j) at O(ε²) (as for a point moment, point_moment_density),
        and so φ̈_j = θ̈ + ẅ2'(x_j). The inertia's virtual work −Σ J_j φ̈_j δφ_j and the kinetic energy
        ½ Σ J_j φ̇_j² are exact for a rigid body in the plane (no centrifugal or Coriolis term: unlike the
        section's γI of the effect `rotary`, which follows the linearised kinematics). With
        Jphi = Σ J_j φ'(x_j) and Jphiphi = Σ J_j φ'ᵀφ'(x_j) (zero without bodies): rows θ: Jphi η̈,
        η: Jphiᵀ θ̈ + Jphiphi η̈; the θθ part Σ J_j is in J0 (flexbeam.structure's J0 includes it).
        The θ–η coupling is rigid-flexible (effect `inertial`); Jphiphi belongs to every model."""
        b = self.beam
        th = self.rigid["theta"]
        w2p = {k: s for s, (n, k) in self.field_symbols.items() if n == "w2p"}
        dth, dw = b.variations["theta"], b.variations["w2p"]
        J = sp.Symbol("J_j", positive=True)
        density = self.truncate(J * (th[2] + w2p[2]) * (dth + dw))
        half = sp.Rational(1, 2)
        terms = []
        for tm in sp.Add.make_args(sp.expand(density)):
            has_w = tm.has(w2p[2])
            row = "theta" if tm.has(dth) else "eta"
            if row == "theta" and not has_w:
                continue  # J_j θ̈ δθ: in J0
            if row == "theta":
                terms.append(Term("theta", sp.Integer(1), modal.Jphi * modal.etadd, frozenset({"inertial"}), "inertia",
                                  "lumped rotary: " + str(tm)))
            elif has_w:
                terms.append(Term("eta", sp.Integer(1), modal.Jphiphi * modal.etadd, frozenset(), "inertia",
                                  "lumped rotary: " + str(tm)))
            else:
                terms.append(Term("eta", th[2], modal.Jphi.T, frozenset({"inertial"}), "inertia",
                                  "lumped rotary: " + str(tm)))
        # T = ½ Σ J (θ̇ + ẇ2')²: the cross and the η̇η̇ parts (½ Σ J θ̇² is in ½ J0 θ̇²)
        terms.append(Term("", th[1], modal.Jphi * modal.etad, frozenset({"inertial"}), "kinetic",
                          "lumped rotary: J theta_t w2p_t"))
        terms.append(Term("", half, modal.etad.T * modal.Jphiphi * modal.etad, frozenset(), "kinetic",
                          "lumped rotary: J w2p_t^2 / 2"))
        if len(terms) != 5:
            raise modal.IntegrationError(f"unexpected lumped rotary-inertia terms: {density}")
        return terms

    def derive(self) -> Derivation:
        strain, potential = self.integrate_strain()
        terms = self.integrate_inertia() + self.integrate_lumped_rotary() + strain + potential + self.integrate_kinetic()
        terms += self.integrate_point_loads() + self.integrate_point_moments() + self.point_kinematics()
        return Derivation(terms)


def sum_points(k, factors, weight, bvec, Cb):
    """Σ_j b_j x_j^k (weight_j)ᵀ Π fields_j over a point set, as a matrix expression."""
    wm = [f for f in factors if f.field == "wm"]
    if weight == "Cbar" or wm:  # the uniform w̄_c = −½ ηᵀ C̄ η at every point: Σ_j b_j = onesᵀ b
        if k or (weight and factors) or len(factors) > (0 if weight else 1) or (wm and wm[0].order):
            raise modal.IntegrationError("w̄_c load term beyond first order")
        total = modal.sum_bx if bvec == modal.bx else modal.sum_by
        if weight:
            return -total * (modal.Cbar * modal.eta)  # Σ_j b_j (−C̄ η)
        return sp.Rational(-1, 2) * total * (modal.eta.T * modal.Cbar * modal.eta)
    modal_f = [f for f in factors if f.field != "wc"]
    wc = [f for f in factors if f.field == "wc"]
    if weight == "C":
        if factors or k:
            raise modal.IntegrationError("δw_c load term beyond first order")
        return -(Cb * modal.eta)  # Σ_j b_j (−C(x_j) η)
    if wc:
        if len(factors) > 1 or k or weight or wc[0].order:
            raise modal.IntegrationError("w_c load term beyond first order")
        return sp.Rational(-1, 2) * modal.eta.T * Cb * modal.eta
    P = {"psi": modal.psiP, "phi": modal.phiP}
    if weight:
        if weight not in P or modal_f or k:
            raise modal.IntegrationError(f"unexpected load term weight={weight} {factors} x^{k}")
        return P[weight].T * bvec
    if not modal_f:
        return {0: modal.ones.T * bvec, 1: modal.xP.T * bvec}[k]
    if len(modal_f) == 1 and k == 0 and modal_f[0].field in ("w1", "w2") and modal_f[0].order == 0:
        basis, vec = modal.FIELD_BASIS[modal_f[0].field]
        v = modal.VECTORS[vec][0]
        return v.T * P[basis].T * bvec
    raise modal.IntegrationError(f"unexpected load term {factors} x^{k}")


def point_field(k, factors):
    """Field value at each point of a point set (an n_p column or the coordinate vector)."""
    if not factors:
        if k == 1:
            return modal.xP
        raise modal.IntegrationError("unexpected constant in point kinematics")
    if len(factors) != 1 or k:
        raise modal.IntegrationError(f"unexpected point-kinematics term {factors}")
    f = factors[0]
    if f.field == "wc":
        return sp.Rational(-1, 2) * WC_POINTS
    if f.field == "wm":  # the same w̄_c = −½ ηᵀ C̄ η at every point
        return sp.Rational(-1, 2) * modal.etaCbar_eta * modal.ones
    basis, vec = modal.FIELD_BASIS[f.field]
    P = {"psi": modal.psiP, "phi": modal.phiP}
    return P[basis] * modal.VECTORS[vec][0]


#: the n_p-vector (ηᵀ C(x_j) η)_j, computed by the generated code with an einsum
WC_POINTS = sp.MatrixSymbol("etaCeta_P", modal.n_p, 1)
