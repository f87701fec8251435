"""The load-adapted basis in models, runs and the closed loop (issue 11 §1 and the §3 leftover).

The shapes themselves are tested in tests/test_modes.py (static response, orthonormality, the
closed-form static tip deflection).  Here: the API/CLI/meta path, the issue's 1 % target on the
point-moment scene (against the converged F answer and the Exudyn ANCF value of
docs/data/load_adapted.json, an independent geometrically exact model), the doc section rendered
from that data, the advisor's refusal, and the point-moment controller actuator.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import flexbeam
from flexbeam.reports import load_adapted as la
from flexbeam.errors import OptionError, SceneError
from flexbeam.runtime.model import load_model
from flexbeam.structure.modes import Basis
from flexbeam.scenes import AttitudeController, PointMoment, builtin_scene
from flexbeam.runtime.simulate import scene_basis, simulate

from conftest import c_param, numba_param

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data" / "load_adapted.json"


def _data():
    return json.loads(DATA.read_text())


# ------------------------------------------------------------------------------------ API, CLI
def test_model_and_simulate_take_the_basis():
    sc = la.moment_scene(6.0, t_end=1.0)
    assert scene_basis(sc, "load-adapted") == Basis.load_adapted([0.0])
    assert scene_basis(sc, None) == Basis() == scene_basis(sc, "free-free")
    m = load_model("F", n_axial=2, n_bending=4, beam=la.BEAM, basis=Basis.load_adapted([0.0]))
    assert m.basis.stations == (("moment", 0.0),) and m.integrals.basis == m.basis
    assert m.points([0.0]).basis == m.basis
    assert "basis: free-free + load-adapted shapes for moment stations at x = 0 m" in m.describe()
    # the first three Ritz frequencies are free-free ones, the fourth is the station shape's
    np.testing.assert_allclose(m.frequencies["bending"][:3], flexbeam.structure.modes.bending_frequencies(la.BEAM, 3),
                               rtol=1e-10)
    r = simulate(sc, "F", n_axial=2, n_bending=4, basis="load-adapted", backend="numpy")
    assert r.ok and r.model.basis == m.basis
    meta = r.meta()
    assert meta["basis"]["stations"] == [["moment", 0.0]] and "load-adapted" in meta["basis"]["description"]
    assert simulate(sc, "Un", n_bending=2, backend="numpy").meta()["basis"]["family"] == "free-free"


def test_basis_errors_are_clear():
    sc = la.moment_scene(6.0, t_end=1.0)
    with pytest.raises(OptionError, match="unknown basis 'adapted'"):
        simulate(sc, "F", basis="adapted")
    with pytest.raises(OptionError, match="no point_moment load and no point_moment actuator"):
        simulate(builtin_scene("freespin", t_end=1.0), "F", basis="load-adapted")
    with pytest.raises(OptionError, match="1 station shape.*n_bending = 0"):
        simulate(sc, "Un", n_bending=0, basis="load-adapted")
    with pytest.raises(OptionError, match="another basis"):
        simulate(sc, load_model("F", n_axial=2, n_bending=4, beam=la.BEAM), basis="load-adapted")
    with pytest.raises(OptionError, match="clamped"):
        load_model("F", n_bending=2, basis=Basis("clamped-free"))
    with pytest.raises(OptionError, match="basis must be"):
        load_model("F", n_bending=2, basis="load-adapted")
    with pytest.raises(flexbeam.ParameterError, match="not on the beam"):
        load_model("F", n_bending=2, beam=la.BEAM, basis=Basis.load_adapted([7.0]))


def test_advisor_refuses_a_non_default_basis():
    from flexbeam.tools.advisor import advise

    with pytest.raises(OptionError, match="assumes the plain free-free modal basis"):
        advise(builtin_scene("freespin", t_end=1.0), basis=Basis.load_adapted([0.0]))
    with pytest.raises(OptionError, match="assumes the plain free-free modal basis"):
        advise(builtin_scene("freespin", t_end=1.0), basis="load-adapted")


def test_cli_basis_option(tmp_path):
    from flexbeam.cli import main

    scene = tmp_path / "wheel.toml"
    scene.write_text(la.moment_scene(6.0, t_end=0.5).to_toml())
    out = tmp_path / "w.csv"
    assert main(["simulate", str(scene), "--model", "F", "--n-bending", "3", "--basis", "load-adapted",
                 "--backend", "numpy", "--out", str(out), "-q", "--no-progress"]) == 0
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    assert meta["basis"]["stations"] == [["moment", 0.0]]
    assert main(["simulate", str(scene), "--model", "F", "--basis", "modal", "--out", str(out)]) != 0
    assert main(["simulate", str(scene), "--model", "auto", "--basis", "load-adapted", "--out", str(out),
                 "-q", "--no-progress"]) != 0


# ------------------------------------------------------------------------------------ §1 target
@pytest.mark.parametrize("spin_rate", [6.0, 80.0])
def test_issue_target_against_a_converged_reference_run_here(spin_rate):
    """The same with the converged F reference (20 load-adapted shapes) recomputed here (~10 s)."""
    ref = la.modal_min(spin_rate, la.N_REF, "load-adapted")["v_min"]
    case = next(c for c in _data()["cases"] if c["spin_rate"] == spin_rate)
    ancf = case["ancf"]["extrapolated"]
    assert abs(ancf / ref - 1) < 0.01  # the two converged answers agree
    assert ref == pytest.approx(case["reference_F"], rel=1e-5)  # the data reproduces (integrator tolerance)
    v8 = la.modal_min(spin_rate, 8, "load-adapted")["v_min"]
    assert abs(v8 / ref - 1) < 0.01 and abs(v8 / ancf - 1) < 0.01
    plain8 = la.modal_min(spin_rate, 8, "free-free")["v_min"]
    assert abs(plain8 / ref - 1) > 0.05  # what the basis fixes (so the test can fail)


@pytest.mark.slow
def test_ancf_reference_recomputed():
    """The ANCF half of the converged answer, recomputed here rather than read from the data: the
    Exudyn beam (8 elements) under the force pair at the two widths, extrapolated to d -> 0 as
    `measure` does, is within 1 % of F with 20 load-adapted shapes recomputed here (6 rad/s)."""
    pytest.importorskip("exudyn")
    spin_rate = 6.0
    ref = la.modal_min(spin_rate, la.N_REF, "load-adapted")["v_min"]
    (d1, v1), (d2, v2) = [(d, la.ancf_min(spin_rate, la.ANCF_ELEMENTS[0], d)["v_min"])
                          for d in la.ANCF_WIDTHS]
    extrap = v2 + (v2 - v1) * d2 / (d1 - d2)
    assert abs(extrap / ref - 1) < 0.01
    assert abs(v2 - v1) < 0.05 * abs(v2)  # the extrapolation is a small correction


def test_data_shows_convergence_and_the_doc_matches_it():
    data = _data()
    for case in data["cases"]:
        ref = case["reference_F"]
        la_err = {int(n): abs(v["v_min"] / ref - 1) for n, v in case["load_adapted"].items()}
        pl_err = {int(n): abs(v["v_min"] / ref - 1) for n, v in case["plain"].items()}
        assert all(e < 0.01 for n, e in la_err.items() if 4 <= n <= 8)
        assert all(e > 0.05 for n, e in pl_err.items() if n <= 12)
        ns = sorted(pl_err)
        assert all(pl_err[a] > pl_err[b] for a, b in zip(ns, ns[1:]))  # plain modes: slow, monotone
        # the ANCF reference: mesh-converged, and the pair-width extrapolation is a small correction
        an = case["ancf"]
        assert abs(an["mesh_change"]) < 1e-3 * abs(an["extrapolated"])
        assert abs(an["extrapolated"] / ref - 1) < 0.01
    doc = (ROOT / "docs" / "control.md").read_text()
    assert la.doc_section(doc) == la.render_markdown(data)


# ------------------------------------------------------------------------------------ §3 actuator
def _slew_with(actuator, x=None, **kw):
    sc = builtin_scene("slew", **kw)
    ct = dataclasses.replace(sc.controllers[0], actuator=actuator, actuator_x=x)
    return dataclasses.replace(sc, controllers=(ct,))


@pytest.mark.parametrize("backend", ["numpy", numba_param("numba"), c_param("c")])
def test_point_moment_actuator_rigid_part_is_the_torque_actuator(backend):
    """On Un (rigid attitude decoupled from the bending) a wheel at x = 50 m moves θ exactly like
    the generalized torque: the moment's virtual work u·δ(θ + φ'(x)η) has the torque's θ part."""
    kw = dict(bandwidth=0.3, u_max=4000.0, t_end=70.0)
    a = simulate(_slew_with("point_moment", 50.0, **kw), "Un", n_bending=4, backend=backend, method="DOP853")
    b = simulate(_slew_with("torque", **kw), "Un", n_bending=4, backend=backend, method="DOP853")
    assert a.ok and b.ok
    assert np.abs(a.nu[:, 2] - b.nu[:, 2]).max() < 1e-8
    cols = a.columns()
    assert np.abs(cols["u_point_moment@50"] - b.columns()["u_torque"]).max() < 1e-6 * 4000.0
    # ... but it bends the beam (the torque does not): η follows φ'(50 m)·u
    assert np.abs(a.nu[:, 3:]).max() > 1e-3 and np.abs(b.nu[:, 3:]).max() < 1e-12
    assert "point_moment actuator at x = 50 m" in a.meta()["controllers"][0]


