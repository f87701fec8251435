"""The Exudyn ANCF reference of the hub configuration (flexbeam.references.ancf_hub) against physics.

Independent values: the centrifugal stretch of a spinning bar (closed form), a hub at rest, a
modal solution of the linear rotating cantilever written here (clamped-free modes from
1 + cos β cosh β = 0, Galerkin with Gauss quadrature, the centrifugal stiffening from the tension
ρA θ̇² (L² − x²)/2 and the softening −ρA θ̇² w, forced by −ρA x θ̈), the sign of the lag read
from the inertial tip position, a mirror spin-up, and the mesh convergence.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from flexbeam.references.ancf import exudyn_available
from flexbeam.errors import OptionError, ParameterError
from flexbeam.structure.modes import Beam

needs_exudyn = pytest.mark.skipif(not exudyn_available(),
                                  reason="Exudyn (the [crosscheck] extra) is not installed")

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data" / "kane_ancf.json"

# Kane's beam, from its physical data (not through flexbeam.references.ancf_hub.kane_beam)
L, RHO_A, EA, EI = 10.0, 1.2, 2.8e7, 1.4e4
E, RHO = 7e10, 3000.0


def kane_beam() -> Beam:
    return Beam(length=L, mass=RHO_A * L, area=4e-4, inertia=2e-7, youngs_modulus=E)


def kane_theta(omega_s: float, t_s: float):
    """(θ, θ̇, θ̈) of Kane's law, written out again."""
    def f(t):
        if t >= t_s:
            return omega_s * (t - t_s / 2), omega_s, 0.0
        w = 2 * math.pi / t_s
        return (omega_s / t_s * (t**2 / 2 + (math.cos(w * t) - 1) / w**2),
                omega_s / t_s * (t - math.sin(w * t) / w),
                omega_s / t_s * (1 - math.cos(w * t)))
    return f


# ============================================================================================
# the independent modal model of the rotating cantilever (r = 0)
# ============================================================================================
def cantilever_model(n_modes: int = 4, n_gauss: int = 96):
    """(M, K, G, f, tip): Galerkin matrices on the clamped-free modes.

    M = ∫ρA φφ, K = ∫EI φ''φ'', G = ∫ ρA (L² − x²)/2 φ'φ' (the tension per θ̇²), f = ∫ρA x φ,
    tip = φ(L).  Linear transverse equation in the hub frame:
    M η̈ + (K + θ̇² (G − M)) η = −θ̈ f, tip_v = tip · η.
    """
    betas = [brentq(lambda b: math.cos(b) + 1 / math.cosh(b), (i + .5) * math.pi - 1.2,
                    (i + .5) * math.pi + .6) for i in range(n_modes)]
    g, w = np.polynomial.legendre.leggauss(n_gauss)
    x, w = 0.5 * L * (g + 1), 0.5 * L * w
    phi, d1, d2, tip = [], [], [], []
    for b in betas:
        k = b / L
        s = (math.cosh(b) + math.cos(b)) / (math.sinh(b) + math.sin(b))
        phi.append(np.cosh(k * x) - np.cos(k * x) - s * (np.sinh(k * x) - np.sin(k * x)))
        d1.append(k * (np.sinh(k * x) + np.sin(k * x) - s * (np.cosh(k * x) - np.cos(k * x))))
        d2.append(k**2 * (np.cosh(k * x) + np.cos(k * x) - s * (np.sinh(k * x) + np.sin(k * x))))
        tip.append(math.cosh(b) - math.cos(b) - s * (math.sinh(b) - math.sin(b)))
    phi, d1, d2 = np.array(phi), np.array(d1), np.array(d2)
    M = RHO_A * (phi * w) @ phi.T
    K = EI * (d2 * w) @ d2.T
    G = (d1 * (w * RHO_A * (L**2 - x**2) / 2)) @ d1.T
    f = RHO_A * phi @ (w * x)
    return M, K, G, f, np.array(tip), betas


