"""The C backend (issue 23) integrates the same equations as the NumPy backend, and builds safely.

The reference of every compiled run is the NumPy backend (generated NumPy kernels + SciPy's DOP853),
an independent implementation of the right-hand side: the C kernels are printed from the loop IR of
derive/loops.py and the loads are evaluated from the load table in C. Both use the same method and
tolerance, so their trajectories differ by the integration error only (the C loop returns to Python
about 20 times per run, so its step sequence differs slightly from SciPy's): at a tight tolerance a
missing term, a sign or a load would show as a far larger gap.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexbeam
from flexbeam.runtime import cbackend
from flexbeam.errors import OptionError
from flexbeam.scenes.profiles import CosineTorque
from flexbeam.scenes import PointMoment, Scene, builtin_scene

pytestmark = pytest.mark.skipif(cbackend.find_compiler() is None, reason="no C compiler")

ROOT = Path(__file__).resolve().parents[1]

SCENES = {
    "transport": lambda: builtin_scene("transport", t_end=30.0),
    "spinup": lambda: builtin_scene("spinup", fac=0.8, t_end=15.0),
    "freespin": lambda: builtin_scene("freespin", fac=0.8, t_end=15.0),
    "endpulse": lambda: builtin_scene("endpulse", t_end=8.0),
}
#: (model, keywords): Un and F with integrated axial dofs, F with reduced ones too
MODELS = [("Un", {"n_axial": 1, "axial": "dynamic"}), ("Sz", {}), ("F", {"n_axial": 2, "axial": "dynamic"}),
          ("F", {"n_axial": 2, "axial": "reduced"})]


def _both(scene, model, **kw):
    a = flexbeam.simulate(scene, model, method="DOP853", backend="numpy", **kw)
    b = flexbeam.simulate(scene, model, method="DOP853", backend="c", **kw)
    assert a.backend == "numpy" and b.backend == "c"
    return a, b


def _close(a, b, tol=1e-8, same_work=True):
    assert a.status == b.status == "success", (a.message, b.message)
    assert np.array_equal(a.t, b.t)
    scale = 1.0 + np.max(np.abs(a.nu), axis=0)
    assert np.max(np.abs(a.nu - b.nu) / scale) < tol
    assert np.max(np.abs(a.nud - b.nud) / (1.0 + np.max(np.abs(a.nud), axis=0))) < 100 * tol
    for p in a.points:
        assert np.max(np.abs(a.points[p] - b.points[p])) < tol * 10  # metres
    # the outputs of the samples (C: fb_samples and the generated output kernels; NumPy: its kernels)
    for x, y in ((a.energy, b.energy), (a.angular_momentum, b.angular_momentum)):
        assert np.max(np.abs(x - y)) <= tol * 10 * (1.0 + np.max(np.abs(x)))
    if same_work:  # the same method: about the same work (the C loop returns to Python ~20 times per
        # segment for progress: each return may cost one shortened step, 13 evaluations)
        assert abs(b.nfev - a.nfev) <= 0.1 * a.nfev + 13 * 21
    else:  # across sample instants the C loop keeps its step size where SciPy starts afresh
        assert b.nfev <= 1.1 * a.nfev


@pytest.mark.parametrize("scene", list(SCENES))
@pytest.mark.parametrize("model,kw", MODELS, ids=["Un", "Sz", "F", "F-reduced"])
def test_c_equals_numpy_on_the_builtin_scenes(scene, model, kw):
    sc = SCENES[scene]()
    if scene != "endpulse" and kw.get("axial") == "dynamic":
        kw = dict(kw, rtol=1e-9)  # integrated axial dofs: the stiff modes set the steps (keep it short)
        sc = dataclasses.replace(sc, t_end=min(sc.t_end, 5.0))
    kw = {"rtol": 1e-10, **kw}
    a, b = _both(sc, model, n_bending=3, **kw)
    _close(a, b, tol=100 * kw["rtol"])
    # the loads did act (not a comparison of two resting beams)
    assert np.max(np.abs(a.nu[:, 2:])) > 1e-3


@pytest.mark.parametrize("kw", [{"n_axial": 2, "axial": "dynamic"}, {"n_axial": 2, "axial": "reduced"}, {}],
                         ids=["dynamic", "reduced", "no-axial"])
def test_c_equals_numpy_with_relief_on_the_towed_beam(kw):
    """F + relief on the towed beam (a dead end force along the axis and a mode-1 perturbation) in C:
    the load kernel's C̄ terms set the bending frequency (docs/crosscheck.md), the point kernel's
    ½ηᵀC̄η shifts every point; backend 'auto' chooses C for it now (the tests' default is NumPy:
    FLEXBEAM_BACKEND is cleared here)."""
    sc = builtin_scene("towed", force=2000.0, t_end=10.0)
    eff = FR if kw else FR - {"axial"}
    a = flexbeam.simulate(sc, effects=eff, method="DOP853", backend="numpy", rtol=1e-10, n_bending=4, **kw)
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("FLEXBEAM_BACKEND", raising=False)
        b = flexbeam.simulate(sc, effects=eff, method="DOP853", rtol=1e-10, n_bending=4, **kw)
    assert b.backend == "c"
    _close(a, b, tol=1e-8)
    # the relief terms are in play: without them the run is far from these
    c = flexbeam.simulate(sc, effects=eff - {"relief"}, method="DOP853", rtol=1e-10, n_bending=4, **kw)
    assert np.max(np.abs(c.nu[:, 3:] - b.nu[:, 3:])) > 1e3 * np.max(np.abs(a.nu[:, 3:] - b.nu[:, 3:]))


@pytest.mark.parametrize("method,kw", [("Radau", {"n_axial": 2, "axial": "dynamic"}), ("RK45", {}),
                                       ("BDF", {"n_axial": 2, "axial": "reduced"})], ids=["Radau", "RK45", "BDF-reduced"])
def test_scipy_solvers_on_the_c_backend_use_the_c_right_hand_side(method, kw, monkeypatch):
    """backend='c' with one of SciPy's solvers: the right-hand side is the C one (fb_deriv, spied on
    here), the Jacobian of the implicit methods the generated one, and the run equals NumPy's."""
    calls = []
    real = cbackend.Library.deriv_fn

    def spy(self, *a, **k):
        calls.append(a)
        return real(self, *a, **k)

    monkeypatch.setattr(cbackend.Library, "deriv_fn", spy)
    sc = builtin_scene("transport", t_end=20.0)
    a = flexbeam.simulate(sc, "F" if kw else "Sz", method=method, backend="numpy", rtol=1e-9, n_bending=3, **kw)
    b = flexbeam.simulate(sc, "F" if kw else "Sz", method=method, backend="c", rtol=1e-9, n_bending=3, **kw)
    assert b.backend == "c" and len(calls) == 1
    assert a.nfev == b.nfev or abs(a.nfev - b.nfev) <= 0.02 * a.nfev  # the same steps up to round-off
    _close(a, b, tol=1e-7)


