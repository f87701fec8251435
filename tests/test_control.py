"""Closed loop (issue 11 §3): [[controller]] tables, simulate(controller=f), zero-order hold, the slew scene.

Every expectation is computed here independently (the exact ZOH recurrence of the rigid body, the
mode shapes) or compared between runs measured here; no result is hard-coded.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import flexbeam
from flexbeam.errors import OptionError, SceneError
from flexbeam.scenes import AttitudeController, builtin_scene, load_scene
from flexbeam.scenes.profiles import Slew

from conftest import COMPILED, c_param, numba_param, requires_cc


def _rigid_zoh(J, kp, kd, rate, angle, t_slew, t_end, u_max):
    """The closed-loop rigid body J θ̈ = u with the discrete PD and a zero-order hold, solved exactly
    over each sample period (θ̈ constant there): θ_{k+1} = θ_k + ω_k T + u_k T²/(2J)."""
    T = 1.0 / rate
    n = int(round(t_end * rate))
    th, om = np.zeros(n + 1), np.zeros(n + 1)
    u = np.zeros(n + 1)
    for k in range(n + 1):
        t = k * T
        tau = min(max(t / t_slew, 0.0), 1.0)
        r = angle * (tau - math.sin(2 * math.pi * tau) / (2 * math.pi))
        rd = angle * (1 - math.cos(2 * math.pi * tau)) / t_slew if t < t_slew else 0.0
        u[k] = max(-u_max, min(u_max, kp * (r - th[k]) + kd * (rd - om[k])))
        if k < n:
            th[k + 1] = th[k] + om[k] * T + u[k] * T * T / (2 * J)
            om[k + 1] = om[k] + u[k] * T / J
    return np.arange(n + 1) * T, th, om, u


def _residual(r, t0):
    """Vibration amplitude of the right end after t0 per bending mode: max |φ_k(L/2) η̇_k| / ω_k."""
    m = r.model
    w = m.frequencies["bending"]
    phi = m.points([0.5 * m.beam.length]).phi[0]
    late = r.t >= t0
    return np.abs(r.nud[late, 3 + m.n_axial:]).max(axis=0) / w * np.abs(phi)


@pytest.mark.parametrize("backend", ["numpy", numba_param("numba"), c_param("c")])
def test_un_rigid_response_matches_the_discrete_rigid_ode(backend):
    # a tight actuator limit so that the saturation is active during the slew
    u_max = 4000.0
    sc = builtin_scene("slew", bandwidth=0.3, u_max=u_max, t_end=80.0)
    r = flexbeam.simulate(sc, "Un", n_bending=4, backend=backend, method="DOP853")
    assert r.ok, r.message
    ct = sc.controllers[0]
    J = sc.beam.mass * sc.beam.length ** 2 / 12.0
    t, th, om, u = _rigid_zoh(J, ct.kp, ct.kd, ct.sample_rate, math.pi / 2, 60.0, 80.0, u_max)
    assert np.allclose(r.t, t)
    assert np.abs(r.nu[:, 2] - th).max() < 1e-7
    assert np.abs(r.nud[:, 2] - om).max() < 1e-8
    cols = r.columns()
    assert np.abs(cols["u_couple"] - u).max() < 1e-3 * u_max
    assert np.abs(r.control.commands["couple"]).max() <= u_max
    assert (np.abs(u) == u_max).sum() > 10  # the saturation was active
    assert "closed loop" in r.method_reason and r.meta()["control_samples"] == 800


@requires_cc
def test_zoh_command_is_constant_between_samples_on_the_output():
    # 2 Hz control, 0.05 s output: Un's θ̈ = u/J is constant on each sample period, so θ̇ is
    # piecewise linear: its second differences vanish inside a period and not across instants
    sc = builtin_scene("slew", bandwidth=0.5, sample_rate=2.0, t_end=20.0, dt_out=0.05)
    r = flexbeam.simulate(sc, "Un", n_bending=4, backend=COMPILED, method="DOP853")
    assert r.ok
    om = r.nud[:, 2]
    d2 = om[2:] - 2 * om[1:-1] + om[:-2]
    tm = r.t[1:-1]                                  # the middle point of each second difference
    inside = np.abs(tm * 2 - np.round(tm * 2)) > 1e-6
    assert np.abs(d2[inside]).max() < 1e-9 * np.abs(d2[~inside]).max() * 1e3
    assert np.abs(d2[~inside]).max() > 1e3 * np.abs(d2[inside]).max()
    u = r.columns()["u_couple"]
    seg = np.floor(r.t * 2 + 1e-9)
    for k in np.unique(seg)[:-1]:
        assert np.ptp(u[seg == k]) == 0.0
    assert np.allclose(r.control.t, np.arange(40) / 2.0)


@requires_cc
def test_api_controller_callable_and_measurement():
    J = flexbeam.Beam.paper().J_s
    seen = []

    def f(t, m):
        seen.append(m)
        return {"torque": -J * 0.04 * m.theta - J * 0.4 * m.theta_dot + (J * 1e-3 if t < 5 else 0.0)}

    sc = builtin_scene("freespin", fac=0.0, perturbation=0.1, t_end=20.0)
    r = flexbeam.simulate(sc, "Sz", n_bending=4, controller=f, sample_rate=4.0, backend=COMPILED)
    assert r.ok and len(seen) == 80
    # the measurement is the state at the sample instant: tangent = θ + φ'(x)·η
    m = seen[10]
    i = int(np.argmin(np.abs(r.t - m.t)))
    P = r.model.points([50.0])
    assert m.theta == pytest.approx(r.nu[i, 2], abs=1e-12)
    assert m.tangent(50.0) == pytest.approx(r.nu[i, 2] + P.dphi[0] @ r.nu[i, 3:], abs=1e-12)
    assert m.tangent_rate(50.0) == pytest.approx(r.nud[i, 2] + P.dphi[0] @ r.nud[i, 3:], abs=1e-12)
    assert m.deflection("right") == pytest.approx(r.model.points([100.0]).phi[0] @ r.nu[i, 3:], abs=1e-12)
    # the same run on the NumPy backend
    r2 = flexbeam.simulate(sc, "Sz", n_bending=4, controller=f, sample_rate=4.0, backend="numpy")
    assert np.abs(r2.nu - r.nu).max() < 1e-6


@requires_cc
def test_slew_flexible_models_expose_what_the_rigid_tuning_misses():
    # frame sensor: the couple excites the antisymmetric mode 2 (3.46 rad/s); the symmetric modes 1, 3
    # stay at rest by symmetry. A higher bandwidth leaves more residual vibration on F.
    res = {}
    for wc in (0.1, 1.5):
        r = flexbeam.simulate(builtin_scene("slew", bandwidth=wc), "F", n_axial=2, n_bending=4, backend=COMPILED)
        assert r.ok
        res[wc] = _residual(r, 80.0)
    assert res[1.5][0] < 1e-9 and res[1.5][2] < 1e-9          # symmetric modes not excited
    assert res[1.5][1] > 2.0 * res[0.1][1]                    # high bandwidth: more residual vibration
    # Un and Sz show the same mode-2 vibration (the slew is slow: the coupling effects are small); F's
    # axial dofs and stiffening change it by about 10 % (the numbers: docs/data/control_linearization.json, "slew")
    other = {model: _residual(flexbeam.simulate(builtin_scene("slew", bandwidth=1.5), model, n_bending=4,
                                                 backend=COMPILED, method="DOP853"), 80.0)[1]
             for model in ("Un", "Sz")}
    assert other["Un"] == pytest.approx(other["Sz"], rel=0.02)
    assert 0.8 < res[1.5][1] / other["Sz"] < 1.25


@requires_cc
@pytest.mark.parametrize("model", ["Sz", "F"])
def test_slew_spillover_with_a_tangent_sensor_away_from_the_actuator_and_the_notch(model):
    kw = dict(n_axial=2) if model == "F" else {}
    base = flexbeam.simulate(builtin_scene("slew", bandwidth=0.5), model, n_bending=4, backend=COMPILED, **kw)
    spill = flexbeam.simulate(builtin_scene("slew", bandwidth=0.5, tangent_sensor=1, sensor_x=0.0), model,
                              n_bending=4, backend=COMPILED, **kw)
    w2 = base.model.frequencies["bending"][1]
    notch = flexbeam.simulate(builtin_scene("slew", bandwidth=0.5, tangent_sensor=1, sensor_x=0.0, notch=w2),
                              model, n_bending=4, backend=COMPILED, **kw)
    a0, a1, a2 = (_residual(r, 80.0)[1] for r in (base, spill, notch))
    assert a1 > 1e3 * a0        # the middle star tracker feeds mode 2 back with the wrong sign: unstable
    assert a2 < 5.0 * a0        # the notch at omega_2 removes it from the loop
    assert abs(notch.nu[-1, 2] - math.pi / 2) < 1e-3
    # the linearised sampled loop predicts it: a discrete pole outside the unit circle without the notch
    import scipy.linalg as sl

    lin = flexbeam.linearize("Sz", 0.0, n_bending=4, inputs=[("force_y", "left"), ("force_y", "right")],
                             outputs=["theta"])
    A, B = lin.A, lin.B
    L = 200.0
    bc = (B[:, 1] - B[:, 0]) / L
    nx = A.shape[0]
    C = np.zeros((2, nx))
    C[0, 0] = 1.0
    C[1, 5] = 1.0
    C[0, 1:5] = C[1, 6:10] = lin.model.points([0.0]).dphi[0]
    ct = spill.scene.controllers[0]
    T = 1.0 / ct.sample_rate
    E = sl.expm(np.block([[A * T, bc[:, None] * T], [np.zeros((1, nx + 1))]]))
    Ad, Bd = E[:nx, :nx], E[:nx, nx]
    z = np.linalg.eigvals(Ad - np.outer(Bd, np.array([ct.kp, ct.kd]) @ C))
    assert np.abs(z).max() > 1.01


@pytest.mark.parametrize("backend", [numba_param("numba"), c_param("c")])
def test_numpy_and_compiled_closed_loop_agree(backend):
    sc = builtin_scene("slew", bandwidth=0.5, tangent_sensor=1, sensor_x=50.0, t_end=30.0)
    a = flexbeam.simulate(sc, "Sz", n_bending=4, backend=backend)
    b = flexbeam.simulate(sc, "Sz", n_bending=4, backend="numpy")
    assert a.backend == backend and b.backend == "numpy"
    # (the quarter-span tracker destabilises mode 4: the states grow, so compare relative to them)
    assert np.abs(a.nu - b.nu).max() < 1e-5 * np.abs(a.nu).max()


def test_pid_difference_and_quasistatic_axial():
    # a PID with the backward-difference derivative on F with quasi-static axial dofs (no saturation)
    ct = AttitudeController(Slew(0.5, 0.0, 20.0), kp=8e4, kd=8e5, ki=2e3, type="pid", sample_rate=5.0,
                            actuator="torque", derivative="difference", label="pid")
    sc = builtin_scene("freespin", fac=0.0, perturbation=0.0, t_end=40.0, dt_out=0.2)
    r = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, controller=ct, axial="quasistatic", backend="numpy")
    assert r.ok, r.message
    sig = r.control.signals["pid"]
    assert np.allclose(sig["t"], r.t[:-1])
    # the measured angle is the run's frame angle at the instants; the command is the PID law of the errors
    assert np.abs(sig["measured"] - r.nu[:-1, 2]).max() < 1e-12
    ref = np.array([Slew(0.5, 0.0, 20.0)(t) for t in sig["t"]])
    e = ref - r.nu[:-1, 2]
    d = np.concatenate([[0.0], np.diff(e) * 5.0])
    u = 8e4 * e + 8e5 * d + 2e3 * np.cumsum(e) / 5.0
    assert np.abs(sig["command"] - u).max() < 1e-9 * np.abs(u).max()
    assert np.abs(r.columns()["u_torque"][:-1] - u).max() < 1e-9 * np.abs(u).max()
    assert abs(r.nu[-1, 2] - 0.5) < 2e-2
    assert np.abs(r.nu[:, 3:5]).max() > 0.0   # the quasi-static stretch is reconstructed


def test_controller_must_keep_its_actuators():
    sc = builtin_scene("freespin", fac=0.0, t_end=2.0)
    with pytest.raises(OptionError, match="return the same actuators"):
        flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"torque": 1.0} if t < 1 else {"couple": 1.0},
                          sample_rate=2.0, backend="numpy")


# -- scene format and bad input ----------------------------------------------------------------
TOML = textwrap.dedent('''
    t_end = 10.0
    [[controller]]
    type = "pd"
    reference = {kind = "slew", value = 0.1, t0 = 0.0, t1 = 5.0}
    kp = 1.0e4
    kd = 1.0e5
    sample_rate = 10.0
    actuator = "couple"
    sensor = "tangent"
    sensor_x = "right"
    u_max = 500.0
    notch = {frequency = 3.46, damping = 0.4}
''')


def test_toml_controller_round_trip(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(TOML)
    sc = load_scene(str(p))
    (ct,) = sc.controllers
    assert ct.sensor_x == 100.0 and ct.notch == (3.46, 0.4) and ct.u_max == 500.0
    q = tmp_path / "d.toml"
    q.write_text(sc.to_toml())
    assert load_scene(str(q)).controllers == sc.controllers
    assert load_scene(str(p), ["controller[1].kp=2e4"]).controllers[0].kp == 2e4


def test_toml_controller_errors_all_in_one_message(tmp_path):
    bad = TOML.replace('actuator = "couple"', 'actuator = "wheel"').replace('sensor_x = "right"', "sensor_x = 150.0") \
        .replace("sample_rate = 10.0", "sample_rate = -1.0").replace("kp = 1.0e4", "kp = -3.0") \
        .replace("u_max = 500.0", "u_max = 0.0")
    p = tmp_path / "bad.toml"
    p.write_text(bad)
    with pytest.raises(SceneError) as info:
        load_scene(str(p))
    msg = str(info.value)
    for text in ("controller[1].actuator = 'wheel'", "controller[1].sensor_x = 150.0", "not on the beam",
                 "controller[1].sample_rate = -1.0", "controller[1].kp = -3.0", ">= 0",
                 "controller[1].u_max = 0.0", "5 problems"):
        assert text in msg, (text, msg)
    p.write_text(TOML.replace('actuator = "couple"', 'actuator = "point_moment"\nactuator_x = 0.0'))
    assert load_scene(str(p)).controllers[0].actuator_x == 0.0  # the point-moment actuator (issue 11 §3)
    p.write_text(TOML.replace('actuator = "couple"', 'actuator = "point_moment"'))
    with pytest.raises(SceneError, match=r"actuator_x is missing"):
        load_scene(str(p))
    p.write_text(TOML.replace('kp = 1.0e4\n', '').replace("sensor_x", "sensorx"))
    with pytest.raises(SceneError) as info:
        load_scene(str(p))
    assert "controller[1].kp is missing" in str(info.value)
    assert "unknown key controller[1].sensorx" in str(info.value)


def test_api_errors():
    sc = builtin_scene("freespin", fac=0.0, t_end=1.0)
    with pytest.raises(OptionError, match="sample_rate"):
        flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"torque": 0.0})
    with pytest.raises(OptionError, match="sample rate > 0"):
        flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"torque": 0.0}, sample_rate=-2.0)
    with pytest.raises(OptionError, match="unknown actuator 'torq'.*did you mean 'torque'"):
        flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"torq": 0.0}, sample_rate=2.0)
    with pytest.raises(OptionError, match="needs its station"):
        flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"point_moment": 0.0}, sample_rate=2.0)
    with pytest.raises(OptionError, match="off the beam"):
        flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"torque": m.tangent(120.0)}, sample_rate=2.0)
    with pytest.raises(SceneError, match="kd = -1 is not allowed"):
        AttitudeController(Slew(1.0, 0.0, 1.0), kp=1.0, kd=-1, sample_rate=1.0)
    r = flexbeam.simulate(sc, "Sz", controller=lambda t, m: {"torque": math.nan}, sample_rate=2.0)
    assert r.status == "failed" and "non-finite" in r.message
