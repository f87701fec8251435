"""Profiles, scenes (built-ins of SPEC §6, TOML files, overrides) and their validation."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from flexbeam.errors import SceneError
from flexbeam.structure.modes import Beam, first_bending_frequency
from flexbeam.scenes.profiles import (
    ZERO,
    Constant,
    CosineTorque,
    Pulse,
    Scaled,
    SmoothedRampAcceleration,
    Sum,
    Table,
)
from flexbeam.scenes import (
    BUILTINS,
    EXAMPLE_SCENE,
    GeneralizedLoad,
    Initial,
    PointForce,
    Scene,
    builtin_defaults,
    builtin_scene,
    couple,
    load_scene,
    parse_set_options,
    parse_value,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = Beam.paper()


def _integrate(f, a, b, points=()):
    pts = [p for p in points if a < p < b]
    return quad(f, a, b, points=pts or None, limit=400, epsabs=1e-13, epsrel=1e-12)[0]


# ============================================================================================
# profiles
# ============================================================================================
class TestProfiles:
    def test_smoothed_ramp_integrates_to_V_and_V_Te(self):
        V, tau, T_e = 1.0, 5.0, 200.0
        a = SmoothedRampAcceleration(V, tau, T_e)
        bps = a.breakpoints
        # velocity: V after the first smoothing interval, 0 after the last
        assert _integrate(a, 0.0, tau, bps) == pytest.approx(V, rel=1e-12)
        assert _integrate(a, 0.0, 100.0, bps) == pytest.approx(V, rel=1e-12)
        assert abs(_integrate(a, 0.0, T_e + tau + 10.0, bps)) < 1e-12
        # position: the double integral is exactly V T_e
        v = lambda t: _integrate(a, 0.0, t, bps)  # noqa: E731
        x_end = _integrate(v, 0.0, T_e + tau, bps)
        assert x_end == pytest.approx(V * T_e, rel=1e-9)
        # the closed forms agree
        for t in (0.0, 2.5, 5.0, 100.0, 201.0, 205.0, 300.0):
            assert a.velocity(t) == pytest.approx(v(t), abs=1e-12)
        assert a.displacement(T_e + tau) == pytest.approx(V * T_e, rel=1e-14)
        assert a.displacement(1e4) == pytest.approx(V * T_e, rel=1e-14)

    def test_smoothed_ramp_shape(self):
        a = SmoothedRampAcceleration(2.0, 5.0, 200.0)
        assert a(-1.0) == 0.0 and a(0.0) == 0.0 and a(100.0) == 0.0 and a(205.0) == 0.0
        assert a(2.5) == pytest.approx(2.0 / 5.0 * 2.0)  # peak 2V/tau at tau/2
        assert a(202.5) == pytest.approx(-0.8)
        assert a.support == (0.0, 205.0)
        assert a.breakpoints == (0.0, 5.0, 200.0, 205.0)
        # tau == T_e is allowed (back-to-back smoothing intervals)
        b = SmoothedRampAcceleration(1.0, 10.0, 10.0)
        assert b.displacement(20.0) == pytest.approx(10.0)

    def test_cosine_torque_integrates_to_fac_Js_omega_c(self):
        fac, T_e = 0.8, 20.0
        omega_c = first_bending_frequency(PAPER)
        p = CosineTorque(fac * PAPER.J_s * omega_c / T_e, T_e)
        impulse = _integrate(p, 0.0, 40.0, p.breakpoints)
        assert impulse == pytest.approx(fac * PAPER.J_s * omega_c, rel=1e-12)
        # so the rigid spin rate is fac * omega_c
        assert impulse / PAPER.J_s == pytest.approx(0.8 * 1.25667, rel=1e-5)
        assert p(T_e) == 0.0 and p(T_e + 1.0) == 0.0 and p(-1.0) == 0.0
        assert p(T_e / 2) == pytest.approx(2.0 * p.amplitude)
        assert p.integral(100.0) == pytest.approx(impulse, rel=1e-12)

    def test_pulse_table_sum_scaled(self):
        p = Pulse(50.0, 0.0, 4.0)
        assert (p(-0.1), p(0.0), p(3.999), p(4.0)) == (0.0, 50.0, 50.0, 0.0)
        assert p.breakpoints == (0.0, 4.0) and p.support == (0.0, 4.0)
        t = Table([0.0, 2.0, 6.0], [0.0, 20.0, 0.0])
        assert t(1.0) == pytest.approx(10.0) and t(4.0) == pytest.approx(10.0)
        assert t(-1.0) == 0.0 and t(6.5) == 0.0 and t(6.0) == 0.0
        assert t.breakpoints == (0.0, 2.0, 6.0)
        s = Sum((p, t.scaled(2.0)))
        assert s(1.0) == pytest.approx(70.0)
        assert s.breakpoints == (0.0, 2.0, 4.0, 6.0)
        assert s.support[0] == 0.0 and s.support[1] >= 6.0
        r = SmoothedRampAcceleration(1.0, 5.0, 200.0)
        sc = r.scaled(300.0).scaled(0.5)
        assert isinstance(sc, Scaled) and sc.factor == 150.0 and sc(2.5) == pytest.approx(60.0)
        assert p.scaled(0.0).is_zero and ZERO.is_zero and ZERO.support == (0.0, 0.0)
        assert Constant(2.0).support == (-math.inf, math.inf)
        assert "pulse 50" in p.describe()

    def test_profiles_are_immutable_and_hashable(self):
        p = Pulse(1.0, 0.0, 1.0)
        with pytest.raises(dataclasses.FrozenInstanceError):
            p.value = 2.0  # type: ignore[misc]
        assert hash(p) == hash(Pulse(1.0, 0.0, 1.0)) and p == Pulse(1, 0, 1)

    @pytest.mark.parametrize("make, field", [
        (lambda: SmoothedRampAcceleration(1.0, 0.0, 10.0), "tau"),
        (lambda: SmoothedRampAcceleration(1.0, 20.0, 10.0), "tau"),
        (lambda: SmoothedRampAcceleration(math.nan, 1.0, 10.0), "V"),
        (lambda: CosineTorque(1.0, -2.0), "T_e"),
        (lambda: Pulse(1.0, 4.0, 4.0), "t1"),
        (lambda: Pulse(math.inf, 0.0, 4.0), "value"),
        (lambda: Table([0.0, 1.0, 1.0], [0.0, 1.0, 2.0]), "t[3]"),
        (lambda: Table([0.0, 1.0], [0.0]), "value"),
        (lambda: Constant("3"), "value"),
    ])
    def test_profile_validation(self, make, field):
        with pytest.raises(SceneError) as info:
            make()
        assert info.value.field == field
        assert f"{field} = " in str(info.value)


# ============================================================================================
# built-in scenes (SPEC §6)
# ============================================================================================
class TestBuiltins:
    def test_registry(self):
        assert set(BUILTINS) == {"transport", "spinup", "freespin", "endpulse", "slew", "kane", "towed"}
        for name, (description, defaults, builder) in BUILTINS.items():
            assert description and callable(builder)
            scene = builtin_scene(name)
            assert scene.name == name
            assert dict(scene.params) == builtin_defaults(name)
            json.dumps(dict(scene.params))  # JSON-serialisable for the result metadata
            if name == "kane":  # a hub scene (docs/hub.md): its own tables and Kane's beam
                assert scene.appendages[0].beam.length == 10.0 and scene.dt_out == 0.05
                continue
            assert scene.points[:3] == (("l", -100.0), ("m", 0.0), ("r", 100.0))
            assert scene.dt_out == 0.1
            json.dumps(dict(scene.params))  # JSON-serialisable for the result metadata

    def test_transport(self):
        s = builtin_scene("transport")
        assert s.t_end == 230.0 and s.window == (195.0, 230.0)
        assert s.initial == Initial()
        inertial = [f for f in s.point_forces if f.frame == "inertial"]
        body = [f for f in s.point_forces if f.frame == "body"]
        assert sorted(f.x for f in inertial) == [-100.0, 100.0]
        assert sorted(f.x for f in body) == [-100.0, 100.0]
        Mb, Js, L = PAPER.mass, PAPER.J_s, PAPER.length
        a = SmoothedRampAcceleration(1.0, 5.0, 200.0)  # V = 200 m / 200 s
        ath = SmoothedRampAcceleration(math.pi / 2 / 200.0, 5.0, 200.0)
        for t in (1.0, 2.5, 4.0, 100.0, 201.0, 203.7, 210.0):
            FX = sum(f.fx(t) for f in inertial)
            FY = sum(f.fy(t) for f in inertial)
            assert FX == pytest.approx(Mb * a(t), abs=1e-12)
            assert FY == pytest.approx(Mb * a(t), abs=1e-12)
            for f in inertial:  # F/2 at each end
                assert f.fx(t) == pytest.approx(0.5 * Mb * a(t), abs=1e-12)
            for f in body:
                assert f.fx(t) == 0.0
                # the couple: + at the right end, - at the left, magnitude J_s theta_dd / L
                assert f.fy(t) == pytest.approx(math.copysign(1.0, f.x) * Js * ath(t) / L,
                                                abs=1e-12)
            moment = sum(f.x * f.fy(t) for f in body)
            assert moment == pytest.approx(Js * ath(t), abs=1e-9)
        # rigid body reaches the target: X_m, Y_m, theta_m
        assert a.displacement(230.0) == pytest.approx(200.0)
        assert ath.displacement(230.0) == pytest.approx(math.pi / 2)
        assert s.breakpoints() == (5.0, 200.0, 205.0)
        assert s.load_end_time() == 205.0

    def test_spinup(self):
        s = builtin_scene("spinup")
        omega_c = first_bending_frequency(PAPER)
        assert omega_c == pytest.approx(1.25667, abs=1e-5)
        assert s.t_end == 60.0 and s.initial.bending == ((1, 0.1),) and s.initial.omega == 0.0
        assert [f.frame for f in s.point_forces] == ["body", "body"]
        left, right = sorted(s.point_forces, key=lambda f: f.x)
        assert (left.x, right.x) == (-100.0, 100.0)
        T_e, fac = 20.0, 0.8
        for t in (0.5, 7.0, 10.0, 19.0):
            F_theta = fac * PAPER.J_s * omega_c / T_e * (1.0 - math.cos(2 * math.pi * t / T_e))
            assert right.fy(t) == pytest.approx(F_theta / PAPER.length, rel=1e-12)
            assert left.fy(t) == pytest.approx(-F_theta / PAPER.length, rel=1e-12)
            assert left.fx(t) == right.fx(t) == 0.0
        assert right.fy(25.0) == 0.0 and s.load_end_time() == 20.0
        # omega_c is computed from the beam: a stiffer beam has a larger omega_c and torque
        stiff = builtin_scene("spinup", **{"beam.youngs_modulus": 4 * 181.72e6})
        r2 = max(stiff.point_forces, key=lambda f: f.x)
        assert r2.fy(10.0) == pytest.approx(2.0 * right.fy(10.0), rel=1e-12)

    def test_freespin_and_endpulse(self):
        s = builtin_scene("freespin", fac=1.2)
        assert s.initial.omega == pytest.approx(1.2 * first_bending_frequency(PAPER))
        assert s.initial.bending == ((1, 0.1),)
        assert s.point_forces == () and s.generalized == () and s.load_end_time() == 0.0
        assert builtin_scene("freespin", perturbation=0.0).initial.bending == ()
        e = builtin_scene("endpulse")
        (f,) = e.point_forces
        assert (f.x, f.frame) == (100.0, "inertial")
        assert f.fy(0.0) == 50.0 and f.fy(3.99) == 50.0 and f.fy(4.0) == 0.0 and f.fx(1.0) == 0.0
        assert e.t_end == 20.0 and e.breakpoints() == (4.0,)

    def test_overrides(self):
        s = load_scene("spinup", {"fac": "1.2", "t_end": "600", "beam.mass": "700"})
        assert s.params["fac"] == 1.2 and s.t_end == 600.0 and s.beam.mass == 700.0
        right = max(s.point_forces, key=lambda f: f.x)
        beam = dataclasses.replace(PAPER, mass=700.0)
        amp = 1.2 * beam.J_s * first_bending_frequency(beam) / 20.0 / beam.length
        assert right.fy(10.0) == pytest.approx(2.0 * amp, rel=1e-12)
        t = load_scene("transport", ["theta_m=pi", "tau=10"])
        assert t.params["theta_m"] == pytest.approx(math.pi) and t.params["tau"] == 10.0
        assert t.breakpoints() == (10.0, 200.0, 210.0)
        # longer beam: the ends move
        long = load_scene("endpulse", {"beam.length": "300"})
        assert long.points[2] == ("r", 150.0) and long.point_forces[0].x == 150.0
        # with_overrides keeps earlier overrides
        s2 = s.with_overrides({"t_end": "100"})
        assert s2.t_end == 100.0 and s2.params["fac"] == 1.2

    def test_scene_is_frozen_and_params_read_only(self):
        s = builtin_scene("endpulse")
        with pytest.raises(dataclasses.FrozenInstanceError):
            s.t_end = 3.0  # type: ignore[misc]
        with pytest.raises(TypeError):
            s.params["force"] = 3.0  # type: ignore[index]


# ============================================================================================
# TOML scenes
# ============================================================================================
def _write(tmp_path, text, name="scene.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return str(p)


BASE = """\
t_end = 20.0
[[load]]
type = "point_force"
x = "right"
fy = {kind = "pulse", value = 50.0, t0 = 4.0, t1 = 8.0}
[[load]]
type = "point_force"
x = "left"
fy = {kind = "pulse", value = 50.0, t0 = 4.0, t1 = 8.0}
"""


class TestToml:
    def test_example(self):
        s = load_scene(str(EXAMPLE_SCENE))
        assert s.name == "example_user" and s.t_end == 30.0 and s.dt_out == 0.05
        assert s.window == (10.0, 30.0) and s.beam.mass == 660.0 and s.beam.length == 200.0
        assert s.initial.omega == 0.1
        assert s.initial.bending == ((1, 0.05), (2, -0.01))
        assert s.initial.axial == ((1, 0.001),)
        assert s.points[3:] == (("q1", 50.0),)
        thruster = s.point_forces[0]
        assert (thruster.x, thruster.frame, thruster.label) == (100.0, "body", "side thruster")
        assert thruster.fy == Pulse(50.0, 0.0, 4.0) and thruster.fx == ZERO
        c_left, c_right = s.point_forces[1:3]
        assert (c_left.x, c_right.x) == (-100.0, 100.0)
        assert c_right.fy(5.0) == pytest.approx(2.0e4 * 2.0 / 200.0)
        assert c_left.fy(5.0) == pytest.approx(-2.0e4 * 2.0 / 200.0)
        (gen,) = s.generalized
        assert gen.dof == "eta1" and gen.profile(1.5) == 1.0 and gen.profile(2.5) == -1.0
        assert s.breakpoints() == (1.0, 2.0, 3.0, 4.0, 6.0, 10.0)
        assert s.load_end_time() == pytest.approx(10.0)
        json.dumps(dict(s.params))
        assert s.params["load[1].fy.value"] == 50.0

    def test_round_trip(self, tmp_path):
        for scene in (load_scene(str(EXAMPLE_SCENE)), builtin_scene("transport"),
                      builtin_scene("spinup", fac=1.2)):
            again = load_scene(_write(tmp_path, scene.to_toml()))
            assert dataclasses.replace(again, params={}) == dataclasses.replace(scene, params={})

    def test_docs_example_is_the_shipped_file(self):
        doc = (ROOT / "docs" / "scenes.md").read_text(encoding="utf-8")
        block = re.search(r"```toml\n(.*?)```", doc, re.S).group(1)
        import tomllib

        shipped = tomllib.loads(EXAMPLE_SCENE.read_text(encoding="utf-8"))
        assert tomllib.loads(block) == shipped

    def test_overrides_of_a_file(self, tmp_path):
        path = _write(tmp_path, BASE)
        s = load_scene(path, {"load[2].fy.t1": "6", "t_end": "40", "beam.mass": "700",
                              "initial.omega": "0.2", "load.1.frame": "body"})
        assert s.t_end == 40.0 and s.beam.mass == 700.0 and s.initial.omega == 0.2
        assert s.point_forces[1].fy == Pulse(50.0, 4.0, 6.0)
        assert s.point_forces[0].frame == "body"
        assert s.name == "scene"  # default: the file name
        assert s.with_overrides({"t_end": "50"}).point_forces[1].fy == Pulse(50.0, 4.0, 6.0)
        # the plot window is clipped to a shortened run
        ex = load_scene(str(EXAMPLE_SCENE), {"t_end": "20"})
        assert ex.window == (10.0, 20.0)
        assert load_scene(str(EXAMPLE_SCENE), {"t_end": "5"}).window is None

    def test_other_load_types(self, tmp_path):
        path = _write(tmp_path, """\