def modal_tip_v(omega_s: float, t_s: float, t_out: np.ndarray, stiffening: bool = True,
                n_modes: int = 4) -> np.ndarray:
    """tip_v of the linear model; stiffening=False drops the tension term G: the
    conventional (zero-order) model, which keeps only the softening −θ̇² M."""
    M, K, G, f, tip, _ = cantilever_model(n_modes)
    Minv = np.linalg.inv(M)
    prof = kane_theta(omega_s, t_s)
    n = len(f)

    def rhs(t, y):
        _, thd, thdd = prof(t)
        Kt = K + thd**2 * ((G - M) if stiffening else -M)
        return np.concatenate([y[n:], Minv @ (-thdd * f - Kt @ y[:n])])

    sol = solve_ivp(rhs, (0, float(t_out[-1])), np.zeros(2 * n), method="DOP853",
                    t_eval=t_out, rtol=1e-10, atol=1e-12, max_step=0.05)
    assert sol.success
    return tip @ sol.y[:n]


def test_modal_model_frequencies():
    """The modal model itself: ω₁ = 1.8751² √(EI/ρA L⁴) = 3.80 rad/s, ω₂ = 4.6941² ..."""
    M, K, _, _, _, betas = cantilever_model(4)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    ref = np.array([1.87510407, 4.69409113, 7.85475744, 10.99554073])**2 * math.sqrt(
        EI / (RHO_A * L**4))
    assert np.allclose(np.sqrt(w2), ref, rtol=1e-7)
    assert math.isclose(ref[0], 3.80, abs_tol=0.005)


# ============================================================================================
# fast physics against Exudyn
# ============================================================================================
@needs_exudyn
@pytest.mark.parametrize("radius", [0.0, 2.0])
def test_constant_rate_gives_the_centrifugal_stretch(radius):
    """θ = Ω t from the stretched rotating state: E u'' + ρ Ω² (r + x) = 0, u(0) = 0,
    u'(L) = 0, so u' = c (r (L − x) + (L² − x²)/2) with c = ρΩ²/E and
    u(L) = c (r L²/2 + L³/3) (r = 0: ρΩ²L³/(3E) = 1.43e-3 m at 10 rad/s); strain energy
    EA/2 ∫u'² dx; kinetic energy ½ ρA Ω² ∫(r + x)² dx (both to the stretch's relative size).
    tip_v: zero up to the time-integration error of the start-up at full rate (the
    generalized-α lag of the rigid rotation, second order: 4x smaller at half the step)."""
    from flexbeam.references.ancf_hub import constant_rate, simulate_hub

    om = 10.0
    kw = dict(radius=radius, elements=8, t_end=1.0, dt_out=0.05)
    r = simulate_hub(constant_rate(om), kane_beam(), step=5e-4, **kw)
    r2 = simulate_hub(constant_rate(om), kane_beam(), step=1e-3, **kw)
    assert r.ok and r2.ok, r.message
    u_exact = RHO * om**2 * (radius * L**2 / 2 + L**3 / 3) / E
    assert np.allclose(r.tip_u, u_exact, rtol=2e-3, atol=0)
    assert np.max(np.abs(r.tip_v)) < 1e-4
    ratio = np.max(np.abs(r2.tip_v)) / np.max(np.abs(r.tip_v))
    assert 3.0 < ratio < 5.0
    c = RHO * om**2 / E
    xg, wg = np.polynomial.legendre.leggauss(8)
    x, wg = 0.5 * L * (xg + 1), 0.5 * L * wg
    U = 0.5 * EA * float(np.sum(wg * (c * (radius * (L - x) + (L**2 - x**2) / 2))**2))
    T = 0.5 * RHO_A * om**2 * float(np.sum(wg * (radius + x)**2))
    assert np.allclose(r.strain, U, rtol=5e-3)
    assert np.allclose(r.kinetic, T, rtol=1e-3)
    assert np.allclose(r.theta, om * r.t) and np.allclose(r.theta_d, om)