@pytest.mark.parametrize("backend", [numba_param("numba"), c_param("c")])
def test_point_moment_actuator_backends_agree_with_the_load_adapted_basis(backend):
    sc = _slew_with("point_moment", 0.0, bandwidth=0.5, t_end=20.0)
    assert scene_basis(sc, "load-adapted") == Basis.load_adapted([0.0])
    a = simulate(sc, "F", n_axial=2, n_bending=4, basis="load-adapted", backend=backend)
    b = simulate(sc, "F", n_axial=2, n_bending=4, basis="load-adapted", backend="numpy")
    assert a.ok and b.ok and a.backend == backend and b.backend == "numpy"
    assert np.abs(a.nu - b.nu).max() < 1e-6 * np.abs(a.nu).max()
    # the same wheel as an open-loop point moment with the recorded command gives the same run
    from flexbeam.scenes.profiles import Pulse, Sum

    cmd = a.control.commands["point_moment@0"]
    tk = list(a.control.t) + [sc.t_end]
    held = Sum(tuple(Pulse(float(u), float(t0), float(t1)) for u, t0, t1 in zip(cmd, tk[:-1], tk[1:]) if u))
    open_sc = dataclasses.replace(sc, controllers=(), point_moments=(PointMoment(0.0, held),))
    c = simulate(open_sc, a.model, backend="numpy")
    assert np.abs(c.nu[:, 2] - b.nu[:, 2]).max() < 1e-4 * abs(b.nu[-1, 2])


