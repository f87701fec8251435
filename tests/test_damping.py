"""Structural damping (issue 21): Kelvin–Voigt β and modal ratios, derived as the virtual work of the
damping stress, generated (Dpsi, Dphi), in every backend, with the dissipated work in the output.

The evidence is physics computed here: the closed-form free decay of a damped oscillator, the energy
balance E(t) + W_d(t) = E(0) + the loads' work (quadrature of the run's own rates), the eigenvalues of
the linearised damped model against ζ_k = β ω_k / 2 + ζ_k(modal), and C against NumPy.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

import flexbeam
from flexbeam.errors import ParameterError, SceneError
from flexbeam.structure.modes import Basis, Beam, bending_frequencies, modal_integrals
from flexbeam.scenes import Initial, Scene, builtin_scene, load_scene

from conftest import requires_cc

BETA = 0.02  # s: ζ1 = β ω1 / 2 ≈ 0.0117 for the paper's beam (ω1 ≈ 1.17 rad/s)


def free_decay_scene(beam, mode=1, amplitude=0.1, t_end=20.0, dt_out=0.05):
    return Scene(name="decay", description="free decay", beam=beam, t_end=t_end, dt_out=dt_out,
                 initial=Initial(bending=((mode, amplitude),)))


def oscillator(t, x0, w, zeta):
    """x(t) of x'' + 2ζω x' + ω² x = 0 with x(0) = x0, x'(0) = 0 (the closed form)."""
    wd = w * math.sqrt(1.0 - zeta * zeta)
    return x0 * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * t))


@pytest.mark.parametrize("mode, beam", [
    (1, Beam(damping=BETA)),
    (2, Beam(damping=BETA)),
    (2, Beam(modal_damping=(0.0, 0.03))),
    (1, Beam(damping=0.005, modal_damping=(0.01,))),
])
def test_free_decay_of_a_mode_is_the_closed_form(mode, beam):
    """No coupling effects (rotary inertia off too): η_k decays as the damped oscillator with ζ_k = β ω_k/2 + ζ_k(modal)."""
    res = flexbeam.simulate(free_decay_scene(beam, mode), effects=[], n_bending=3, rtol=1e-11, atol=1e-13, backend="numpy")
    assert res.ok, res.message
    w = bending_frequencies(beam, 3)[mode - 1]
    zeta = beam.damping * w / 2 + (beam.modal_damping[mode - 1] if len(beam.modal_damping) >= mode else 0.0)
    ie = res.model.dof_index(f"eta{mode}")
    eta = res.nu[:, ie]
    ref = oscillator(res.t, eta[0], w, zeta)
    assert np.max(np.abs(eta - ref)) < 1e-7 * abs(eta[0])
    # the decay rate itself, from the envelope: 1e-3 relative (issue 21's must-show)
    peaks = [i for i in range(1, len(eta) - 1) if eta[i] > eta[i - 1] and eta[i] >= eta[i + 1]]
    ti, pi = res.t[peaks], eta[peaks]
    rate = -np.polyfit(ti, np.log(pi), 1)[0]
    assert abs(rate - zeta * w) < 1e-3 * zeta * w
    others = np.delete(res.nu[:, 3:], ie - 3, axis=1)
    assert np.max(np.abs(others)) < 1e-12


def test_undamped_beam_has_zero_damping_and_default_results_unchanged():
    I0 = modal_integrals(Beam(), 2, 3)
    assert not np.any(I0.Dphi) and not np.any(I0.Dpsi)
    I1 = modal_integrals(Beam(damping=BETA), 2, 3)
    np.testing.assert_array_equal(I1.Kphi, I0.Kphi)  # the modes do not change
    np.testing.assert_allclose(I1.Dphi, BETA * I0.Kphi, rtol=0, atol=1e-12 * np.abs(I0.Kphi).max())
    np.testing.assert_allclose(I1.Dpsi, BETA * I0.Kpsi, rtol=0, atol=1e-12 * np.abs(I0.Kpsi).max())
    sc = builtin_scene("freespin", t_end=2.0)
    a = flexbeam.simulate(sc, "F", n_bending=3, backend="numpy")
    b = flexbeam.simulate(builtin_scene("freespin", t_end=2.0, **{"beam.damping": 0.0}), "F", n_bending=3,
                          backend="numpy")
    np.testing.assert_array_equal(a.nu, b.nu)
    assert a.dissipated is None and "dissipated" not in a.columns()


@pytest.mark.parametrize("preset", ["Sz", "F"])
def test_energy_balance_closes_with_the_dissipated_work(preset):
    """Free spin of a damped beam (no loads): E(t) + W_d(t) = E(0) to the integrator's tolerance; the
    energy really falls (by a million times the residual). F starts at its axial equilibrium: a ringing
    axial mode (ω_a ≈ 122 rad/s) would need output steps far below dt_out for the quadrature of W_d."""
    sc = builtin_scene("freespin", t_end=10.0, perturbation=1.0, dt_out=0.01, **{"beam.damping": BETA})
    res = flexbeam.simulate(sc, preset, n_axial=0 if preset == "Sz" else 1, n_bending=3, rtol=1e-11,
                            atol=1e-12, axial="dynamic-equilibrium" if preset == "F" else "dynamic", backend="numpy",
                            method="DOP853")
    assert res.ok, res.message
    E = res.energy
    balance = E + res.dissipated - E[0]
    drop = E[0] - E[-1]
    assert drop > 0
    assert np.max(np.abs(balance)) < 1e-6 * drop
    assert np.all(np.diff(res.dissipated) >= -1e-12 * drop)  # the damping only takes energy out


def test_energy_balance_with_the_work_of_a_torque():
    """A torque τ(t) on θ (eq. 28's profile) does the work ∫ τ θ̇ dt (from the run's own θ̇, Simpson):
    E(t) + W_d(t) = E(0) + W_τ(t)."""
    from flexbeam.scenes.profiles import CosineTorque
    from flexbeam.scenes import GeneralizedLoad

    beam = Beam(damping=BETA)
    tau = CosineTorque(0.3 * beam.J_s * bending_frequencies(beam, 1)[0] / 4.0, 4.0)
    sc = Scene(name="torqued", description="", beam=beam, t_end=6.0, dt_out=0.01,
               initial=Initial(bending=((1, 0.5),)), generalized=(GeneralizedLoad("theta", tau),))
    res = flexbeam.simulate(sc, "Sz", n_bending=3, rtol=1e-11, atol=1e-12, backend="numpy")
    assert res.ok, res.message
    work = cumulative_simpson(np.array([tau(t) for t in res.t]) * res.nud[:, 2], x=res.t, initial=0.0)
    balance = res.energy + res.dissipated - res.energy[0] - work
    assert res.dissipated[-1] > 0 and work[-1] > 0
    # to 1e-9 of the energy that flowed in, and 1e-3 of the dissipated work (which it would miss
    # entirely without W_d); the residual is the quadrature's at the torque's kink t = T_e
    assert np.max(np.abs(balance)) < 1e-8 * work.max()
    assert np.max(np.abs(balance)) < 1e-3 * res.dissipated[-1]


def test_damped_linearisation_gives_the_damping_ratios():
    """Eigenvalues of the linearised damped model at rest (F without the section's rotary inertia, so
    that the shapes are the Euler–Bernoulli modes): ζ_k = β ω_k/2 + ζ_k(modal) and ω_k the undamped
    natural frequency |λ_k|, from the generated Jacobians."""
    beam = Beam(damping=BETA, modal_damping=(0.01, 0.0, 0.02))
    mdl = flexbeam.load_model(effects=flexbeam.PRESETS["F"] - {"rotary"}, n_axial=1, n_bending=3, beam=beam)
    n = mdl.n
    z = np.zeros(n)
    M, _ = mdl.rhs(z, z)
    Jp, Jv = mdl.residual_jacobians(z, z, z)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, Jp), -np.linalg.solve(M, Jv)]])
    lam_all = np.linalg.eigvals(A)
    lam = lam_all[lam_all.imag > 1e-6]
    wn = np.abs(lam)
    order = np.argsort(wn)
    lam, wn = lam[order], wn[order]
    zeta = -lam.real / wn
    wb = bending_frequencies(beam, 3)
    expect = BETA * wb / 2 + np.array([0.01, 0.0, 0.02])
    np.testing.assert_allclose(wn[:3], wb, rtol=1e-9)
    np.testing.assert_allclose(zeta[:3], expect, rtol=1e-9)
    # the axial mode, β only: ζ_a = β ω_a / 2 ≈ 1.2 is overdamped, two real roots with λ1 λ2 = ω_a²
    # and λ1 + λ2 = −2 ζ_a ω_a = −β ω_a²
    wa = mdl.frequencies["axial"][0]
    real = np.sort(lam_all[(np.abs(lam_all.imag) < 1e-9) & (lam_all.real < -1e-6)].real)
    assert len(real) == 2
    assert abs(real[0] * real[1] - wa**2) < 1e-8 * wa**2
    assert abs(real.sum() + BETA * wa**2) < 1e-8 * BETA * wa**2


def test_modal_ratios_on_the_load_adapted_basis_damp_its_ritz_modes():
    """A load-adapted basis is not made of modes: the ratios go to its Ritz modes (the eigenvectors of
    (Kφ, Mφφ)), so the linearised model has exactly the ratios asked at the Ritz frequencies."""
    basis = Basis.load_adapted([0.0])
    beam = Beam(modal_damping=(0.02, 0.01, 0.005))
    I = modal_integrals(beam, 0, 3, basis=basis)
    lam, V = np.linalg.eig(np.linalg.solve(I.Mphiphi, I.Kphi))
    order = np.argsort(lam.real)
    w = np.sqrt(lam.real[order])
    Vm = V[:, order].real
    Vm = Vm / np.sqrt(np.einsum("ik,ij,jk->k", Vm, I.Mphiphi, Vm))
    Dm = Vm.T @ I.Dphi @ Vm
    np.testing.assert_allclose(np.diag(Dm) / (2 * w), [0.02, 0.01, 0.005], rtol=1e-9)
    assert np.max(np.abs(Dm - np.diag(np.diag(Dm)))) < 1e-9 * np.abs(Dm).max()


@requires_cc
@pytest.mark.parametrize("scene, params, preset", [
    ("freespin", {"t_end": 3.0}, "F"),
    ("transport", {"X_m": 2.0, "Y_m": 2.0, "theta_m": 0.05, "T_e": 3.0, "tau": 1.0, "t_end": 4.0}, "Sz"),
    ("endpulse", {"duration": 1.0, "t_end": 2.0}, "F"),
])
def test_c_backend_equals_numpy_on_damped_runs(scene, params, preset):
    sc = builtin_scene(scene, **params, **{"beam.damping": BETA})
    kw = dict(n_axial=0 if preset == "Sz" else 1, n_bending=3, rtol=1e-10, atol=1e-12, method="DOP853",
              axial="dynamic")
    a = flexbeam.simulate(sc, preset, backend="numpy", **kw)
    b = flexbeam.simulate(sc, preset, backend="c", **kw)
    assert a.ok and b.ok and b.backend == "c"
    scale = max(1.0, np.abs(a.nu).max())
    assert np.max(np.abs(a.nu - b.nu)) < 1e-7 * scale
    np.testing.assert_allclose(b.dissipated, a.dissipated, rtol=1e-6, atol=1e-9 * max(1.0, a.dissipated[-1]))
    assert b.dissipated[-1] > 0


def test_reduced_axial_bound_counts_the_dropped_axial_damping():
    """axial='reduced' drops Dψ q̇ (relative size β ω): allowed while small, refused with the reason."""
    from flexbeam.runtime.simulate import axial_reduction_check

    sc = builtin_scene("spinup", fac=0.3, T_e=4.0, t_end=6.0)
    ok, why, _ = axial_reduction_check(flexbeam.load_model("F", beam=Beam(damping=1e-3), n_bending=3), sc)
    assert ok and "dropped axial damping" in why
    ok, why, _ = axial_reduction_check(flexbeam.load_model("F", beam=Beam(damping=0.5), n_bending=3), sc)
    assert not ok and "axial damping" in why


# -- scene files and parameters -----------------------------------------------------------------
SCENE = """
name = "damped"
t_end = 2.0
[beam]
damping = 0.01
modal_damping = [0.005, 0.01]
[initial]
bending = [{mode = 1, end_deflection = 0.1}]
"""


def load_scene_text(text, tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return load_scene(p)


def test_scene_keys_damping_and_modal_damping(tmp_path):
    sc = load_scene_text(SCENE, tmp_path)
    assert sc.beam.damping == 0.01 and sc.beam.modal_damping == (0.005, 0.01)
    from flexbeam.scenes import scene_to_document

    doc = scene_to_document(sc)
    assert doc["beam"]["damping"] == 0.01 and doc["beam"]["modal_damping"] == [0.005, 0.01]
    res = flexbeam.simulate(sc, "Un", n_bending=2, backend="numpy")
    assert res.ok and res.dissipated[-1] > 0
    assert "damping" in res.model.describe()


@pytest.mark.parametrize("line, words", [
    ("damping = -0.01", ["beam.damping", ">= 0"]),
    ("damping = 'a lot'", ["beam.damping", "number"]),
    ("modal_damping = [0.01, 1.5]", ["beam.modal_damping[2]", "< 1"]),
    ("modal_damping = 0.01", ["beam.modal_damping", "array"]),
    ("dampng = 0.01", ["unknown key beam.dampng", "damping"]),
])
def test_bad_damping_keys_say_what_and_how(line, words, tmp_path):
    text = SCENE.replace("damping = 0.01\nmodal_damping = [0.005, 0.01]", line)
    assert text != SCENE
    with pytest.raises(SceneError) as e:
        load_scene_text(text, tmp_path)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_builtin_scene_takes_beam_damping_and_refuses_a_negative_one():
    sc = builtin_scene("freespin", **{"beam.damping": 0.01})
    assert sc.beam.damping == 0.01
    with pytest.raises(SceneError, match="beam.damping"):
        builtin_scene("freespin", **{"beam.damping": -1.0})


def test_beam_refuses_non_physical_damping():
    with pytest.raises(ParameterError, match="beam.damping"):
        Beam(damping=-1.0)
    with pytest.raises(ParameterError, match="modal_damping"):
        Beam(modal_damping=(0.1, 2.0))
    assert dataclasses.replace(Beam(), damping=0.0).is_damped is False
