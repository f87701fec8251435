"""The advisor (flexbeam.advise, `flexbeam advise`, `--model auto`): the advice is checked against
full runs of the reference (F, REFERENCE_AXIAL / REFERENCE_BENDING modes), not against itself.

- the quick cases (default run) and every validation case (slow) of flexbeam.tools.advisor_check: the
  advised run's tracked points are within the tolerance of the reference;
- single error channels against the error they predict, measured on full runs (leaving out the axial
  dofs in a free spin, the foreshortening kinematics in the transport, modal truncation);
- the output-only foreshortening against the first-order kinematics written by hand;
- interfaces (dataclass, JSON, CLI, meta file) and bad input.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import flexbeam
from flexbeam.tools.advisor import REFERENCE_AXIAL, REFERENCE_BENDING, Advice, advise
from flexbeam.tools.advisor_check import CASES, QUICK, run_case, tracked_error
from flexbeam.cli import main
from flexbeam.errors import OptionError
from flexbeam.scenes import builtin_scene

from conftest import requires_cc

BUILD = dict(CASES)


def _ref(scene):
    return flexbeam.simulate(scene, "F", n_axial=REFERENCE_AXIAL, n_bending=REFERENCE_BENDING, axial="dynamic")


# --------------------------------------------------------------------------------------------
# validation against the full answer
# --------------------------------------------------------------------------------------------
#: the quick cases in the default run (the dearest are slow: the full validation is slow anyway)
DEFAULT_QUICK = ("endpulse",)


@pytest.mark.parametrize("label", [q if q in DEFAULT_QUICK else pytest.param(q, marks=pytest.mark.slow) for q in QUICK])
def test_quick_cases_within_tolerance(label):
    row = run_case(label, BUILD[label]())
    assert row["advised_status"] == "success" and row["reference_status"] == "success"
    assert row["actual_error"] <= row["tolerance"], (
        f"{label}: advised {row['advice']} n_a={row['n_axial']} n_b={row['n_bending']} is "
        f"{row['actual_error']:.3g} m from the reference, tolerance {row['tolerance']:.3g} m "
        f"(predicted {row['predicted_error']:.3g} m): the advisor is wrong here")


@pytest.mark.slow
@pytest.mark.parametrize("label", [c for c, _ in CASES if c not in QUICK])
def test_every_validation_case_within_tolerance(label):
    row = run_case(label, BUILD[label]())
    assert row["reference_status"] == "success"
    assert row["actual_error"] <= row["tolerance"], (
        f"{label}: advised {row['advice']} n_a={row['n_axial']} n_b={row['n_bending']} is "
        f"{row['actual_error']:.3g} m from the reference, tolerance {row['tolerance']:.3g} m "
        f"(predicted {row['predicted_error']:.3g} m): the advisor is wrong here")


def test_the_paper_case_1_is_no_longer_advised_sz():
    """The issue's finding: Sz is 0.32 m off on transport, 10 % of the 3.2 m deflection."""
    scene = builtin_scene("transport")
    adv = advise(scene)
    assert adv.effects != flexbeam.PRESETS["Sz"] or adv.output_foreshortening
    assert adv.tolerance == pytest.approx(max(0.01 * adv.peak_deflection, 0.01))
    assert 2.5 < adv.peak_deflection < 4.0  # the paper's metre-level deflection
    ref = _ref(scene)
    run = flexbeam.simulate(scene, **adv.simulate_kwargs())
    assert tracked_error(run, ref) <= adv.tolerance
    sz = flexbeam.simulate(scene, "Sz", n_bending=adv.n_bending)
    assert tracked_error(sz, ref) > adv.tolerance  # and the advisor knows why Sz is not enough
    assert adv.kept["foreshortening (output kinematics)"] > adv.tolerance


