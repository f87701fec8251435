"""docs/sweeps.md's cost paragraph is rendered from the committed sweep record
(python -m flexbeam.reports.sweeps_report): doc == render(record), and the record is consistent."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from flexbeam.reports import sweeps_report as swr
ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "docs" / "data" / "fidelity_map_sweep.json"
DOC = ROOT / "docs" / "sweeps.md"


def test_doc_matches_record():
    rec = json.loads(RECORD.read_text())
    assert swr.doc_sections(DOC.read_text()) == swr.render_sections(rec), (
        "docs/sweeps.md differs from docs/data/fidelity_map_sweep.json: run python -m flexbeam.reports.sweeps_report --update-doc")


def test_record_is_consistent_with_its_spec():
    rec = json.loads(RECORD.read_text())
    n = math.prod(len(g["values"]) for g in rec["spec"]["grid"]) * len(rec["spec"]["models"])
    assert rec["runs"] == rec["rows"] == rec["ran"] == n == sum(rec["counts"].values())
    assert not rec["interrupted"] and rec["skipped"] == 0


def test_missing_markers_are_named():
    with pytest.raises(ValueError, match="sweeps:cost:begin"):
        swr.doc_sections("no markers")
