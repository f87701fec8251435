"""The ANCF cross-check of hub scenes (issue 24): a rigid Exudyn bus with clamped ANCF cable appendages
(flexbeam.references.ancf_bus) and the comparison with the model (flexbeam.references.crosscheck_hub).

The reference is checked first on its own, against answers that owe nothing to the model: the rigid
limit's closed form, the clamped-free frequency of Euler–Bernoulli, the angular-momentum balance of its
own loads, and the other ANCF hub reference of the project (Kane's benchmark, a cantilever clamped to
ground with a rheonomic constraint, flexbeam.references.ancf_hub). Then the model against it: a bus with
two arrays under a closed-loop slew with a thruster on one array, damped and undamped, with the
reference's convergence (twice the elements, half the step)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import flexbeam
from flexbeam.references.ancf import exudyn_available
from flexbeam.scenes import AttitudeController, GeneralizedLoad, PointForce, PointMoment
from flexbeam.scenes.hub import Appendage, ConstantRate, Hub, HubScene, kane_beam, kane_scene
from flexbeam.scenes.profiles import Constant, CosineTorque, Pulse
from flexbeam.reports.hub_crosscheck import controller_variants, slew_scene
from flexbeam.structure.modes import Beam

needs_exudyn = pytest.mark.skipif(not exudyn_available(), reason="the crosscheck needs the optional extra "
                                  "[crosscheck] (Exudyn)")


def _two_arms(hub=Hub(0.5, 50.0, 20.0), beam=None, **kw) -> HubScene:
    arm = kane_beam() if beam is None else beam
    kw.setdefault("t_end", 1.0)
    kw.setdefault("dt_out", 0.05)
    return HubScene("bus", "", hub, (Appendage(arm, 0.0, "north"), Appendage(arm, math.pi, "south")), **kw)


# ============================================================================================
# the reference on its own
# ============================================================================================
@needs_exudyn
def test_a_rigid_bus_with_stiff_arms_turns_as_the_closed_form():
    """Arms a million times stiffer than Kane's: the bus and its arms turn as one rigid body under a torque τ,
    θ = τ t² / 2J with J = J_hub + Σ m (r + L/2)² + m L²/12 (the clamps hold the arms on the bus)."""
    from flexbeam.references.ancf_bus import simulate_ancf_hub

    stiff = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-3, youngs_modulus=7e12)
    hub = Hub(1.0, 50.0, 20.0)
    sc = _two_arms(hub, stiff, torque=Constant(100.0))
    a = simulate_ancf_hub(sc, 4, 1e-3)
    assert a.ok, a.message
    J = hub.inertia + 2 * (12.0 * (1.0 + 5.0) ** 2 + 12.0 * 100.0 / 12.0)
    th = 100.0 * a.t**2 / (2 * J)
    assert np.max(np.abs(a.bus[:, 2] - th)) < 1e-5 * th[-1]
    assert np.max(np.abs(a.bus[:, :2])) < 1e-9  # symmetric arms: the bus centre stays put


@needs_exudyn
def test_a_held_bus_rings_at_the_clamped_free_frequency():
    """A bus held at rest (Kane's law with Ω_s = 0), a 0.1 s tip pulse, then free vibration: the tip rings at
    the Euler–Bernoulli clamped-free frequency ω1 = 1.8751² √(EI/ρA L⁴) (zero crossings, 1e-3)."""
    from flexbeam.references.ancf_bus import simulate_ancf_hub
    from flexbeam.scenes.hub import KaneSpinUp

    arm = kane_beam()
    sc = HubScene("ring", "", Hub(0.5, 0.0, 0.0), (Appendage(arm, 0.3, "a"),), t_end=12.0, dt_out=0.01,
                  motion=KaneSpinUp(0.0, 1.0), point_forces=(PointForce(10.0, "body", fy=Pulse(5.0, 0.0, 0.1), member=0),))
    a = simulate_ancf_hub(sc, 16)
    assert a.ok, a.message
    # the deflection projected on the first clamped-free mode (trapezoidal mass weights): the pulse also rings
    # the higher modes, which would shift the zero crossings of the tip alone
    from flexbeam.structure.modes import clamped_bending_modes

    n = 17
    x = np.linspace(0.0, arm.length, n)
    xy = a.Q[:, :4 * n].reshape(len(a.t), n, 4)[:, :, :2]
    v_nodes = -math.sin(0.3) * xy[:, :, 0] + math.cos(0.3) * xy[:, :, 1]
    w = np.full(n, arm.length / (n - 1))
    w[[0, -1]] *= 0.5
    v, t = v_nodes @ (w * clamped_bending_modes(arm, 1, x)[:, 0]), a.t
    k = np.flatnonzero((t > 0.2)[:-1] & (np.sign(v[:-1]) != np.sign(v[1:])))
    tz = t[k] - v[k] * (t[k + 1] - t[k]) / (v[k + 1] - v[k])
    period = 2.0 * (tz[-1] - tz[0]) / (len(tz) - 1)
    w1 = 1.875104068711961**2 * math.sqrt(arm.EI / (arm.mass / arm.length) / arm.length**4)
    assert abs(2 * math.pi / period - w1) < 1e-3 * w1, (2 * math.pi / period, w1)


@needs_exudyn
def test_the_bus_clamp_reproduces_the_ground_clamp_of_kanes_reference():
    """Kane's spin-up (Ω_s = 6 rad/s) on the bus (a rigid body driven by a rheonomic constraint, the arm clamped
    to it) equals the project's other ANCF reference, the arm clamped to ground by a rheonomic constraint
    (flexbeam.references.ancf_hub): the same tip to 1e-6 of its deflection."""
    from flexbeam.references.ancf_bus import simulate_ancf_hub
    from flexbeam.references.ancf_hub import kane_profile, simulate_hub

    ks = kane_scene(6.0, t_s=15.0, t_end=5.0, dt_out=0.05)
    b = simulate_ancf_hub(ks, 16, 1e-3)
    g = simulate_hub(kane_profile(6.0, 15.0), ks.appendages[0].beam, radius=ks.hub.radius, elements=16, step=1e-3,
                     t_end=5.0, dt_out=0.05)
    assert b.ok and g.ok
    peak = np.max(np.abs(g.tip_v))
    assert peak > 0.1
    assert np.max(np.abs(b.tips_local[:, 0, 1] - g.tip_v)) < 1e-6 * peak
    assert np.max(np.abs(b.tips_local[:, 0, 0] - g.tip_u)) < 1e-6 * peak


@needs_exudyn
def test_every_load_kind_balances_on_the_ancf_bus():
    """Point force (body frame), point moment, a force and a torque on the bus, a controller's torque: the
    reference's angular momentum about the origin changes by the angular impulse of what it applied (1e-3,
    the first-order freezing of the loads over a step), and the energy by their work."""
    from flexbeam.references.ancf_bus import simulate_ancf_hub
    from flexbeam.references.crosscheck_hub import _balance

    pd = AttitudeController(Constant(0.05), kp=50.0, kd=80.0, sample_rate=10.0)
    sc = _two_arms(t_end=2.0, point_forces=(PointForce(10.0, "body", fy=Constant(1.0), member=0),),
                   point_moments=(PointMoment(4.0, CosineTorque(3.0, 2.0), member=1),),
                   generalized=(GeneralizedLoad("x", Constant(5.0)), GeneralizedLoad("theta", Constant(2.0))),
                   controllers=(pd,))
    a = simulate_ancf_hub(sc, 8)
    assert a.ok, a.message
    b = _balance(a)
    assert abs(b["angmom"]["input"]) > 1.0 and b["angmom"]["relative"] < 1e-3, b
    assert abs(b["energy"]["input"]) > 0.1 and b["energy"]["relative"] < 1e-2, b


@needs_exudyn
@pytest.mark.parametrize("scene, match", [
    (dataclasses.replace(kane_scene(2.0, t_end=0.5), motion=ConstantRate(1.0)), "starts spinning"),
    (_two_arms(hub=Hub(0.5, 0.0, 0.0)), "mass and an inertia"),
    (_two_arms(beam=dataclasses.replace(kane_beam(), modal_damping=(0.01,))), "modal damping"),
])
def test_what_the_ancf_bus_cannot_take_is_refused_with_the_reason(scene, match):
    from flexbeam.references.ancf_bus import simulate_ancf_hub

    with pytest.raises(flexbeam.OptionError, match=match):
        simulate_ancf_hub(scene, 4)


# ============================================================================================
# the model against it
# ============================================================================================
@needs_exudyn
def test_the_cli_crosschecks_a_hub_scene(tmp_path, capsys):
    """`flexbeam crosscheck` on a hub scene file: the files, the report's tip table, the summary line."""
    from flexbeam.cli import main

    sc = _two_arms(t_end=0.5, point_forces=(PointForce(10.0, "body", fy=Constant(1.0), member=0),),
                   controllers=(AttitudeController(Constant(0.02), kp=50.0, kd=80.0, sample_rate=10.0),))
    p = tmp_path / "bus.toml"
    p.write_text(sc.to_toml())
    rc = main(["crosscheck", str(p), "--model", "Sz", "--n-bending", "3", "--elements", "4", "--out",
               str(tmp_path / "xc"), "--no-progress"])
    assert rc == 0
    for f in ("model.csv", "ancf.csv", "ancf_refined.csv", "report.md", "overlay.png"):
        assert (tmp_path / "xc" / f).exists(), f
    rep = (tmp_path / "xc" / "report.md").read_text()
    assert "| tip_2 | south |" in rep and "Balance of the reference" in rep
    assert "max distance" in capsys.readouterr().err


