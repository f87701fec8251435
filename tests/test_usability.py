"""What a new user meets first (issue 16): the import from the folder above a clone, --out checked
before the run, --help that lists choices and defaults, the summary line with its warnings,
warnings after an invalid stop, a one-line repr(Model), the compile notice."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import flexbeam
import flexbeam.io
import flexbeam.structure.modes
from flexbeam import cli
from flexbeam.cli import main
from flexbeam.progress import CompileNotice, ProgressBar

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------------------------
# point 3: Python started in the folder that contains a clone named 'flexbeam'
# --------------------------------------------------------------------------------------------
def _import_from(cwd: Path) -> subprocess.CompletedProcess:
    code = ("import flexbeam; print(type(flexbeam.simulate).__name__, "
            "flexbeam.load_model('Sz', n_bending=2).n)")
    env = dict(os.environ, FLEXBEAM_BACKEND="numpy")
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


def test_import_from_the_folder_containing_the_clone(tmp_path):
    (tmp_path / "flexbeam").symlink_to(ROOT, target_is_directory=True)  # ~/flexbeam, Python in ~
    proc = _import_from(tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["function", "5"]


def test_a_folder_named_flexbeam_without_the_redirect_shadows_the_package(tmp_path):
    """The failure the root __init__.py prevents (so the test above can fail without it)."""
    (tmp_path / "flexbeam").mkdir()  # an empty folder: imported as a namespace package
    proc = _import_from(tmp_path)
    assert proc.returncode != 0 and "has no attribute 'simulate'" in proc.stderr


# --------------------------------------------------------------------------------------------
# point 2: --out checked before simulating; --help says that parent directories are created
# --------------------------------------------------------------------------------------------
@pytest.fixture
def no_simulate(monkeypatch):
    calls = []
    monkeypatch.setattr(flexbeam, "simulate", lambda *a, **k: calls.append(a) or 1 / 0)
    return calls


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc (Linux)")
def test_unwritable_out_is_reported_before_the_run(capsys, no_simulate):
    rc = main(["simulate", "spinup", "--model", "Sz", "--out", "/proc/x.csv"])
    err = capsys.readouterr().err
    assert rc == 2 and not no_simulate
    assert err.startswith("flexbeam: error: --out '/proc/x.csv': the directory '/proc' does not "
                          "accept new files") and "Traceback" not in err


def test_out_under_a_file_is_reported_before_the_run(tmp_path, capsys, no_simulate):
    (tmp_path / "f").write_text("x")
    rc = main(["simulate", "spinup", "--model", "Sz", "--out", str(tmp_path / "f" / "r.csv")])
    assert rc == 2 and not no_simulate
    assert "is not a directory" in capsys.readouterr().err


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc (Linux)")
def test_unwritable_plot_is_a_message_not_a_traceback(tmp_path, capsys):
    from flexbeam.io import write_result
    from flexbeam.scenes import builtin_scene

    res = flexbeam.simulate(builtin_scene("endpulse", t_end=0.5), "Un", n_bending=1)
    write_result(res, tmp_path / "r.csv")
    rc = main(["plot", str(tmp_path / "r.csv"), "--out", "/proc/x.png"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("flexbeam: error: cannot write or read") and "Traceback" not in err


def test_missing_parent_directories_are_created(tmp_path, capsys):
    out = tmp_path / "a" / "b" / "r.csv"
    assert main(["simulate", "endpulse", "--model", "Un", "--n-bending", "1", "--set", "t_end=0.5",
                 "--out", str(out), "-q"]) == 0
    assert out.exists() and not list(out.parent.glob(".*probe"))


def _help(*args) -> str:
    buf = io.StringIO()
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[args[0]]
    sub.print_help(buf)
    return " ".join(buf.getvalue().split())


def test_help_lists_methods_defaults_and_directories():
    text = _help("simulate")
    assert "{DOP853,RK45,RK23,Radau,BDF,LSODA}" in text
    assert "relative tolerance (default 1e-8)" in text
    assert "(default: equal to --rtol)" in text
    assert "missing parent directories are created" in text
    assert set(cli.METHODS) == set(flexbeam.METHODS)  # the CLI's list is the runtime's
    assert "{DOP853,RK45,RK23,Radau,BDF,LSODA}" in _help("crosscheck")


def test_unknown_method_is_a_usage_error(tmp_path, capsys, no_simulate):
    rc = main(["simulate", "spinup", "--model", "F", "--method", "rk4",
               "--out", str(tmp_path / "x.csv")])
    assert rc == 2 and "invalid choice: 'rk4'" in capsys.readouterr().err and not no_simulate


# --------------------------------------------------------------------------------------------
# points 6, 7: warnings after an invalid stop; the summary carries the warnings
# --------------------------------------------------------------------------------------------
def test_summary_line_carries_the_validity_warnings(tmp_path, capsys):
    # Sz above the critical rate: K(theta_dot) loses definiteness and the deflection passes 5 % L
    out = tmp_path / "sz.csv"
    rc = main(["simulate", "spinup", "--model", "Sz", "--n-bending", "2", "--set", "fac=1.2",
               "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 0, err
    meta = flexbeam.io.read_csv(out).meta
    n = len(meta["warnings"])
    assert n >= 2  # both kinds, recorded in the meta file
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"flexbeam: success, {n} validity warnings: scene spinup"), last


def test_no_warning_after_an_invalid_stop(tmp_path, capsys):
    from flexbeam.scenes import builtin_scene

    scene = builtin_scene("spinup", fac=1.2)
    res = flexbeam.simulate(scene, "Sz", n_bending=2, stop_on_invalid=True)
    assert res.status == "invalid"
    t_stop = float(res.t[-1])
    assert res.warnings and all(t <= t_stop + 1e-9 for t, _ in res.warnings), res.warnings
    # the same run without the stop warns later as well: the filter is what the test sees
    free = flexbeam.simulate(scene, "Sz", n_bending=2)
    assert any(t > t_stop for t, _ in free.warnings)
    rc = main(["simulate", "spinup", "--model", "Sz", "--n-bending", "2", "--set", "fac=1.2",
               "--stop-on-invalid", "--out", str(tmp_path / "s.csv"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 3
    times = [float(line.split("t = ")[1].split(" s")[0]) for line in err.splitlines()
             if line.startswith("flexbeam: warning: t = ")]
    assert times and max(times) <= t_stop + 1e-6, err


# --------------------------------------------------------------------------------------------
# point 8: repr(Model) is one line
# --------------------------------------------------------------------------------------------
def test_model_repr_is_one_line_and_describe_the_long_form():
    m = flexbeam.load_model("F", n_axial=2, n_bending=6)
    r = repr(m)
    assert "\n" not in r and len(r) < 200 and "array" not in r
    assert r.startswith("Model('F', effects=axial,inertial,") and "n_bending=6" in r
    d = m.describe()
    w1 = flexbeam.structure.modes.bending_frequencies(m.beam, 1)[0]
    assert f"{w1:.6g}" in d and "eta6" in d and f"{m.critical_spin_rate:.6g}" in d


# --------------------------------------------------------------------------------------------
# point 5: the compile notice; the tqdm progress bar
# --------------------------------------------------------------------------------------------
def test_compile_notice_silent_when_quick_and_explains_when_slow():
    quick = io.StringIO()
    with CompileNotice("model X", stream=quick, delay=0.5, enabled=True):
        pass
    assert quick.getvalue() == ""
    slow = io.StringIO()
    with CompileNotice("model Sz (n_axial=0, n_bending=4)", stream=slow, delay=0.05,
                       enabled=True, cache="/tmp/c"):
        time.sleep(0.3)
    text = slow.getvalue()
    assert "compiling model Sz (n_axial=0, n_bending=4) for the numba backend" in text
    assert "once per model and integrator kind on this machine, then cached in /tmp/c" in text
    assert "compiled model Sz (n_axial=0, n_bending=4) in 0." in text
    off = io.StringIO()
    with CompileNotice("model X", stream=off, delay=0.0, enabled=False):
        time.sleep(0.05)
    assert off.getvalue() == ""


@pytest.mark.slow  # numba (optional backend) compiles the model
def test_compile_notice_is_shown_by_a_cold_numba_run(tmp_path, monkeypatch):
    pytest.importorskip("numba")
    from flexbeam.runtime import fast
    shown = []
    monkeypatch.setattr(fast, "warm_up", lambda *a, **k: time.sleep(1.3) or 1.3)
    import flexbeam.progress as pg

    class Recording(pg.CompileNotice):
        def __exit__(self, *exc):
            super().__exit__(*exc)
            shown.append((self.what, self.shown))

    monkeypatch.setattr(pg, "CompileNotice", Recording)
    monkeypatch.setenv("FLEXBEAM_PROGRESS", "1")
    try:
        res = flexbeam.simulate("endpulse", "Sz", n_bending=2, backend="numba", t_end=0.2)
    except flexbeam.OptionError as exc:  # numba present but the run not compilable
        pytest.skip(str(exc))
    assert res.backend == "numba"
    assert shown == [("model Sz (n_axial=0, n_bending=2)", True)]


def test_progress_bar_quiet_then_drawn_with_status():
    now = [0.0]
    stream = io.StringIO()
    bar = ProgressBar("spinup", 60.0, stream=stream, force=True, clock=lambda: now[0])
    for t in np.linspace(0.0, 10.0, 100):  # first 2 s of wall time: nothing
        now[0] = t / 10.0 * 1.9
        bar(t, 60.0)
    assert stream.getvalue() == "" and not bar.shown
    for k in range(100):
        now[0] = 2.0 + k / 10.0
        bar(10.0 + k * 0.5, 60.0)
    assert bar.shown and "spinup" in stream.getvalue() and "%|" in stream.getvalue()
    bar.close("success")
    assert stream.getvalue().endswith("\n") and "success" in stream.getvalue()
    bar.close()
    silent = io.StringIO()
    quiet = ProgressBar("x", 1.0, stream=silent)  # not a TTY
    quiet(0.5, 1.0)
    quiet.close()
    assert silent.getvalue() == ""
