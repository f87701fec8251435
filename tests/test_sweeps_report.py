"""docs/sweeps.md's fidelity-map section is rendered from the committed data
(python -m flexbeam.reports.sweeps_report): doc == render(data), and the data hold every run of the
preset's grid (docs/data/fidelity_map_sweep.json, fidelity_map_results.csv, fidelity_map_advisor*.csv)."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import pytest

from flexbeam.reports import sweeps_report as swr
from flexbeam.tools.sweep.spec import load_sweep_file, preset_path

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "docs" / "data" / "fidelity_map_sweep.json"
DOC = ROOT / "docs" / "sweeps.md"


@pytest.fixture(scope="module")
def data():
    return swr.load(ROOT)


def test_doc_matches_data(data):
    doc = swr.doc_sections(DOC.read_text())
    rendered = swr.render_sections(data)
    assert set(doc) == set(rendered) == set(swr.SECTIONS)
    for name in swr.SECTIONS:
        assert doc[name] == rendered[name], (
            f"docs/sweeps.md section {name!r} differs from the data in docs/data: "
            "run python -m flexbeam.reports.sweeps_report --update-doc")


def test_record_is_consistent_with_its_spec():
    rec = json.loads(RECORD.read_text())
    n = math.prod(len(g["values"]) for g in rec["spec"]["grid"]) * len(rec["spec"]["models"])
    sessions = rec.get("sessions", [rec])
    assert rec["runs"] == rec["rows"] == n == sum(rec["counts"].values())
    assert sum(s["ran"] for s in sessions) == n  # every run ran once (resumed sessions skip)
    assert not rec["interrupted"] and not any(s["interrupted"] for s in sessions)


def _preset():
    spec = load_sweep_file(preset_path("fidelity"))
    axes = {a.key: a.values for a in spec.grid}
    return axes, [m.label for m in spec.models]


def test_results_are_the_presets_grid(data):
    axes, models = _preset()
    want = sorted(itertools.product(axes["fac"], axes["T_e"], models))
    rows = data["results"]
    got = sorted((r["fac"], r["T_e"], r["model"]) for r in rows)
    assert len(rows) == 900 and got == want  # all runs, each once
    assert {r["status"] for r in rows} == {"success"}
    assert all(r["role"] == "run" for r in rows)
    assert all(isinstance(r[c], float) for r in rows for c in ("ref_distance", "ref_theta_error", "cpu_s"))
    assert all(r["ref_distance"] == 0 for r in rows if r["model"] == "F")  # F is the reference
    # the record's totals are the rows'
    rec = data["record"]
    assert rec["counts"] == {"success": len(rows)}
    assert sum(r["cpu_s"] for r in rows) == pytest.approx(rec["cpu_s_total"], rel=1e-9)


@pytest.mark.parametrize("key", ["advisor", "advisor_loose"])
def test_advisor_tables_are_the_presets_grid_points(data, key):
    axes, _ = _preset()
    rows = data[key]
    assert sorted((r["fac"], r["T_e"]) for r in rows) == sorted(itertools.product(axes["fac"], axes["T_e"]))
    assert {r["advised_status"] for r in rows} == {"success"} == {r["reference_status"] for r in rows}


def test_advisor_tolerances_are_the_named_ones(data):
    from flexbeam.tools.advisor import TOL_ABS, TOL_REL
    for key, rel, ab in (("advisor", TOL_REL, TOL_ABS), ("advisor_loose", 0.1, 1.0)):
        for r in data[key]:
            assert r["tolerance"] == pytest.approx(max(rel * r["peak_deflection"], ab), rel=1e-6)


def test_data_files_are_small():
    for p in (swr.RESULTS, swr.ADVISOR, swr.ADVISOR_LOOSE, swr.DATA):
        assert (ROOT / p).stat().st_size < 300_000, p


def test_missing_markers_are_named():
    with pytest.raises(ValueError, match="sweeps:cost:begin"):
        swr.doc_sections("no markers")
