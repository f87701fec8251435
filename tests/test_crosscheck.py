"""The Exudyn ANCF cross-check (flexbeam.references.crosscheck, `flexbeam crosscheck`).

The discrete-beam algebra (mass, centroid, mean axis, strain energy, initial state) is NumPy and
always tested.  Everything that runs Exudyn is skipped cleanly when it is missing (install the
extra: pip install 'flexbeam[crosscheck]'; CI does).  Tolerances are justified in
docs/crosscheck.md ("Convergence study and tolerances"):

* the reference error (change when mesh and step are refined once, measured) is ≤ 1.2e-5 m for
  freespin (32 elements, 20 s) and ≤ 4.7e-5 m for endpulse (64 elements vs 128, 10 s); the
  tolerance for "F agrees with ANCF" must sit well above it (here ≥ 200×) so that the test checks
  the model, not the reference;
* F's own measured distance from the reference (0.7–5 mm: truncation to 4 bending modes and the
  neglected mean of the foreshortening w_c) must sit below it with margin;
* TOL = 1 cm = 5e-5 L satisfies both on every scene below; Sz at fac 1.2 is 160 m off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexbeam.references.crosscheck import (AncfMesh, compare_runs, default_step, exudyn_available,
                                 initial_rows)
from flexbeam.structure.modes import Beam, bending_modes, first_bending_frequency
import flexbeam  # noqa: E402
from flexbeam.scenes import builtin_scene

needs_exudyn = pytest.mark.skipif(not exudyn_available(),
                                  reason="Exudyn missing: pip install 'flexbeam[crosscheck]'")

#: F vs ANCF, position of the ends and the midpoint, and their deflection relative to the mean
#: axis [m] (see the module docstring)
TOL_F = 0.01
BEAM = Beam.paper()


def _rows_of_straight(mesh: AncfMesh, angle: float = 0.0, stretch: float = 1.0,
                      centre=(0.0, 0.0)) -> np.ndarray:
    A = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    Q = np.zeros((mesh.n_rows, 2))
    Q[0::2, 0] = stretch * mesh.s
    Q[1::2, 0] = stretch
    return Q @ A.T + np.outer(mesh.t, centre)


# ============================================================================================
# the discrete beam (no Exudyn needed)
# ============================================================================================
@pytest.mark.parametrize("n", [4, 7, 32])
def test_mesh_mass_centroid_inertia_exact(n):
    mesh = AncfMesh(BEAM, n)
    assert mesh.mass == pytest.approx(BEAM.mass, rel=1e-13)
    Q = _rows_of_straight(mesh, 0.3, centre=(5.0, -2.0))
    assert mesh.centroid(Q) == pytest.approx([5.0, -2.0], abs=1e-10)
    S = mesh.second_moment(Q)
    assert np.trace(S) == pytest.approx(BEAM.J_s, rel=1e-12)
    assert mesh.mean_axis(Q, 0.0) == pytest.approx(0.3, abs=1e-13)
    # the best-fit line is defined modulo pi: the branch nearest the reference is returned
    assert mesh.mean_axis(Q, 2 * math.pi) == pytest.approx(0.3 + 2 * math.pi, abs=1e-12)
    assert mesh.mean_axis(Q, 0.3 + math.pi) == pytest.approx(0.3 + math.pi, abs=1e-12)


def test_mesh_rigid_motion_energy_and_momentum():
    mesh = AncfMesh(BEAM, 16)
    Q = _rows_of_straight(mesh, 0.7, centre=(1.0, 2.0))
    assert mesh.strain_energy(Q) == pytest.approx(0.0, abs=1e-9)
    w, v = 0.9, np.array([0.3, -0.2])
    R = mesh.relative(Q, mesh.centroid(Q))
    E = np.array([[0.0, -1.0], [1.0, 0.0]])
    V = np.outer(mesh.t, v) + w * R @ E.T
    assert mesh.kinetic_energy(V) == pytest.approx(
        0.5 * BEAM.mass * v @ v + 0.5 * BEAM.J_s * w**2, rel=1e-12)
    assert mesh.angular_momentum(Q, V) == pytest.approx(BEAM.J_s * w, rel=1e-12)
    assert mesh.centroid(V) == pytest.approx(v, abs=1e-12)


def test_mesh_strain_energy_stretch_and_arc():
    mesh = AncfMesh(BEAM, 32)
    lam = 1.001
    Q = _rows_of_straight(mesh, 0.2, stretch=lam)
    assert mesh.strain_energy(Q) == pytest.approx(0.5 * BEAM.EA * (lam - 1) ** 2 * BEAM.length,
                                                  rel=1e-10)
    # an inextensible circular arc of radius R: U = EI L / (2 R^2) (cubic interpolation error)
    Rad = 400.0
    phi = mesh.s / Rad
    Q = np.zeros((mesh.n_rows, 2))
    Q[0::2] = np.column_stack([Rad * np.sin(phi), Rad * (1 - np.cos(phi))])
    Q[1::2] = np.column_stack([np.cos(phi), np.sin(phi)])
    assert mesh.strain_energy(Q) == pytest.approx(BEAM.EI * BEAM.length / (2 * Rad**2),
                                                  rel=1e-6)


@needs_exudyn
def test_point_interpolation_and_stability_limit():
    mesh = AncfMesh(BEAM, 5)  # x = 0 inside an element
    Q = _rows_of_straight(mesh, 0.0)
    xs = [-100.0, -37.0, 0.0, 12.5, 100.0]
    assert (mesh.point_matrix(xs) @ Q)[:, 0] == pytest.approx(xs, abs=1e-12)
    # measured here: RK4 limit 2.38e-4 s for 32 elements (axial-dominated), the default step
    # just under it and a whole fraction of dt_out
    step, limit = default_step(BEAM, 32, 0.1)
    assert limit == pytest.approx(2.379e-4, rel=1e-3)
    assert 0.8 * limit < step < limit
    assert 0.1 / step == pytest.approx(round(0.1 / step), abs=1e-9)
    step64, limit64 = default_step(BEAM, 64, 0.1)
    assert limit64 == pytest.approx(limit / 2, rel=1e-2)


def _assembled_max_frequency(mesh: AncfMesh) -> float:
    """Independent of Exudyn: the linear axial and bending stiffness of the cubic Hermite chain
    assembled by hand (Gauss 4), the highest generalized eigenvalue with the consistent mass."""
    from scipy.linalg import eigh

    from flexbeam.references.ancf import _gauss, _hermite

    ka, kb = np.zeros_like(mesh.Ms), np.zeros_like(mesh.Ms)
    xg, wg = _gauss(4, mesh.h)
    D1, D2 = _hermite(xg, mesh.h, 1), _hermite(xg, mesh.h, 2)
    for e in range(mesh.N):
        r = mesh.elem_rows[e]
        ka[np.ix_(r, r)] += BEAM.EA * (D1.T * wg) @ D1
        kb[np.ix_(r, r)] += BEAM.EI * (D2.T * wg) @ D2
    top = [eigh(k, mesh.Ms, eigvals_only=True)[-1] for k in (ka, kb)]
    return math.sqrt(max(top))


@needs_exudyn
@pytest.mark.parametrize("n", [4, 32])
def test_exudyn_eigenvalues_and_energies_match_the_discrete_beam(n):
    """The stability limit comes from Exudyn's ComputeODE2Eigenvalues and the energies of a run
    from its KineticEnergy / PotentialEnergy outputs: both against the exact discrete beam."""
    from flexbeam.references.ancf import _add_cable, _exudyn, exudyn_energies

    mesh = AncfMesh(BEAM, n)
    assert mesh.max_frequency() == pytest.approx(_assembled_max_frequency(mesh), rel=1e-8)
    # a bent, stretched, moving state: Exudyn's energies equal the consistent-mass kinetic
    # energy and the Gauss-rule strain energy of the mesh
    Rad, lam = 300.0, 1.0005
    phi = mesh.s / Rad
    Q = np.zeros((mesh.n_rows, 2))
    Q[0::2] = lam * np.column_stack([Rad * np.sin(phi), Rad * (1 - np.cos(phi))])
    Q[1::2] = lam * np.column_stack([np.cos(phi), np.sin(phi)])
    rng = np.random.default_rng(3)
    V = rng.standard_normal(Q.shape)
    exu, ii = _exudyn()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ref = mesh.straight_reference()
    _, cables = _add_cable(mbs, ii, mesh, ref, np.zeros_like(ref), np.zeros_like(ref))
    mbs.Assemble()
    kin, pot = exudyn_energies(mbs, cables, Q.reshape(-1) - ref.reshape(-1), V.reshape(-1))
    assert kin == pytest.approx(mesh.kinetic_energy(V), rel=1e-10)
    assert pot == pytest.approx(mesh.strain_energy(Q), rel=1e-8)
    assert pot > 0 and kin > 0


@pytest.mark.parametrize("n", [16, 33])
def test_initial_state_matches_the_scene(n):
    scene = builtin_scene("freespin", fac=1.2)
    mesh = AncfMesh(scene.beam, n)
    Q, V, info = initial_rows(scene, mesh)
    rc = mesh.centroid(Q)
    assert rc == pytest.approx([0.0, 0.0], abs=1e-12)
    assert mesh.mean_axis(Q, 0.0) == pytest.approx(0.0, abs=1e-14)
    # the end deflection is the scene's 0.1 m (the shape is the mass-normalised mode 1)
    ends = mesh.point_matrix([-100.0, 100.0]) @ Q
    assert ends[1, 1] == pytest.approx(0.1, rel=1e-6)
    assert ends[0, 1] == pytest.approx(0.1, rel=1e-6)  # mode 1 is symmetric
    # inextensible start: strain energy only from bending, axial part negligible
    nb = bending_modes(scene.beam, 1, [100.0])[0, 0]
    eta = 0.1 / nb
    omega1 = first_bending_frequency(scene.beam)
    U_bend = 0.5 * omega1**2 * eta**2  # mass-normalised mode: U = ω²η²/2
    assert mesh.strain_energy(Q) == pytest.approx(U_bend, rel=1e-3)
    # rigid rotation field about the centroid
    omega = scene.initial.omega
    assert mesh.angular_momentum(Q, V) / np.trace(mesh.second_moment(Q)) == pytest.approx(
        omega, rel=1e-12)
    assert mesh.centroid(V) == pytest.approx([0.0, 0.0], abs=1e-12)


def test_compare_runs_definitions():
    t = np.linspace(0, 1, 11)
    a = {"t": t, "xc": 0 * t, "yc": 0 * t, "theta": 0 * t}
    b = {"t": t, "xc": 0 * t, "yc": 0 * t, "theta": 0 * t + 1e-3}
    for p, x in (("l", -100.0), ("m", 0.0), ("r", 100.0)):
        a["x" + p], a["y" + p] = x + 0 * t, 0 * t
        b["x" + p], b["y" + p] = x + 0 * t, 0.01 + 0 * t
    d = compare_runs(a, b, ("l", "m", "r", "c"))
    assert d["points"]["r"]["position"]["max"] == pytest.approx(0.01)
    # deflection relative to each run's own mean axis: b's axis is turned by 1e-3 rad
    assert d["points"]["r"]["deflection"]["max"] == pytest.approx(abs(0.01 - 0.1), rel=1e-3)
    assert d["points"]["m"]["deflection"]["max"] == pytest.approx(0.01, rel=1e-6)
    assert d["theta"]["max"] == pytest.approx(1e-3)
    assert "deflection" not in d["points"]["c"]


def test_cli_without_exudyn(monkeypatch, tmp_path, capsys):
    import flexbeam.references.crosscheck as xc
    from flexbeam.cli import main

    monkeypatch.setattr(xc, "exudyn_available", lambda: False)
    rc = main(["crosscheck", "freespin", "--out", str(tmp_path / "xc")])
    assert rc == 2
    assert "pip install 'flexbeam[crosscheck]'" in capsys.readouterr().err
    assert not (tmp_path / "xc").exists()


# ============================================================================================
# against Exudyn
# ============================================================================================
def _crosscheck(scene, model, elements, refine=False):
    from flexbeam.references.crosscheck import crosscheck

    return crosscheck(scene, model, method="DOP853", elements=elements, refine=refine)


@pytest.fixture(scope="module")
def freespin_runs():
    """freespin (fac 0.8 and 1.2, 20 s): F vs ANCF (32 elements), and the Sz model."""
    from flexbeam.references.crosscheck import run_model

    out = {}
    for fac in (0.8, 1.2):
        scene = builtin_scene("freespin", fac=fac, t_end=20.0)
        cc = _crosscheck(scene, "F", 32)
        sz = run_model(scene, "Sz", method="DOP853")
        out[fac] = (cc, compare_runs(sz.columns(), cc.ancf.columns()), sz)
    return out


@pytest.fixture(scope="module")
def endpulse_run():
    scene = builtin_scene("endpulse", t_end=10.0)
    return _crosscheck(scene, "F", 64)


def _crosscheck_modes(scene, model, elements, **kw):
    from flexbeam.references.crosscheck import crosscheck

    return crosscheck(scene, model, method="DOP853", elements=elements, refine=False, **kw)


def _worst(distance, what="position"):
    return max(distance["points"][p][what]["max"] for p in ("l", "m", "r"))


@needs_exudyn
@pytest.mark.parametrize("fac", [0.8, 1.2])
def test_freespin_F_agrees_with_ancf(freespin_runs, fac):
    cc, _, _ = freespin_runs[fac]
    assert cc.ancf.ok and cc.model.status == "success"
    assert _worst(cc.distance) < TOL_F
    assert _worst(cc.distance, "deflection") < TOL_F
    # the centroids agree to round-off (no loads: both at rest)
    assert cc.distance["points"]["c"]["position"]["max"] < 1e-9
    assert cc.distance["theta"]["max"] < 1e-4


@needs_exudyn
def test_freespin_Sz_supercritical_does_not_agree(freespin_runs):
    _, d_sz, sz = freespin_runs[1.2]
    assert _worst(d_sz) > 1000 * TOL_F  # Sz diverges above the critical rate, ANCF does not
    cc = freespin_runs[1.2][0]
    assert _worst(cc.distance) < TOL_F
    # below the critical rate Sz stays bounded (a few decimetres, no divergence)
    _, d_sz08, sz08 = freespin_runs[0.8]
    assert sz08.status == "success" and _worst(d_sz08) < 1.0


@needs_exudyn
@pytest.mark.parametrize("fac", [0.8, 1.2])
def test_freespin_ancf_conserves_energy_and_angular_momentum(freespin_runs, fac):
    cc, _, _ = freespin_runs[fac]
    b = cc.balances["ancf"]
    # no loads: the residuals are the drifts.  RK4 at 0.85 of its stability limit: measured
    # 3e-10 (energy) and 2e-14 (angular momentum, exactly conserved by the method up to
    # round-off) relative over 20 s
    assert b["energy"]["input"] == 0.0 and b["angmom"]["input"] == 0.0
    assert b["energy"]["relative"] < 1e-8
    assert b["angmom"]["relative"] < 1e-11
    # the ANCF beam starts with the model's energy and angular momentum (same initial state,
    # up to the model's rotary inertia and its uncentred foreshortening)
    m = cc.balances["model"]
    assert b["energy"]["initial"] == pytest.approx(m["energy"]["initial"], rel=1e-7)
    assert b["angmom"]["initial"] == pytest.approx(m["angmom"]["initial"], rel=1e-7)


@needs_exudyn
@pytest.mark.parametrize("fac", [pytest.param(0.8, marks=pytest.mark.slow), 1.2])
def test_spinup_F_with_12_modes_agrees_with_ancf(fac):
    """The spin-up (torque (28), 30 s: spin-up and 10 s beyond) against ANCF. Measured
    deflection distances: F with 12 bending modes 3.4 mm (fac 0.8) / 5.4 mm (fac 1.2), with 4
    modes 4.1 / 6.3 cm (truncation of the end couple), Sz 0.39 / 77 m (diverges above the
    critical rate). Positions carry F's neglected mean of w_c, a shift along the axis of
    4.1 / 8.2 cm (docs/crosscheck.md)."""
    from flexbeam.references.crosscheck import run_model
    from flexbeam.references.crosscheck_report import _mean_wc

    scene = builtin_scene("spinup", fac=fac, t_end=30.0)
    cc = _crosscheck_modes(scene, "F", 32, n_bending=12)
    assert cc.ancf.ok and cc.model.status == "success"
    assert _worst(cc.distance, "deflection") < TOL_F  # a few mm
    f4 = run_model(scene, "F", method="DOP853")
    d4 = compare_runs(f4.columns(), cc.ancf.columns())
    assert _worst(d4, "deflection") > 3 * _worst(cc.distance, "deflection")  # truncation shows
    # the position error of F(12) is its uncompensated mean foreshortening, to 10 %
    shift = _mean_wc(cc.model)
    assert abs(_worst(cc.distance) - shift) < max(0.15 * shift, TOL_F), (_worst(cc.distance), shift)
    sz = run_model(scene, "Sz", method="DOP853")
    d_sz = compare_runs(sz.columns(), cc.ancf.columns())
    assert _worst(d_sz, "deflection") > (10.0 if fac > 1 else 0.1)


@needs_exudyn
def test_endpulse_F_agrees_with_ancf_and_balances(endpulse_run):
    cc = endpulse_run
    assert cc.ancf.ok and cc.model.status == "success"
    assert _worst(cc.distance) < TOL_F
    assert _worst(cc.distance, "deflection") < TOL_F
    # the dead force does the same work on both (to the models' accuracy) and the ANCF
    # energy balances it: W = ∫ f·dr
    ba, bm = cc.balances["ancf"], cc.balances["model"]
    assert ba["energy"]["input"] > 100.0
    # (the work differs by 0.1 %: with 4 bending modes the end responds slightly stiffer)
    assert ba["energy"]["input"] == pytest.approx(bm["energy"]["input"], rel=5e-3)
    assert ba["energy"]["relative"] < 1e-5
    assert ba["angmom"]["relative"] < 1e-8
    assert bm["energy"]["relative"] < 1e-4
    # with 8 bending modes F's deflection error drops from ~5 mm (truncation of the end force
    # to 4 modes) to below 1 mm, towards F's own (second-order) modelling error
    from flexbeam.references.crosscheck import run_model

    f8 = run_model(cc.scene, "F", n_bending=8, method="DOP853")
    d8 = compare_runs(f8.columns(), cc.ancf.columns())
    assert _worst(d8, "deflection") < 1e-3 < _worst(cc.distance, "deflection")
    # the centroid obeys M r_c'' = F exactly in both
    assert cc.distance["points"]["c"]["position"]["max"] < 1e-9
    yc = cc.ancf.centroid[-1, 1]
    assert yc == pytest.approx(50.0 * 4.0 / 600.0 * (10.0 - 2.0), rel=1e-9)


@needs_exudyn
def test_every_load_kind_balances():
    """The example user scene (body force, couple, table force, modal doublet) and a scene with
    a torque, a generalized x force and an axial modal force: the ANCF run balances its energy
    and angular momentum with the work and angular impulse of its loads; generalized loads give
    the model's impulse and work."""
    import dataclasses

    from flexbeam.references.crosscheck import crosscheck
    from flexbeam.scenes.profiles import CosineTorque, Pulse
    from flexbeam.scenes import EXAMPLE_SCENE, GeneralizedLoad, load_scene

    scene = load_scene(str(EXAMPLE_SCENE), {"t_end": "6"})
    gen = dataclasses.replace(scene, point_forces=(), generalized=(
        GeneralizedLoad("theta", CosineTorque(2e4, 4.0)), GeneralizedLoad("x", Pulse(30.0, 0, 2)),
        GeneralizedLoad("q1", Pulse(5.0, 1.0, 2.0))))
    for sc in (scene, gen):
        cc = crosscheck(sc, "F", method="DOP853", elements=16, refine=False)
        ba, bm = cc.balances["ancf"], cc.balances["model"]
        assert ba["energy"]["input"] > 1e3 and ba["angmom"]["input"] > 1e4
        assert ba["energy"]["relative"] < 1e-7 and ba["angmom"]["relative"] < 1e-8
        assert bm["energy"]["relative"] < 1e-5 and bm["angmom"]["relative"] < 1e-5
        assert ba["energy"]["input"] == pytest.approx(bm["energy"]["input"], rel=1e-3)
        assert ba["angmom"]["input"] == pytest.approx(bm["angmom"]["input"], rel=1e-5)
        assert cc.distance["points"]["c"]["position"]["max"] < 1e-6
        assert "q1" in cc.points  # the scene's extra output point is tracked
    assert cc.balances["ancf"]["angmom"]["input"] == pytest.approx(8e4, rel=1e-6)


