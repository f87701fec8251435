"""Smoke test of the benchmark machinery (flexbeam.bench) on a tiny grid: no timing assertions.

The tiny configuration runs every section except baseline (a) (the naive SymPy route, minutes)
and the derivation timing, on the NumPy backend (no numba compile), in a few seconds.
"""

import math
import subprocess
import sys

import pytest

from flexbeam.bench.__main__ import main, run
from flexbeam.bench.common import Log, end_error


@pytest.fixture(scope="module")
def bench_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    results = run("tiny", out, log=Log(quiet=True))
    return out, results


def test_outputs_written(bench_out):
    out, _ = bench_out
    report = (out / "REPORT.md").read_text()
    for heading in ("## Targets", "## Work-precision", "## Per-call costs", "## Derivation cost", "## Baselines"):
        assert heading in report
    assert "PASS" in report or "FAIL" in report
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert {"wp_freespin08.png", "percall.png", "derivation.png", "baselines.png"} <= set(figs)
    for p in (out / "figures").glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name in ("workprecision.csv", "references.csv", "percall.csv", "ops.csv", "targets.csv", "results.json"):
        assert (out / "data" / name).stat().st_size > 0
    header = (out / "data" / "workprecision.csv").read_text().splitlines()[0].split(",")
    assert {"scene", "sweep", "model", "n_b", "n_a", "rtol", "error_m", "cpu_s", "nfev"} <= set(header)
    # atomic writes leave no temporary files behind
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


def test_results_consistent(bench_out):
    _, results = bench_out
    wp = results["workprecision"]
    rows = wp["rows"]
    assert {r["sweep"] for r in rows} == {"nb", "rtol"}
    assert {r["model"] for r in rows} == {"Sz", "F-ax"}
    for r in rows:
        assert r["status"] == "success"
        assert math.isfinite(r["error_m"]) and r["error_m"] >= 0
        assert r["cpu_s"] >= 0 and r["nfev"] > 0
    ref = wp["references"][0]
    assert ref["ref_vs_ref2_m"] < 1e-2
    # foreshortening matters in a free spin: F without axial dofs is closer to F than Sz
    err = {r["model"]: r["error_m"] for r in rows if r["sweep"] == "nb" and r["n_b"] == 2}
    assert err["F-ax"] < err["Sz"]
    bl = results["baselines"]
    t1, t2 = bl["target_transport"], bl["target_freespin"]
    # the hand-written baseline integrates the same Sz equations as the generated model
    assert t1["hand_vs_ours_m"] < 1e-4
    assert t2["ours_integration_error_m"] < 1e-5 and t2["c_integration_error_m"] < 1e-5
    assert set(results["percall"]["rows"][0]) >= {"numpy_rhs_us", "numpy_ode_rhs_us", "numpy_load_projection_us"}
    ops = results["derivation"]["ops"]
    import flexbeam_generated

    assert len(ops) == len(flexbeam_generated.MODULES) and all(r["ops_rhs"] is not None for r in ops)


def test_report_only(bench_out, tmp_path):
    out, _ = bench_out
    before = (out / "REPORT.md").read_text()
    assert main(["--report-only", "--out", str(out)]) == 0
    after = (out / "REPORT.md").read_text()
    assert after.split("\n", 3)[3] == before.split("\n", 3)[3]  # same body (the header line may differ)


def test_end_error_metric():
    import numpy as np

    t = np.arange(3.0)
    a = {"t": t, "l": np.zeros((3, 2)), "r": np.zeros((3, 2))}
    b = {"t": t, "l": np.zeros((3, 2)), "r": np.array([[0, 0], [3.0, 4.0], [0, 1.0]])}
    assert end_error(a, b) == (5.0, 3)
    b["l"][2, 0] = np.nan
    assert end_error(a, b)[0] == math.inf


