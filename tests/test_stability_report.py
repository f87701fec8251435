"""docs/stability.md's numbers come from docs/data/stability.json (python -m flexbeam.reports.stability_report).

* the doc's marked passages equal the rendering of the data (fails when either is edited alone);
* the data satisfy the doc's claims (bounds of tests/test_stability.py, fitted ≈ predicted rates);
* cheap recomputations (linearised rates and ω̃₁ from the generated M, K and Jacobians; a short
  run) agree with the stored values, so the data cannot silently go stale.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexbeam
from flexbeam.reports import stability_report as sr
from flexbeam.structure.modes import first_bending_frequency
from flexbeam.scenes import builtin_scene

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data" / "stability.json"
DOC = ROOT / "docs" / "stability.md"


@pytest.fixture(scope="module")
def data():
    return json.loads(DATA.read_text())


def test_doc_matches_data(data):
    doc = sr.doc_sections(DOC.read_text())
    rendered = sr.render_sections(data)
    for name in sr.SECTIONS:
        assert doc[name] == rendered[name], (
            f"docs/stability.md section {name!r} differs from docs/data/stability.json: "
            "run python -m flexbeam.reports.stability_report --render-only --update-doc (or re-measure)")


def test_render_doc_is_idempotent(data):
    text = DOC.read_text()
    assert sr.render_doc(text, data) == text


def test_missing_markers_are_named():
    with pytest.raises(ValueError, match="stability:supercritical:begin"):
        sr.doc_sections("no markers")


def test_data_holds_the_docs_claims(data):
    for scene, d in data["supercritical"].items():
        assert d["status"] == "success" and d["warnings"] == 0, scene
        assert d["circle_deviation"] < 2.0  # bounded
        assert d["energy_drift"] < 1e-6 and d["angular_momentum_drift"] < 1e-8
    for case, g in data["growth"].items():
        assert abs(g["fitted"] / g["predicted"] - 1) < 0.02, case
        if "rotary_frequency" in g:
            assert abs(g["predicted"] - np.sqrt(g["omega"] ** 2 - g["rotary_frequency"] ** 2)) < 0.01 * g["predicted"]
            assert g["warning_not_pd"] == 0.0 and 5.0 < g["warning_deflection"] < 40.0
    assert data["omega1_rotary"] < data["omega1"]
    c = data["critical"]
    assert c["status"] == "success" and c["loglog_slope"] < 2.0 and c["final_envelope"] < 20.0
    for m, r in c["rotary"].items():
        assert r["status"] == "success" and 0 < r["rate"] < 0.02 and r["eta1_growth"] < 10, m
    assert data["many_modes"]["highest_axial_frequency"] > 1.2e3 and data["many_modes"]["energy_drift"] < 1e-7
    ra = data["radau_transport"]
    assert ra["status"] == "success" and ra["method"].startswith("Radau") and ra["njev"] > 0
    for r in data["quasistatic"]:
        assert r["error_vs_equilibrium_start"] < (2e-3 if r["scene"] == "freespin" else 1.0), r["scene"]
    lr = data["long_run"]
    assert lr["status"] == "success" and lr["energy_drift"] < 1e-6 and lr["angular_momentum_drift"] < 1e-8
    hs = data["validity"]["high_spin"]
    assert hs["status"] == "success" and hs["circle_deviation"] < 2.0 and hs["energy_drift"] < 1e-6


def test_first_bending_frequency_is_current(data):
    assert first_bending_frequency(flexbeam.structure.modes.Beam()) == pytest.approx(data["omega1"], rel=1e-12)


@pytest.mark.parametrize("model", ["Z", "Sz"])
def test_linearised_rate_recomputed_from_generated_model(data, model):
    """λ and ω̃₁ from the generated M, K and residual Jacobians, at the stored mean spin rate."""
    g = data["growth"][f"freespin {model}"]
    m = flexbeam.load_model(model, n_bending=data["settings"]["n_bending"])
    assert sr.linear_growth_rate(m, g["omega"]) == pytest.approx(g["predicted"], rel=1e-9)
    assert sr.rotary_corrected_frequency(m) == pytest.approx(g["rotary_frequency"], rel=1e-9)
    rot = data["critical"]["rotary"][model]
    om0 = builtin_scene("freespin", fac=1.0).initial.omega  # fac 1: the start spin rate is ω₁
    assert sr.linear_growth_rate(m, om0) == pytest.approx(rot["rate"], rel=1e-6)


def test_first_axial_frequency_recomputed(data):
    m = flexbeam.load_model("F", n_axial=data["settings"]["n_axial"], n_bending=data["settings"]["n_bending"])
    assert m.frequencies["axial"][0] == pytest.approx(data["validity"]["first_axial_frequency"], rel=1e-12)


def test_short_growth_run_recomputed(data):
    """Re-run the Sz freespin fac 1.2 case (NumPy, ≈ 2 s) and refit the stored rate."""
    g = data["growth"]["freespin Sz"]
    sc = builtin_scene("freespin", fac=g["fac"], t_end=g["t_end"], dt_out=0.05)
    r = flexbeam.simulate(sc, "Sz", n_bending=data["settings"]["n_bending"], backend="numpy")
    slope, om = sr.fitted_growth(r, *g["fit_window"])
    assert slope == pytest.approx(g["fitted"], rel=1e-4)
    assert om == pytest.approx(g["omega"], rel=1e-6)
