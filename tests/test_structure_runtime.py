"""Members in the runtime (issue 21): [[section]] and [[mass]] scenes, the lumped bodies' rotary
inertia in the derivation (Jphi, Jphiphi), and two descriptions of one physics that must agree.

Evidence computed here: the two descriptions (a free bus with two arrays, and the free-free beam
of twice the length with the bus as a lumped body at its middle) are different generated models
(clamped-free hub appendages / free-free finite-element member modes), different bases and frames;
they agree only if the derivation treats the bus's mass and rotary inertia right on both sides.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import flexbeam
from flexbeam.errors import SceneError
from flexbeam.scenes.hub import Appendage, Hub, HubScene
from flexbeam.runtime.hub import load_hub_model
from flexbeam.runtime.simulate import simulate
from flexbeam.structure.modes import Beam
from flexbeam.scenes.profiles import CosineTorque
from flexbeam.scenes import Scene, PointMoment, load_scene, scene_to_document
from flexbeam.structure import Damping, LumpedBody, Member, Section, member_modes

from conftest import requires_cc

ARM = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)  # Kane's beam
WHOLE = Beam(length=20.0, mass=24.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
M_BUS, J_BUS = 50.0, 20.0
#: the first-order model without the section's rotary inertia γI (whose linearised kinematics differ
#: between the clamped and the floating frame at O(γI/J): 1e-4 here) and without axial dofs; the
#: free-free side keeps the mean of w_c (relief), which the hub frame keeps as Cmean
EFF_HUB = flexbeam.PRESETS["F"] - {"axial", "rotary"}
EFF_FREE = EFF_HUB | {"relief"}
N_ARM, N_FREE = 8, 12  # bending modes per arm / of the whole (converged: test below)


def free_frequencies(M, K, n_rigid):
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    return np.sqrt(np.clip(lam[n_rigid:], 0.0, None))


def beam_model_frequencies(mdl):
    z = np.zeros(mdl.n)
    M, _ = mdl.rhs(z, z)
    return free_frequencies(M, mdl.stiffness(z), 3)


def bus_with_arms(n_b, beam=ARM, damping=None):
    b = beam if damping is None else Beam(**{**_fields(beam), "damping": damping})
    return load_hub_model(Hub(0.0, M_BUS, J_BUS), effects=EFF_HUB, n_bending=n_b,
                          appendages=(Appendage(b, 0.0, "a"), Appendage(b, math.pi, "b")))


def _fields(b):
    return {k: getattr(b, k) for k in ("length", "mass", "area", "inertia", "youngs_modulus")}


def truss(damping=None):
    return Member.uniform(WHOLE, bodies=(LumpedBody(10.0, M_BUS, J_BUS),),
                          damping=Damping(beta=damping) if damping else None)


@pytest.mark.parametrize("J_bus", [J_BUS, 0.0])
def test_bus_with_two_arms_has_the_frequencies_of_the_beam_with_a_central_body(J_bus):
    """The first three elastic frequencies of the two descriptions within 1e-5 (issue 21)."""
    hub = load_hub_model(Hub(0.0, M_BUS, J_bus), effects=EFF_HUB, n_bending=N_ARM,
                         appendages=(Appendage(ARM, 0.0), Appendage(ARM, math.pi)))
    fh = hub.frequencies(prescribed=False)
    fh = fh[fh > 1e-6 * fh.max()][:3]
    body = LumpedBody(10.0, M_BUS, J_bus) if J_bus else LumpedBody(10.0, M_BUS)
    mdl = flexbeam.load_model(effects=EFF_FREE, n_bending=N_FREE, beam=WHOLE,
                              member=Member.uniform(WHOLE, bodies=(body,)))
    ff = beam_model_frequencies(mdl)[:3]
    np.testing.assert_allclose(ff, fh, rtol=1e-5)
    # and they are the member's finite-element frequencies (no section rotary inertia here)
    np.testing.assert_allclose(ff, mdl.frequencies["bending"][:3], rtol=1e-9)


def test_the_mode_counts_are_converged():
    """The counts used above: one more step changes the first three frequencies by < 1e-6."""
    def hub_f(n):
        f = bus_with_arms(n).frequencies(prescribed=False)
        return f[f > 1e-6 * f.max()][:3]

    assert np.max(np.abs(hub_f(N_ARM + 2) / hub_f(N_ARM) - 1)) < 1e-6
    a = beam_model_frequencies(flexbeam.load_model(effects=EFF_FREE, n_bending=N_FREE, beam=WHOLE, member=truss()))
    b = beam_model_frequencies(flexbeam.load_model(effects=EFF_FREE, n_bending=N_FREE + 2, beam=WHOLE, member=truss()))
    assert np.max(np.abs(b[:3] / a[:3] - 1)) < 1e-6


def test_without_the_bodies_rotary_terms_the_descriptions_disagree():
    """The test above can fail: the free-free model with the lumped bus's Jphi, Jphiphi zeroed (as
    the derivation had it before) is off by far more than 1e-5 on the antisymmetric modes."""
    import dataclasses

    mdl = flexbeam.load_model(effects=EFF_FREE, n_bending=N_FREE, beam=WHOLE, member=truss())
    broken = dataclasses.replace(mdl, integrals=dataclasses.replace(
        mdl.integrals, Jphi=np.zeros(N_FREE), Jphiphi=np.zeros((N_FREE, N_FREE))))
    fh = bus_with_arms(N_ARM).frequencies(prescribed=False)
    fh = fh[fh > 1e-6 * fh.max()][:3]
    assert np.max(np.abs(beam_model_frequencies(broken)[:3] / fh - 1)) > 1e-2


def _tips_inertial(res):
    """(n_t, 2, 2) inertial positions of the two arm tips of a hub run."""
    th = res.nu[:, 2]
    out = np.empty((len(res.t), 2, 2))
    for k, alpha in enumerate((0.0, math.pi)):
        u, v = res.tips[:, k, 0], res.tips[:, k, 1]
        c, s = np.cos(th + alpha), np.sin(th + alpha)
        a = ARM.length + u
        out[:, k, 0] = res.nu[:, 0] + c * a - s * v
        out[:, k, 1] = res.nu[:, 1] + s * a + c * v
    return out


@pytest.mark.slow
@pytest.mark.parametrize("damping", [None, 0.01])
def test_bus_torque_and_centre_moment_move_the_tips_alike(damping):
    """The time response: a torque on the bus (hub description) and the same moment at the middle
    of the free-free beam with the central body. Tip positions within 0.1 % of the peak deflection,
    undamped and damped (β = 0.01 s on both sides)."""
    T_e, amp = 4.0, 15.0
    prof = CosineTorque(amp, T_e)
    arm = ARM if damping is None else Beam(**_fields(ARM), damping=damping)
    hs = HubScene("bus", "", Hub(0.0, M_BUS, J_BUS), (Appendage(arm, 0.0), Appendage(arm, math.pi)),
                  t_end=8.0, dt_out=0.05, torque=prof)
    h = simulate(hs, effects=EFF_HUB, n_bending=N_ARM, rtol=1e-10, atol=1e-12)
    whole = WHOLE if damping is None else Beam(**_fields(WHOLE), damping=damping)
    sc = Scene(name="beam", description="", beam=whole, t_end=8.0, dt_out=0.05,
               point_moments=(PointMoment(0.0, prof),), member=truss(damping))
    f = flexbeam.simulate(sc, effects=EFF_FREE, n_bending=N_FREE, rtol=1e-10, atol=1e-12, backend="numpy")
    assert h.ok and f.ok, (h.message, f.message)
    tips = _tips_inertial(h)
    defl = np.max(np.abs(h.tips[:, :, 1]))
    assert defl > 1e-3  # the arms really bend
    err = max(np.max(np.abs(tips[:, 0] - f.points["r"])), np.max(np.abs(tips[:, 1] - f.points["l"])))
    print(f"tip error {err:.3g} m = {err / defl:.2e} of the peak deflection {defl:.3g} m")
    assert err < 1e-3 * defl, (err, defl)
    if damping:
        assert f.dissipated[-1] > 0


# -- [[section]] and [[mass]] scenes --------------------------------------------------------------
SCENE = """
name = "truss"
t_end = 3.0
[beam]
length = 200.0
[[section]]
x0 = -100.0
x1 = -30.0
mass_per_length = 3.0
EA = 1.8e8
EI = 1.5e7
[[section]]
x0 = -30.0
x1 = 30.0
mass_per_length = [3.0, 4.0]
EA = 1.8e8
EI = 2.0e7
[[section]]
x0 = 30.0
x1 = 100.0
mass_per_length = 4.0
EA = 1.8e8
EI = 1.5e7
[[mass]]
x = 0.0
mass = 300.0
inertia = 500.0
[[mass]]
x = 100.0
mass = 20.0
[initial]
bending = [{mode = 1, end_deflection = 0.5}]
"""


def _load(text, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return load_scene(p)


def test_section_and_mass_tables_make_the_member(tmp_path):
    sc = _load(SCENE, tmp_path)
    m = sc.member
    assert len(m.sections) == 3 and len(m.bodies) == 2
    assert m.sections[1].mass_per_length == (3.0, 4.0) and m.sections[0].x0 == 0.0  # s from the left end
    assert m.bodies[0].x == 100.0 and m.bodies[0].inertia == 500.0
    expect = 70 * 3.0 + 60 * 3.5 + 70 * 4.0 + 320.0
    assert math.isclose(m.mass, expect)
    doc = scene_to_document(sc)
    assert len(doc["section"]) == 3 and doc["section"][1]["mass_per_length"] == [3.0, 4.0]
    assert doc["mass"][0] == {"x": 0.0, "mass": 300.0, "inertia": 500.0}
    assert "mass" not in doc["beam"]


def test_member_run_uses_the_member_modes_and_conserves(tmp_path):
    """The run's frequencies are the member's; positions refer to the centroid of the whole (bodies
    included); energy and angular momentum are conserved (no loads, undamped)."""
    sc = _load(SCENE, tmp_path)
    res = flexbeam.simulate(sc, "F", n_axial=1, n_bending=4, rtol=1e-10, atol=1e-12, backend="numpy",
                            axial="dynamic", method="DOP853")
    assert res.ok, res.message
    mm = member_modes(sc.member, 1, 4)
    np.testing.assert_allclose(res.model.frequencies["bending"], mm.frequencies["bending"], rtol=1e-12)
    L, sc_ = sc.member.length, sc.member.centroid
    x_end = L - sc_  # frame coordinate of the right end
    assert abs(res.points["r"][0, 0] - x_end) < 1e-9 * L + 1.0  # the end, bent by 0.5 m
    assert abs(res.points["r"][0, 1] - 0.5) < 1e-9  # the initial end deflection asked for
    E, H = res.energy, res.angular_momentum
    assert np.max(np.abs(E - E[0])) < 1e-7 * abs(E).max()
    assert np.max(np.abs(H - H[0])) < 1e-9 * max(1.0, abs(H).max()) + 1e-6
    # the centroid of the whole does not move (free, no loads)
    assert np.max(np.abs(res.nu[:, :2])) < 1e-9


@requires_cc
def test_member_run_in_c_equals_numpy(tmp_path):
    sc = _load(SCENE.replace("t_end = 3.0", "t_end = 2.0") + "\n[[load]]\ntype = \"point_force\"\nx = 100.0\n"
               "frame = \"body\"\nfy = {kind = \"constant\", value = 30.0}\n", tmp_path)
    kw = dict(n_axial=1, n_bending=4, rtol=1e-10, atol=1e-12, method="DOP853", axial="dynamic")
    a = flexbeam.simulate(sc, "F", backend="numpy", **kw)
    b = flexbeam.simulate(sc, "F", backend="c", **kw)
    assert a.ok and b.ok and b.backend == "c"
    assert np.max(np.abs(a.nu - b.nu)) < 1e-7 * max(1.0, np.abs(a.nu).max())
    for k in a.points:
        assert np.max(np.abs(a.points[k] - b.points[k])) < 1e-7 * 100


@pytest.mark.parametrize("old, new, words", [
    ("x0 = -30.0\nx1 = 30.0", "x0 = -20.0\nx1 = 30.0", ["gap", "contiguous"]),
    ("mass_per_length = 4.0", "mass_per_length = -4.0", ["section[3].mass_per_length", "> 0"]),
    ("mass_per_length = [3.0, 4.0]", "mass_per_length = [3.0, 4.0, 5.0]", ["section[2].mass_per_length", "pair"]),
    ("x = 100.0\nmass = 20.0", "x = 140.0\nmass = 20.0", ["mass[2].x", "L/2"]),
    ("x = 100.0\nmass = 20.0", "x = 100.0\nmas = 20.0", ["unknown key mass[2].mas", "mass"]),
    ("length = 200.0", "length = 200.0\nmass = 600.0", ["beam.mass", "[[section]]"]),
])
def test_bad_section_and_mass_tables_say_what_and_how(old, new, words, tmp_path):
    assert old in SCENE
    with pytest.raises(SceneError) as e:
        _load(SCENE.replace(old, new, 1), tmp_path)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_uniform_beam_with_a_tip_mass_lowers_the_first_frequency(tmp_path):
    """[[mass]] on the [beam] of the paper: the member is the uniform beam with the body; its modes
    satisfy the centroid constraints with the body, and a tip mass lowers ω1 (Rayleigh)."""
    text = 'name = "tip"\nt_end = 1.0\n[[mass]]\nx = 100.0\nmass = 60.0\n'
    sc = _load(text, tmp_path)
    mdl = flexbeam.load_model("F", n_bending=3, beam=sc.beam, member=sc.member)
    w_plain = flexbeam.load_model("F", n_bending=3).frequencies["bending"][0]
    assert mdl.frequencies["bending"][0] < w_plain
    I = mdl.integrals
    assert abs(I.Mb - 660.0) < 1e-9
    assert np.max(np.abs(I.Sphi)) < 1e-8 * math.sqrt(I.Mb)


def test_animate_draws_the_member_run_from_its_own_modes(tmp_path):
    """`flexbeam animate` rebuilds a member run's model from its meta file: the drawn points are the
    run's own positions (its ends l, r at the output times), not a uniform beam's."""
    from flexbeam.reports.animate import load_run
    from flexbeam.io import write_result

    sc = _load(SCENE, tmp_path)
    res = flexbeam.simulate(sc, "F", n_axial=1, n_bending=4, backend="numpy")
    write_result(res, tmp_path / "run.csv")
    shape = load_run(tmp_path / "run.csv", n_points=3)
    assert shape.model.member == sc.member
    for i in (0, len(res.t) // 2, len(res.t) - 1):
        xy = shape.shape(res.t[i])
        np.testing.assert_allclose(xy[0], res.points["l"][i], atol=1e-9)
        np.testing.assert_allclose(xy[-1], res.points["r"][i], atol=1e-9)


def test_campbell_takes_the_member_and_the_other_tools_refuse_it(tmp_path):
    """`flexbeam campbell` on a damped member scene: at rest each branch is the member's FE mode with
    the damped frequency ω√(1−ζ²) and the growth rate −ζω, ζ = β ω / 2. The advisor, which does not
    know members yet, refuses with the reason instead of advising the uniform beam."""
    from flexbeam.cli import main
    from flexbeam.io import read_csv

    text = SCENE.replace("length = 200.0", "length = 200.0\ndamping = 0.01")
    (tmp_path / "truss.toml").write_text(text)
    out = tmp_path / "c.csv"
    assert main(["campbell", str(tmp_path / "truss.toml"), "--model", "Sz", "--n-bending", "3",
                 "--spin-rates", "0,0.5", "--out", str(out)]) == 0
    c = read_csv(out)
    rest = np.asarray(c["spin_rate"]) == 0.0
    w = member_modes(_load(text, tmp_path).member, 0, 3).frequencies["bending"]
    zeta = 0.01 * w / 2
    np.testing.assert_allclose(np.asarray(c["frequency"])[rest], w * np.sqrt(1 - zeta**2), rtol=1e-8)
    np.testing.assert_allclose(np.asarray(c["growth_rate"])[rest], -zeta * w, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(c["damping_ratio"])[rest], zeta, rtol=1e-6)
    from flexbeam.tools.advisor import advise
    from flexbeam.errors import OptionError

    with pytest.raises(OptionError, match=r"\[\[section\]\] or \[\[mass\]\]"):
        advise(_load(text, tmp_path))


# -- lumped bodies on hub appendages ([[mass]] with appendage = label) -----------------------------
def _cantilever_tip_mass_roots(mu, n):
    """β_k of a clamped-free Euler–Bernoulli beam with a tip mass μ·(beam mass) (closed form):
    1 + cos β cosh β + μ β (cos β sinh β − sin β cosh β) = 0."""
    from scipy.optimize import brentq

    f = lambda b: 1 + math.cos(b) * math.cosh(b) + mu * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))  # noqa: E731
    grid = np.linspace(0.05, 3.5 * n + 2, 20000)
    vals = [f(b) / math.cosh(b) for b in grid]
    roots = [brentq(f, a, b) for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]) if fa * fb < 0]
    return np.array(roots[:n])


def test_boom_with_a_tip_mass_has_the_closed_form_frequencies():
    """A hub appendage with a tip mass (a [[mass]] on it): the prescribed hub at rest has the
    clamped-free beam-with-tip-mass frequencies (closed form, 1e-6), from the member's FE modes."""
    from flexbeam.structure import LumpedBody

    m_tip = 6.0  # half the boom's mass
    app = Appendage(ARM, 0.0, "boom", bodies=(LumpedBody(ARM.length, m_tip),))
    hub = load_hub_model(Hub(0.0, 0.0, 0.0), effects=EFF_HUB, n_bending=4, appendages=(app,))
    w = hub.frequencies(spin_rate=0.0, prescribed=True)[:3]
    beta = _cantilever_tip_mass_roots(m_tip / ARM.mass, 3)
    expect = beta**2 * math.sqrt(ARM.EI / (ARM.mass / ARM.length * ARM.length**4))
    np.testing.assert_allclose(w, expect, rtol=1e-6)
    plain = load_hub_model(Hub(0.0, 0.0, 0.0), effects=EFF_HUB, n_bending=4, appendages=(Appendage(ARM, 0.0),))
    assert plain.frequencies(spin_rate=0.0, prescribed=True)[0] > 1.2 * w[0]  # the mass matters