def test_bench_does_not_import_sympy():
    code = ("import sys; import flexbeam.bench.__main__, flexbeam.bench.baselines, flexbeam.bench.workprecision, "
            "flexbeam.bench.percall, flexbeam.bench.derivation, flexbeam.bench.report, flexbeam.bench.handwritten; "
            "assert 'sympy' not in sys.modules, 'sympy imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_quick_run_cannot_overwrite_full_report(bench_out, tmp_path, monkeypatch):
    """make bench-quick wrote quick numbers over the committed full bench/REPORT.md: the quick default
    folder differs from the full one, and a non-full report is refused where a full one is."""
    import json

    from flexbeam.bench import __main__ as bm
    from flexbeam.bench import report

    assert bm.default_out("full") == bm.FULL_OUT
    assert bm.default_out("quick") != bm.FULL_OUT and bm.default_out("tiny") != bm.FULL_OUT
    # a folder holding a full report (as bench/ does)
    out, results = bench_out
    full = tmp_path / "bench"
    (full / "data").mkdir(parents=True)
    full_results = json.loads((out / "data" / "results.json").read_text())
    full_results["config"]["mode"] = "full"
    (full / "data" / "results.json").write_text(json.dumps(full_results))
    (full / "REPORT.md").write_text("full report\n")
    assert report.full_report_in(full)
    with pytest.raises(report.FullReportProtected, match="--overwrite-full"):
        report.write_all(full, results)  # results of the tiny run
    with pytest.raises(report.FullReportProtected):
        run("quick", full, sections=("derive",), log=Log(quiet=True))  # refused before any work
    assert main(["--quick", "--out", str(full), "--sections", "derive"]) == 2
    assert (full / "REPORT.md").read_text() == "full report\n"
    # the committed bench/ report of the repository is a full one and is protected the same way
    from pathlib import Path

    repo_bench = Path(__file__).resolve().parents[1] / "bench"
    if (repo_bench / "data" / "results.json").exists():
        assert report.full_report_in(repo_bench)
        with pytest.raises(report.FullReportProtected):
            report.check_overwrite(repo_bench, "quick")
    # on purpose it is allowed
    report.write_all(full, results, allow_overwrite_full=True)
    assert "full report" not in (full / "REPORT.md").read_text()


def test_readme_headlines_come_from_the_committed_report():
    """README's benchmark headlines are the rendering of the committed bench/data (make bench
    rewrites both): a number typed into README, or a report re-run without README, fails here."""
    from pathlib import Path

    from flexbeam.bench import headlines
    from flexbeam.bench.common import read_json

    root = Path(__file__).resolve().parents[1]
    results = read_json(root / "bench" / "data" / "results.json")
    readme = (root / "README.md").read_text()
    assert headlines.BEGIN in readme and headlines.END in readme and headlines.INTRO_BEGIN in readme
    assert headlines.splice(readme, headlines.render(results), headlines.render_intro(results)) == readme, \
        "README headlines disagree with bench/data: run python -m flexbeam.bench.headlines"
    assert main_headlines_check(root) == 0


def main_headlines_check(root, **paths):
    from flexbeam.bench import headlines

    args = ["--check"] + [f"--{k}={v}" for k, v in paths.items()]
    return headlines.main(args)


def test_headlines_check_can_fail(tmp_path):
    """The check fails when README and the data disagree (one ratio changed in the data)."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    data = json.loads((root / "bench" / "data" / "results.json").read_text())
    data["baselines"]["target_transport"]["hand_runs"] = [x * 2 for x in data["baselines"]["target_transport"]["hand_runs"]]
    data["baselines"]["target_transport"]["ratio"] *= 2
    data["baselines"]["target_transport"]["ours_cpu_s"] *= 3
    (tmp_path / "results.json").write_text(json.dumps(data))
    (tmp_path / "README.md").write_text((root / "README.md").read_text())
    assert main_headlines_check(root, data=tmp_path / "results.json", readme=tmp_path / "README.md") == 1
    data["config"]["mode"] = "quick"  # headlines come from a full run only
    (tmp_path / "results.json").write_text(json.dumps(data))
    assert main_headlines_check(root, data=tmp_path / "results.json", readme=tmp_path / "README.md") == 2


def test_end_to_end_sections(bench_out):
    """The fixed-cost section and the matched-accuracy baselines are measured and reported."""
    out, results = bench_out
    fx = results["fixed"]
    # measured, and in the order the work implies; not compared to each other to the noise: in tiny
    # mode the hand-written script's integration is a few ms, below the spread of one process's start-up
    # CPU on a shared machine (a CI run measured it 0.012 s under its own imports)
    assert fx["cli_cpu_s"] > fx["base_cpu_s"] > 0 and fx["hand_imports_cpu_s"] > 0
    assert fx["hand_cpu_s"] > 0.8 * fx["hand_imports_cpu_s"]
    assert math.isclose(fx["ratio_e2e"], fx["hand_beyond_imports_s"] / fx["cli_beyond_start_s"])
    assert len(fx["inproc"]) >= 2 and all(r["total_s"] >= r["integration_s"] for r in fx["inproc"])
    t2 = results["baselines"]["target_freespin"]
    assert t2["c_tried"] and t2["c2_tried"] and t2["c_rtol"] in [r["rtol"] for r in t2["c_tried"]]
    # the chosen tolerance is the loosest of the grid at least as accurate as ours (or the tightest)
    ok = [r for r in t2["c_tried"] if r["integration_error_m"] <= t2["ours_integration_error_m"]]
    assert t2["c_rtol"] == (ok[0]["rtol"] if ok else t2["c_tried"][-1]["rtol"])
    # equal accuracy is a check that can fail: it follows the errors, not a constant
    e_o, e_c = t2["ours_integration_error_m"], t2["c_integration_error_m"]
    assert t2["pass_accuracy"] == bool(t2["reference_converged"] and e_c <= e_o <= 3 * e_c)
    report = (out / "REPORT.md").read_text()
    assert "## What a run costs end to end" in report and "1c: the CLI run end to end" in report


def test_kernelops_solve_is_the_drivers_elimination():
    """The operation count of target 3 needs no numba: kernelops.solve_into is the numba driver's (and
    csrc/dop853.c's) elimination, operation for operation."""
    import numpy as np

    pytest.importorskip("numba")
    from flexbeam.bench import kernelops
    from flexbeam.runtime import fast
    from flexbeam.runtime.model import load_model

    m = load_model("Sz", n_bending=4)
    drv = fast.driver(m.module.__name__)
    rng = np.random.default_rng(1)
    A = rng.normal(size=(m.n, m.n)) + 5 * np.eye(m.n)
    b = rng.normal(size=m.n)
    xs, counts = [], []
    for solve in (kernelops.solve_into, drv.solve_into.py_func):
        M, f = kernelops._obj(A), kernelops._obj(b)
        x = np.empty(m.n, dtype=object)
        kernelops.Counted.n = 0
        solve(M, f, x)
        counts.append(kernelops.Counted.n)
        xs.append(np.array([float(v) for v in x]))
    assert counts[0] == counts[1] > 0
    assert np.allclose(xs[0], xs[1], rtol=0, atol=0) and np.allclose(A @ xs[0], b)