@needs_exudyn
def test_the_model_follows_the_ancf_bus_and_a_wrong_model_does_not():
    """Two seconds of the slew: F follows the reference within 1 % of the tip deflection; the same run with
    the arms' point force left out of the model (a model that misses a load) is far off — the comparison
    sees what the model leaves out."""
    from flexbeam.references.crosscheck import crosscheck

    sc = slew_scene(t_end=2.0)
    cc = crosscheck(sc, "F", n_bending=6, n_axial=0, refine=False)
    d = cc.distance["tips"]["tip_2"]
    assert cc.ancf.ok and cc.model.status == "success"
    assert d["deflection"]["max"] < 1e-2 * d["peak_deflection"], d
    # a model that misses the thruster, against the same reference
    from flexbeam.references.crosscheck_hub import compare_hub_runs

    wrong = flexbeam.simulate(dataclasses.replace(sc, point_forces=()), "F", n_bending=6, n_axial=0)
    dw = compare_hub_runs(wrong.columns(), cc.ancf.columns(), 2)["tips"]["tip_2"]
    assert dw["deflection"]["max"] > 10 * d["deflection"]["max"], (dw["deflection"]["max"], d["deflection"]["max"])


@needs_exudyn
@pytest.mark.parametrize("case", list(controller_variants()))
def test_the_controllers_sensors_and_actuators_are_the_same_on_the_ancf_bus(case):
    """A star tracker on an array (the tangent angle 2 m out) and a wheel on an array (a point-moment
    actuator, the model on the load-adapted basis): the loop is closed on both sides, the commands agree within
    1 % and the tips within 1 % of their deflection."""
    from flexbeam.references.crosscheck import crosscheck

    pd, basis = controller_variants()[case]
    sc = dataclasses.replace(slew_scene(t_end=2.0), controllers=(pd,))
    cc = crosscheck(sc, "F", n_bending=6, n_axial=0, refine=False, basis=basis)
    assert cc.ancf.ok and cc.model.status == "success"
    u_a, u_m = cc.ancf.control["slew"]["command"], cc.model.result.control.signals["slew"]["command"]
    assert np.max(np.abs(u_a - u_m)) < 1e-2 * np.max(np.abs(u_m))
    for tip, d in cc.distance["tips"].items():
        assert d["deflection"]["max"] < 1e-2 * d["peak_deflection"], (tip, d)