@needs_exudyn
def test_cli_writes_the_files(tmp_path, capsys):
    from flexbeam.cli import main

    out = tmp_path / "xc"
    rc = main(["crosscheck", "spinup", "--set", "t_end=2", "--model", "Sz",
               "--method", "DOP853", "--elements", "8", "--out", str(out), "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    for name in ("model.csv", "ancf.csv", "ancf_refined.csv", "report.md", "overlay.png",
                 "model.meta.json", "ancf.meta.json"):
        assert (out / name).is_file(), name
    head = (out / "ancf.csv").read_text().splitlines()[0].split(",")
    assert head[:10] == ["t", "xl", "yl", "xm", "ym", "xr", "yr", "xc", "yc", "theta"]
    report = (out / "report.md").read_text()
    for section in ("## Runs", "## Distance model Sz − ANCF", "## Convergence of the ANCF",
                    "## Energy and angular-momentum balance", "wall time", "CPU time",
                    "8 ANCF cable elements", "16 ANCF cable elements"):
        assert section in report, section
    from flexbeam.io import read_csv

    a, m = read_csv(out / "ancf.csv"), read_csv(out / "model.csv")
    assert len(a["t"]) == len(m["t"]) == 21
    # the end couple spins both up: same angular impulse (within the couple's chord effect)
    assert a["ang_impulse"][-1] == pytest.approx(m["ang_impulse"][-1], rel=1e-4)
    assert a["angmom"][-1] - a["angmom"][0] == pytest.approx(a["ang_impulse"][-1], rel=1e-8)
    assert "elements" in a.meta and a.meta["elements"] == 8


@needs_exudyn
@pytest.mark.parametrize("args,message", [
    (["--step", "0.01"], "above the RK4 stability limit"),
    (["--step", "0.00003", "--elements", "4"], "whole number of steps"),
    (["--elements", "1"], "at least 2 elements"),
])
def test_cli_rejects_bad_reference_options_before_running(tmp_path, capsys, args, message):
    from flexbeam.cli import main

    rc = main(["crosscheck", "freespin", "--out", str(tmp_path / "xc"), *args])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "xc").exists()