HUB_SCENE = """
name = "boom"
t_end = 2.0
dt_out = 0.02
[hub]
mass = 50.0
inertia = 20.0
torque = {kind = "cosine_torque", amplitude = 5.0, T_e = 1.0}
[[appendage]]
label = "boom"
damping = 0.002
[[appendage]]
label = "array"
angle = 3.141592653589793
[[mass]]
appendage = "boom"
x = 10.0
mass = 3.0
inertia = 0.5
"""


def test_hub_scene_mass_tables_and_a_run(tmp_path):
    """[[mass]] on a hub scene goes to the labelled appendage (x from its root); the free hub driven by
    its torque runs on NumPy and C alike; a prescribed hub scene with the body writes it back to TOML."""
    sc = _load(HUB_SCENE, tmp_path)
    boom, array = sc.appendages
    assert boom.bodies and boom.bodies[0].x == 10.0 and boom.bodies[0].inertia == 0.5 and not array.bodies
    assert boom.beam.damping == 0.002
    runs = {}
    for backend in ("numpy", "c"):
        runs[backend] = simulate(sc, effects=EFF_HUB, n_bending=3, rtol=1e-10, atol=1e-12, backend=backend)
        assert runs[backend].ok, runs[backend].message
    a, b = runs["numpy"], runs["c"]
    assert np.max(np.abs(a.nu - b.nu)) < 1e-8 * max(1.0, np.abs(a.nu).max())
    assert np.max(np.abs(a.tips[:, 0, 1])) > 1e-4  # the boom bends
    pres = _load(HUB_SCENE.replace('torque = {kind = "cosine_torque", amplitude = 5.0, T_e = 1.0}',
                                   'motion = {kind = "kane", omega_s = 1.0, t_s = 1.0}'), tmp_path)
    (tmp_path / "again.toml").write_text(pres.to_toml())
    again = load_scene(tmp_path / "again.toml")
    assert again.appendages == pres.appendages  # bodies and damping included


