"""The command line (in-process ``main([...])``), result files, progress bar and plots."""

from __future__ import annotations

import io
import json
import math
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest

import flexbeam
from flexbeam.cli import EFFECTS, main, parse_effects
from flexbeam.errors import OptionError
from flexbeam.io import partial_paths, read_csv, write_result

STANDARD = ["t", "xl", "yl", "xm", "ym", "xr", "yr", "xc", "yc", "theta"]


# --------------------------------------------------------------------------------------------
# a stand-in for the runtime's Result (for the file-handling and exit-code paths)
# --------------------------------------------------------------------------------------------
class FakeResult:
    def __init__(self, status="success", n=11, message="", nan_from=None, scene="endpulse",
                 model="Un", extra=()):
        self.status = status
        self.ok = status == "success"
        self.message = message or ("integration finished" if self.ok else "step size too small")
        t = np.linspace(0.0, 1.0, n)
        self._cols = {"t": t}
        for k, name in enumerate(STANDARD[1:] + list(extra)):
            self._cols[name] = np.sin(t + k) * 100.0 + k
        if nan_from is not None:
            for name in STANDARD[1:]:
                self._cols[name][nan_from:] = np.nan
        self._scene, self._model = scene, model

    def columns(self):
        return dict(self._cols)

    def meta(self):
        return {"status": self.status, "message": self.message, "model": self._model,
                "effects": ["rotary"], "n_axial": 0, "n_bending": 2, "method": "Radau",
                "rtol": 1e-8, "atol": 1e-10, "nfev": 123, "njev": 4, "nlu": 5,
                "cpu_time": 0.01, "wall_time": 0.01, "warnings": [], "scene": self._scene,
                "params": {"t_end": 1.0}}


@pytest.fixture
def fake_runtime(monkeypatch):
    """Replace flexbeam.simulate/advise by recorders returning queued FakeResults."""
    calls = []
    queue = []

    def simulate(scene, model, **kwargs):
        calls.append((scene, model, kwargs))
        if kwargs.get("progress"):
            kwargs["progress"](0.5 * scene.t_end, scene.t_end)
        return queue.pop(0) if queue else FakeResult()

    def advise(scene, **kwargs):
        from flexbeam.tools.advisor import Advice

        return Advice(scene=scene.name, effects=frozenset({"inertial", "rotary"}), model_name="{inertial,rotary}",
                      n_axial=0, n_bending=3, output_foreshortening=False, method="DOP853", tol_rel=0.01,
                      tol_abs=0.01, tolerance=0.01, peak_deflection=0.1, predicted_error=0.005, predicted_cpu=0.1,
                      omitted={}, kept={}, truncation={}, tracked_points=("l", "m", "r"),
                      reasons=("reason one", "reason two"), advice_cpu=0.01)

    monkeypatch.setattr(flexbeam, "simulate", simulate, raising=False)
    monkeypatch.setattr(flexbeam, "advise", advise, raising=False)
    return calls, queue


def _header(path: Path) -> list[str]:
    return path.read_text().splitlines()[0].split(",")