@needs_exudyn
@pytest.mark.slow
@pytest.mark.parametrize("name,params,elements,bound", [
    ("freespin", {"fac": 1.2, "t_end": 20.0}, 32, 2e-5),  # measured 1.2e-5 m
    ("endpulse", {"t_end": 10.0}, 32, 3e-4),  # measured 2.2e-4 m (64 → 128: 4.7e-5 m)
])
def test_reference_converges(name, params, elements, bound):
    """The convergence study of docs/crosscheck.md: refining mesh and step once changes the
    reference by less than the stated accuracy (≥ 30× below TOL_F)."""
    scene = builtin_scene(name, **params)
    cc = _crosscheck(scene, "F", elements, refine=True)
    assert cc.refined.ok
    assert _worst(cc.convergence) < bound <= TOL_F / 30


# -- point moments and closed loops on the ANCF side (issue 24 §2) ---------------------------------
@needs_exudyn
def test_a_point_moment_on_the_ancf_beam_is_a_pure_couple():
    """A point moment M(t) at x = 30 m: on the ANCF beam its row load is M δφ of the section angle, so the
    angular momentum about the centroid is ∫M dt (no net force: the centroid stays), and the first-order
    model with the mean of w_c (relief: the ANCF beam shortens about its centroid, not from its left
    end) on the load-adapted basis follows the ANCF beam's three points (measured 1.2e-3 of the span)."""
    from flexbeam.scenes import PointMoment, Scene
    from flexbeam.scenes.profiles import CosineTorque
    from flexbeam.references.ancf import simulate_ancf
    from scipy.integrate import cumulative_trapezoid

    prof = CosineTorque(2.0e4, 4.0)
    sc = Scene(name="wheel", description="", beam=Beam.paper(), t_end=5.0, dt_out=0.05,
               point_moments=(PointMoment(30.0, prof),))
    a = simulate_ancf(sc, elements=16)
    assert a.ok, a.message
    H = cumulative_trapezoid([prof(t) for t in a.t], a.t, initial=0.0)
    assert np.max(np.abs(a.angular_momentum - H)) < 2e-3 * np.max(np.abs(H))
    assert np.max(np.abs(a.centroid)) < 1e-9
    m = flexbeam.simulate(sc, flexbeam.PRESETS["F"] | {"relief"}, n_bending=6, rtol=1e-9, basis="load-adapted")
    defl = np.max(np.abs(m.nu[:, 3:]))  # modal amplitudes: the beam bends
    assert defl > 1e-3
    err = max(np.max(np.abs(m.points[k] - a.points[k])) for k in "lmr")
    span = np.max(np.abs(m.points["r"] - m.points["r"][0]))
    assert err < 3e-3 * span, (err, span)