@pytest.mark.parametrize("old, new, words", [
    ('appendage = "boom"\nx = 10.0', 'appendage = "bom"\nx = 10.0', ["mass[1].appendage", "'boom'"]),
    ('appendage = "boom"\nx = 10.0', 'x = 10.0', ["mass[1].appendage is missing", "2 appendages"]),
    ('x = 10.0\nmass = 3.0', 'x = 12.0\nmass = 3.0', ["mass[1].x", "L = 10"]),
])
def test_bad_hub_mass_tables_say_what_and_how(old, new, words, tmp_path):
    assert old in HUB_SCENE
    with pytest.raises(SceneError) as e:
        _load(HUB_SCENE.replace(old, new, 1), tmp_path)
    for w in words:
        assert w in str(e.value), str(e.value)


@requires_cc
def test_member_scene_with_a_wheel_controller_closes_the_loop(tmp_path):
    """A closed loop on the truss with the bus: a PD on the tangent at the bus drives a wheel (point
    moment) at the bus; it slews the structure (the frame angle reaches the reference), C = NumPy."""
    text = SCENE.replace("t_end = 3.0", "t_end = 40.0").replace('[initial]\nbending = [{mode = 1, end_deflection = 0.5}]\n', "") + """
[[controller]]
type = "pd"
reference = {kind = "slew", value = 0.2, t0 = 0.0, t1 = 30.0}
kp = 1.5e5
kd = 1.5e6
sample_rate = 10.0
actuator = "point_moment"
actuator_x = 0.0
sensor = "tangent"
sensor_x = 0.0
"""
    sc = _load(text, tmp_path)
    kw = dict(n_axial=0, n_bending=3, rtol=1e-9, atol=1e-11)
    a = flexbeam.simulate(sc, effects=flexbeam.PRESETS["F"] - {"axial"}, backend="numpy", **kw)
    b = flexbeam.simulate(sc, effects=flexbeam.PRESETS["F"] - {"axial"}, backend="c", **kw)
    assert a.ok and b.ok and b.backend == "c"
    assert abs(a.nu[-1, 2] - 0.2) < 0.02  # the slew is done
    assert np.max(np.abs(a.nu - b.nu)) < 1e-6 * max(1.0, np.abs(a.nu).max())
    assert "u_point_moment@0" in a.columns() or any(k.startswith("u_point_moment") for k in a.columns())