@needs_exudyn
@pytest.mark.parametrize("radius", [0.0, 1.5])
def test_hub_at_rest_gives_no_deflection(radius):
    from flexbeam.references.ancf_hub import at_rest, simulate_hub

    r = simulate_hub(at_rest(), kane_beam(), radius=radius, elements=4, step=5e-3, t_end=2.0,
                     dt_out=0.1)
    assert r.ok and len(r.t) == 21
    assert np.max(np.abs(r.tip_u)) < 1e-12 and np.max(np.abs(r.tip_v)) < 1e-12
    assert np.max(r.kinetic) < 1e-20


@needs_exudyn
def test_slow_spin_up_matches_the_linear_modal_solution():
    """Ω_s = 0.05 rad/s (θ̇ ≪ ω₁: stiffening negligible, deflection 5 mm): tip_v against the
    modal solution of this file, during the spin-up and the free vibration after it."""
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    om, ts = 0.05, 15.0
    r = simulate_hub(kane_profile(om, ts), kane_beam(), elements=8, step=2e-3, t_end=20.0,
                     dt_out=0.05)
    assert r.ok, r.message
    ref = modal_tip_v(om, ts, r.t)
    peak = float(np.max(np.abs(ref)))
    assert 3e-3 < peak < 1e-2
    assert np.max(np.abs(r.tip_v - ref)) < 1e-3 * peak
    # the linear quasi-static deflection under the load −ρA θ̈ x at T_s/2 (θ̈ = 2Ω_s/T_s):
    # 11 q L⁴/(120 EI) with q = ρA θ̈ L, i.e. a tip lag (negative)
    i = int(np.argmin(np.abs(r.t - ts / 2)))
    qs = -11 * RHO_A * (2 * om / ts) * L * L**4 / (120 * EI)
    assert r.tip_v[i] == pytest.approx(qs, rel=0.05)


@needs_exudyn
def test_spin_up_in_plus_theta_lags_the_tip_and_mirrors():
    """Sign convention: a spin-up in +θ leaves the tip behind the root direction -- read from
    the inertial tip position (its polar angle below θ) -- i.e. tip_v < 0; the spin-up in −θ is
    the mirror image (tip_u equal, tip_v opposite)."""
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    kw = dict(elements=4, step=2e-3, t_end=7.5, dt_out=0.25)
    plus = simulate_hub(kane_profile(2.0), kane_beam(), **kw)
    minus = simulate_hub(kane_profile(-2.0), kane_beam(), **kw)
    assert plus.ok and minus.ok
    N = plus.elements
    xt, yt = plus.Q[:, 4 * N], plus.Q[:, 4 * N + 1]
    lag = np.arctan2(yt, xt) - plus.theta
    assert np.all(lag[plus.t >= 1.5] < -1e-3)  # from t = 1.5 s on (θ̈ grows as t²)
    assert np.all(plus.tip_v[plus.t >= 1.5] < -0.01)
    assert np.allclose(np.sin(lag) * np.hypot(xt, yt), plus.tip_v, atol=1e-12)
    assert np.allclose(minus.tip_v, -plus.tip_v, atol=1e-9)
    assert np.allclose(minus.tip_u, plus.tip_u, atol=1e-10)


@needs_exudyn
def test_kane_omega6_against_the_first_order_linear_model_and_two_meshes():
    """Ω_s = 6 rad/s (above ω₁ = 3.80 rad/s): the ANCF beam stays bounded and follows the
    linear first-order (stiffened) modal model of this file to 0.5 % of the peak, not the
    unstiffened one; 4 and 8 elements agree to 1 mm."""
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    kw = dict(step=2e-3, t_end=20.0, dt_out=0.05)
    coarse = simulate_hub(kane_profile(6.0), kane_beam(), elements=4, **kw)
    fine = simulate_hub(kane_profile(6.0), kane_beam(), elements=8, **kw)
    assert coarse.ok and fine.ok
    assert np.max(np.abs(coarse.tip_v - fine.tip_v)) < 1e-3
    ref = modal_tip_v(6.0, 15.0, fine.t)
    peak = float(np.max(np.abs(ref)))
    assert np.max(np.abs(fine.tip_v - ref)) < 5e-3 * peak
    zero = modal_tip_v(6.0, 15.0, fine.t, stiffening=False)
    assert np.max(np.abs(zero)) > 100.0  # the conventional model diverges (θ̇ > ω₁)
    # bounded, lags during the spin-up, returns near zero afterwards
    assert -0.7 < float(np.min(fine.tip_v)) < -0.45
    assert np.max(np.abs(fine.tip_v[fine.t >= 15.0])) < 0.02