t_end = 10
[[load]]
type = "torque"
profile = {kind = "cosine_torque", amplitude = 3.0, T_e = 5.0}
[[load]]
type = "generalized"
dof = "q2"
profile = 1.5
[[load]]
type = "point_force"
x = 10.0
fx = {kind = "ramp_acceleration", V = 1.0, tau = 2.0, T_e = 5.0, scale = 300.0}
""")
        s = load_scene(path)
        assert s.generalized[0] == GeneralizedLoad("theta", CosineTorque(3.0, 5.0),
                                                   "load[1] (torque)")
        assert s.generalized[1].dof == "q2" and s.generalized[1].profile == Constant(1.5)
        pf = s.point_forces[0]
        assert pf.frame == "inertial" and pf.fx(1.0) == pytest.approx(300.0 * 1.0)  # (V/tau)(1 - cos pi) = 1


# ============================================================================================
# bad input: each gives a SceneError naming the field, the value and what is allowed
# ============================================================================================
BAD_FILES = [
    # (file text, substrings the message must contain)
    ("t_endd = 20\n", ["t_endd", "allowed keys", "t_end", "did you mean 't_end'"]),
    ("t_end = 20\nx = = 2\n", ["TOML syntax error", "line 2"]),
    ("t_end = -5\n", ["t_end = -5", "> 0"]),
    ("t_end = 20\ndt_out = 30\n", ["dt_out = 30", "<= t_end"]),
    ("t_end = \"600\"\n", ["t_end = '600'", "number"]),
    ("t_end = 20\n[beam]\nmass = -600\n", ["beam.mass = -600", "> 0"]),
    ("t_end = 20\n[beam]\nmas = 3\n", ["beam.mas", "did you mean 'mass'"]),
    (BASE.replace('"right"', "150.0"), ["load[1].x = 150.0", "[-100, 100]"]),
    (BASE.replace('kind = "pulse", value = 50.0, t0 = 4.0, t1 = 8.0}\n[[load]]',
                  'kind = "pluse", value = 50.0, t0 = 4.0, t1 = 8.0}\n[[load]]'),
     ["load[1].fy.kind = 'pluse'", "'pulse'", "'table'"]),
    (BASE.replace('t1 = 8.0}\n', 't1 = 2.0}\n', 2).replace('t1 = 2.0}\n[[load]]',
                                                         't1 = 8.0}\n[[load]]'),
     ["load[2].fy.t1 = 2.0", "> t0 = 4"]),
    ("t_end=20\n[[load]]\ntype='point_force'\nx=0\nfx={kind='table',t=[0,1,1],value=[0,1,2]}\n",
     ["load[1].fx.t[3] = 1", "strictly increasing"]),
    ("t_end=20\n[[load]]\ntype='point_force'\nx=0\nframe='bodyy'\nfx=1\n",
     ["load[1].frame = 'bodyy'", "'inertial', 'body'", "did you mean 'body'"]),
    ("t_end=20\n[[load]]\ntype='generalized'\ndof='eta0'\nprofile=1\n",
     ["load[1].dof = 'eta0'", "eta<k>"]),
    ("t_end=20\n[[load]]\ntype='point_forc'\n", ["load[1].type = 'point_forc'", "'couple'"]),
    ("t_end=20\n[[load]]\ntype='couple'\n", ["load[1].moment is missing"]),
    ("t_end=20\n[[load]]\ntype='torque'\nprofile={kind='ramp_acceleration',V=1,tau=10,T_e=5}\n",
     ["load[1].profile.tau = 10", "<= T_e = 5"]),
    ("t_end=20\n[initial]\nbending=[{mode=0,end_deflection=0.1}]\n",
     ["initial.bending[1].mode = 0", "1..60"]),
    ("t_end=20\n[initial]\nomega='fast'\n", ["initial.omega = 'fast'", "number"]),
    ("t_end=20\n[[point]]\nname='l'\nx=3\n", ["point[1].name = 'l'", "reserved"]),
    ("t_end=20\nwindow=[30, 10]\n", ["window = [30, 10]", "t0 < t1"]),
    ("t_end=20\nwindow=[10]\n", ["window = [10]", "[t0, t1]"]),
]


@pytest.mark.parametrize("text, expected", BAD_FILES)
def test_bad_scene_files(tmp_path, text, expected):
    path = _write(tmp_path, text, "bad.toml")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    msg = str(info.value)
    assert "bad.toml" in msg, msg
    for piece in expected:
        assert piece in msg, (piece, msg)


BAD_CALLS = [
    # (spec, overrides, substrings)
    ("transprot", {}, ["unknown scene 'transprot'", "transport, spinup, freespin, endpulse",
                       "did you mean 'transport'"]),
    ("nope.toml", {}, ["'nope.toml' not found"]),
    ("spinup", {"fax": "1"}, ["--set fax=1", "unknown parameter 'fax'", "allowed: fac",
                              "did you mean 'fac'"]),
    ("spinup", {"fac": "abc"}, ["--set fac=abc", "fac = 'abc'", "finite number"]),
    ("spinup", {"t_end": "-5"}, ["--set t_end=-5", "t_end = -5", "> 0"]),
    ("spinup", {"beam.mass": "-600"}, ["--set beam.mass=-600", "beam.mass = -600", "> 0"]),
    ("transport", {"tau": "300"}, ["--set tau=300", "tau = 300", "<= T_e = 200"]),
    ("endpulse", {"duration": "0"}, ["duration = 0", "> 0"]),
    ("freespin", {"perturbation": "150"}, ["perturbation = 150", "L/2"]),
]


@pytest.mark.parametrize("spec, overrides, expected", BAD_CALLS)
def test_bad_scene_calls(tmp_path, monkeypatch, spec, overrides, expected):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SceneError) as info:
        load_scene(spec, overrides)
    msg = str(info.value)
    for piece in expected:
        assert piece in msg, (piece, msg)


@pytest.mark.parametrize("overrides, expected", [
    ({"load[3].fy.t1": "1"}, ["--set load[3].fy.t1", "load[3] does not exist", "2 entries"]),
    ({"load[2].fz": "1"}, ["--set load[2].fz=1", "load[2].fz", "allowed keys", "fx, fy"]),
    ({"bean.mass": "1"}, ["--set bean.mass=1", "unknown key bean", "did you mean 'beam'"]),
    ({"load[2].fy.t1": "1"}, ["--set load[2].fy.t1=1", "load[2].fy.t1 = 1", "> t0 = 4"]),
    ({"t_end": "soon"}, ["--set t_end=soon", "t_end = 'soon'", "number"]),
])
def test_bad_overrides_of_a_file(tmp_path, overrides, expected):
    path = _write(tmp_path, BASE)
    with pytest.raises(SceneError) as info:
        load_scene(path, overrides)
    msg = str(info.value)
    for piece in expected:
        assert piece in msg, (piece, msg)


@pytest.mark.parametrize("items, expected", [
    (["fac"], ["--set 'fac'", "expected key=value"]),
    (["=3"], ["--set '=3'", "expected key=value"]),
    (["load[x].a=1"], ["load[x].a", "not a key path"]),
    (["load[0].x=1"], ["indices start at 1"]),
])
def test_bad_set_syntax(items, expected):
    with pytest.raises(SceneError) as info:
        parse_set_options(items)
    for piece in expected:
        assert piece in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(SceneError, match="not found"):
        load_scene(str(tmp_path / "missing.toml"))
    with pytest.raises(SceneError, match="is a directory"):
        load_scene(str(tmp_path) + "/")


def test_parse_value():
    assert parse_value("1.2") == 1.2 and parse_value("3") == 3 and parse_value("1e3") == 1000.0
    assert parse_value("pi/2") == pytest.approx(math.pi / 2)
    assert parse_value("-0.8*2") == pytest.approx(-1.6)
    assert parse_value("true") is True and parse_value("[0, 1]") == [0, 1]
    assert parse_value("body") == "body" and parse_value('"x y"') == "x y"
    assert parse_value("9**9**9") == "9**9**9"  # no huge computations: left as a string


def test_programmatic_scene_validation():
    with pytest.raises(SceneError, match=r"t_end = 0"):
        Scene("x", "", PAPER, t_end=0.0)
    with pytest.raises(SceneError, match=r"not on the beam"):
        Scene("x", "", PAPER, t_end=1.0, point_forces=(PointForce(120.0, "inertial", ZERO,
                                                                  Constant(1.0)),))
    with pytest.raises(SceneError, match=r"frame = 'global'"):
        PointForce(0.0, "global")
    with pytest.raises(SceneError, match=r"mode = 0"):
        Initial(bending=((0, 0.1),))
    s = Scene("x", "", PAPER, t_end=1.0, points=(("tip", 99.0),))
    assert s.points == (("l", -100.0), ("m", 0.0), ("r", 100.0), ("tip", 99.0))
    left, right = couple(Constant(400.0), PAPER)
    assert (left.frame, right.frame) == ("body", "body")
    assert left.fy(0.0) == -2.0 and right.fy(0.0) == 2.0
    assert s.n_samples == 11 and np.allclose(s.output_times(), np.linspace(0, 1, 11))


# ============================================================================================
# every mistake of a scene in one message (issue 16)
# ============================================================================================
MANY = """\
t_end = -5
[beam]
mas = 3
[initial]
omega = "fast"
[[load]]
type = "point_force"
x = 150.0
frame = "bodyy"
fy = {kind = "pulse", value = 50.0, t0 = 4.0, t1 = 2.0}
[[load]]
type = "generalized"
dof = "eta0"
profile = {kind = "pluse"}
[[point]]
name = "l"
x = 3
"""


def test_all_mistakes_of_a_file_in_one_message(tmp_path):
    with pytest.raises(SceneError) as info:
        load_scene(_write(tmp_path, MANY, "many.toml"))
    msg = str(info.value)
    expected = ["t_end = -5", "unknown key beam.mas", "did you mean 'mass'",
                "initial.omega = 'fast'", "load[1].x = 150.0", "[-100, 100]",
                "load[1].frame = 'bodyy'", "did you mean 'body'", "load[1].fy.t1 = 2.0",
                "> t0 = 4", "load[2].dof = 'eta0'", "load[2].profile.kind = 'pluse'",
                "point[1].name = 'l'", "reserved"]
    for piece in expected:
        assert piece in msg, (piece, msg)
    assert msg.startswith("scene file ") and "9 problems:" in msg, msg
    assert len(info.value.problems) == 9
    paths = [p.path for p in info.value.problems]
    assert len(set(paths)) == len(paths)  # each problem once (the validation runs once)
    # fixing one mistake removes exactly its line
    fixed = MANY.replace("t_end = -5", "t_end = 5")
    with pytest.raises(SceneError) as again:
        load_scene(_write(tmp_path, fixed, "many.toml"))
    assert "8 problems:" in str(again.value) and "t_end" not in str(again.value)


def test_all_mistakes_of_a_programmatic_scene():
    with pytest.raises(SceneError) as info:
        Scene("", "", PAPER, t_end=-1.0, dt_out=0.0, points=(("tip", 300.0), ("m", 0.0)),
              window=(5.0, 1.0))
    msg = str(info.value)
    for piece in ("name = ''", "t_end = -1.0", "dt_out = 0.0", "points[1].x = 300.0",
                  "not on the beam", "points[2].name = 'm'", "window = (5.0, 1.0)"):
        assert piece in msg, (piece, msg)
    with pytest.raises(SceneError) as info:
        PointForce("tip", "global", fy="x")
    assert all(p in str(info.value) for p in ("x = 'tip'", "frame = 'global'", "fy = 'x'"))


def test_set_options_are_named_per_problem(tmp_path):
    path = _write(tmp_path, BASE)
    with pytest.raises(SceneError) as info:
        load_scene(path, {"t_end": "-1", "load[2].fy.t1": "1"})
    lines = str(info.value).splitlines()
    assert "2 problems" in lines[0]
    assert any(ln.startswith("  - --set t_end=-1: t_end = -1") for ln in lines), lines
    assert any(ln.startswith("  - --set load[2].fy.t1=1: load[2].fy.t1 = 1") for ln in lines)
