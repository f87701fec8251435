"""The runtime (flexbeam.simulate): every built-in scene with every preset, point kinematics,
the rigid-body limit, conservation laws, result bookkeeping and divergence handling.

Fast by construction: short horizons (builtin_scene(name, t_end=...), shortened ramps) and
2-3 bending modes; the one full-length run (transport, 230 s) has no deformation dofs.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import integrate

import flexbeam
from flexbeam.cli import main
from flexbeam.io import read_csv
from flexbeam.structure.modes import axial_modes, bending_modes
from flexbeam.scenes.profiles import SmoothedRampAcceleration
from flexbeam.scenes import builtin_scene

STANDARD = ["t", "xl", "yl", "xm", "ym", "xr", "yr", "xc", "yc", "theta"]
PRESETS = ("Un", "Z", "Sz", "F")
STATUSES = {"success", "diverged", "failed", "invalid"}

#: short versions of the built-in scenes (loads switched on and off inside the horizon)
SHORT = {
    # the whole ramp (start, cruise, stop) in 4 s, with displacements scaled down accordingly
    "transport": {"X_m": 2.0, "Y_m": 2.0, "theta_m": 0.05, "T_e": 3.0, "tau": 1.0, "t_end": 4.0},
    "spinup": {"fac": 0.1, "T_e": 2.0, "t_end": 3.0},
    # Z and F ring their axial mode (centrifugal load from t = 0): Radau needs small steps
    "freespin": {"t_end": 1.0},
    "endpulse": {"duration": 1.0, "t_end": 2.0},
}


def n_axial_for(preset: str) -> int:
    return 0 if preset == "Sz" else 1


def cli_args(scene: str, preset: str, out, n_bending: int = 2, params: dict | None = None):
    args = ["simulate", scene, "--model", preset, "--n-bending", str(n_bending),
            "--n-axial", str(n_axial_for(preset)), "--out", str(out), "--no-progress", "-q"]
    for k, v in (SHORT[scene] if params is None else params).items():
        args += ["--set", f"{k}={v!r}"]
    return args


# --------------------------------------------------------------------------------------------
# 1. every built-in scene with every preset, through the CLI
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("scene", list(SHORT))
def test_every_scene_every_preset_through_cli(tmp_path, scene, preset):
    out = tmp_path / f"{scene}_{preset}.csv"
    assert main(cli_args(scene, preset, out)) == 0
    run = read_csv(out)
    assert list(run)[:10] == STANDARD
    assert run.meta["status"] == "success"
    assert run.meta["model"] == preset
    assert run.meta["partial"] is False
    assert run.meta["dropped_nonfinite_rows"] == 0
    t = run["t"]
    t_end = SHORT[scene]["t_end"]
    np.testing.assert_allclose(t, np.linspace(0.0, t_end, round(t_end / 0.1) + 1), atol=1e-12)
    for name in run:
        assert np.all(np.isfinite(run[name])), name
    # the output of a short run stays near the start: ends at (±100, 0) of a 200 m beam
    assert abs(run["xl"][0] + 100.0) < 1e-3 and abs(run["xr"][0] - 100.0) < 1e-3
    assert np.all(np.hypot(run["xr"] - run["xl"], run["yr"] - run["yl"]) < 200.0 + 1.0)


def test_cli_and_api_agree(tmp_path):
    out = tmp_path / "endpulse.csv"
    assert main(cli_args("endpulse", "F", out)) == 0
    run = read_csv(out)
    res = flexbeam.simulate(builtin_scene("endpulse", **SHORT["endpulse"]), "F", n_axial=1,
                            n_bending=2)
    cols = res.columns()
    assert list(run) == list(cols)
    for name in STANDARD:
        np.testing.assert_array_equal(run[name], cols[name])  # repr round trip is exact


# --------------------------------------------------------------------------------------------
# 2. tracked points: the generated kinematics and an independent hand computation
# --------------------------------------------------------------------------------------------
def _C_by_hand(beam, nb, x):
    """C(x) = ∫_{−L/2}^{x} φ'ᵀφ' dξ by adaptive quadrature (independent of flexbeam.structure.modes' rule)."""
    if x <= -0.5 * beam.length:
        return np.zeros((nb, nb))

    def f(xi):
        d = bending_modes(beam, nb, [xi], deriv=1)[0]
        return np.outer(d, d)

    val, _ = integrate.quad_vec(f, -0.5 * beam.length, x, epsabs=1e-13, epsrel=1e-12)
    return val


def _positions_by_hand(model, nu, xs, foreshortening):
    beam = model.beam
    na, nb = model.n_axial, model.n_bending
    psi = axial_modes(beam, na, xs)
    phi = bending_modes(beam, nb, xs)
    C = [_C_by_hand(beam, nb, x) for x in xs]
    out = np.empty((len(nu), len(xs), 2))
    for i, v in enumerate(nu):
        q, eta = v[3:3 + na], v[3 + na:]
        c, s = math.cos(v[2]), math.sin(v[2])
        for j, x in enumerate(xs):
            u1 = psi[j] @ q - (0.5 * eta @ C[j] @ eta if foreshortening else 0.0)
            u2 = phi[j] @ eta
            out[i, j] = v[0] + c * (x + u1) - s * u2, v[1] + s * (x + u1) + c * u2
    return out


@pytest.fixture(scope="module")
def deformed_runs():
    # a brisk shortened transport: several metres of deflection and visible axial motion
    scene = builtin_scene("transport", X_m=20.0, Y_m=10.0, theta_m=0.5, T_e=3.0, tau=1.0,
                          t_end=3.5, dt_out=0.5)
    # explicit DOP853: the kinematics do not depend on the integrator and it is ~2x cheaper here
    return {p: flexbeam.simulate(scene, p, n_axial=None if p == "Sz" else 2, n_bending=3,
                                 method="DOP853")
            for p in PRESETS}


@pytest.mark.parametrize("preset", PRESETS)
def test_points_match_generated_and_hand_kinematics(deformed_runs, preset):
    res = deformed_runs[preset]
    assert res.ok, res.message
    mdl = res.model
    L = mdl.beam.length
    xs = [-0.5 * L, 0.0, 0.5 * L]
    # the run is actually deformed, so that the comparison means something
    defl = np.abs(res.nu[:, 3 + mdl.n_axial:] @ mdl.points(xs).phi.T)
    assert defl.max() > 1.0
    P = mdl.points(xs)
    gen = np.array([mdl.point_positions(v, P) for v in res.nu])
    stored = np.stack([res.points[k] for k in ("l", "m", "r")], axis=1)
    np.testing.assert_allclose(stored, gen, rtol=0, atol=1e-12)
    fs = "foreshortening" in mdl.effects
    hand = _positions_by_hand(mdl, res.nu, xs, fs)
    np.testing.assert_allclose(gen, hand, rtol=0, atol=1e-9)
    # the foreshortening term is visible here: only F may (and must) contain it
    other = _positions_by_hand(mdl, res.nu, xs, not fs)
    assert np.abs(gen - other).max() > 1e-4
    # the centroid columns are the generalized coordinates
    cols = res.columns()
    np.testing.assert_array_equal(cols["xc"], res.nu[:, 0])
    np.testing.assert_array_equal(cols["theta"], res.nu[:, 2])


def test_axial_dofs_move_in_the_deformed_runs(deformed_runs):
    for p in ("Un", "Z", "F"):
        res = deformed_runs[p]
        assert np.abs(res.nu[:, 3:3 + res.model.n_axial]).max() > 1e-6, p


# --------------------------------------------------------------------------------------------
# 3. rigid body: the analytic motion of the smoothed ramp
# --------------------------------------------------------------------------------------------
def _ramp_by_hand(V, tau, T_e, t):
    """Displacement and velocity of a(t) = (V/τ)(1 − cos 2πt/τ) on [0, τ), −(...)(t − T_e) on
    [T_e, T_e + τ): the double integral written out."""
    w = 2.0 * math.pi / tau

    def up(s):  # ∫∫ of the rising half over [0, s], s in [0, τ]
        return V / tau * (0.5 * s * s - (1.0 - math.cos(w * s)) / w**2)

    def up_v(s):
        return V / tau * (s - math.sin(w * s) / w)

    if t <= tau:
        x, v = up(t), up_v(t)
    else:
        x, v = 0.5 * V * tau + V * (t - tau), V
    if t > T_e:
        s = min(t - T_e, tau)
        x -= up(s) + (t - T_e - s) * V
        v -= up_v(s)
    return x, v


@pytest.fixture(scope="module")
def rigid_transport():
    scene = builtin_scene("transport")  # the full paper case 1, 230 s
    return {p: flexbeam.simulate(scene, p, n_axial=0, n_bending=0) for p in ("Un", "F")}


@pytest.mark.parametrize("preset", ["Un", "F"])
def test_rigid_transport_follows_the_analytic_ramp(rigid_transport, preset):
    res = rigid_transport[preset]
    assert res.ok, res.message
    assert res.model.n == 3
    sc = res.scene
    p = sc.params
    T_e, tau = p["T_e"], p["tau"]
    assert res.t[-1] == pytest.approx(230.0)
    np.testing.assert_allclose(res.points["l"][-1], [200.0, 100.0], atol=1e-6)
    np.testing.assert_allclose(res.points["r"][-1], [200.0, 300.0], atol=1e-6)
    np.testing.assert_allclose(res.points["m"][-1], [200.0, 200.0], atol=1e-6)
    for k, (key, tol) in enumerate((("X_m", 1e-6), ("Y_m", 1e-6), ("theta_m", 1e-8))):
        V = p[key] / T_e
        hand = np.array([_ramp_by_hand(V, tau, T_e, t) for t in res.t])
        prof = SmoothedRampAcceleration(V, tau, T_e)
        np.testing.assert_allclose(hand[:, 0], [prof.displacement(t) for t in res.t],
                                   rtol=0, atol=1e-12 * max(1.0, p[key]))
        np.testing.assert_allclose(hand[:, 1], [prof.velocity(t) for t in res.t], rtol=0,
                                   atol=1e-14 * max(1.0, p[key]))
        np.testing.assert_allclose(res.nu[:, k], hand[:, 0], rtol=0, atol=tol)
        np.testing.assert_allclose(res.nud[:, k], hand[:, 1], rtol=0, atol=tol)
    # rigid: the three points stay 100 m from the centroid, on the line of the frame angle
    c, s = np.cos(res.nu[:, 2]), np.sin(res.nu[:, 2])
    np.testing.assert_allclose(res.points["r"] - res.nu[:, :2], 100.0 * np.c_[c, s], atol=1e-9)


# --------------------------------------------------------------------------------------------
# 4. conservation in a free run
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("preset,n_axial,method", [("F", 1, "DOP853"), ("Sz", None, None)])
def test_free_spin_conserves_energy_and_momenta(preset, n_axial, method):
    scene = builtin_scene("freespin", t_end=10.0, dt_out=0.5)
    res = flexbeam.simulate(scene, preset, n_axial=n_axial, n_bending=3, method=method)
    assert res.ok, res.message
    E, H = res.energy, res.angular_momentum
    assert E[0] > 1e5 and H[0] > 1e6  # ½ J ω² and J ω at 0.8 ω_c
    assert np.abs(E / E[0] - 1.0).max() < 1e-7
    assert np.abs(H / H[0] - 1.0).max() < 1e-7
    # zero net force: the centroid stays at rest at the origin
    p = np.array([res.model.linear_momentum(v) for v in res.nud])
    assert np.abs(p).max() < 1e-9
    assert np.abs(res.nu[:, :2]).max() < 1e-9
    # the run did something: the beam turned and its modes moved
    assert res.nu[-1, 2] > 8.0
    assert np.ptp(res.nu[:, 3 + res.model.n_axial]) > 1.0


def test_free_spin_conserves_with_the_implicit_method():
    # F with an axial dof: Radau with the generated Jacobian; a short horizon. (The default here is
    # DOP853: the spin excites the undamped axial vibration, see simulate.default_method.)
    res = flexbeam.simulate(builtin_scene("freespin", t_end=1.0), "F", n_axial=1, n_bending=3, method="Radau",
                            axial="dynamic")
    assert res.method == "Radau" and res.njev > 0 and res.nlu > 0
    assert np.abs(res.energy / res.energy[0] - 1.0).max() < 1e-7
    assert np.abs(res.angular_momentum / res.angular_momentum[0] - 1.0).max() < 1e-7


# --------------------------------------------------------------------------------------------
# 5. bookkeeping, divergence and the partial result files
# --------------------------------------------------------------------------------------------
def test_result_bookkeeping():
    res = flexbeam.simulate(builtin_scene("endpulse", **SHORT["endpulse"]), "F", n_axial=1,
                            n_bending=2)
    assert res.status == "success" and res.ok
    assert res.nfev > 0 and res.nsteps > 0 and res.cpu_time > 0 and res.wall_time > 0
    assert res.method.startswith("Radau") and "axial" in res.method_reason
    meta = res.meta()
    text = json.dumps(meta, allow_nan=False)  # plain JSON, no NumPy types
    back = json.loads(text)
    assert back["status"] == "success" and back["model"] == "F" and back["scene"] == "endpulse"
    assert back["n_axial"] == 1 and back["n_bending"] == 2
    assert back["t_reached"] == pytest.approx(2.0)
    assert back["params"]["duration"] == 1.0
    assert set(back["effects"]) == set(flexbeam.PRESETS["F"])
    cols = res.columns()
    assert list(cols)[:10] == STANDARD
    assert all(len(v) == len(res.t) for v in cols.values())


# Sz at fac = 1.5 does NOT reach the divergence threshold (deflection > L): angular momentum is
# conserved and m33 grows with η², so θ̇ falls back towards ω_1 and the growth saturates
# (about 130 m, bounded).  At fac = 3 the deflection passes L within 3 s.
DIVERGING = {"fac": 3.0, "t_end": 60.0}


def test_divergence_is_a_status_not_an_exception():
    res = flexbeam.simulate(builtin_scene("freespin", **DIVERGING), "Sz", n_bending=2)
    assert res.status == "diverged" and not res.ok
    assert "diverge" in res.message
    assert 0.5 < res.t[-1] < 60.0
    assert len(res.t) == len(res.nu) == len(res.energy) and len(res.t) > 5
    for arr in (res.t, res.nu, res.nud, res.energy, res.angular_momentum, *res.points.values()):
        assert np.all(np.isfinite(arr))
    # it was growing: the last sample is far beyond the small-deformation range
    phi_r = res.model.points([100.0]).phi[0]
    assert abs(res.nu[-1, 3:] @ phi_r) > 50.0
    assert any("deflection" in m for _, m in res.warnings)
    meta = json.loads(json.dumps(res.meta(), allow_nan=False))
    assert meta["status"] == "diverged" and meta["t_reached"] < 60.0


def test_stop_on_invalid_gives_status_invalid():
    res = flexbeam.simulate(builtin_scene("freespin", fac=1.5, t_end=10.0), "Sz", n_bending=2,
                            stop_on_invalid=True)
    assert res.status == "invalid" and res.status in STATUSES and not res.ok
    assert res.t[-1] < 1.0 and "stiffness" in res.message


def test_cli_divergence_exit_3_and_partial_files(tmp_path, capsys):
    out = tmp_path / "spin.csv"
    out.write_text("previous good result\n")
    args = cli_args("freespin", "Sz", out, params=DIVERGING)
    assert main(args) == 3
    err = capsys.readouterr().err
    assert "diverged" in err and "left untouched" in err
    assert out.read_text() == "previous good result\n"
    assert not (tmp_path / "spin.meta.json").exists()
    partial = tmp_path / "spin.partial.csv"
    run = read_csv(partial)
    assert list(run)[:10] == STANDARD
    assert run.meta["status"] == "diverged" and run.meta["partial"] is True
    assert run.meta["intended_output"] == "spin.csv"
    assert 5 < len(run["t"]) and run["t"][-1] < 60.0
    for name in run:
        assert np.all(np.isfinite(run[name])), name