def test_c_closed_loop_slew_equals_numpy():
    """Closed loop: the C run stops at every sample instant, Python updates the held command (the
    placeholder loads of the load table are rewritten in place) and the C run goes on."""
    sc = builtin_scene("slew", t_end=20.0)
    a, b = _both(sc, "Sz", n_bending=3, rtol=1e-10)
    _close(a, b, same_work=False)
    assert abs(a.nu[-1, 2]) > 0.1  # it did slew


def test_c_point_moment_equals_numpy():
    from flexbeam.structure.modes import Beam

    beam = Beam(length=10.0, mass=12.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)
    sc = Scene(name="pm", description="", beam=beam, t_end=15.0, dt_out=0.05,
               point_moments=(PointMoment(2.0, CosineTorque(16.0, 15.0), "wheel"),))
    a, b = _both(sc, "Sz", n_bending=3, rtol=1e-10)
    _close(a, b)
    assert np.max(np.abs(a.nu[:, 3:])) > 1e-4


def test_c_divergence_is_a_status_with_partial_result():
    sc = builtin_scene("freespin", fac=3.0, t_end=60.0)
    a, b = _both(sc, "Sz", n_bending=2)
    assert a.status == b.status == "diverged"
    assert 0.5 < b.t[-1] < 60.0 and len(b.t) > 5 and np.all(np.isfinite(b.nu))
    assert abs(b.t[-1] - a.t[-1]) <= max(0.2, 0.05 * a.t[-1])


FR = flexbeam.PRESETS["F"] | {"relief"}  # F + the mean of w_c (issue 22)