@needs_exudyn
@pytest.mark.slow
def test_the_slew_controller_is_closed_on_the_ancf_beam_too():
    """`slew` (a PD on the frame angle with an end couple, 10 Hz): the ANCF side samples the same law at the
    same instants on its own mean axis and holds the couple; its commands and the ends follow the
    model's (a reference without the controller would not turn at all)."""
    from flexbeam.scenes import load_scene
    from flexbeam.references.ancf import simulate_ancf

    sc = load_scene("slew", ["t_end=10"])
    a = simulate_ancf(sc, elements=16)
    m = flexbeam.simulate(sc, flexbeam.PRESETS["F"] | {"relief"}, n_bending=4, rtol=1e-9)
    assert a.ok and m.ok
    (label, sig), = a.control.items()
    u_a, t_a = sig["command"], sig["t"]
    u_m = m.control.signals[label]["command"]
    np.testing.assert_allclose(t_a, m.control.t, atol=1e-9)
    assert np.max(np.abs(u_a - u_m)) < 1e-2 * np.max(np.abs(u_m)), (np.max(np.abs(u_a - u_m)), np.max(np.abs(u_m)))
    assert a.theta[-1] > 0.005 and abs(a.theta[-1] - m.nu[-1, 2]) < 1e-2 * m.nu[-1, 2]  # it turned, as the model
    span = np.max(np.abs(m.points["r"] - m.points["r"][0]))
    assert np.max(np.abs(m.points["r"] - a.points["r"])) < 1e-3 * span