@needs_exudyn
@pytest.mark.slow
@pytest.mark.parametrize("beta", [0.0, 0.02])
def test_a_bus_with_two_arrays_under_a_closed_loop_slew_agrees_with_ancf(beta):
    """The closed-loop slew of a bus with two arrays and a thruster on one, undamped and with Kelvin–Voigt
    damping β = 0.02 s on both sides: F (6 clamped modes per array) follows the ANCF bus within 1 % of the peak
    tip deflection and 1e-3 of the tips' travel; the reference itself moves less than that on refinement
    (twice the elements, half the step); the controller's commands agree within 1 % (it is closed on both
    sides at the same instants). Damped: the damped model is several times closer to the damped reference
    than the undamped model is, and the reference dissipates."""
    from flexbeam.references.crosscheck import crosscheck
    from flexbeam.references.crosscheck_hub import compare_hub_runs

    sc = slew_scene(beta)
    cc = crosscheck(sc, "F", n_bending=6, n_axial=0, rtol=1e-9, atol=1e-11)
    assert cc.ancf.ok and cc.refined.ok and cc.model.status == "success"
    tips = cc.ancf.tips
    travel = float(np.max(np.hypot(*(tips[:, 0] - tips[0, 0]).T)))
    assert travel > 4.0  # it slewed: 0.5 rad at 11 m
    for tip, d in cc.distance["tips"].items():
        conv = cc.convergence["tips"][tip]
        assert d["deflection"]["max"] < 1e-2 * d["peak_deflection"], (tip, d)
        assert d["position"]["max"] < 1e-3 * travel, (tip, d)
        assert conv["deflection"]["max"] < d["deflection"]["max"] + 1e-3 * d["peak_deflection"], (tip, conv, d)
    u_a = cc.ancf.control["slew"]["command"]
    u_m = cc.model.result.control.signals["slew"]["command"]
    assert np.max(np.abs(u_a - u_m)) < 1e-2 * np.max(np.abs(u_m))
    if beta:
        b = cc.balances["ancf"]["energy"]
        assert b["input"] - (b["final"] - b["initial"]) > 1e-2 * b["input"]  # the work not stored: dissipated
        undamped = flexbeam.simulate(slew_scene(0.0), "F", n_bending=6, n_axial=0, rtol=1e-9, atol=1e-11)
        d0 = compare_hub_runs(undamped.columns(), cc.ancf.columns(), 2)["tips"]
        for tip, d in cc.distance["tips"].items():
            assert d["deflection"]["max"] < 0.25 * d0[tip]["deflection"]["max"], (tip, d, d0[tip])


