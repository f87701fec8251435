"""The paper comparison (python -m flexbeam.reports.reproduce): the pipeline runs, and the tables that
docs/paper_comparison.md quotes are the ones the script wrote (docs/data/reproduce_summary.md)."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _table_rows(text: str) -> list[str]:
    return [ln.strip() for ln in text.splitlines() if re.match(r"\|\s*(Un|Sz|Z|F|\d)", ln.strip())]


def test_quoted_tables_are_the_scripts():
    """Case 1's end table and the τ table of the doc are rows of the summary, verbatim (signs
    typeset: the doc writes − where the summary writes -)."""
    doc = (ROOT / "docs/paper_comparison.md").read_text()
    summary = (ROOT / "docs/data/reproduce_summary.md").read_text()
    rows = set(_table_rows(summary.replace("+0.0000", "0.0000").replace("-0.0000", "0.0000")))
    doc_rows = [r.replace("−", "-") for r in _table_rows(doc)]
    case1 = [r for r in doc_rows if r.count("|") == 8 and "–" in r.split("|")[2]]  # the end-X table
    tau = [r for r in doc_rows if r.count("|") == 7 and re.match(r"\| (2\.5|5|10) \|", r)]
    assert len(case1) == 3 and len(tau) == 6
    for r in case1 + tau:
        assert r in rows, f"docs/paper_comparison.md quotes a row the summary does not have:\n{r}"


def test_summary_says_how_the_axial_dofs_were_treated():
    data = json.loads((ROOT / "docs/data/reproduce_summary.json").read_text())
    for row in data["case1"] + data["case2"]:
        assert row["axial"] in ("dynamic", "reduced", "none")
    red = data["reduced_vs_integrated"]
    assert red, "the default reduced no run: the comparison of reduced and integrated axial dofs is empty"
    for r in red:
        assert r["status"] == ["success", "success"] or r["model"] != "F"
    # F, the model the paper trusts, is within 1 cm of its integrated axial dofs wherever reduced
    assert all(r["distance_m"] < 0.01 for r in red if r["model"] == "F")


@pytest.mark.slow
def test_quick_pipeline_runs(tmp_path):
    from flexbeam.reports.reproduce import main

    assert main(["--quick", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "data/reproduce_summary.json").read_text())
    assert data["settings"]["quick"] and {r["model"] for r in data["case1"]} == {"Un", "Sz", "F"}
    assert (tmp_path / "figures/case1_transport_ends.png").stat().st_size > 10_000
    assert "Reduced against integrated" in (tmp_path / "data/reproduce_summary.md").read_text()
