"""The compiled backend integrates the same equations as the NumPy backend (issue 5).

The compiled DOP853 (flexbeam.fast: generated loop kernels, allocation-free step loop) uses SciPy's
tableau, error norm and step control; it returns to Python about 20 times per run (progress), so
its step sequence differs slightly from scipy's DOP853 and the two trajectories differ by their
integration errors. At a tight tolerance they must therefore agree to about that tolerance: a
difference in the equations (a term, a sign, a load) would show as a much larger gap. Scenes
cover every load path: dead (inertial) and follower (body) point forces, several forces at one
material point, smoothed ramps, cosine torques, pulses, linear tables, and generalized loads on
x, theta and a modal coordinate.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import flexbeam
from flexbeam import fast
from flexbeam.profiles import CosineTorque, Pulse, Table
from flexbeam.scenes import GeneralizedLoad, PointForce, builtin_scene

pytestmark = pytest.mark.skipif(not fast.HAVE_NUMBA, reason="numba not installed")


def _both(scene, model, **kw):
    a = flexbeam.simulate(scene, model, method="DOP853", backend="numpy", **kw)
    b = flexbeam.simulate(scene, model, method="DOP853", backend="numba", **kw)
    assert a.backend == "numpy" and b.backend == "numba"
    return a, b


def _custom_scene():
    sc = builtin_scene("endpulse", t_end=8.0)
    L = sc.beam.length
    forces = sc.point_forces + (
        PointForce(0.5 * L, "body", Table((0.0, 1.0, 3.0), (0.0, 20.0, 0.0)), Pulse(-15.0, 2.0, 4.0)),
        PointForce(-0.25 * L, "inertial", Pulse(10.0, 0.5, 1.5), Table((0.0, 2.0, 5.0), (5.0, -5.0, 0.0))),
    )
    gen = (GeneralizedLoad("theta", CosineTorque(2e3, 6.0)), GeneralizedLoad("x", Pulse(30.0, 0.0, 2.0)),
           GeneralizedLoad("eta2", Pulse(0.5, 1.0, 3.0)))
    return dataclasses.replace(sc, point_forces=forces, generalized=gen)


CASES = [
    ("transport", lambda: builtin_scene("transport", t_end=40.0), "Sz", {}),
    ("spinup", lambda: builtin_scene("spinup", fac=0.8, t_end=20.0), "Sz", {}),
    ("custom", _custom_scene, "Sz", {}),
    ("custom-F", _custom_scene, "F", {"n_axial": 2}),
]


@pytest.mark.parametrize("name,make,model,kw", CASES, ids=[c[0] for c in CASES])
def test_compiled_dop853_equals_scipy_dop853(name, make, model, kw):
    scene = make()
    a, b = _both(scene, model, n_bending=4, rtol=1e-11, **kw)
    assert a.status == b.status == "success"
    assert abs(b.nfev - a.nfev) <= 0.05 * a.nfev  # the same method: about the same work
    assert a.t.shape == b.t.shape and np.array_equal(a.t, b.t)
    scale = 1.0 + np.max(np.abs(a.nu), axis=0)
    assert np.max(np.abs(a.nu - b.nu) / scale) < 1e-9
    for p in a.points:
        assert np.max(np.abs(a.points[p] - b.points[p])) < 1e-9  # metres
    # the loads did act (the comparison is not between two resting beams)
    assert np.max(np.abs(a.nu[:, 3 + kw.get("n_axial", 0):])) > 1e-2


def test_compiled_backend_divergence_is_a_status_with_partial_result():
    """A diverging run (Sz far above the critical spin rate: the deflection passes L within
    seconds) ends with status 'diverged', not an exception, and keeps the finite samples computed
    so far -- on both backends, at about the same time."""
    sc = builtin_scene("freespin", fac=3.0, t_end=60.0)
    a, b = _both(sc, "Sz", n_bending=2)
    assert a.status == b.status == "diverged"
    assert 0.5 < b.t[-1] < 60.0 and len(b.t) > 5 and np.all(np.isfinite(b.nu))
    assert math.isclose(b.t[-1], a.t[-1], rel_tol=0.05, abs_tol=0.2)


def test_driver_cache_follows_the_generated_code():
    """The compiled driver embeds the generated kernels, and numba's disk cache only watches the
    driver file: its name must change with the generated module's text (make derive)."""
    import flexbeam_generated.eom_ickr as mod

    with open(mod.__file__, "rb") as fh:
        text = fh.read()
    name, src = fast.driver_source("eom_ickr", text)
    assert name.startswith("fast_eom_ickr_") and "flexbeam_generated.eom_ickr" in src
    assert fast.driver_source("eom_ickr", text) == (name, src)
    changed, _ = fast.driver_source("eom_ickr", text.replace(b"acc += ", b"acc += 1.0*", 1))
    assert changed != name
    assert fast.driver("flexbeam_generated.eom_ickr").__file__.endswith(name)


def test_default_method_follows_the_backend():
    """F on transport (axial dofs at rest, moved by the loads): Radau on the NumPy backend, the
    compiled DOP853 on the numba backend -- and the two agree (both resolve the same equations)."""
    sc = builtin_scene("transport", t_end=20.0)
    a = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, backend="numpy")
    b = flexbeam.simulate(sc, "F", n_axial=2, n_bending=4, backend="numba")
    assert (a.method, a.backend) == ("Radau", "numpy") and "stiff" in a.method_reason
    assert (b.method, b.backend) == ("DOP853", "numba") and "compiled explicit" in b.method_reason
    for p in a.points:
        assert np.max(np.abs(a.points[p] - b.points[p])) < 1e-5  # metres, at rtol 1e-8


def test_compiled_jacobian_matches_finite_differences_with_loads():
    """The compiled Jacobian (generated residual and load Jacobians, plus the rotation of the dead
    forces into the body frame) equals central differences of the compiled right-hand side, at a
    time when the transport thrusters act (dead and follower forces)."""
    from flexbeam.model import load_model

    sc = builtin_scene("transport")
    m = load_model("F", n_axial=2)
    drv = fast.driver(m.module.__name__)
    I = fast.integral_tuple(m.integrals)
    LD = fast.load_tuple(fast.compile_loads(sc, m))
    rng = np.random.default_rng(5)
    y = rng.normal(size=2 * m.n) * 0.1
    y[2] = 0.7
    assert np.max(np.abs(drv.deriv(3.0, y, m.n, I, LD, 1e300)[:3] - y[m.n:m.n + 3])) == 0.0
    J = drv.jacobian(3.0, y, m.n, I, LD, 1e300)
    h = 1e-6
    Jfd = np.empty_like(J)
    for k in range(2 * m.n):
        e = np.zeros(2 * m.n)
        e[k] = h
        Jfd[:, k] = (drv.deriv(3.0, y + e, m.n, I, LD, 1e300) - drv.deriv(3.0, y - e, m.n, I, LD, 1e300)) / (2 * h)
    assert np.max(np.abs(J - Jfd)) < 1e-8 * np.max(np.abs(J))
    # the loads matter at this state: without them the Jacobian differs
    LD0 = fast.load_tuple(fast.compile_loads(builtin_scene("freespin"), m))
    assert np.max(np.abs(J - drv.jacobian(3.0, y, m.n, I, LD0, 1e300))) > 1e-6 * np.max(np.abs(J))
