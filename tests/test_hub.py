"""The hub with cantilevered appendages (issue 13): generated hub models against hand-written terms
(tests/handwritten_hub.py) and against physics (clamped-free frequencies, the rotating cantilever's
Southwell coefficient, conservation, the symmetric pair on a free hub = the free-free beam)."""

from __future__ import annotations

import importlib
import itertools

import numpy as np
import pytest

import flexbeam_generated as gen
from flexbeam.scenes.hub import Appendage, ConstantRate, Hub, HubScene, KaneSpinUp, kane_beam, kane_scene
from flexbeam.runtime.hub import load_hub_model
from flexbeam.runtime.simulate import simulate
from flexbeam.structure.modes import Beam, bending_frequencies, cantilever_roots

import handwritten_hub as hwh
from test_generated import ALL_SETS, random_integrals, rel, sizes


def hub_module(effects):
    return importlib.import_module("flexbeam_generated." + gen.CONFIGURATIONS["hub"][frozenset(effects)])


def random_hub_integrals(rng, na, nb):
    I = random_integrals(rng, na, nb)
    I.S0 = rng.uniform(-50, 50)
    I.Spsi = rng.standard_normal(na)
    I.Sphi = rng.standard_normal(nb)
    a = rng.standard_normal((nb, nb))
    I.Cmean = (a + a.T) / 2
    I.Mh, I.Jh = rng.uniform(10, 100), rng.uniform(10, 100)
    return I


def test_descriptions_are_registered():
    assert set(gen.DESCRIPTIONS) == {"floating", "hub"}
    assert gen.DESCRIPTIONS["hub"]["attachment"] == "clamped"
    assert set(gen.CONFIGURATIONS["hub"]) == set(gen.MODULES)


@pytest.mark.parametrize("effects", ALL_SETS, ids=lambda s: gen.CONFIGURATIONS["hub"][s])
def test_every_hub_effect_set_equals_handwritten(effects):
    rng = np.random.default_rng(13)
    mod = hub_module(effects)
    na, nb = sizes(effects, 3)
    for _ in range(2):
        I = random_hub_integrals(rng, na, nb)
        nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
        assert rel(mod.mass_matrix(nu, I), hwh.mass_matrix(nu, I, effects)) < 1e-12
        M, f = mod.rhs(nu, nud, I)
        assert rel(M, hwh.mass_matrix(nu, I, effects)) < 1e-12
        assert rel(f, hwh.rhs_f(nu, nud, I, effects)) < 1e-12
        E = mod.kinetic_energy(nu, nud, I) + mod.potential_energy(nu, I)
        assert abs(E - hwh.energy(nu, nud, I, effects)) < 1e-10 * max(1.0, abs(E))


def test_handwritten_hub_pass_can_fail():
    """The comparison sees a wrong sign of one hub term (S0's centripetal force)."""
    rng = np.random.default_rng(5)
    eff = frozenset(gen.PRESETS["F"])
    na, nb = sizes(eff, 2)
    I = random_hub_integrals(rng, na, nb)
    nu, nud = rng.standard_normal(3 + na + nb), rng.standard_normal(3 + na + nb)
    _, f = hub_module(eff).rhs(nu, nud, I)
    I.S0 = -I.S0
    assert rel(f, hwh.rhs_f(nu, nud, I, eff)) > 1e-3


def test_clamped_free_frequencies_at_rest():
    """Prescribed hub at rest, no rotary inertia: the cantilever's frequencies (β_i L)² sqrt(EI / (ρA L⁴))."""
    beam = kane_beam()
    m = load_hub_model(Hub(), {"axial", "inertial", "centrifugal", "coriolis", "foreshortening"}, n_axial=2,
                       n_bending=5, appendages=(Appendage(beam),))
    w = m.frequencies(0.0)
    beta = cantilever_roots(5)
    exact = beta**2 * np.sqrt(beam.EI / (beam.mass / beam.length * beam.length**4))
    assert np.allclose(np.sort(w)[:5], exact, rtol=1e-9)
    assert abs(exact[0] - 3.80) < 0.005  # issue 13's ω₁ = 3.80 rad/s