# -- one runtime: a free bus with two arrays carrying loads and a controller ------------------------
def _loaded_pair(damping=None, t_end=3.0, station=None):
    """The same structure twice: a free bus with two arrays (hub description) and the free-free beam of
    twice the length with the bus as a central body (member description); a dead transverse force at
    the tip of one array; a PD controller on the bus angle commanding a torque on the bus."""
    from flexbeam.scenes import AttitudeController, PointForce
    from flexbeam.scenes.profiles import Slew

    force = Slew(2.0, 0.0, 1.0)  # N: 0 -> 2 N over the first second, then held
    arm = ARM if damping is None else Beam(**_fields(ARM), damping=damping)
    ref = Slew(0.05, 0.0, 2.0)  # rad
    if station is None:  # the bus angle and a wheel on the bus
        ct_hub = AttitudeController(ref, kp=400.0, kd=300.0, sample_rate=20.0, sensor="frame", actuator="torque",
                                    derivative="rate", label="bus")
        ct_beam = AttitudeController(ref, kp=400.0, kd=300.0, sample_rate=20.0, sensor="tangent", sensor_x=0.0,
                                     actuator="point_moment", actuator_x=0.0, derivative="rate", label="bus")
    else:  # a star tracker and a wheel at x = station on array a
        ct_hub = AttitudeController(ref, kp=40.0, kd=30.0, sample_rate=20.0, sensor="tangent", sensor_x=station,
                                    sensor_appendage="a", actuator="point_moment", actuator_x=station,
                                    actuator_appendage="a", derivative="rate", label="array")
        ct_beam = AttitudeController(ref, kp=40.0, kd=30.0, sample_rate=20.0, sensor="tangent", sensor_x=station,
                                     actuator="point_moment", actuator_x=station, derivative="rate", label="array")
    hs = HubScene("bus", "", Hub(0.0, M_BUS, J_BUS), (Appendage(arm, 0.0, "a"), Appendage(arm, math.pi, "b")),
                  t_end=t_end, dt_out=0.05, point_forces=(PointForce(ARM.length, "inertial", ZERO_P, force, "tip",
                                                                      member=0),),
                  controllers=(ct_hub,))
    whole = WHOLE if damping is None else Beam(**_fields(WHOLE), damping=damping)
    sc = Scene(name="beam", description="", beam=whole, t_end=t_end, dt_out=0.05,
               point_forces=(PointForce(10.0, "inertial", ZERO_P, force, "tip"),), controllers=(ct_beam,),
               member=truss(damping))
    return hs, sc