# ============================================================================================
# scenes subcommand
# ============================================================================================
def test_scenes_listing(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name in ("transport", "spinup", "freespin", "endpulse"):
        assert f"\n{name}:" in out
    for param in ("X_m", "theta_m", "tau", "fac", "perturbation", "force", "duration",
                  "beam.youngs_modulus"):
        assert param in out


def test_scenes_describe_and_toml(capsys, tmp_path):
    assert main(["scenes", "spinup", "--set", "fac=1.2"]) == 0
    assert "1.2 × 1.25667" in capsys.readouterr().out
    assert main(["scenes", "transport", "--toml"]) == 0
    text = capsys.readouterr().out
    doc = tomllib.loads(text)
    assert doc["t_end"] == 230.0 and len(doc["load"]) == 4
    (tmp_path / "t.toml").write_text(text)
    assert main(["scenes", str(tmp_path / "t.toml")]) == 0


# ============================================================================================
# bad input: exit code 2, a message, no traceback, nothing integrated
# ============================================================================================
@pytest.mark.parametrize("argv, expected", [
    (["simulate", "transprot", "--model", "F", "--out", "{out}"],
     ["unknown scene 'transprot'", "did you mean 'transport'"]),
    (["simulate", "spinup", "--model", "F", "--set", "fax=1", "--out", "{out}"],
     ["--set fax=1", "allowed: fac"]),
    (["simulate", "spinup", "--model", "F", "--set", "fac", "--out", "{out}"],
     ["expected key=value"]),
    (["simulate", "spinup", "--effects", "axial,centrifgal", "--out", "{out}"],
     ["unknown effect 'centrifgal'", ", ".join(EFFECTS), "did you mean 'centrifugal'"]),
    (["simulate", "spinup", "--model", "G", "--out", "{out}"],
     ["'G' is not allowed", "Un, Z, Sz, F, FR, auto"]),
    (["simulate", "spinup", "--out", "{out}"], ["give --model"]),
    (["simulate", "spinup", "--model", "F", "--rtol", "-1", "--out", "{out}"],
     ["--rtol", "'-1'", "> 0"]),
    (["simulate", "spinup", "--model", "F", "--n-bending", "two", "--out", "{out}"],
     ["--n-bending", "'two'"]),
    (["simulate", "spinup", "--model", "F", "--out", "{dir}/result.txt"], [".csv"]),
    (["simulate", "{dir}/missing.toml", "--model", "F", "--out", "{out}"], ["not found"]),
    (["simulate", "{bad}", "--model", "F", "--out", "{out}"], ["TOML syntax error", "line 2"]),
    (["simulate", "spinup", "--model", "F", "--set", "t_end=-1", "--out", "{out}"],
     ["t_end = -1", "> 0"]),
    (["plot", "{dir}/nothing.csv"], ["not found"]),
    (["bogus"], ["invalid choice"]),
])
def test_bad_input_exit_2(tmp_path, capsys, fake_runtime, argv, expected):
    bad = tmp_path / "bad.toml"
    bad.write_text("t_end = 20\nx = = 1\n")
    subs = {"{out}": str(tmp_path / "out.csv"), "{dir}": str(tmp_path), "{bad}": str(bad)}
    argv = [a for a in argv]
    for i, a in enumerate(argv):
        for k, v in subs.items():
            a = a.replace(k, v)
        argv[i] = a
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexbeam: error: "), err
    assert "Traceback" not in err
    for piece in expected:
        assert piece in err, (piece, err)
    calls, _ = fake_runtime
    assert calls == []  # failed before integrating
    assert not (tmp_path / "out.csv").exists()


def test_parse_effects():
    assert parse_effects("axial, Centrifugal") == frozenset({"axial", "centrifugal"})
    assert parse_effects("none") == frozenset() and parse_effects("") == frozenset()
    with pytest.raises(OptionError, match="foreshortening"):
        parse_effects("stiffening")


# ============================================================================================
# simulate with a stand-in runtime: options passed through, files, exit codes
# ============================================================================================
def test_simulate_passes_options(tmp_path, capsys, fake_runtime):
    calls, _ = fake_runtime
    out = tmp_path / "sub" / "run.csv"
    rc = main(["simulate", "endpulse", "--model", "Sz", "--n-axial", "0", "--n-bending", "3",
               "--method", "BDF", "--rtol", "1e-7", "--atol", "1e-9", "--set", "t_end=2",
               "--stop-on-invalid", "--no-progress", "--axial", "quasistatic", "--backend", "numpy",
               "--out", str(out)])
    assert rc == 0
    scene, model, kw = calls[0]
    assert scene.name == "endpulse" and scene.t_end == 2.0 and model == "Sz"
    assert kw == {"n_axial": 0, "n_bending": 3, "effects": None, "method": "BDF",
                  "rtol": 1e-7, "atol": 1e-9, "progress": None, "stop_on_invalid": True,
                  "axial": "quasistatic", "backend": "numpy", "compile_notice": False,
                  "output_foreshortening": False}
    assert _header(out) == STANDARD
    meta = json.loads((tmp_path / "sub" / "run.meta.json").read_text())
    assert meta["status"] == "success" and meta["rows"] == 11 and meta["partial"] is False
    err = capsys.readouterr().err
    assert "success" in err and "nfev 123" in err and str(out) in err and "Radau" in err


def test_model_and_effects_and_auto(tmp_path, capsys, fake_runtime):
    calls, _ = fake_runtime
    out = str(tmp_path / "a.csv")
    assert main(["simulate", "spinup", "--model", "F", "--effects", "inertial,rotary",
                 "--out", out]) == 0
    assert calls[-1][1] is None
    assert calls[-1][2]["effects"] == frozenset({"inertial", "rotary"})
    assert "using the effects inertial,rotary" in capsys.readouterr().err
    assert main(["simulate", "spinup", "--model", "auto", "--out", out]) == 0
    assert calls[-1][2]["effects"] == frozenset({"inertial", "rotary"})
    assert calls[-1][2]["n_bending"] == 3 and calls[-1][2]["method"] == "DOP853"
    err = capsys.readouterr().err
    assert "--model auto: {inertial,rotary}, n_axial = 0, n_bending = 3" in err
    assert "reason one" in err and "reason two" in err


def test_failure_writes_partial_and_keeps_previous(tmp_path, capsys, fake_runtime):
    _, queue = fake_runtime
    out = tmp_path / "run.csv"
    assert main(["simulate", "endpulse", "--model", "Un", "--out", str(out)]) == 0
    good = out.read_bytes()
    queue.append(FakeResult(status="diverged", message="|eta| grew past 1e3 at t = 0.6 s",
                            nan_from=7))
    rc = main(["simulate", "endpulse", "--model", "Z", "--out", str(out)])
    assert rc == 3
    assert out.read_bytes() == good  # the previous result is untouched
    part_csv, part_meta = partial_paths(out)
    assert part_csv.name == "run.partial.csv" and part_meta.name == "run.partial.meta.json"
    data = read_csv(part_csv)
    assert list(data) == STANDARD and len(data["t"]) == 7  # the NaN rows were dropped
    assert all(np.all(np.isfinite(v)) for v in data.values())
    meta = data.meta
    assert meta["status"] == "diverged" and "grew past" in meta["message"]
    assert meta["dropped_nonfinite_rows"] == 4 and meta["partial"] is True
    assert any("NaN" in w["message"] for w in meta["warnings"])
    err = capsys.readouterr().err
    assert "diverged" in err and "grew past" in err and "left untouched" in err
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary files left behind


def test_solver_error_exits_3(tmp_path, capsys, monkeypatch):
    from flexbeam.errors import SolverError

    def simulate(scene, model, **kw):
        raise SolverError("Newton iteration failed")

    monkeypatch.setattr(flexbeam, "simulate", simulate, raising=False)
    assert main(["simulate", "endpulse", "--model", "F", "--out",
                 str(tmp_path / "x.csv")]) == 3
    assert "Newton iteration failed" in capsys.readouterr().err


def test_write_and_read_round_trip(tmp_path):
    res = FakeResult(extra=("xq1", "yq1"))
    written = write_result(res, tmp_path / "r.csv")
    assert written.csv == tmp_path / "r.csv" and not written.partial and written.rows == 11
    data = read_csv(tmp_path / "r.csv")
    assert list(data) == STANDARD + ["xq1", "yq1"]
    for k, v in res.columns().items():
        np.testing.assert_array_equal(data[k], v)  # repr-precise floats
    assert data.meta["model"] == "Un" and data.label == "Un"
    mask = os.umask(0o022)
    os.umask(mask)
    assert (tmp_path / "r.csv").stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600
    assert json.loads((tmp_path / "r.meta.json").read_text())["columns"] == list(data)


# the progress bar (tqdm) and the compile notice: tests/test_usability.py


def test_plot_overlays_runs(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    a, b = tmp_path / "F.csv", tmp_path / "Sz.csv"
    write_result(FakeResult(model="F", scene="spinup"), a)
    write_result(FakeResult(model="Sz", scene="spinup"), b)
    png = tmp_path / "fig.png"
    assert main(["plot", str(a), str(b), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    t = tmp_path / "tr.png"
    assert main(["plot", str(a), "--kind", "transport", "--window", "0.2", "0.8",
                 "--out", str(t)]) == 0
    assert t.exists() and t.stat().st_size > 1000


# ============================================================================================
# with the real runtime (flexbeam.simulate, written by the lead)
# ============================================================================================
def test_simulate_writes_exactly_the_columns(tmp_path, capsys):
    out = tmp_path / "endpulse.csv"
    rc = main(["simulate", "endpulse", "--model", "Un", "--n-bending", "2", "--set", "t_end=1",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    header = _header(out)
    assert header[:10] == STANDARD  # SPEC §6 columns first, exactly; extras may follow
    assert len(set(header)) == len(header)
    data = read_csv(out)
    assert len(data["t"]) == 11 and data["t"][-1] == pytest.approx(1.0)
    assert data["xl"][0] == pytest.approx(-100.0) and data["xr"][0] == pytest.approx(100.0)
    assert data.meta["status"] == "success"


def _pts_scene(tmp_path):
    scene = tmp_path / "pts.toml"
    scene.write_text('t_end = 1.0\n[[point]]\nname = "q1"\nx = 50.0\n'
                     '[[load]]\ntype = "point_force"\nx = "right"\n'
                     'fy = {kind = "pulse", value = 50.0, t1 = 0.5}\n')
    return scene


def test_simulate_toml_scene_with_extra_points(tmp_path, capsys):
    out = tmp_path / "pts.csv"
    rc = main(["simulate", str(_pts_scene(tmp_path)), "--model", "Sz", "--n-bending", "2",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert _header(out)[:12] == STANDARD + ["xq1", "yq1"]
    data = read_csv(out)
    assert math.isclose(data["xq1"][0], 50.0, abs_tol=1e-9)
    assert data.meta["params"]["load[1].fy.value"] == 50.0


def test_simulate_model_auto(tmp_path, capsys):
    out = tmp_path / "auto.csv"
    rc = main(["simulate", str(_pts_scene(tmp_path)), "--model", "auto", "--n-bending", "2",
               "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert _header(out)[:10] == STANDARD
    assert "--model auto:" in capsys.readouterr().err
    assert json.loads(out.with_suffix(".meta.json").read_text())["n_bending"] == 2  # fixed by the user


def test_simulate_divergence_keeps_previous_result(tmp_path, capsys):
    # Z above the critical rate diverges (SPEC §4); a previous good file must survive
    out = tmp_path / "free.csv"
    out.write_text("previous good result\n")
    rc = main(["simulate", "freespin", "--model", "Z", "--n-bending", "2", "--set", "fac=3",
               "--set", "t_end=60", "--set", "perturbation=1", "--stop-on-invalid",
               "--out", str(out)])
    err = capsys.readouterr().err
    if rc == 0:
        pytest.fail(f"expected a divergence or an invalid stop: {err}")
    assert rc == 3, err
    assert out.read_text() == "previous good result\n"
    part = read_csv(tmp_path / "free.partial.csv")
    assert part.meta["status"] in ("diverged", "invalid", "failed")
    assert list(part)[:10] == STANDARD
