"""docs/control.md's linearisation numbers, load-adapted summary and slew bullets come from data
(python -m flexbeam.reports.control_report): doc == render(data), and the data are recomputed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexbeam.reports import control_report as cr
from conftest import requires_cc
ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data" / "control_linearization.json"
LOAD_ADAPTED = ROOT / "docs" / "data" / "load_adapted.json"
DOC = ROOT / "docs" / "control.md"


@pytest.fixture(scope="module")
def data():
    return json.loads(DATA.read_text())


def test_doc_matches_data(data):
    doc = cr.doc_sections(DOC.read_text())
    rendered = cr.render_sections(data, json.loads(LOAD_ADAPTED.read_text()))
    for name in cr.SECTIONS:
        assert doc[name] == rendered[name], (
            f"docs/control.md section {name!r} differs from its data: "
            "run python -m flexbeam.reports.control_report --render-only --update-doc (or re-measure)")


def test_missing_markers_are_named():
    with pytest.raises(ValueError, match="control:linearisation:begin"):
        cr.doc_sections("no markers")


def test_linearisation_numbers_recomputed(data):
    """Model-only numbers (no integration, < 1 s): equal to the stored ones."""
    now = cr.linearisation_numbers()
    for k, v in now.items():
        assert v == pytest.approx(data[k], rel=1e-9), k
    assert data["axial_branch_shift"] < 1e-3  # the bound the doc quotes from test_f_branch_has_the_G_term


def test_nonlinear_growth_recomputed(data):
    """The Sz run (NumPy, ≈ 1 s) refits the stored slope; it matches the linearisation (5e-4)."""
    nl = cr.nonlinear_growth()
    assert nl["fitted"] == pytest.approx(data["nonlinear"]["fitted"], rel=1e-6)
    assert nl["linearised"] == pytest.approx(data["nonlinear"]["linearised"], rel=1e-9)
    assert nl["fitted"] == pytest.approx(nl["linearised"], rel=5e-4)


@requires_cc
def test_slew_numbers_recomputed(data):
    """Two slew runs of the doc (F, frame sensor, ω_c = 0.1 and 1.5 rad/s; C backend, ≈ 3 s) measured
    afresh by the report: its residual equals the one computed here from an own run (max |φ₂(L/2) η̇₂|/ω₂
    after 80 s), the doc's ratio holds, and the stored numbers are reproduced."""
    import numpy as np

    import flexbeam
    from flexbeam.scenes import builtin_scene

    now = cr.slew_numbers(["F/frame/0.1", "F/frame/1.5"])["runs"]
    for wc in (0.1, 1.5):
        r = flexbeam.simulate(builtin_scene("slew", bandwidth=wc), "F", n_axial=2, n_bending=4, backend="c")
        m = r.model
        phi2 = m.points([0.5 * m.beam.length]).phi[0, 1]
        own = np.abs(r.nud[r.t >= 80.0, 3 + m.n_axial + 1]).max() / m.frequencies["bending"][1] * abs(phi2)
        assert now[f"F/frame/{wc:g}"]["residual"][1] == pytest.approx(own, rel=1e-9)
        assert now[f"F/frame/{wc:g}"]["residual"][1] == pytest.approx(
            data["slew"]["runs"][f"F/frame/{wc:g}"]["residual"][1], rel=1e-4)
    assert now["F/frame/1.5"]["residual"][1] / now["F/frame/0.1"]["residual"][1] > 2.0
    assert max(now["F/frame/1.5"]["residual"][k] for k in (0, 2)) < 1e-9  # symmetric modes at rest
