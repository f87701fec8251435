"""Point moments (issue 11 §1): the scene format, both backends, and physics checks.

The generalized forces themselves are tested in tests/test_generated.py (hand-written terms for
all 64 effect sets, limit of a force couple); here: the TOML layer, the runtime on the NumPy and
the compiled backend, the rigid-body balance and the force-couple equivalence in a full run.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexbeam.errors import SceneError
from flexbeam.runtime.model import load_model
from flexbeam.structure.modes import Beam
from flexbeam.scenes.profiles import CosineTorque
from flexbeam.scenes import PointForce, PointMoment, Scene, load_scene
from flexbeam.runtime.simulate import simulate

from conftest import COMPILED, HAVE_CC

# the scene: free-free beam, M(t) = 100 (6/15)(1 - cos 2 pi t/15) N m at the midpoint
BEAM = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
M = CosineTorque(100 * 6 / 15, 15.0)

TOML = """
name = "wheel"
t_end = 15.0
dt_out = 0.05
[beam]
length = 10.0
mass = 12.0
area = 4e-4
inertia = 2e-7
youngs_modulus = 7e10
[[load]]
type = "point_moment"
x = "middle"
moment = {kind = "cosine_torque", amplitude = 40.0, T_e = 15.0}
label = "wheel"
"""


def _write(tmp_path, text):
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


def moment_scene():
    return Scene(name="pm", description="", beam=BEAM, t_end=15.0, dt_out=0.05,
                 point_moments=(PointMoment(0.0, M, "wheel"),))


def pair_scene(d):
    return Scene(name="pair", description="", beam=BEAM, t_end=15.0, dt_out=0.05, point_forces=(
        PointForce(-d, "body", fy=M.scaled(-1 / (2 * d))), PointForce(d, "body", fy=M.scaled(1 / (2 * d)))))


def tip_deflection(result, model):
    """v = -sin(phi_m)(x_r - x_m) + cos(phi_m)(y_r - y_m), phi_m the tangent angle at the midpoint."""
    c = result.columns()
    dphi = model.points([0.0]).dphi[0]
    eta = np.stack([c[f"eta{k + 1}"] for k in range(model.n_bending)], axis=1)
    ph = c["theta"] + eta @ dphi
    return -np.sin(ph) * (c["xr"] - c["xm"]) + np.cos(ph) * (c["yr"] - c["ym"])


def test_toml_point_moment_reads_and_round_trips(tmp_path):
    sc = load_scene(str(_write(tmp_path, TOML)))
    (pm,) = sc.point_moments
    assert pm.x == 0.0 and pm.label == "wheel"
    assert pm.moment(7.5) == pytest.approx(40.0 * 2.0)
    assert "point moment at x = 0 m (wheel)" in sc.describe()
    again = load_scene(str(_write(tmp_path, sc.to_toml())))
    assert again.point_moments == sc.point_moments


def test_toml_point_moment_mistakes_in_one_message(tmp_path):
    bad = TOML.replace('x = "middle"', "x = 7.0").replace("label = \"wheel\"", "label = \"wheel\"\nforce = 3.0")
    bad += '\n[[load]]\ntype = "point_moment"\nx = 1.0\n'
    bad += '\n[[load]]\ntype = "point_moment"\nmoment = 1.0\n'
    with pytest.raises(SceneError) as e:
        load_scene(str(_write(tmp_path, bad)))
    msg = str(e.value)
    assert "load[1].x" in msg and "5" in msg  # off the beam (|x| <= L/2 = 5 m)
    assert "force" in msg                     # unknown key
    assert "load[2]" in msg and "moment" in msg
    assert "load[3]" in msg and "needs x" in msg


def test_scene_refuses_a_station_off_the_beam():
    with pytest.raises(SceneError, match=r"point_moments\[1\]\.x"):
        Scene(name="pm", description="", beam=BEAM, t_end=1.0, point_moments=(PointMoment(6.0, M),))


def test_rigid_body_balance_and_backends_agree():
    """The angular impulse of the moment ends up in the angular momentum (600 N m s: 6 rad/s on
    J_s = 100 kg m^2, 45 rad at 15 s for a rigid beam), and the compiled backend (the moment as
    generalized channels scaled by the generated unit projection) equals the NumPy backend (the
    generated load_projection_moment at every evaluation)."""
    r_np = simulate(moment_scene(), "F", n_axial=2, n_bending=4, backend="numpy")
    c = r_np.columns()
    assert c["angmom"][-1] == pytest.approx(600.0, rel=1e-6)
    assert c["omega"][-1] == pytest.approx(6.0, rel=2e-3)
    assert c["theta"][-1] == pytest.approx(45.0, rel=2e-3)
    if not HAVE_CC:
        pytest.skip("no C compiler found ($CC, cc, gcc or clang): the compiled backend (C) is off")
    r_c = simulate(moment_scene(), "F", n_axial=2, n_bending=4, backend=COMPILED)
    assert r_c.backend == COMPILED
    assert np.max(np.abs(r_c.columns()["yr"] - c["yr"])) < 1e-6 * np.max(np.abs(c["yr"]))


def test_moment_equals_a_close_force_couple_in_a_run():
    """A pair of opposite body forces ±M/(2d) at ±d (load_projection_body) converges to the point
    moment (load_projection_moment, another generated path) as d -> 0, at the rate O(d²) of the
    pair's error: halving d divides the tip-deflection difference by about 4."""
    model = load_model("F", n_axial=2, n_bending=4, beam=BEAM)
    vm = tip_deflection(simulate(moment_scene(), model, backend="numpy"), model)
    errs = []
    for d in (0.1, 0.05):
        vp = tip_deflection(simulate(pair_scene(d), model, backend="numpy"), model)
        errs.append(np.max(np.abs(vm - vp)))
    assert abs(vm.min()) > 1e-3                 # the moment bends the beam
    assert errs[1] < 2e-3 * abs(vm.min())       # the close pair is the moment
    assert 3.0 < errs[0] / errs[1] < 5.0        # ... and it converges to it as d²


def test_the_advisor_takes_point_moments_into_account():
    """The advisor advises point moments (issue 25): against F with PM_REFERENCE_BENDING modes, the moment's
    response in the truncation channel (tests/test_advisor_validation.py checks the advice against runs)."""
    import dataclasses

    from flexbeam.tools import advisor

    adv = advisor.advise(dataclasses.replace(moment_scene(), t_end=3.0), backend="c" if HAVE_CC else "numpy")
    assert any("point moments: advised against F" in r for r in adv.reasons)
    assert 0 < adv.predicted_error < float("inf") and adv.n_bending <= advisor.PM_REFERENCE_BENDING
    assert advisor.LAST_CHANNELS["truncation n_b=1"] > advisor.LAST_CHANNELS["truncation n_b=2"] > 0