from flexbeam.scenes.profiles import Constant as _Constant  # noqa: E402

ZERO_P = _Constant(0.0)


@pytest.mark.parametrize("damping", [None, pytest.param(0.01, marks=pytest.mark.slow)])
def test_bus_with_loaded_arrays_and_a_controller_matches_the_member_description(damping):
    """Loads at (array, x) and a closed loop on a hub scene run through the one simulate: the tips move
    as in the free-free member description of the same structure (0.1 % of the peak deflection),
    with the same held commands; undamped and damped."""
    hs, sc = _loaded_pair(damping)
    h = simulate(hs, effects=EFF_HUB, n_bending=N_ARM, rtol=1e-8, atol=1e-11)
    f = flexbeam.simulate(sc, effects=EFF_FREE, n_bending=N_FREE, rtol=1e-8, atol=1e-11)
    assert h.ok and f.ok, (h.message, f.message)
    tips = _tips_inertial(h)
    defl = np.max(np.abs(h.tips[:, :, 1]))
    assert defl > 1e-3, defl  # the arms bend
    err = max(np.max(np.abs(tips[:, 0] - f.points["r"])), np.max(np.abs(tips[:, 1] - f.points["l"])))
    assert err < 1e-3 * defl, (err, defl)
    uh, uf = h.columns()["u_torque"], f.columns()["u_point_moment@0"]
    assert np.max(np.abs(uh)) > 1.0  # the controller acts
    assert np.max(np.abs(uh - uf)) < 1e-3 * np.max(np.abs(uh))
    print(f"tip error {err:.3g} m = {err / defl:.2e} of the peak deflection {defl:.3g} m")


def test_hub_balances_close_under_a_torque_and_damping():
    """On a free hub with an asymmetric pair (a tip mass on one array: the hub centre moves) and damping,
    driven by a hub torque τ(t): the angular momentum about the origin is ∫τ dt and the energy plus the
    dissipated work is ∫τ θ̇ dt (the torque's work), to the integration tolerance."""
    from scipy.integrate import cumulative_simpson

    arm = Beam(**_fields(ARM), damping=0.02)
    prof = CosineTorque(15.0, 3.0)
    hs = HubScene("bus", "", Hub(0.0, M_BUS, J_BUS),
                  (Appendage(arm, 0.0, "a", bodies=(LumpedBody(10.0, 3.0, 0.5),)), Appendage(arm, 2.0, "b")),
                  t_end=5.0, dt_out=0.01, torque=prof)
    r = simulate(hs, effects=flexbeam.PRESETS["F"] - {"axial"}, n_bending=4, rtol=1e-10, atol=1e-12)
    assert r.ok, r.message
    c = r.columns()
    tau = np.array([prof(t) for t in r.t])
    H_expected = cumulative_simpson(tau, x=r.t, initial=0.0)
    scale = np.max(np.abs(H_expected))
    assert np.max(np.abs(c["angmom"] - H_expected)) < 1e-6 * scale
    W = cumulative_simpson(tau * c["theta_dot"], x=r.t, initial=0.0)
    assert c["dissipated"][-1] > 1e-6 * np.max(np.abs(W))  # the damping dissipates
    assert np.max(np.abs(c["energy"] + c["dissipated"] - W)) < 1e-6 * np.max(np.abs(W))
    assert np.max(np.hypot(c["xc"], c["yc"])) > 1e-4  # the hub centre moves (about it, H is not ∫τ dt)


@requires_cc
def test_hub_with_loads_and_a_controller_runs_the_same_on_c_kernels():
    hs, _ = _loaded_pair(0.01, t_end=2.0)
    a = simulate(hs, effects=EFF_HUB, n_bending=3, rtol=1e-10, atol=1e-12, backend="numpy")
    b = simulate(hs, effects=EFF_HUB, n_bending=3, rtol=1e-10, atol=1e-12, backend="c")
    assert a.ok and b.ok and a.backend == "numpy" and b.backend == "c"
    assert np.max(np.abs(a.nu - b.nu)) <= 1e-8 * (1.0 + np.max(np.abs(a.nu)))


HUB_LOADS = """
name = "bus2"
t_end = 1.0
dt_out = 0.05
[hub]
mass = 50.0
inertia = 20.0
[[appendage]]
label = "a"
[[appendage]]
label = "b"
angle = 3.141592653589793
[[load]]
type = "point_force"
appendage = "a"
x = "tip"
frame = "body"
fy = {kind = "constant", value = 1.0}
[[load]]
type = "point_moment"
appendage = "b"
x = 5.0
moment = {kind = "constant", value = 0.5}
[[load]]
type = "torque"
profile = {kind = "constant", value = 2.0}
[[controller]]
reference = {kind = "constant", value = 0.0}
kp = 100.0
kd = 50.0
sample_rate = 10.0
"""