@pytest.mark.parametrize("radius", [0.0, 2.0])
def test_rotating_cantilever_in_plane_frequency(radius):
    """F about a steady spin Ω: ω² = ω₀² + (K − 1) Ω² with the Southwell coefficient K of the rotating
    cantilever, computed here independently by a Rayleigh–Ritz on the centrifugal tension
    T(x) = ρAΩ²((r+L)² − x²)/2 with the clamped-free modes of another library path (polynomials);
    Z: ω² = ω₀² − Ω² (no stiffening)."""
    beam = kane_beam()
    L, rhoA, EI = beam.length, beam.mass / beam.length, beam.EI
    Om = 3.0
    mF = load_hub_model(Hub(radius=radius), {"inertial", "centrifugal", "coriolis", "foreshortening"},
                        n_bending=8, appendages=(Appendage(beam),))
    mZ = load_hub_model(Hub(radius=radius), {"inertial", "centrifugal", "coriolis"}, n_bending=8, appendages=(Appendage(beam),))
    # independent Ritz with polynomial shapes s^2..s^9 (s = (x - r)/L), Gauss quadrature
    xg, wg = np.polynomial.legendre.leggauss(60)
    s = 0.5 * (xg + 1.0)
    w = 0.5 * wg
    x = radius + L * s
    pw = np.arange(2, 10)
    phi = s[:, None] ** pw
    dphi = pw * s[:, None] ** (pw - 1) / L
    ddphi = pw * (pw - 1) * s[:, None] ** np.clip(pw - 2, 0, None) / L**2
    Mr = (phi * (rhoA * L * w)[:, None]).T @ phi
    Kr = (ddphi * (EI * L * w)[:, None]).T @ ddphi
    T = 0.5 * rhoA * Om**2 * ((radius + L) ** 2 - x**2)
    Gr = (dphi * (T * L * w)[:, None]).T @ dphi
    from scipy.linalg import eigh

    w0 = np.sqrt(eigh(Kr, Mr, eigvals_only=True)[0])
    wF_ref = np.sqrt(eigh(Kr + Gr - Om**2 * Mr, Mr, eigvals_only=True)[0])
    wF = np.sort(mF.frequencies(Om))[0]
    wZ = np.sort(mZ.frequencies(Om))[0]
    # the rotary-inertia-free F model (rotary off above) vs the Ritz reference
    assert abs(wF - wF_ref) < 1e-4 * wF_ref
    assert abs(wZ - np.sqrt(w0**2 - Om**2)) < 1e-4 * w0
    if radius == 0.0:  # the textbook Southwell coefficient of mode 1 (small Ω): K = 1.1933
        small = 0.05
        K = (np.sort(mF.frequencies(small))[0] ** 2 - np.sort(mF.frequencies(0.0))[0] ** 2) / small**2 + 1.0
        assert abs(K - 1.1933) < 2e-3