def test_the_doc_section_is_the_rendering_of_the_data():
    """docs/crosscheck.md's hub section is what flexbeam.reports.hub_crosscheck renders from
    docs/data/hub_crosscheck.json, and the figure it links is committed and renders from the data."""
    import json
    from pathlib import Path

    from flexbeam.reports import hub_crosscheck as hx

    root = Path(__file__).resolve().parents[1]
    data = json.loads((root / hx.DATA).read_text())
    assert hx.doc_section((root / hx.DOC).read_text()) == hx.render_markdown(data)
    assert (root / hx.FIGURE).exists()
    assert {c["name"] for c in data["cases"]} == {n for n, _, _ in hx.cases()}


def test_the_figure_renders_from_the_data(tmp_path):
    import json
    from pathlib import Path

    from flexbeam.reports import hub_crosscheck as hx

    data = json.loads((Path(__file__).resolve().parents[1] / hx.DATA).read_text())
    assert hx.render_figure(data, tmp_path / "f.png").stat().st_size > 10_000


@needs_exudyn
def test_an_array_with_sections_and_a_tip_body_on_the_ancf_bus():
    """One array a stepped member (two pieces of different mass and stiffness) with a 2 kg tip body (the
    model on the clamped member's finite-element modes, the reference on cables with the pieces' properties and
    the body at the tip node): F follows the reference within 1 % of the tip deflection, and the bus turns as
    the reference's."""
    from flexbeam.references.crosscheck import crosscheck
    from flexbeam.structure import LumpedBody, Section

    sc = slew_scene(t_end=2.0)
    stepped = Appendage(Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10), math.pi, "south",
                        bodies=(LumpedBody(10.0, 2.0, 0.1),),
                        sections=(Section(0.0, 5.0, 1.5, 2.8e7, 2.0e4), Section(5.0, 10.0, 0.9, 2.8e7, 1.2e4)))
    sc = dataclasses.replace(sc, appendages=(sc.appendages[0], stepped))
    cc = crosscheck(sc, "F", n_bending=6, n_axial=0, refine=False)
    assert cc.ancf.ok and cc.model.status == "success"
    for tip, d in cc.distance["tips"].items():
        assert d["deflection"]["max"] < 1e-2 * d["peak_deflection"], (tip, d)
    assert cc.distance["theta"]["max"] < 1e-3 * np.max(np.abs(cc.ancf.bus[:, 2]))
    # the reference carries the body: without it the stepped array's tip is elsewhere
    bare = dataclasses.replace(sc, appendages=(sc.appendages[0], dataclasses.replace(stepped, bodies=())))
    from flexbeam.references.ancf_bus import simulate_ancf_hub
    from flexbeam.references.crosscheck_hub import compare_hub_runs

    d_bare = compare_hub_runs(simulate_ancf_hub(bare).columns(), cc.ancf.columns(), 2)["tips"]["tip_2"]
    assert d_bare["deflection"]["max"] > 10 * cc.distance["tips"]["tip_2"]["deflection"]["max"]