@needs_exudyn
@pytest.mark.slow
def test_a_damped_beam_on_the_ancf_side():
    """Kelvin–Voigt damping on both sides (Exudyn's cable damping d_b = β EI, d_a = β EA; the RK4 step kept
    inside the real-axis limit of the overdamped modes): the damped model follows the damped ANCF beam
    (freespin with β = 0.005 s) several times closer than the undamped model does."""
    from flexbeam.scenes import load_scene
    from flexbeam.references.ancf import simulate_ancf

    eff = flexbeam.PRESETS["F"] | {"relief"}
    damped = load_scene("freespin", ["beam.damping=0.005", "t_end=10"])
    a = simulate_ancf(damped, elements=8)
    assert a.ok, a.message
    m = flexbeam.simulate(damped, eff, n_bending=6, rtol=1e-9)
    m0 = flexbeam.simulate(load_scene("freespin", ["t_end=10"]), eff, n_bending=6, rtol=1e-9)
    e = max(np.max(np.abs(m.points[k] - a.points[k])) for k in "lmr")
    e0 = max(np.max(np.abs(m0.points[k] - a.points[k])) for k in "lmr")
    assert e < 0.25 * e0, (e, e0)
    assert a.energy[-1] < a.energy[0]  # the ANCF beam dissipates
    import dataclasses

    modal = dataclasses.replace(damped, beam=dataclasses.replace(damped.beam, damping=0.0, modal_damping=(0.01,)))
    with pytest.raises(flexbeam.OptionError, match="modal damping"):
        simulate_ancf(modal, elements=8)


