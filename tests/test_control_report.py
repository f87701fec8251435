"""docs/control.md's linearisation numbers and load-adapted summary come from data
(python -m flexbeam.reports.control_report): doc == render(data), and the data are recomputed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexbeam.reports import control_report as cr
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