def test_point_moment_actuator_errors():
    sc = builtin_scene("freespin", fac=0.0, t_end=1.0)
    with pytest.raises(SceneError, match="actuator_x is missing"):
        AttitudeController(sc.reference if hasattr(sc, "reference") else flexbeam.scenes.profiles.Constant(0.0),
                           kp=1.0, kd=1.0, sample_rate=1.0, actuator="point_moment")
    with pytest.raises(SceneError, match="actuator_x"):
        dataclasses.replace(sc, controllers=(AttitudeController(flexbeam.scenes.profiles.Constant(0.0), kp=1.0, kd=1.0,
                                                                sample_rate=1.0, actuator="point_moment",
                                                                actuator_x=150.0),))
    with pytest.raises(OptionError, match="off the beam"):
        simulate(sc, "Sz", controller=lambda t, m: {("point_moment", 150.0): 0.0}, sample_rate=2.0)
    with pytest.raises(OptionError, match="needs its station"):
        simulate(sc, "Sz", controller=lambda t, m: {("point_moment",): 0.0}, sample_rate=2.0)
    r = simulate(sc, "Sz", controller=lambda t, m: {("point_moment", 0): 1.0, "torque": 0.0},
                 sample_rate=2.0, backend="numpy")
    assert r.ok and set(r.control.commands) == {"torque", "point_moment@0"}
    assert r.angular_momentum[-1] == pytest.approx(1.0, rel=1e-6)  # 1 N m for 1 s
    assert math.isfinite(r.nu[-1, 3])