def _member_scenes():
    from flexbeam.scenes import PointForce, PointMoment, Scene
    from flexbeam.scenes.profiles import CosineTorque
    from flexbeam.structure import LumpedBody, Member, Section

    W = Beam(length=20.0, mass=24.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    payload = Member.uniform(W, bodies=(LumpedBody(10.0, 50.0, 20.0),))
    stepped = Member(20.0, (Section(0.0, 10.0, 1.5, 2.8e7, 2.0e4), Section(10.0, 20.0, 0.9, 2.8e7, 1.2e4)),
                     (LumpedBody(20.0, 3.0, 0.5),))
    return {
        "truss with a central payload, wheel at the payload": Scene(
            name="payload", description="", beam=W, t_end=4.0, dt_out=0.02, member=payload,
            point_moments=(PointMoment(0.0, CosineTorque(5.0, 2.0)),)),
        "stepped truss with a tip mass, thruster at the tip": Scene(
            name="stepped", description="", beam=W, t_end=4.0, dt_out=0.02, member=stepped,
            point_forces=(PointForce(10.0, "body", fy=CosineTorque(2.0, 2.0)),)),
    }


@needs_exudyn
@pytest.mark.slow
@pytest.mark.parametrize("case", list(_member_scenes()))
def test_members_on_the_ancf_side(case):
    """Members with sections and lumped bodies on the ANCF side (cables with the pieces' properties, the
    bodies' mass and rotary inertia at their nodes): F with relief (its finite-element modes) follows
    the ANCF beam within 1e-5 of the span of its motion at 16 elements, closer than at 8 (the mesh
    converges onto the model; measured 8.5e-7 and 4.7e-7), and both keep the angular momentum."""
    from flexbeam.references.ancf import simulate_ancf

    sc = _member_scenes()[case]
    m = flexbeam.simulate(sc, flexbeam.PRESETS["F"] | {"relief"}, n_bending=8, rtol=1e-9,
                          basis="load-adapted" if sc.point_moments else None)
    span = max(np.max(np.abs(m.points[k] - m.points[k][0])) for k in "lmr")
    errs = []
    for el in (8, 16):
        a = simulate_ancf(sc, elements=el)
        assert a.ok, a.message
        errs.append(max(np.max(np.abs(m.points[k] - a.points[k])) for k in "lmr"))
        np.testing.assert_allclose(a.angular_momentum[-1], m.angular_momentum[-1], rtol=1e-6)
    assert errs[1] < 1e-5 * span and errs[1] < errs[0], (errs, span)


@needs_exudyn
def test_a_body_off_the_ancf_nodes_is_refused_with_the_fix():
    from flexbeam.references.ancf import AncfMesh

    sc = _member_scenes()["truss with a central payload, wheel at the payload"]
    with pytest.raises(flexbeam.OptionError, match="not at a node"):
        AncfMesh(sc.beam, 7, sc.member)


@needs_exudyn
def test_the_crosscheck_balances_count_point_moments_and_bodies():
    """`crosscheck` of a truss with a central payload driven by a wheel at the payload: the energy and
    angular-momentum balances close on both sides with the moment's work ∫M dφ and impulse ∫M dt (the
    model's from its section angle at the station, the ANCF beam's from its row loads), and the two
    inputs agree."""
    from flexbeam.references.crosscheck import crosscheck

    sc = _member_scenes()["truss with a central payload, wheel at the payload"]
    cc = crosscheck(sc, flexbeam.PRESETS["F"] | {"relief"}, n_bending=6, elements=8, refine=False,
                    basis="load-adapted")
    for side in ("model", "ancf"):
        for q in ("energy", "angmom"):
            assert cc.balances[side][q]["relative"] < 1e-6, (side, q, cc.balances[side][q])
    W = [cc.balances[s]["energy"]["input"] for s in ("model", "ancf")]
    H = [cc.balances[s]["angmom"]["input"] for s in ("model", "ancf")]
    assert W[0] > 0 and abs(W[0] - W[1]) < 1e-4 * W[0], W
    assert abs(H[0] - 10.0) < 1e-6 and abs(H[1] - 10.0) < 1e-6, H  # ∫ 5 (1 − cos 2πt/2) dt over [0, 2]


@needs_exudyn
def test_a_member_starts_in_its_own_mode_shape_on_the_ancf_side():
    """An initial bending perturbation of a member is its own first finite-element mode on the ANCF side
    too (not the uniform beam's): the truss with a central payload starts where the model starts (2.5e-8 m
    for a 5 cm end deflection) and stays with it."""
    import dataclasses

    from flexbeam.scenes import Initial
    from flexbeam.references.ancf import simulate_ancf

    sc = dataclasses.replace(_member_scenes()["truss with a central payload, wheel at the payload"],
                             initial=Initial(bending=((1, 0.05),)), point_moments=(), t_end=0.5)
    a = simulate_ancf(sc, elements=16)
    m = flexbeam.simulate(sc, flexbeam.PRESETS["F"] | {"relief"}, n_bending=6, rtol=1e-9)
    assert a.ok and m.ok
    assert max(np.max(np.abs(m.points[k][0] - a.points[k][0])) for k in "lmr") < 1e-6
    assert max(np.max(np.abs(m.points[k] - a.points[k])) for k in "lmr") < 2e-5