def test_hub_scene_file_with_loads_and_a_controller_round_trips(tmp_path):
    from flexbeam.scenes.hub import HubScene

    p = tmp_path / "bus.toml"
    p.write_text(HUB_LOADS + """
[[controller]]
reference = {kind = "constant", value = 0.0}
kp = 10.0
kd = 5.0
sample_rate = 10.0
sensor = "tangent"
sensor_x = 4.0
sensor_appendage = "b"
actuator = "point_moment"
actuator_x = 6.0
actuator_appendage = "a"
""")
    sc = load_scene(p)
    assert isinstance(sc, HubScene)
    assert [(f.member, f.x, f.frame) for f in sc.point_forces] == [(0, ARM.length, "body")]
    assert [(m.member, m.x) for m in sc.point_moments] == [(1, 5.0)]
    assert [g.dof for g in sc.generalized] == ["theta"] and len(sc.controllers) == 2
    ct = sc.controllers[1]
    assert (ct.sensor_appendage, ct.sensor_x, ct.actuator_appendage, ct.actuator_x) == ("b", 4.0, "a", 6.0)
    res = simulate(sc, "Sz", n_bending=2)  # the station controller runs
    assert res.ok and "u_point_moment@6" in res.columns()
    (tmp_path / "again.toml").write_text(sc.to_toml())
    again = load_scene(tmp_path / "again.toml")
    assert again.point_forces == sc.point_forces and again.point_moments == sc.point_moments
    assert again.generalized == sc.generalized and again.controllers == sc.controllers


@pytest.mark.parametrize("edit, needle", [
    (('appendage = "a"\nx = "tip"', 'x = "tip"'), "appendage is missing"),
    (('x = 5.0', 'x = 11.0'), "on the boom"),
    (('type = "torque"', 'type = "couple"\nmoment = {kind = "constant", value = 1.0}'), "no meaning on a hub"),
    (('kp = 100.0', 'kp = 100.0\nsensor = "tangent"\nsensor_x = 1.0'), "sensor_appendage is missing"),
    (('kp = 100.0', 'kp = 100.0\nsensor = "tangent"\nsensor_x = 11.0\nsensor_appendage = "a"'), "off appendage"),
    (('kp = 100.0', 'kp = 100.0\nactuator = "couple"'), "no meaning on a hub"),
    (('kp = 100.0', 'kp = 100.0\nactuator = "point_moment"\nactuator_x = 2.0\nactuator_appendage = "z"'),
     "not the label"),
    (('appendage = "b"', 'appendage = "c"'), "label of an [[appendage]]"),
])
def test_hub_load_and_controller_mistakes_are_named(tmp_path, edit, needle):
    text = HUB_LOADS.replace(*edit)
    assert text != HUB_LOADS
    if edit[0] == 'type = "torque"':
        text = text.replace('profile = {kind = "constant", value = 2.0}\n', "")
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises((SceneError, flexbeam.OptionError)) as e:
        load_scene(p)
    assert needle in str(e.value), str(e.value)


def test_animate_draws_the_hub_and_both_arrays_where_the_run_put_them(tmp_path):
    """`flexbeam animate` of a free bus with two arrays rebuilds the hub model from the meta file's scene:
    the drawn tip of each array (the last point of its line) is where the run's own tip columns put it
    (mount-frame tip_u, tip_v turned by the hub angle, from the hub centre xc, yc)."""
    from flexbeam.io import write_result
    from flexbeam.reports.animate import build_animation

    p = tmp_path / "bus.toml"
    p.write_text(HUB_LOADS)
    res = simulate(load_scene(p), "Sz", n_bending=3)
    assert res.ok
    write_result(res, tmp_path / "run.csv")
    fig, info = build_animation([tmp_path / "run.csv"], fps=10.0)
    c = res.columns()
    L = ARM.length
    for k_frame in (0, len(info["times"]) - 1):
        t = float(info["times"][k_frame])
        i = int(np.argmin(np.abs(res.t - t)))
        assert abs(res.t[i] - t) < 1e-9
        info["update"](k_frame)
        xy = np.column_stack(info["lines"][0].get_data())
        segs = np.split(xy, np.flatnonzero(np.isnan(xy[:, 0])))
        segs = [s[~np.isnan(s[:, 0])] for s in segs if np.any(~np.isnan(s[:, 0]))]
        assert len(segs) == 2  # one line per array, each from the hub centre
        for k, (sfx, alpha) in enumerate((("", 0.0), ("_2", math.pi))):
            th = c["theta"][i] + alpha
            u, v = c["tip_u" + sfx][i], c["tip_v" + sfx][i]
            tip = np.array([c["xc"][i] + math.cos(th) * (L + u) - math.sin(th) * v,
                            c["yc"][i] + math.sin(th) * (L + u) + math.cos(th) * v])
            assert np.max(np.abs(segs[k][-1] - tip)) < 1e-9, (segs[k][-1], tip)
            assert np.max(np.abs(segs[k][0] - [c["xc"][i], c["yc"][i]])) < 1e-12
    assert np.max(np.abs(c["tip_v"])) > 1e-5  # the arrays bend: the test sees the deformation