# ============================================================================================
# options, errors, CLI
# ============================================================================================
def test_profile_values():
    from flexbeam.references.ancf_hub import kane_profile

    p, ref = kane_profile(6.0, 15.0), kane_theta(6.0, 15.0)
    for t in (0.0, 1.0, 7.5, 14.999, 15.0, 18.0):
        assert np.allclose(p(t), ref(t), rtol=1e-12, atol=1e-12)
    # continuity at T_s and θ̇ = finite difference of θ
    assert np.allclose(p(15.0 - 1e-9), p(15.0), atol=1e-8)
    for t in (3.0, 10.0, 16.0):
        h = 1e-5
        assert (p(t + h)[0] - p(t - h)[0]) / (2 * h) == pytest.approx(p(t)[1], rel=1e-7)
        assert (p(t + h)[1] - p(t - h)[1]) / (2 * h) == pytest.approx(p(t)[2], abs=1e-6)


@needs_exudyn
@pytest.mark.parametrize("kwargs, err, text", [
    (dict(step=0.03), OptionError, "whole number of steps"),
    (dict(elements=0), OptionError, "elements"),
    (dict(radius=-1.0), ParameterError, "radius"),
    (dict(t_end=0.0), ParameterError, "t_end"),
    (dict(spectral_radius=1.5), OptionError, "spectral_radius"),
])
def test_bad_options(kwargs, err, text):
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    with pytest.raises(err, match=text):
        simulate_hub(kane_profile(6.0), kane_beam(), **{"dt_out": 0.05, **kwargs})


def test_bad_profile():
    from flexbeam.references.ancf_hub import HubProfile, kane_profile, simulate_hub

    with pytest.raises(ParameterError, match="omega_s"):
        kane_profile(float("nan"))
    with pytest.raises(ParameterError, match="t_s"):
        kane_profile(6.0, 0.0)
    with pytest.raises(OptionError, match="HubProfile"):
        simulate_hub(lambda t: (0, 0, 0))
    if exudyn_available():
        with pytest.raises(OptionError, match="theta"):
            simulate_hub(HubProfile(lambda t: (0.1 + t, 1.0, 0.0), "offset", omega0=1.0))


def test_missing_exudyn_is_a_clear_error(monkeypatch, tmp_path, capsys):
    from flexbeam.references.ancf_hub import kane_profile, main, simulate_hub

    monkeypatch.setitem(sys.modules, "exudyn", None)  # import exudyn -> ImportError
    with pytest.raises(OptionError, match=r"pip install 'flexbeam\[crosscheck\]'"):
        simulate_hub(kane_profile(6.0), kane_beam())
    out = tmp_path / "k.json"
    assert main(["--out", str(out)]) == 2
    assert "pip install 'flexbeam[crosscheck]'" in capsys.readouterr().err
    assert not out.exists()