@pytest.mark.parametrize("effects", [flexbeam.PRESETS["F"], FR], ids=["F", "FR"])
def test_c_rhs_equals_numpy_rhs_with_loads(effects):
    """One evaluation of the C right-hand side at a random state equals the NumPy model's (with relief:
    the load kernel's C̄ terms, Σ b_x C̄ η and ½ Σ b_y ηᵀC̄η, on the transport thrusters)."""
    from flexbeam.runtime import fast
    from flexbeam.runtime.simulate import _Loads, _RHS

    sc = builtin_scene("transport", t_end=30.0)
    mdl = flexbeam.load_model(effects=effects, n_axial=2, n_bending=4)
    lib = cbackend.library(mdl.module.__name__)
    rng = np.random.default_rng(1)
    y = rng.normal(scale=0.1, size=2 * mdl.n)
    for t in (0.5, 3.0, 201.0):
        ref = _RHS(mdl, _Loads(sc, mdl))(t, y)
        got = lib.deriv(mdl, fast.loads(sc, mdl), t, y)
        assert np.allclose(got, ref, rtol=1e-11, atol=1e-11 * np.max(np.abs(ref)))


# -- building and caching ---------------------------------------------------------------------------
MODULE = "flexbeam_generated.eom_ickr"


def test_library_is_cached_by_content_and_rebuilt_when_the_source_changes(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXBEAM_CACHE", str(tmp_path))
    monkeypatch.setattr(cbackend, "_LIBS", {})
    lib = cbackend.library(MODULE, notice=False)
    first = lib.path
    assert first.parent == tmp_path / "c" and first.exists()
    mtime = first.stat().st_mtime_ns
    monkeypatch.setattr(cbackend, "_LIBS", {})
    assert cbackend.library(MODULE, notice=False).path == first and first.stat().st_mtime_ns == mtime  # loaded
    # a changed integrator source (here: one more comment line) is another library
    changed = tmp_path / "dop853.c"
    changed.write_text(cbackend.INTEGRATOR.read_text() + "\n/* changed */\n")
    monkeypatch.setattr(cbackend, "INTEGRATOR", changed)
    second = cbackend.library(MODULE, notice=False).path
    assert second != first and second.exists()
    assert not [p for p in (tmp_path / "c").iterdir() if p.name.startswith(".")]  # no temporary left


def test_concurrent_builds_of_one_model_are_safe(tmp_path):
    code = ("import sys; from flexbeam.runtime import cbackend; lib = cbackend.library(sys.argv[1], notice=False); "
            "print(lib.path)")
    env = dict(os.environ, FLEXBEAM_CACHE=str(tmp_path))
    procs = [subprocess.Popen([sys.executable, "-c", code, "flexbeam_generated.eom_ckr"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    paths = {o[0].strip() for o in outs}
    assert len(paths) == 1
    files = list((tmp_path / "c").iterdir())
    assert [f.name for f in files] == [Path(paths.pop()).name]


def test_build_notice_is_one_line_on_stderr(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FLEXBEAM_CACHE", str(tmp_path))
    monkeypatch.delenv("FLEXBEAM_PROGRESS", raising=False)
    monkeypatch.setattr(cbackend, "_LIBS", {})
    cbackend.library(MODULE)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "building the C backend of eom_ickr" in err


def test_no_compiler_falls_back_to_numpy_with_one_line(monkeypatch, capsys):
    import importlib

    sim = importlib.import_module("flexbeam.runtime.options")

    monkeypatch.setattr(cbackend, "find_compiler", lambda: None)
    monkeypatch.setattr(sim, "_NOTED", set())
    monkeypatch.delenv("FLEXBEAM_BACKEND", raising=False)
    sc = builtin_scene("endpulse", t_end=1.0)
    res = flexbeam.simulate(sc, "Sz", n_bending=2)
    assert res.backend == "numpy"
    err = capsys.readouterr().err
    assert "no C compiler found" in err and err.count("no C compiler") == 1
    with pytest.raises(OptionError, match="backend 'c' is not available"):
        flexbeam.simulate(sc, "Sz", n_bending=2, backend="c")


def test_failed_build_shows_the_compiler_stderr(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXBEAM_CACHE", str(tmp_path))
    monkeypatch.setattr(cbackend, "_LIBS", {})
    monkeypatch.setattr(cbackend, "source_text", lambda m: "int broken(void) { return undefined_name; }\n")
    with pytest.raises(cbackend.CBuildError, match="undefined_name"):
        cbackend.library(MODULE, notice=False)
    assert not list((tmp_path / "c").iterdir())


def test_default_backend_is_c_where_a_compiler_exists(monkeypatch):
    monkeypatch.delenv("FLEXBEAM_BACKEND", raising=False)
    res = flexbeam.simulate(builtin_scene("endpulse", t_end=1.0), "Sz", n_bending=2)
    assert res.backend == "c"
    monkeypatch.setenv("FLEXBEAM_BACKEND", "numpy")
    assert flexbeam.simulate(builtin_scene("endpulse", t_end=1.0), "Sz", n_bending=2).backend == "numpy"


def test_generated_c_kernels_exist_and_are_stamped():
    gen = ROOT / "generated"
    cs = sorted(gen.glob("eom_*.c"))
    hub = [p for p in cs if p.name.startswith("eom_hub_")]
    assert len(cs) == 160 and len(hub) == 64  # every free-beam model (96, relief included) and the hub's
    for p in cs[::7] + [gen / "eom_aickfrm.c", gen / "eom_ickfm.c"]:
        text = p.read_text()
        assert "DO NOT EDIT" in text and "content hash" in text and "SymPy" in text
        assert "fb_rhs_into" in text and ("FB_HUB 1" in text) == (p in hub)
        relief = p not in hub and "m" in p.stem.split("_", 1)[1]
        assert ("FB_RELIEF 1" in text) == relief
        if p not in hub:
            assert "fb_load_projection_body_into" in text and "fb_point_uv_into" in text
            assert ("fb_reduced_system_into" in text) == ("FB_AXIAL 1" in text)


def test_hub_default_backend_is_the_c_kernels_where_a_compiler_exists(monkeypatch):
    sc = builtin_scene("kane", t_end=1.0)
    monkeypatch.delenv("FLEXBEAM_BACKEND", raising=False)
    assert flexbeam.simulate(sc, "Sz", n_bending=3).backend == "c"
    monkeypatch.setenv("FLEXBEAM_BACKEND", "numpy")
    assert flexbeam.simulate(sc, "Sz", n_bending=3).backend == "numpy"
    monkeypatch.delenv("FLEXBEAM_BACKEND")
    monkeypatch.setattr(cbackend, "find_compiler", lambda: None)
    assert flexbeam.simulate(sc, "Sz", n_bending=3).backend == "numpy"


@pytest.mark.parametrize("model,kw", [("F", {"n_axial": 2}), ("Sz", {})], ids=["F", "Sz"])
def test_hub_run_on_c_kernels_equals_numpy(model, kw):
    """A hub scene (Kane's spin-up) with the appendage kernel in C (generated eom_hub_*.c, csrc/hub.c)
    and SciPy's solver equals the NumPy kernels' run: same solver, same steps, kernels equal to round-off."""
    from flexbeam.scenes.hub import kane_scene
    from flexbeam.runtime.simulate import simulate

    sc = kane_scene(t_end=4.0)
    a = simulate(sc, model, n_bending=3, rtol=1e-10, atol=1e-10, backend="numpy", **kw)
    b = simulate(sc, model, n_bending=3, rtol=1e-10, atol=1e-10, backend="c", **kw)
    assert a.backend == "numpy" and b.backend == "c" and a.status == b.status == "success"
    assert np.array_equal(a.t, b.t)
    assert np.max(np.abs(a.nu - b.nu)) <= 1e-8 * (1.0 + np.max(np.abs(a.nu)))
    assert np.max(np.abs(a.nu[:, 3:])) > 1e-4  # the appendage did bend


def test_stale_library_is_refused_with_a_clear_error(tmp_path, monkeypatch):
    """A library whose struct layout (fb_abi) is not the runtime's is refused, not called."""
    monkeypatch.setenv("FLEXBEAM_CACHE", str(tmp_path))
    monkeypatch.setattr(cbackend, "_LIBS", {})
    monkeypatch.setattr(cbackend, "ABI", cbackend.ABI + 1)
    with pytest.raises(cbackend.CBuildError, match="stale C library"):
        cbackend.library(MODULE, notice=False)


def test_cli_failed_build_is_one_message_without_traceback(tmp_path):
    env = dict(os.environ, FLEXBEAM_CACHE=str(tmp_path), CC="false")  # a "compiler" that always fails
    p = subprocess.run([sys.executable, "-m", "flexbeam.cli", "simulate", "endpulse", "--model", "Sz", "--n-bending", "2",
                        "--set", "t_end=0.5", "--backend", "c", "--out", str(tmp_path / "r.csv"), "--no-progress"],
                       capture_output=True, text=True, env=env)
    assert p.returncode != 0
    assert "the C compiler failed on eom_ickr" in p.stderr and "Traceback" not in p.stderr