# --------------------------------------------------------------------------------------------
# single channels: predicted vs measured
# --------------------------------------------------------------------------------------------
def test_axial_prediction_matches_a_free_spin_without_axial_dofs():
    """Leaving out the axial dofs in a free spin at 0.8 ω_1: the centrifugal stretch raises J and the
    rotation loses phase (0.8 m after 60 s). The prediction must be within a factor 2 of the run."""
    scene = builtin_scene("freespin", fac=0.8)
    adv = advise(scene)
    assert "axial" in adv.effects
    ref = _ref(scene)
    no_ax = flexbeam.simulate(scene, effects=frozenset(flexbeam.EFFECTS) - {"axial"}, n_bending=REFERENCE_BENDING)
    actual = tracked_error(no_ax, ref)
    predicted = adv.kept["axial"]
    assert actual > 0.1
    assert 0.5 * actual <= predicted <= 2.0 * actual, (predicted, actual)


def test_foreshortening_kinematics_prediction_on_transport():
    """Sz with converged modes vs the same run with w_c in its output points: the difference is the
    kinematic shortening alone, which the advisor predicts from the pilot's bending."""
    scene = builtin_scene("transport")
    adv = advise(scene)
    a = flexbeam.simulate(scene, "Sz", n_bending=6)
    b = flexbeam.simulate(scene, "Sz", n_bending=6, output_foreshortening=True)
    actual = tracked_error(a, b)
    predicted = adv.kept["foreshortening (output kinematics)"]
    assert actual > 0.1
    assert 0.7 * actual <= predicted <= 1.5 * actual, (predicted, actual)


@pytest.mark.slow
def test_truncation_prediction_is_conservative_and_tight():
    """F without axial dofs on transport at n_b = 2, 4, 6 against the reference: the predicted
    truncation error is at least the measured one and at most 5 times it."""
    from flexbeam.tools import advisor
    scene = builtin_scene("transport")
    advise(scene)
    ch = dict(advisor.LAST_CHANNELS)
    ref = _ref(scene)
    eff = flexbeam.PRESETS["F"] - {"axial"}  # the reference's effects (F: no relief) less the axial dofs
    for nb in (2, 4, 6):
        run = flexbeam.simulate(scene, effects=eff, n_bending=nb)
        actual = tracked_error(run, ref)
        pred = ch[f"truncation n_b={nb}"]
        assert actual <= pred <= 5.0 * actual, (nb, pred, actual)


def test_supercritical_free_spin_keeps_foreshortening():
    """At 2 ω_1 the zero-order models lose stiffness: the advisor must predict divergence without
    the foreshortening effect and keep it."""
    adv = advise(builtin_scene("freespin", fac=2.0, t_end=10.0))
    assert "foreshortening" in adv.effects
    assert math.isinf(adv.kept["foreshortening (dynamics)"])