@pytest.mark.slow
def test_a_star_tracker_and_a_wheel_on_an_array_match_the_member_description():
    """Sensor and actuator at a station of an appendage (the tangent angle and a point moment at x = 6 m of
    array a): the hub run equals the member description with both at x = +6 m, the tips within 0.1 % of
    the peak, the commands within 0.5 % (a tracker away from the wheel's station feeds the two
    descriptions' different truncation of the high modes back: measured 4.6e-4 and 1.2e-3)."""
    hs, sc = _loaded_pair(None, station=6.0)
    h = simulate(hs, effects=EFF_HUB, n_bending=N_ARM, rtol=1e-8, atol=1e-11)
    f = flexbeam.simulate(sc, effects=EFF_FREE, n_bending=N_FREE, rtol=1e-8, atol=1e-11)
    assert h.ok and f.ok, (h.message, f.message)
    tips = _tips_inertial(h)
    defl = np.max(np.abs(h.tips[:, :, 1]))
    err = max(np.max(np.abs(tips[:, 0] - f.points["r"])), np.max(np.abs(tips[:, 1] - f.points["l"])))
    assert err < 1e-3 * defl, (err, defl)
    uh, uf = h.columns()["u_point_moment@6"], f.columns()["u_point_moment@6"]
    assert np.max(np.abs(uh)) > 1.0
    assert np.max(np.abs(uh - uf)) < 5e-3 * np.max(np.abs(uh))
    # the tracker sees the section's rotation, not the bus angle: the measured angles differ from θ_hub
    meas = h.control.signals["array"]["measured"]
    assert np.max(np.abs(meas - np.interp(h.control.t, h.t, h.nu[:, 2]))) > 1e-5


def test_the_hub_tangent_sensor_is_the_section_rotation():
    """The tangent sensor at (appendage, x) of a hub scene reads the section's inertial angle minus the
    mount angle: the slope of the run's own point positions (finite differences) at a bent state."""
    from flexbeam.runtime.control import ClosedLoop
    from flexbeam.scenes import AttitudeController
    from flexbeam.scenes.profiles import Constant

    hs, _ = _loaded_pair(None, t_end=0.5)
    res = simulate(hs, effects=EFF_HUB, n_bending=4, controller=False)
    m = res.model
    ct = AttitudeController(Constant(0.0), kp=1.0, kd=1.0, sample_rate=10.0, sensor="tangent", sensor_x=6.0,
                            sensor_appendage="b")
    loop = ClosedLoop.build(hs, m, [ct], None, 0.5, (m.n, 3))
    i = len(res.t) - 1
    y = np.concatenate([res.nu[i], res.nud[i]])
    meas = loop.measure(res.t[i], y)
    d = 1e-4
    pa, pb = (m.point_positions(res.nu[i], m.points([(1, 6.0 + s)]))[0] for s in (d, -d))
    ang = math.atan2(pa[1] - pb[1], pa[0] - pb[0]) - math.pi  # appendage b is mounted at π
    ang = (ang + math.pi) % (2 * math.pi) - math.pi
    assert abs(meas.tangent((1, 6.0)) - ang) < 1e-7 * max(abs(ang), 1e-3), (meas.tangent((1, 6.0)), ang)
    assert abs(meas.tangent((1, 6.0)) - meas.theta) > 1e-6  # the boom is bent there


# -- the load-adapted basis on a member ----------------------------------------------------------
def _wheel_truss(t_end=4.0):

    mem = Member(20.0, (Section(0.0, 8.0, 1.5, 2.8e7, 2.0e4), Section(8.0, 20.0, 0.9, 2.8e7, 1.2e4)),
                 (LumpedBody(10.0, 50.0, 20.0), LumpedBody(20.0, 3.0, 0.5)))
    return Scene(name="wheel_truss", description="", beam=WHOLE, t_end=t_end, dt_out=0.05,
                 point_moments=(PointMoment(4.0, CosineTorque(10.0, 4.0)),), member=mem)


def test_the_load_adapted_basis_on_a_member_resolves_the_wheel():
    """A stepped truss with a central bus and a tip mass, driven by a wheel at x = 4 m: with four
    shapes, the member's load-adapted basis (three modes + the wheel's static-correction shape, from its
    own finite-element model) is within 1e-5 of the peak displacement of the converged answer (16
    modes) at the three points, more than ten times closer than its four plain modes (measured: 2.1e-6
    against 8.5e-5)."""
    sc = _wheel_truss()
    eff = flexbeam.PRESETS["Sz"]
    ref = flexbeam.simulate(sc, eff, n_bending=16, rtol=1e-10)
    plain = flexbeam.simulate(sc, eff, n_bending=4, rtol=1e-10)
    la = flexbeam.simulate(sc, eff, n_bending=4, rtol=1e-10, basis="load-adapted")
    assert la.model.basis.station_positions == (4.0,)
    peak = max(np.max(np.abs(ref.points[k] - ref.points[k][0])) for k in "lmr")
    e_plain = max(np.max(np.abs(plain.points[k] - ref.points[k])) for k in "lmr")
    e_la = max(np.max(np.abs(la.points[k] - ref.points[k])) for k in "lmr")
    assert e_la < 1e-5 * peak and e_la < 0.1 * e_plain, (e_la, e_plain, peak)
    # the shapes are M-orthonormal with a diagonal stiffness (the Ritz solve)
    I = la.model.integrals
    np.testing.assert_allclose(I.Mphiphi + I.Jphiphi, np.eye(4), atol=1e-9)  # the FE mass: bodies' J included
    assert np.max(np.abs(I.Kphi - np.diag(np.diag(I.Kphi)))) < 1e-8 * np.max(np.abs(I.Kphi))