@pytest.mark.parametrize("preset", ["Un", "Z", "Sz", "F"])
def test_free_hub_conserves_energy_and_angular_momentum(preset):
    """A free hub with two unequal appendages, spinning and deformed, no loads: the energy and the
    angular momentum about the fixed origin are conserved (the hub centre moves: the pair is not
    symmetric)."""
    beam = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    apps = (Appendage(beam, 0.0), Appendage(Beam(length=8.0, mass=8.0, area=4e-4, inertia=2e-7, youngs_modulus=5e10), 2.0))
    sc = HubScene("spin", "", Hub(radius=1.0, mass=50.0, inertia=40.0), apps, t_end=0.5, dt_out=0.5)
    m = load_hub_model(sc, preset, n_axial=1 if preset != "Sz" else None, n_bending=2)
    # initial spin and a deformation: start the integrator from a non-trivial state
    y0 = np.zeros(2 * m.n)
    rng = np.random.default_rng(3)
    y0[3:m.n] = 0.05 * rng.standard_normal(m.n - 3)
    y0[m.n + 2] = 0.8
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        M, f = m.rhs(y[:m.n], y[m.n:])
        return np.concatenate([y[m.n:], np.linalg.solve(M, f)])

    sol = solve_ivp(rhs, (0, 0.5), y0, method="DOP853", rtol=1e-10, atol=1e-12)
    E = [m.energy(y[:m.n], y[m.n:]) for y in sol.y.T]
    assert np.ptp(E) < 1e-6 * abs(E[0])
    if m.effects >= {"inertial", "centrifugal", "coriolis"} or not m.effects & {"inertial", "centrifugal", "coriolis"}:
        # angular momentum about the fixed origin: p_theta + x_b p_y - y_b p_x (rows x, y are inertial)
        def H(y):
            M, _ = m.rhs(y[:m.n], y[m.n:])
            p = M @ y[m.n:]
            return p[2] + y[0] * p[1] - y[1] * p[0]
        Hs = [H(y) for y in sol.y.T]
        assert np.ptp(Hs) < 1e-6 * abs(Hs[0])