# --------------------------------------------------------------------------------------------
# output-only foreshortening vs the first-order kinematics by hand
# --------------------------------------------------------------------------------------------
def test_output_foreshortening_is_the_first_order_kinematics():
    scene = builtin_scene("freespin", fac=0.5, t_end=5.0)
    res = flexbeam.simulate(scene, "Sz", n_bending=3, output_foreshortening=True)
    plain = flexbeam.simulate(scene, "Sz", n_bending=3)
    assert res.output_foreshortening and res.meta()["output_foreshortening"] is True
    np.testing.assert_array_equal(res.nu, plain.nu)  # the dynamics is unchanged
    P = flexbeam.point_eval(scene.beam, [x for _, x in scene.points], 0, 3)
    for i in (0, len(res.t) // 2, len(res.t) - 1):
        nu = res.nu[i]
        th, eta = nu[2], nu[3:]
        A = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        for j, (name, x) in enumerate(scene.points):
            wc = -0.5 * eta @ P.C[j] @ eta
            r = nu[:2] + A @ np.array([x + wc, P.phi[j] @ eta])
            np.testing.assert_allclose(res.points[name][i], r, rtol=0, atol=1e-9)
    # and it changes the output by the amount of w_c
    d = max(np.max(np.abs(res.points[n] - plain.points[n])) for n in res.points)
    assert d > 1e-6


# --------------------------------------------------------------------------------------------
# interfaces
# --------------------------------------------------------------------------------------------
def test_advice_is_a_dataclass_with_what_simulate_needs():
    adv = flexbeam.advise(builtin_scene("endpulse"), tol_rel=0.02, tol_abs=0.005)
    assert isinstance(adv, Advice) and dataclasses.is_dataclass(adv)
    assert adv.tol_rel == 0.02 and adv.tol_abs == 0.005
    assert adv.tolerance == pytest.approx(max(0.02 * adv.peak_deflection, 0.005))
    assert adv.predicted_error <= adv.tolerance
    assert adv.tracked_points == ("l", "m", "r")
    kw = adv.simulate_kwargs()
    assert set(kw) == {"effects", "n_axial", "n_bending", "method", "output_foreshortening", "axial"}
    assert kw["axial"] in ("dynamic", "reduced")  # explicit: simulate()'s default auto may decide otherwise
    d = json.loads(json.dumps(adv.to_dict(), default=str))
    assert d["n_bending"] == adv.n_bending and set(d["effects"]) == set(adv.effects)
    assert any("bending modes" in r for r in adv.reasons)


def test_a_tighter_tolerance_never_gives_a_cheaper_advice():
    scene = builtin_scene("freespin", fac=0.3, t_end=30.0)
    loose = advise(scene, tol_rel=0.05, tol_abs=0.05)
    tight = advise(scene, tol_rel=0.001, tol_abs=0.001)
    assert tight.predicted_cpu >= loose.predicted_cpu
    assert tight.n_bending >= loose.n_bending
    assert tight.predicted_error <= tight.tolerance or tight.effects == frozenset(flexbeam.EFFECTS)


def test_fixed_mode_counts_are_kept():
    adv = advise(builtin_scene("endpulse"), n_bending=6, n_axial=0)
    assert adv.n_bending == 6 and adv.n_axial == 0


@pytest.mark.parametrize("kw, words", [
    (dict(tol_rel=-1.0), "tol_rel"),
    (dict(tol_abs=float("nan")), "tol_abs"),
    (dict(tol_rel=0.0, tol_abs=0.0), "both 0"),
    (dict(n_bending=99), "n_bending"),
    (dict(n_axial=-1), "n_axial"),
    (dict(n_bending=0), "at least 1 bending mode"),
])
def test_bad_input_is_explained(kw, words):
    with pytest.raises(OptionError, match=words):
        advise(builtin_scene("endpulse"), **kw)


def test_cli_advise_json_and_text(capsys):
    assert main(["advise", "endpulse", "--set", "duration=2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["scene"] == "endpulse" and d["predicted_error"] <= d["tolerance"]
    assert main(["advise", "endpulse", "--tol-abs", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "tolerance 0.05 m" in text and "why:" in text and "predicted CPU" in text


def test_cli_simulate_auto_records_the_advice(tmp_path, capsys):
    csv = tmp_path / "auto.csv"
    assert main(["simulate", "endpulse", "--model", "auto", "--tol-abs", "0.02", "--no-progress",
                 "--out", str(csv)]) == 0
    meta = json.loads(csv.with_suffix(".meta.json").read_text())
    adv = meta["advice"]
    assert adv["tol_abs"] == 0.02 and adv["predicted_error"] <= adv["tolerance"]
    assert meta["n_bending"] == adv["n_bending"] and meta["n_axial"] == adv["n_axial"]
    assert sorted(meta["effects"]) == sorted(adv["effects"])
    assert "--model auto" in capsys.readouterr().err


def test_cli_tolerances_need_auto(tmp_path, capsys):
    code = main(["simulate", "endpulse", "--model", "Sz", "--tol-rel", "0.1", "--out", str(tmp_path / "x.csv")])
    assert code != 0 and "--model auto" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# the committed validation report and the README's promise come from the same data
# --------------------------------------------------------------------------------------------
def test_committed_validation_report_is_current_and_all_within():
    from pathlib import Path

    from flexbeam.tools import advisor_check as ac
    root = Path(__file__).resolve().parents[1]
    rows, first = ac.load(root / "docs/data/advisor_validation.json")
    assert [(r["case"], r["reference"]) for r in rows] == [(c, ref) for c, _, ref in ac.VALIDATION], \
        "re-run python -m flexbeam.tools.advisor_check"
    assert all(r["within"] for r in rows)
    assert all(r["actual_error"] <= r["tolerance"] for r in rows)
    doc = (root / "docs/advisor.md").read_text()
    assert ac.table(rows, first) in doc, "docs/advisor.md's table is not the one of the committed data"
    readme = (root / "README.md").read_text()
    assert ac.promise(rows) in readme, "README's advisor paragraph is not the one of the committed data"


def test_point_moments_enter_the_truncation_channel():
    """A moment at the centre excites only the antisymmetric modes, through φ_k'(0)M: the predicted
    truncation error scales with the moment, and an odd mode count buys nothing over the even one below."""
    from flexbeam.tools import advisor
    from flexbeam.tools.advisor_check import wheel_scene

    tr = {}
    for M in (1000.0, 2000.0):
        advise(wheel_scene(0.0, M, t_slew=4.0, t_end=6.0), n_bending=4)
        tr[M] = {k: advisor.LAST_CHANNELS[f"truncation n_b={k}"] for k in (2, 3, 4)}
    assert tr[1000.0][2] > tr[1000.0][4] > 0
    assert tr[2000.0][4] == pytest.approx(2 * tr[1000.0][4], rel=0.05)
    assert tr[1000.0][3] == pytest.approx(tr[1000.0][2], rel=1e-6)  # mode 3 is symmetric: φ_3'(0) = 0


def test_point_moment_scene_is_advised_against_the_finer_reference():
    from flexbeam.tools import advisor
    from flexbeam.tools.advisor_check import wheel_scene

    adv = advise(wheel_scene(100.0, 2000.0, t_slew=4.0, t_end=6.0))
    assert adv.n_bending <= advisor.PM_REFERENCE_BENDING
    assert any(f"against F with {advisor.PM_REFERENCE_BENDING} free-free bending modes" in r for r in adv.reasons)
    with pytest.raises(OptionError, match=f"0 to {advisor.PM_REFERENCE_BENDING}"):
        advise(wheel_scene(100.0, 2000.0, t_slew=4.0, t_end=6.0), n_bending=advisor.PM_REFERENCE_BENDING + 1)


def test_open_loop_equivalent_replays_the_closed_loop():
    """The held commands of a closed loop, as open-loop loads, give the same run (couple and wheel)."""
    from flexbeam.tools.advisor import open_loop_equivalent
    from flexbeam.tools.advisor_check import wheel_slew_scene

    for scene in (builtin_scene("slew", t_end=8.0, t_slew=5.0), wheel_slew_scene(0.0, t_end=8.0, t_slew=5.0)):
        closed = flexbeam.simulate(scene, "Sz", n_bending=4)
        eq = open_loop_equivalent(scene, closed)
        assert not eq.controllers
        opened = flexbeam.simulate(eq, "Sz", n_bending=4)
        assert tracked_error(closed, opened) < 1e-8


def test_closed_loop_is_advised_and_says_what_it_does_not_model():
    adv = advise(builtin_scene("slew", t_end=10.0, t_slew=5.0))
    assert any("closed loop" in r and "not modelled" in r for r in adv.reasons)
    assert adv.predicted_error <= adv.tolerance or any("no configuration" in r for r in adv.reasons)


@requires_cc
def test_unstable_closed_loop_gets_the_reference():
    """The star tracker at the middle feeds mode 6 back unstably (docs/control.md): a perturbation grows
    by orders of magnitude along the pilot, and the advisor advises the reference instead of a reduced model."""
    adv = advise(builtin_scene("slew", t_end=40.0, bandwidth=0.5, tangent_sensor=1.0, sensor_x=0.0, notch=3.464),
                 backend="c")
    assert any("amplifies a perturbation" in r for r in adv.reasons)
    assert adv.effects == flexbeam.PRESETS["F"] and adv.n_bending == REFERENCE_BENDING


def test_committed_held_out_section_is_the_one_of_its_data():
    """docs/advisor.md's held-out section is rendered from docs/data/advisor_heldout.json (the rows are
    the cases of HELD_OUT); not evidence of the advice — tests/test_advisor_validation.py reruns that."""
    from pathlib import Path

    from flexbeam.tools import advisor_check as ac
    root = Path(__file__).resolve().parents[1]
    rows = json.loads((root / "docs/data/advisor_heldout.json").read_text())["rows"]
    assert [r["case"] for r in rows] == [c for c, _, _ in ac.HELD_OUT], "re-run python -m flexbeam.tools.advisor_check --held-out"
    assert ac.held_out_table(rows) in (root / "docs/advisor.md").read_text()