@requires_cc
def test_load_adapted_member_runs_the_same_on_c_and_animates_from_its_own_basis(tmp_path):
    from flexbeam.io import write_result
    from flexbeam.reports.animate import load_run

    sc = _wheel_truss(t_end=2.0)
    a = flexbeam.simulate(sc, "F", n_axial=1, n_bending=4, basis="load-adapted", backend="numpy", rtol=1e-10)
    b = flexbeam.simulate(sc, "F", n_axial=1, n_bending=4, basis="load-adapted", backend="c", rtol=1e-10)
    assert a.ok and b.ok and b.backend == "c"
    assert max(np.max(np.abs(a.points[k] - b.points[k])) for k in "lmr") < 1e-7
    write_result(a, tmp_path / "run.csv")
    shape = load_run(tmp_path / "run.csv", n_points=3)
    assert shape.model.basis == a.model.basis
    for i in (0, len(a.t) // 2, len(a.t) - 1):
        xy = shape.shape(a.t[i])
        np.testing.assert_allclose(xy[0], a.points["l"][i], atol=1e-9)
        np.testing.assert_allclose(xy[-1], a.points["r"][i], atol=1e-9)


def _wheel_bus(t_end=4.0):
    """A free bus with two arrays, a wheel at x = 6 m from the root of array a."""
    return HubScene("wheel_bus", "", Hub(0.0, M_BUS, J_BUS), (Appendage(ARM, 0.0, "a"), Appendage(ARM, math.pi, "b")),
                    t_end=t_end, dt_out=0.05,
                    point_moments=(PointMoment(6.0, CosineTorque(2.0, 4.0), "wheel", member=0),))


def test_the_load_adapted_basis_on_a_hub_appendage_resolves_the_wheel():
    """A wheel at 6 m on one array of a free bus: with four shapes per array, the load-adapted basis
    (three clamped modes + the wheel's static-correction shape on the clamped member's own finite-element
    model) is within 2e-4 of the peak tip deflection of the converged answer (16 clamped modes per
    array), more than ten times closer than the four plain clamped modes (measured: 3.0e-5 against
    2.2e-3; 12 plain modes are 1.5e-4 off). Only the array that
    carries the wheel gets a station shape; the shapes are M-orthonormal with a diagonal stiffness."""
    from flexbeam.runtime.hub import hub_basis_stations

    sc = _wheel_bus()
    assert hub_basis_stations(sc) == ((6.0,), ())
    eff = flexbeam.PRESETS["Sz"]
    ref = simulate(sc, eff, n_bending=16, rtol=1e-10)
    plain = simulate(sc, eff, n_bending=4, rtol=1e-10)
    la = simulate(sc, eff, n_bending=4, rtol=1e-10, basis="load-adapted")
    assert ref.ok and plain.ok and la.ok
    assert la.model.stations == ((6.0,), ()) and la.model.basis_name == "load-adapted"
    assert la.model.member_modes[1] is None  # array b keeps the analytic clamped modes
    peak = np.max(np.abs(ref.tips))
    e_plain = np.max(np.abs(plain.tips - ref.tips))
    e_la = np.max(np.abs(la.tips - ref.tips))
    assert peak > 1e-3 and e_la < 2e-4 * peak and e_la < 0.1 * e_plain, (e_la, e_plain, peak)
    I = la.model.integrals[0]
    np.testing.assert_allclose(I.Mphiphi + I.Jphiphi, np.eye(4), atol=1e-9)
    assert np.max(np.abs(I.Kphi - np.diag(np.diag(I.Kphi)))) < 1e-8 * np.max(np.abs(I.Kphi))


@requires_cc
def test_load_adapted_hub_runs_the_same_on_c_and_animates_from_its_own_basis(tmp_path):
    """The hub scene file with a moment on array b, `flexbeam simulate --basis load-adapted`: the C kernels
    give the NumPy run, the meta file records the stations, and `flexbeam animate` draws the tips
    where the run put them (rebuilt on the run's own basis, not the plain clamped modes)."""
    import json

    from flexbeam.cli import main
    from flexbeam.io import meta_path_for
    from flexbeam.reports.animate import build_animation

    p = tmp_path / "bus.toml"
    p.write_text(HUB_LOADS)
    sc = load_scene(p)
    a = simulate(sc, "Sz", n_bending=3, basis="load-adapted", backend="numpy", rtol=1e-10)
    b = simulate(sc, "Sz", n_bending=3, basis="load-adapted", backend="c", rtol=1e-10)
    assert a.ok and b.ok and b.backend == "c" and a.model.stations == ((), (5.0,))
    assert np.max(np.abs(a.tips - b.tips)) < 1e-9
    out = tmp_path / "run.csv"
    assert main(["simulate", str(p), "--model", "Sz", "--n-bending", "3", "--basis", "load-adapted",
                 "--rtol", "1e-10", "--out", str(out)]) == 0
    meta = json.loads(meta_path_for(out).read_text())
    assert meta["stations"] == [[], [5.0]] and "load-adapted" in meta["basis"]
    fig, info = build_animation([out], fps=10.0)
    c = a.columns()
    i = len(a.t) - 1
    assert abs(float(info["times"][-1]) - a.t[i]) < 1e-9
    info["update"](len(info["times"]) - 1)
    xy = np.column_stack(info["lines"][0].get_data())
    segs = [s[~np.isnan(s[:, 0])] for s in np.split(xy, np.flatnonzero(np.isnan(xy[:, 0])))
            if np.any(~np.isnan(s[:, 0]))]
    th = c["theta"][i] + math.pi
    u, v = c["tip_u_2"][i], c["tip_v_2"][i]
    tip = np.array([c["xc"][i] + math.cos(th) * (ARM.length + u) - math.sin(th) * v,
                    c["yc"][i] + math.sin(th) * (ARM.length + u) + math.cos(th) * v])
    assert np.max(np.abs(segs[1][-1] - tip)) < 1e-9, (segs[1][-1], tip)
    # the plain clamped modes put that tip elsewhere: the drawing sees the basis
    plain = simulate(sc, "Sz", n_bending=3, backend="numpy", rtol=1e-10)
    assert np.max(np.abs(plain.tips[:, 1] - a.tips[:, 1])) > 1e-3 * np.max(np.abs(a.tips[:, 1]))


def test_load_adapted_hub_refusals_say_why():
    sc = HubScene("bus", "", Hub(0.0, M_BUS, J_BUS), (Appendage(ARM, 0.0, "a"),), t_end=1.0, dt_out=0.1,
                  point_moments=(PointMoment(0.0, CosineTorque(1.0, 1.0), "root", member=0),))
    with pytest.raises(flexbeam.errors.OptionError, match="no point_moment"):
        simulate(sc, "Sz", n_bending=3, basis="load-adapted")
    with pytest.raises(flexbeam.errors.OptionError, match="unknown basis"):
        simulate(sc, "Sz", n_bending=3, basis="modal")
    with pytest.raises(flexbeam.errors.OptionError, match="clamped root has no shape"):
        load_hub_model(sc, "Sz", n_bending=3, basis=((0.0,),))