def test_symmetric_pair_on_a_free_hub_is_the_free_free_beam():
    """Two appendages of length L at 0 and π on a massless free hub of radius 0 are one free-free beam
    of length 2L: the pair's frequencies converge to the free-free beam's (mirror image)."""
    half = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    whole = Beam(length=20.0, mass=24.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    m = load_hub_model(Hub(), "Sz", n_bending=10, appendages=(Appendage(half, 0.0), Appendage(half, np.pi)))
    w = m.frequencies(0.0, prescribed=False)
    flex = np.sort(w[w > 1e-6 * w.max()])[:4]
    ref = bending_frequencies(whole, 4)
    assert np.allclose(flex, ref, rtol=2e-3), (flex, ref)


@pytest.mark.parametrize("omega_s", [4.0, 6.0, 10.0])
def test_kane_zero_order_diverges_first_order_bounded(omega_s):
    """Issue 13: every Ω_s of 4, 6, 10 rad/s exceeds ω₁ = 3.80 rad/s: the zero-order model diverges
    after the spin-up passes ω₁, the first-order one stays bounded (|tip_v| well below 1 m)."""
    sc = kane_scene(omega_s, t_end=20.0, dt_out=0.1)
    rZ = simulate(sc, "Sz", n_bending=4)
    assert rZ.status == "diverged"
    rF = simulate(sc, {"inertial", "centrifugal", "coriolis", "foreshortening", "rotary"}, n_bending=4)
    assert rF.ok
    assert np.abs(rF.columns()["tip_v"]).max() < 1.0


# -- docs/hub.md: the Kane figures and tables come from docs/data/hub_kane.json ---------------------------
def _hub_data():
    import json

    from flexbeam.reports import hub_report
    return hub_report, json.loads(hub_report.DATA.read_text())


def test_hub_doc_shows_the_data_and_f_matches_ancf():
    hr, data = _hub_data()
    doc = hr.DOC.read_text()
    assert hr.render_doc(doc, data) == doc, "docs/hub.md is stale: run python -m flexbeam.reports.hub_report --render-only"
    assert hr.FIGURE.exists()
    assert [c["omega_s"] for c in data["curves"]] == [4.0, 6.0, 10.0]
    for c in data["curves"]:
        assert c["F"]["status"] == "success" and c["Z"]["status"] == "diverged"
        assert c["F_vs_ancf_rel"] < 0.01  # F within 1 % of the ANCF peak over the whole run
    rows = data["convergence"]["rows"]
    assert rows[-1]["max_diff"] < rows[0]["max_diff"]  # converges in the modes


@pytest.mark.slow
def test_hub_data_reproduces():
    """The committed data are what the code gives now (F at Ω_s = 6 with the report's settings)."""
    hr, data = _hub_data()
    c = next(c for c in data["curves"] if c["omega_s"] == 6.0)
    r = simulate(kane_scene(6.0, t_end=20.0, dt_out=0.05), "F", n_axial=hr.N_AXIAL, n_bending=hr.N_BENDING)
    v = r.columns()["tip_v"]
    assert np.abs(v - np.asarray(c["F"]["tip_v"])).max() < 1e-5


def test_kane_scene_from_the_cli_and_toml(tmp_path):
    """flexbeam simulate kane writes tip_u/tip_v; a [hub]/[[appendage]] file validates; mistakes are clear."""
    import subprocess
    import sys

    from flexbeam.errors import SceneError
    from flexbeam.scenes import load_scene

    out = tmp_path / "k.csv"
    p = subprocess.run([sys.executable, "-m", "flexbeam.cli", "simulate", "kane", "--set", "omega_s=6", "--set", "t_end=10",
                        "--model", "Sz", "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 3 and "diverge" in p.stderr  # EXIT_FAILED, as docs/hub.md says
    assert (tmp_path / "k.partial.csv").exists()
    head = (tmp_path / "k.partial.csv").read_text().splitlines()[0].split(",")
    assert head[:5] == ["t", "theta", "theta_dot", "tip_u", "tip_v"]
    from flexbeam.reports.plot import plot_runs

    png = plot_runs([tmp_path / "k.partial.csv"], tmp_path / "k.png")  # the hub figure (tip_v, spin rate)
    assert png.stat().st_size > 10_000
    toml_text = load_scene("kane").to_toml()
    (tmp_path / "kane.toml").write_text(toml_text)
    again = load_scene(tmp_path / "kane.toml")
    assert again.motion == load_scene("kane").motion and again.appendages[0].beam == load_scene("kane").appendages[0].beam
    f = tmp_path / "pair.toml"
    f.write_text('name = "pair"\nt_end = 2.0\n[hub]\nradius = 1.0\nmass = 50.0\ninertia = 20.0\n'
                 'torque = {kind = "cosine_torque", amplitude = 10.0, T_e = 2.0}\n'
                 '[[appendage]]\nangle = 0.0\n[[appendage]]\nangle = 3.141592653589793\nlength = 8.0\n')
    sc = load_scene(f)
    assert len(sc.appendages) == 2 and sc.appendages[1].beam.length == 8.0 and not sc.prescribed
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nt_end = 2.0\n[hub]\nradius = -1.0\nmotion = {kind = "kane", omega_s = 6.0}\n'
                   'torque = 3.0\n[[appendage]]\nlenght = 8.0\n')
    with pytest.raises(SceneError) as e:
        load_scene(bad)
    msg = str(e.value)
    assert "hub.radius" in msg and "lenght" in msg and "length" in msg and "torque" in msg
    with pytest.raises(Exception, match="hub"):
        import flexbeam

        flexbeam.advise(sc)


@pytest.mark.parametrize("argv", [["advise", "kane"]])
def test_free_beam_tools_refuse_hub_scenes_plainly(argv, tmp_path, monkeypatch):
    """The tools that do not know hub scenes yet (docs/ARCHITECTURE.md: the advisor) say so in one message;
    `flexbeam campbell kane` runs (tests/test_hub_linear.py), and so does `flexbeam crosscheck` on a hub scene
    (tests/test_crosscheck_hub.py)."""
    from flexbeam.cli import main

    monkeypatch.chdir(tmp_path)
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(argv)
    assert rc == 2 and "hub" in err.getvalue() and "Traceback" not in err.getvalue()


def test_symmetric_pair_spun_up_moves_like_the_free_free_beam():
    """The mirror image in motion: a torque on a massless free hub with two appendages at 0 and π moves
    their tips like the ends of the free-free beam of twice the length under the same torque as a point
    moment at its middle (inertial positions; the free beam neglects the mean of w_c, the hub model keeps
    it: second order)."""
    import flexbeam
    from flexbeam.scenes.profiles import CosineTorque
    from flexbeam.scenes import PointMoment, Scene

    half = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    whole = Beam(length=20.0, mass=24.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    J = whole.mass * whole.length**2 / 12
    torque = CosineTorque(3.0 * J / 15.0, 15.0)  # a rigid body would reach 3 rad/s (ω₁ of the 20 m beam ≈ 6 rad/s)
    eff = {"inertial", "centrifugal", "coriolis", "foreshortening"}
    pair = HubScene("pair", "", Hub(), (Appendage(half, 0.0), Appendage(half, np.pi)), t_end=20.0, dt_out=0.5,
                    torque=torque)
    rh = simulate(pair, effects=eff, n_bending=4, rtol=1e-7)
    beam = Scene(name="beam", description="", beam=whole, t_end=20.0, dt_out=0.5,
                 point_moments=(PointMoment(0.0, torque, "hub"),))
    rb = flexbeam.simulate(beam, effects=eff, n_bending=8, rtol=1e-7, basis="load-adapted", backend="numpy")
    assert rh.ok and rb.ok
    th, xb, yb = rh.nu[:, 2], rh.nu[:, 0], rh.nu[:, 1]
    u, v = rh.tips[:, 0, 0], rh.tips[:, 0, 1]
    tip = np.stack([xb + np.cos(th) * (10.0 + u) - np.sin(th) * v, yb + np.sin(th) * (10.0 + u) + np.cos(th) * v], 1)
    cb = rb.columns()
    end = np.stack([cb["xr"], cb["yr"]], 1)
    defl = np.abs(v).max()
    assert defl > 0.05  # a real deflection to compare
    assert np.abs(tip - end).max() < 0.01 * defl, (np.abs(tip - end).max(), defl)


def test_output_foreshortening_on_a_hub_adds_w_c_to_the_tips():
    """output_foreshortening on a hub scene (a model without foreshortening, Kane's spin-up): the tips
    move along the boom by w_c = −½ ∫₀ᴸ (∂v/∂x̄)² dx̄, computed here independently from the run's
    bending coordinates and finite differences of the analytic clamped modes, while the dynamics and
    the transverse tip stay those of the plain run."""
    from flexbeam.structure.modes import clamped_bending_modes

    sc = kane_scene(t_end=6.0, dt_out=0.5)
    eff = {"inertial", "centrifugal", "coriolis"}
    plain = simulate(sc, effects=eff, n_bending=4, rtol=1e-9)
    wc = simulate(sc, effects=eff, n_bending=4, rtol=1e-9, output_foreshortening=True)
    assert plain.ok and wc.ok and wc.output_foreshortening and not plain.output_foreshortening
    np.testing.assert_allclose(wc.nu, plain.nu, rtol=0, atol=1e-12)
    np.testing.assert_allclose(wc.tips[:, 0, 1], plain.tips[:, 0, 1], rtol=0, atol=1e-12)
    beam = sc.appendages[0].beam
    L, h = beam.length, 1e-5
    x = np.linspace(0.0, L, 4001)
    dphi = (clamped_bending_modes(beam, 4, np.clip(x + h, 0, L)) - clamped_bending_modes(beam, 4, np.clip(x - h, 0, L))) \
        / (np.clip(x + h, 0, L) - np.clip(x - h, 0, L))[:, None]
    eta = plain.nu[:, 3:7]
    slope = eta @ dphi.T  # (n_t, n_x)
    w_c = -0.5 * np.trapezoid(slope**2, x, axis=1)
    assert np.max(np.abs(w_c)) > 1e-4  # the spin-up bends the boom enough to see it
    du = wc.tips[:, 0, 0] - plain.tips[:, 0, 0]
    np.testing.assert_allclose(du, w_c, rtol=1e-4, atol=1e-9)
