"""Hard cases stay numerically stable (issue 4): the failures are the models' physics, never the numerics.

The long cases are marked `slow` (make test-all); each also has a short twin in the default run.
They use the compiled backend (C, `COMPILED`; skipped without a C compiler) where they integrate
long horizons; the static condensation (axial='quasistatic') has no C form and runs on NumPy.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexbeam
from flexbeam.structure.modes import first_bending_frequency
from flexbeam.scenes import builtin_scene
from flexbeam.runtime.simulate import default_method

from conftest import COMPILED, requires_cc

FAST = COMPILED
pytestmark = requires_cc


def rel_drift(x, start=0):
    x = np.asarray(x)[start:]
    return float((x.max() - x.min()) / abs(x[0]))


def linear_growth_rate(model, theta_dot):
    """Largest real eigenvalue of the generated model linearised about a steady spin θ̇
    (axial dofs at their static stretch): the derived prediction of the divergence rate."""
    n = model.n
    nu = np.zeros(n)
    nud = np.zeros(n)
    nud[2] = theta_dot
    if model.n_axial:
        K = model.stiffness(nud)
        Q = model.forces(nu, nud)
        iq = slice(3, 3 + model.n_axial)
        nu[iq] = np.linalg.solve(K[iq, iq], Q[iq])
    M, f = model.rhs(nu, nud)
    nudd = np.linalg.solve(M, f)
    Jp, Jv = model.residual_jacobians(nu, nud, nudd)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(M, Jp)
    A[n:, n:] = -np.linalg.solve(M, Jv)
    return float(np.max(np.linalg.eigvals(A).real))


def rotary_corrected_frequency(model):
    """First bending frequency with rotary inertia, from the generated M and K at rest."""
    n, nb = model.n, model.n_bending
    M = model.mass_matrix(np.zeros(n))[n - nb:, n - nb:]
    K = model.stiffness(np.zeros(n))[n - nb:, n - nb:]
    return float(np.sqrt(np.min(np.linalg.eigvals(np.linalg.solve(M, K)).real)))


def fitted_growth(res, lo=0.3, hi=3.0, t_min=0.0):
    """Exponential rate of the mode-1 deflection while it grows from `lo` to `hi` metres (after t_min)."""
    col = res.columns()
    tip = res.model.points([0.5 * res.model.beam.length]).phi[0, 0]
    d = np.abs(col["eta1"] * tip)
    d[col["t"] < t_min] = 0.0
    i0 = np.argmax(d > lo)
    i1 = np.argmax(d > hi)
    assert 0 < i0 < i1, "the deflection did not grow through the fit window"
    t, y = col["t"][i0:i1], np.log(d[i0:i1])
    slope = np.polyfit(t, y, 1)[0]
    return slope, float(np.mean(col["omega"][i0:i1]))


# -- 1. supercritical spin ------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["Z", "Sz"])
def test_zero_order_diverges_at_the_linearised_rate(model):
    """freespin fac 1.2: Z/Sz deflection grows like exp(λt), λ from the generated linearisation
    (with rotary inertia), and λ ≈ √(θ̇² − ω̃₁²) with ω̃₁ the rotary-corrected frequency."""
    sc = builtin_scene("freespin", fac=1.2, t_end=25.0, dt_out=0.05)
    res = flexbeam.simulate(sc, model, n_bending=4, backend=FAST)
    assert res.status in ("success", "diverged"), res.message
    slope, om = fitted_growth(res)
    lam = linear_growth_rate(res.model, om)
    w1r = rotary_corrected_frequency(res.model)
    assert w1r < first_bending_frequency(sc.beam)  # rotary inertia lowers the frequency
    assert abs(slope - lam) < 0.02 * lam
    assert abs(lam - np.sqrt(om**2 - w1r**2)) < 0.01 * lam
    assert any("not positive definite" in m for _, m in res.warnings)


def test_zero_order_spinup_diverges_at_the_linearised_rate():
    """spinup fac 1.2: with a small perturbation (1e-4 m) the deflection is still linear when the
    torque ends at T_e; from then on the spin is steady and the growth rate is the linearised one.
    (With the default 0.1 m the growth happens during the ramp, where θ̇ changes.)"""
    sc = builtin_scene("spinup", fac=1.2, t_end=45.0, dt_out=0.05, perturbation=1e-4)
    res = flexbeam.simulate(sc, "Sz", n_bending=4, backend=FAST)
    slope, om = fitted_growth(res, lo=0.05, hi=3.0, t_min=sc.load_end_time() + 3.0)
    lam = linear_growth_rate(res.model, om)
    assert abs(slope - lam) < 0.02 * lam


def test_first_order_bounded_short():
    """F at fac 1.2 (freespin, 60 s): bounded, energy and angular momentum conserved."""
    sc = builtin_scene("freespin", fac=1.2, t_end=60.0)
    res = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, backend=FAST)
    assert res.ok, res.message
    d = np.hypot(res.columns()["xr"] - res.columns()["xc"], res.columns()["yr"] - res.columns()["yc"])
    assert np.all(np.abs(d - 100.0) < 1.0)  # the ends stay on the circle of radius L/2
    assert rel_drift(res.energy) < 1e-6
    assert rel_drift(res.angular_momentum) < 1e-8
    assert not res.warnings


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["freespin", "spinup"])
def test_first_order_bounded_600s(scene):
    sc = builtin_scene(scene, fac=1.2, t_end=600.0)
    res = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, backend=FAST)
    assert res.ok, res.message
    c = res.columns()
    after = c["t"] >= sc.load_end_time()
    d = np.hypot(c["xr"] - c["xc"], c["yr"] - c["yc"])
    assert np.all(np.abs(d[after] - 100.0) < 2.0)
    i0 = int(np.argmax(after))
    assert rel_drift(res.energy, i0) < 1e-6
    assert rel_drift(res.angular_momentum, i0) < 1e-8


# -- 2. exactly critical --------------------------------------------------------------------------------------
def test_exactly_critical_grows_polynomially():
    """At θ̇ = ω₁ exactly (zero-order without rotary inertia, whose critical rate is ω₁), the mode-1
    stiffness vanishes: no solver failure, and the deflection grows at most polynomially."""
    sc = builtin_scene("spinup", fac=1.0, t_end=120.0)
    eff = {"inertial", "centrifugal", "coriolis"}  # Sz without rotary inertia
    res = flexbeam.simulate(sc, effects=eff, n_bending=4, backend=FAST)
    assert res.ok, res.message
    c = res.columns()
    d = np.abs(c["eta1"]) * res.model.points([100.0]).phi[0, 0]
    t = c["t"]
    late = t > 40
    # envelope growth: log-log slope of the running maximum, well below any exponential
    env = np.maximum.accumulate(d[late])
    slope = np.polyfit(np.log(t[late]), np.log(env), 1)[0]
    assert slope < 2.0
    assert env[-1] < 20.0


@pytest.mark.parametrize("model", ["Z", "Sz"])
def test_critical_fac_one_with_rotary_inertia_is_barely_supercritical(model):
    """With rotary inertia the zero-order critical rate is ω̃₁ < ω₁: at fac = 1 the run is slightly
    supercritical; it completes without solver failure and grows at the tiny derived rate."""
    sc = builtin_scene("freespin", fac=1.0, t_end=60.0)
    res = flexbeam.simulate(sc, model, n_bending=4, backend=FAST)
    assert res.ok, res.message
    lam = linear_growth_rate(res.model, float(res.columns()["omega"][0]))
    assert 0 < lam < 0.02
    assert np.max(np.abs(res.columns()["eta1"])) < 10 * abs(res.columns()["eta1"][0])


# -- 3. many modes --------------------------------------------------------------------------------------------
def test_many_modes_build_and_simulate():
    sc = builtin_scene("freespin", fac=0.8, t_end=2.0)
    res = flexbeam.simulate(sc, "F", n_axial=10, n_bending=20, backend=FAST)
    assert res.ok, res.message
    assert res.model.frequencies["axial"][-1] > 1.2e3
    assert rel_drift(res.energy) < 1e-7


def _end_error(a, b):
    ca, cb = a.columns(), b.columns()
    k = min(len(ca["t"]), len(cb["t"]))
    return max(np.max(np.hypot(ca["x" + e][:k] - cb["x" + e][:k], ca["y" + e][:k] - cb["y" + e][:k])) for e in "lr")


@pytest.mark.parametrize("scene, kw", [("transport", {}), ("spinup", {"fac": 0.8})])
def test_modal_convergence_fitted(scene, kw):
    """End-point trajectories converge as n_b grows: fitted log-log slope of error vs n_b."""
    sc = builtin_scene(scene, **kw)
    ref = flexbeam.simulate(sc, "Sz", n_bending=12, backend=FAST, rtol=1e-10)
    ns = [2, 3, 4, 5, 6]
    errs = [_end_error(flexbeam.simulate(sc, "Sz", n_bending=n, backend=FAST, rtol=1e-10), ref) for n in ns]
    slope = np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert slope < -2.0, (errs, slope)
    assert errs[-1] < 0.1 * errs[0]


# -- 4. stiff axial dofs -----------------------------------------------------------------------------------------
def _point_distance(a, b):
    """Largest distance [m] between the tracked points (l, m, r) of two runs on the same times."""
    k = min(len(a.t), len(b.t))
    assert k > 1 and np.allclose(a.t[:k], b.t[:k])
    return max(float(np.max(np.hypot(*(a.points[p][:k] - b.points[p][:k]).T))) for p in ("l", "m", "r"))


def test_stiff_axial_implicit_with_generated_jacobian_short():
    """Radau with the generated Jacobian and with finite differences land on the trajectory of an
    independent explicit DOP853 run held to a much tighter tolerance (measured: 6e-10 m for both,
    where Sz instead of F is 0.1 m off)."""
    sc = builtin_scene("transport", t_end=30.0)
    ax = dict(axial="dynamic")  # the stiff axial dofs integrated (the default would reduce them here)
    res = flexbeam.simulate(sc, "F", n_axial=3, n_bending=4, method="Radau", backend=FAST, **ax)
    assert res.ok and res.method.startswith("Radau")
    assert res.njev > 0 and res.nfev > 0 and res.nlu > 0
    fd = flexbeam.simulate(sc, "F", n_axial=3, n_bending=4, method="Radau", jacobian="fd", backend="numpy", t_end=5.0, **ax)
    assert fd.ok
    ref = flexbeam.simulate(sc, "F", n_axial=3, n_bending=4, method="DOP853", rtol=1e-11, atol=1e-11, backend=FAST, **ax)
    assert ref.ok and len(ref.t) == len(res.t)
    assert _point_distance(res, ref) < 1e-6
    assert _point_distance(fd, ref) < 1e-6


#: Radau rtol 1e-8 vs DOP853 rtol 1e-11 over the 230 s transport (measured 3e-9 m)
LONG_TRANSPORT_TOL = 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("scene, t_end, rtol", [("transport", 230.0, 1e-8), ("freespin", 600.0, 1e-6)])
def test_stiff_axial_implicit_long(scene, t_end, rtol):
    sc = builtin_scene(scene, t_end=t_end)
    res = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, method="Radau", rtol=rtol, backend=FAST, axial="dynamic")
    assert res.ok, res.message
    assert res.njev > 0 and res.nfev > 0
    if scene == "freespin":
        assert rel_drift(res.energy) < 1e-4
    else:  # the whole transport against an explicit DOP853 run at a much tighter tolerance
        ref = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, method="DOP853", rtol=1e-11, atol=1e-11,
                                backend=FAST, axial="dynamic")
        assert ref.ok and _point_distance(res, ref) < LONG_TRANSPORT_TOL


# the static condensation runs on NumPy (no C form): the 230 s transport takes ~30 s there, so slow
@pytest.mark.parametrize("scene, kw, tol", [("freespin", {"t_end": 60.0}, 2e-3),
                                            pytest.param("transport", {}, 1e-3, marks=pytest.mark.slow)])
def test_quasistatic_axial_error_against_dynamic(scene, kw, tol):
    """Static condensation of q against the dynamic F started at the same (equilibrium) axial state."""
    sc = builtin_scene(scene, **kw)
    dyn = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, method="DOP853", axial="dynamic-equilibrium", backend=FAST)
    qs = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, axial="quasistatic", backend="numpy")  # no C form
    assert qs.ok and qs.method.startswith("DOP853")
    assert _end_error(qs, dyn) < tol
    assert np.max(np.abs(qs.columns()["q1"] - dyn.columns()["q1"])) < 0.05 * np.max(np.abs(dyn.columns()["q1"])) + 1e-12


# -- 5. integrator defaults -----------------------------------------------------------------------------------------
def test_default_methods_are_chosen_and_reported():
    spin = builtin_scene("freespin")
    move = builtin_scene("transport")
    sz = flexbeam.load_model("Sz")
    f = flexbeam.load_model("F", n_axial=2)
    assert default_method(sz, "dynamic", move)[0] == "DOP853"
    assert default_method(f, "dynamic", move)[0] == "Radau"  # stiff axial modes, not excited
    assert default_method(f, "dynamic", spin)[0] == "DOP853"  # excited by the spin: resolved anyway
    assert default_method(f, "quasistatic", move)[0] == "DOP853"
    # compiled backend: explicit DOP853 within the stability-cost bound, Radau beyond it
    m, why = default_method(f, "dynamic", move, compiled=True)
    assert m == "DOP853" and "compiled explicit" in why
    f_many = flexbeam.load_model("F", n_axial=20)  # 2445 rad/s: 218x the highest bending frequency
    assert f_many.frequencies["axial"][-1] > 100 * f_many.frequencies["bending"][-1]
    m, why = default_method(f_many, "dynamic", move, compiled=True)
    assert m == "Radau" and "more than 100x" in why
    assert default_method(f_many, "dynamic", spin, compiled=True)[0] == "DOP853"  # excited: resolved anyway
    res = flexbeam.simulate(builtin_scene("endpulse", t_end=1.0), "Sz", n_bending=2)
    assert res.method.startswith("DOP853") and "non-stiff" in res.method_reason
    res = flexbeam.simulate(builtin_scene("endpulse", t_end=1.0), "Sz", n_bending=2, method="RK45")
    assert res.method == "RK45" and res.method_reason == "chosen by the user"


# -- 6. long runs -----------------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_long_free_spin_2000s_energy_drift():
    res = flexbeam.simulate(builtin_scene("freespin", fac=0.8, t_end=2000.0), "F", backend=FAST, axial="dynamic")
    assert res.ok, res.message
    assert rel_drift(res.energy) < 1e-6
    assert rel_drift(res.angular_momentum) < 1e-8


def test_long_free_spin_short_twin_default_settings():
    res = flexbeam.simulate(builtin_scene("freespin", fac=0.8, t_end=200.0), "F", backend=FAST)
    assert res.ok
    assert rel_drift(res.energy) < 1e-7


# -- 7. leaving the range of validity -------------------------------------------------------------------------------------
def test_validity_warnings_and_stop_on_invalid():
    sc = builtin_scene("freespin", fac=1.2, t_end=40.0)
    res = flexbeam.simulate(sc, "Sz", n_bending=4, backend=FAST)
    kinds = [m for _, m in res.warnings]
    assert any("not positive definite" in m for m in kinds)
    assert any("exceeds 5% of L" in m for m in kinds)
    times = [t for t, m in res.warnings if "exceeds" in m]
    assert 5.0 < times[0] < 40.0
    assert np.all(np.isfinite(res.nu))
    stopped = flexbeam.simulate(sc, "Sz", n_bending=4, backend=FAST, stop_on_invalid=True)
    assert stopped.status == "invalid" and stopped.t[-1] <= 0.1 + 1e-9
    assert "stiffness" in stopped.message


def test_first_order_near_axial_critical_rate_warns():
    """F loses definiteness near the first axial frequency (≈122 rad/s): K44 = Kψ − θ̇²Mψψ."""
    sc = builtin_scene("freespin", fac=100.0, t_end=0.05, dt_out=0.01)  # θ̇ ≈ 125.7 rad/s > 122.3
    res = flexbeam.simulate(sc, "F", n_axial=1, n_bending=2, backend=FAST, method="DOP853")
    assert any("not positive definite" in m for _, m in res.warnings)


@pytest.mark.parametrize("t_end", [30.0])
def test_first_order_at_high_spin_bounded(t_end):
    """F at ≈ 5 ω₁ runs and stays bounded (dynamic stiffening)."""
    sc = builtin_scene("freespin", fac=5.0, t_end=t_end)
    res = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, backend=FAST)
    assert res.ok, res.message
    c = res.columns()
    d = np.hypot(c["xr"] - c["xc"], c["yr"] - c["yc"])
    assert np.all(np.abs(d - 100.0) < 2.0)
    assert rel_drift(res.energy) < 1e-6