@needs_exudyn
def test_cli_writes_the_json(tmp_path, capsys):
    from flexbeam.references.ancf_hub import main

    out = tmp_path / "k.json"
    rc = main(["--out", str(out), "--omega-s", "1", "2", "--t-end", "1", "--dt-out", "0.1",
               "--elements", "2", "--step", "0.01", "--no-convergence"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "omega_s = 2 rad/s" in err and "wrote" in err
    data = json.loads(out.read_text())
    assert [c["omega_s"] for c in data["curves"]] == [1.0, 2.0]
    c = data["curves"][1]
    assert len(c["t"]) == len(c["tip_v"]) == 11 and c["t"][-1] == pytest.approx(1.0)
    assert c["tip_v_min"] == pytest.approx(min(c["tip_v"]), abs=1e-8)
    assert data["convergence"] is None
    assert not list(tmp_path.glob(".k.json.*"))  # no temporary file left
    assert main(["--out", str(tmp_path / "missing" / "k.json"), "--t-end", "0.1",
                 "--no-convergence"]) == 2
    assert "does not exist" in capsys.readouterr().err


# ============================================================================================
# the committed reference data
# ============================================================================================
def _data() -> dict:
    if not DATA.exists():
        pytest.fail(f"{DATA} is missing: run python -m flexbeam.references.ancf_hub --out {DATA}")
    return json.loads(DATA.read_text())


def test_reference_data_is_converged_and_physical():
    """docs/data/kane_ancf.json: Ω_s = 4, 6, 10 on the stated mesh and step; the convergence
    table shows the reference within 1 mm of the finest mesh and step; every curve is bounded,
    lags (tip_v < 0) during the spin-up and is back within a few mm of zero after T_s."""
    d = _data()
    assert [c["omega_s"] for c in d["curves"]] == [4.0, 6.0, 10.0]
    assert d["t_s"] == 15.0 and d["t_end"] == 20.0 and d["hub_radius"] == 0.0
    assert d["beam"]["rhoA"] == pytest.approx(RHO_A) and d["beam"]["EA"] == pytest.approx(EA)
    assert d["beam"]["EI"] == pytest.approx(EI)
    for c in d["curves"]:
        t, v = np.array(c["t"]), np.array(c["tip_v"])
        assert c["status"] == "success"
        assert np.allclose(np.diff(t), d["dt_out"]) and t[-1] == pytest.approx(20.0)
        assert c["tip_v_min"] == pytest.approx(v.min(), abs=1e-8) and v.min() < -0.2
        assert np.max(np.abs(v[t >= 15.0])) < 0.02 * abs(v.min())
    conv = d["convergence"]
    assert conv["omega_s"] == 6.0
    ref_e = [row for row in conv["elements"] if row["elements"] == d["elements"]]
    ref_h = [row for row in conv["step"] if row["step"] == d["step"]]
    assert ref_e and ref_h
    assert ref_e[0]["vs_finest"]["max_dtip_v"] < 1e-3
    assert ref_h[0]["vs_finest"]["max_dtip_v"] < 1e-3
    six = [c for c in d["curves"] if c["omega_s"] == 6.0][0]
    assert ref_e[0]["tip_v_min"] == pytest.approx(six["tip_v_min"], abs=1e-9)


# ============================================================================================
# slow: the full convergence and the reproduction of the data
# ============================================================================================
@needs_exudyn
@pytest.mark.slow
def test_reference_data_reproduces():
    """One curve of docs/data/kane_ancf.json recomputed with its mesh and step."""
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    d = _data()
    c = [c for c in d["curves"] if c["omega_s"] == 10.0][0]
    r = simulate_hub(kane_profile(10.0, d["t_s"]), kane_beam(), elements=d["elements"],
                     step=d["step"], t_end=d["t_end"], dt_out=d["dt_out"])
    assert np.allclose(r.tip_v, c["tip_v"], atol=1e-6)
    assert np.allclose(r.tip_u, c["tip_u"], atol=1e-8)


@needs_exudyn
@pytest.mark.slow
def test_kane_omega10_against_the_first_order_model_on_16_elements():
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    r = simulate_hub(kane_profile(10.0), kane_beam(), elements=16, step=1e-3, t_end=20.0,
                     dt_out=0.05)
    ref = modal_tip_v(10.0, 15.0, r.t)
    assert np.max(np.abs(r.tip_v - ref)) < 5e-3 * np.max(np.abs(ref))
