"""Linearised models about the steady spin (flexbeam.tools.linear) and the Campbell diagram.

The references are independent of the linearisation code: closed forms from the modal integrals
(generalized eigenproblems of the K55/M55 blocks written out by hand), central differences of the
nonlinear generated right-hand side, and the growth rate fitted to a nonlinear run.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
import scipy.linalg as sl

import flexbeam
from flexbeam.cli import main
from flexbeam.errors import OptionError
from flexbeam.tools.linear import campbell, linearize, parse_spin_rates, relative_equilibrium
from flexbeam.scenes import builtin_scene

F_NO_AXIAL = ("inertial", "centrifugal", "coriolis", "foreshortening", "rotary")


def _closed_form(I, W, foreshortening: bool):
    """ω_k(Ω) from K55 = Kφ + Ω²(G − Mφφ − Rφφ) (G only with foreshortening), M55 = Mφφ + Rφφ;
    the θ row decouples from η at η = 0 (no axial dofs), so this is the whole bending problem."""
    M55 = I.Mphiphi + I.Rphiphi
    out = []
    for w in W:
        K55 = I.Kphi - w * w * M55 + (w * w * I.G if foreshortening else 0.0)
        lam = sl.eigh(0.5 * (K55 + K55.T), 0.5 * (M55 + M55.T), eigvals_only=True)
        out.append(lam)
    return np.array(out)  # ω² (may be negative)


# -- closed forms ------------------------------------------------------------------------------
def test_sz_frequencies_follow_the_closed_form():
    mdl = flexbeam.load_model("Sz", n_bending=4)
    I = mdl.integrals
    W = np.linspace(0.0, 1.25, 26)
    d = campbell(mdl, W)
    w2 = _closed_form(I, W, foreshortening=False)
    np.testing.assert_allclose(d.frequency ** 2, w2, rtol=1e-9, atol=1e-9)
    # the derived form: K55 - Ω² M55 with the same M55 => ω_k(Ω)² = ω̃_k² − Ω² for every mode
    np.testing.assert_allclose(d.frequency ** 2 + W[:, None] ** 2, np.broadcast_to(d.frequency[:1] ** 2, d.frequency.shape), rtol=1e-9)
    # one-mode form with the rotary-inertia correction r = R11 (Mφφ = I): ω² = ω_1²/(1+r) − Ω²
    w1 = mdl.frequencies["bending"][0]           # Euler-Bernoulli (closed-form root), no rotary inertia
    r = I.Rphiphi[0, 0]
    np.testing.assert_allclose(d.frequency[:, 0] ** 2, (w1 ** 2 - W ** 2 * (1 + r)) / (1 + r), rtol=1e-6, atol=1e-9)
    assert d.frequency[0, 0] < w1                # rotary inertia lowers the frequency
    assert np.all(d.growth_rate == 0.0)


def test_sz_theta_dot_decouples_from_bending_at_eta_zero():
    lin = linearize("Sz", 1.1, inputs=["torque"], outputs=["theta_dot"], n_bending=4)
    s = list(lin.states)
    td = s.index("theta_dot")
    eta = [s.index(f"eta{k}") for k in range(1, 5)]
    etad = [s.index(f"eta{k}_dot") for k in range(1, 5)]
    A = lin.A
    scale = np.abs(A).max()
    assert np.abs(A[td, eta + etad]).max() < 1e-12 * scale
    assert np.abs(A[np.ix_(etad, [td])]).max() < 1e-12 * scale
    # the torque spins the rigid body only: θ̈ = τ / J0 (η rows get Sxφ ≈ 0)
    assert lin.B[td, 0] == pytest.approx(1.0 / lin.model.integrals.J0, rel=1e-12)
    assert np.abs(lin.B[etad, 0]).max() < 1e-12 / lin.model.integrals.J0


def test_sz_growth_rate_above_critical():
    mdl = flexbeam.load_model("Sz", n_bending=4)
    wc = mdl.critical_spin_rate
    W = np.array([1.3, 1.6, 2.0, 2.5])
    d = campbell(mdl, W)
    lam2 = _closed_form(mdl.integrals, W, foreshortening=False)[:, 0]
    assert np.all(lam2 < 0)
    np.testing.assert_allclose(d.growth_rate[:, 0], np.sqrt(-lam2), rtol=1e-9)
    np.testing.assert_allclose(d.growth_rate[:, 0], np.sqrt(W ** 2 - wc ** 2), rtol=1e-8)
    # one-mode form: σ² = Ω² − ω_1²/(1+r)
    w1, r = mdl.frequencies["bending"][0], mdl.integrals.Rphiphi[0, 0]
    np.testing.assert_allclose(d.growth_rate[:, 0], np.sqrt(W ** 2 - w1 ** 2 / (1 + r)), rtol=1e-6)
    assert np.all(d.frequency[:, 0] == 0.0)
    assert np.all(d.growth_rate[:, 1:] == 0.0)   # the higher modes stay stable


def test_f_branch_has_the_G_term():
    W = np.linspace(0.0, 2.5, 11)
    fx = flexbeam.load_model(F_NO_AXIAL, n_bending=4)
    d = campbell(fx, W)
    w2 = _closed_form(fx.integrals, W, foreshortening=True)
    np.testing.assert_allclose(d.frequency ** 2, w2, rtol=1e-9)
    assert np.all(d.growth_rate == 0.0)
    # stiffening: ω_1² − ω_1(0)² ≈ Ω²(G11 − 1 − R11)/(1+R11) (one mode), G11 ≈ 3.05
    I = fx.integrals
    g = (I.G[0, 0] - 1 - I.Rphiphi[0, 0]) / (1 + I.Rphiphi[0, 0])
    # (mode 1 couples to mode 3 through G13: the one-mode form holds to first order in Ω², 1 % at 2.5 rad/s)
    lo = W <= 1.0
    np.testing.assert_allclose(d.frequency[lo, 0] ** 2 - d.frequency[0, 0] ** 2, W[lo] ** 2 * g, rtol=4e-3)
    rel = (d.frequency[1:, 0] ** 2 - d.frequency[0, 0] ** 2) / (W[1:] ** 2 * g) - 1
    assert abs(rel[0]) < 3e-4 and abs(rel[0]) < abs(rel[3]) / 10       # the deviation is O(Ω²)
    assert d.frequency[-1, 0] ** 2 - d.frequency[0, 0] ** 2 == pytest.approx(W[-1] ** 2 * g, rel=0.02)
    # full F (2 axial modes): the axial dofs (stretch q*, Coriolis coupling) shift it only slightly
    dF = campbell(flexbeam.load_model("F", n_axial=2, n_bending=4), W)
    np.testing.assert_allclose(dF.frequency[0], d.frequency[0], rtol=1e-12)
    np.testing.assert_allclose(dF.frequency, d.frequency, rtol=1e-3)   # measured: 2.0e-4 at most
    assert not np.allclose(dF.frequency[1:], d.frequency[1:], rtol=1e-6)   # ... but they do enter


def test_branches_follow_continuity_from_rest():
    """A grid that does not start at 0, in any order, gives the same branches."""
    mdl = flexbeam.load_model("Z", n_axial=2, n_bending=3)
    W = np.array([2.0, 0.7, 1.5])
    d = campbell(mdl, W)
    ref = campbell(mdl, np.sort(W))
    for i, w in enumerate(W):
        j = int(np.where(np.sort(W) == w)[0][0])
        np.testing.assert_array_equal(d.frequency[i], ref.frequency[j])
        np.testing.assert_array_equal(d.growth_rate[i], ref.growth_rate[j])
    assert d.growth_rate[0, 0] > 0 and d.growth_rate[1, 0] == 0.0


# -- against the nonlinear equations -----------------------------------------------------------
def _full_state(lin, x, theta0=0.3):
    mdl = lin.model
    n = mdl.n
    nu, nud = lin.nu0.copy(), lin.nud0.copy()
    nu[2] = theta0
    s = list(lin.states)
    for k, name in enumerate(s):
        if name == "theta":
            nu[2] += x[k]
        elif name == "theta_dot":
            nud[2] += x[k]
        elif name.endswith("_dot"):
            nud[mdl.coordinate_names().index(name[:-4])] += x[k]
        else:
            nu[mdl.coordinate_names().index(name)] += x[k]
    return nu, nud


def _xdot(lin, x, u, stations):
    """Reduced state derivative from the full nonlinear generated equations + loads."""
    mdl = lin.model
    nu, nud = _full_state(lin, x)
    M, f = mdl.rhs(nu, nud)
    P = mdl.points(stations)
    b = np.zeros((len(stations), 2))
    b[0, 1] = u[1]                  # force_y at stations[0]
    b[1, 0] = u[2]                  # force_x at stations[1]
    F = mdl.module.load_projection_body(nu, P, b)
    F[2] += u[0]                    # torque
    nudd = np.linalg.solve(M, f + F)
    out = []
    for name in lin.states:
        if name == "theta":
            out.append(nud[2] - lin.nud0[2])
        elif name == "theta_dot":
            out.append(nudd[2])
        elif name.endswith("_dot"):
            out.append(nudd[mdl.coordinate_names().index(name[:-4])])
        else:
            out.append(nud[mdl.coordinate_names().index(name)])
    return np.array(out)


@pytest.mark.parametrize("name,na,w", [("F", 2, 1.4), ("Sz", 0, 0.9), ("Z", 2, 1.6), ("Un", 1, 0.5)])
def test_A_B_C_match_central_differences(name, na, w):
    mdl = flexbeam.load_model(name, n_axial=na or None, n_bending=3)
    st = [70.0, -100.0]
    lin = linearize(mdl, w, inputs=["torque", ("force_y", st[0]), f"force_x@{st[1]}"],
                    outputs=["theta", ("deflection", "right"), ("deflection", 30.0), "theta_dot", "eta2"]
                    + ([("axial", 100.0)] if na else []))
    nx, nu_ = lin.A.shape[0], lin.B.shape[1]
    x0, u0 = np.zeros(nx), np.zeros(nu_)
    assert np.abs(_xdot(lin, x0, u0, st)).max() < 1e-10       # an equilibrium of the nonlinear equations
    h = 1e-5
    A = np.column_stack([(_xdot(lin, h * e, u0, st) - _xdot(lin, -h * e, u0, st)) / (2 * h) for e in np.eye(nx)])
    B = np.column_stack([(_xdot(lin, x0, h * e, st) - _xdot(lin, x0, -h * e, st)) / (2 * h) for e in np.eye(nu_)])
    np.testing.assert_allclose(lin.A, A, rtol=1e-6, atol=1e-7 * np.abs(A).max())
    np.testing.assert_allclose(lin.B, B, rtol=1e-6, atol=1e-7 * np.abs(B).max())
    # outputs: rotating-frame displacements of the generated point positions
    xs = [100.0, 30.0, 100.0]

    def y(x):
        nu, nud = _full_state(lin, x)
        r = mdl.point_positions(nu, mdl.points(xs))
        c, s = math.cos(nu[2]), math.sin(nu[2])
        rel = r - nu[:2]
        body = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
        nu0 = lin.nu0.copy()
        nu0[2] = 0.3
        r0 = mdl.point_positions(nu0, mdl.points(xs)) - nu0[:2]
        c0, s0 = math.cos(0.3), math.sin(0.3)
        body0 = np.column_stack([c0 * r0[:, 0] + s0 * r0[:, 1], -s0 * r0[:, 0] + c0 * r0[:, 1]])
        d = body - body0
        out = [nu[2] - 0.3, d[0, 1], d[1, 1], nud[2] - w, nu[mdl.coordinate_names().index("eta2")]]
        return np.array(out + ([d[2, 0]] if na else []))

    C = np.column_stack([(y(h * e) - y(-h * e)) / (2 * h) for e in np.eye(nx)])
    np.testing.assert_allclose(lin.C, C, rtol=1e-6, atol=1e-8)
    assert lin.D.shape == (C.shape[0], nu_) and not lin.D.any()
    assert lin.states[0] == "theta"
    assert "theta" not in linearize(mdl, w, outputs=["theta_dot"]).states   # only when asked for


def test_equilibrium_stretch_is_the_centrifugal_one():
    mdl = flexbeam.load_model("F", n_axial=3, n_bending=2)
    w = 2.0
    nu, nud = relative_equilibrium(mdl, w)
    I = mdl.integrals
    q = np.linalg.solve(I.Kpsi - w * w * I.Mpsipsi, w * w * I.Sxpsi)
    np.testing.assert_allclose(nu[3:6], q, rtol=1e-12)
    assert nud[2] == w and not nu[6:].any()


def test_growth_rate_matches_a_nonlinear_run():
    """Sz freespin above the critical rate: fit the log of the tip deflection (rotating frame)."""
    fac = 1.3
    scene = builtin_scene("freespin", fac=fac, perturbation=1e-4, t_end=10.0)
    res = flexbeam.simulate(scene, "Sz", n_bending=2, backend="numpy", rtol=1e-10, atol=1e-12)
    assert res.ok
    c = res.columns()
    th = c["theta"]
    v = -np.sin(th) * (c["xr"] - c["xc"]) + np.cos(th) * (c["yr"] - c["yc"])
    win = (c["t"] >= 4.0) & (c["t"] <= 10.0)
    slope = np.polyfit(c["t"][win], np.log(np.abs(v[win])), 1)[0]
    omega0 = scene.initial.omega
    sigma = campbell(res.model, [omega0]).growth_rate[0, 0]
    assert sigma > 0.5
    # cosh(σt) ≈ e^{σt}/2 on the window (e^{-2σt} < 3e-4): the fitted slope is σ
    assert slope == pytest.approx(sigma, rel=5e-4)
    assert np.abs(v).max() < 5.0            # still small (linear regime)


# -- python-control ----------------------------------------------------------------------------
def test_to_control():
    control = pytest.importorskip("control")
    lin = linearize("F", 1.0, inputs=["torque", ("force_y", "right")], outputs=["theta_dot", "deflection@right"],
                    n_axial=2, n_bending=3)
    sys = lin.to_control()
    assert isinstance(sys, control.StateSpace)
    np.testing.assert_array_equal(sys.A, lin.A)
    np.testing.assert_array_equal(sys.B, lin.B)
    assert list(sys.input_labels) == ["torque", "force_y@right"]
    assert list(sys.output_labels) == ["theta_dot", "deflection@right"]
    assert list(sys.state_labels) == list(lin.states)
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(lin.eigenvalues()), atol=1e-9)


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs,match", [
    (dict(spin_rate=-1.0), "spin_rate = -1.0 is not allowed"),
    (dict(spin_rate=float("nan")), "finite number"),
    (dict(spin_rate=1.0, inputs=["thrust"]), "unknown input 'thrust'"),
    (dict(spin_rate=1.0, outputs=["tip"]), "unknown output 'tip'"),
    (dict(spin_rate=1.0, inputs=[("force_y", 120.0)]), "station x = 120 m is off the beam"),
    (dict(spin_rate=1.0, outputs=["deflection@-101"]), "station x = -101 m is off the beam"),
    (dict(spin_rate=1.0, outputs=["deflection"]), "needs a station"),
    (dict(spin_rate=1.0, inputs=[("point_moment", 150.0)]), "station x = 150 m is off the beam"),
    (dict(spin_rate=1.0, inputs=["point_moment"]), "needs a station"),
    (dict(spin_rate=1.0, inputs=["generalized@eta7"]), "has the coordinates"),
    (dict(spin_rate=1.0, outputs=[("axial", 0.0)]), "no axial dofs"),
])
def test_bad_input_is_a_clear_option_error(kwargs, match):
    with pytest.raises(OptionError, match=match):
        linearize("Sz", n_bending=3, **kwargs)


def test_point_moment_input_is_the_limit_of_a_force_couple():
    """B of ('point_moment', x) (generated load_projection_moment) equals the limit of a couple of
    body forces ±1/(2d) at x ± d, (B(force_y@x+d) - B(force_y@x-d))/(2d), to O(d²) (at rest, where
    the moment arm has no axial stretch)."""
    x0 = 37.0
    lin = linearize("F", 0.0, inputs=[("point_moment", x0)], outputs=["theta_dot"], n_bending=3, n_axial=1)
    assert lin.inputs == ("point_moment@37",)
    errs = []
    for d in (0.5, 0.25):
        pair = linearize("F", 0.0, inputs=[("force_y", x0 - d), ("force_y", x0 + d)], outputs=["theta_dot"],
                         n_bending=3, n_axial=1)
        Bc = (pair.B[:, 1] - pair.B[:, 0]) / (2 * d)
        errs.append(np.max(np.abs(Bc - lin.B[:, 0])) / np.max(np.abs(lin.B[:, 0])))
    assert errs[1] < 1e-3 and 3.0 < errs[0] / errs[1] < 5.0


def test_a_lone_input_or_output_needs_no_list():
    lin = linearize("Sz", 1.0, inputs=("force_y", "right"), outputs=("deflection", "right"), n_bending=2)
    assert lin.inputs == ("force_y@right",) and lin.outputs == ("deflection@right",)
    lin2 = linearize("Sz", 1.0, inputs=[("force_y", 100.0)], outputs=["deflection@100"], n_bending=2)
    np.testing.assert_array_equal(lin.B, lin2.B)
    np.testing.assert_array_equal(lin.C, lin2.C)
    assert linearize("Sz", 1.0, inputs="torque", outputs="eta1", n_bending=2).inputs == ("torque",)


def test_spin_rate_grid_parsing():
    np.testing.assert_allclose(parse_spin_rates("0:2.5:51")[:3], [0.0, 0.05, 0.1])
    assert parse_spin_rates("0:2.5:51").size == 51
    for bad in ("0:2.5", "a:b:c", "0:-1:3", "1,-2", "0:1:0"):
        with pytest.raises(OptionError, match="--spin-rates"):
            parse_spin_rates(bad)


# -- the CLI -----------------------------------------------------------------------------------
def test_cli_campbell_csv_and_plot(tmp_path, capsys):
    out, png = tmp_path / "c.csv", tmp_path / "c.png"
    assert main(["campbell", "--model", "Sz", "--n-bending", "3", "--spin-rates", "0:2.5:11",
                 "--out", str(out), "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert list(rows[0]) == ["spin_rate", "mode", "frequency", "growth_rate", "damping_ratio"]
    assert len(rows) == 33 and {r["mode"] for r in rows} == {"1", "2", "3"}
    mdl = flexbeam.load_model("Sz", n_bending=3)
    for r in rows:
        w, k = float(r["spin_rate"]), int(r["mode"])
        lam2 = _closed_form(mdl.integrals, [w], foreshortening=False)[0, k - 1]
        assert float(r["frequency"]) == pytest.approx(math.sqrt(max(lam2, 0.0)), rel=1e-9, abs=1e-9)
        assert float(r["growth_rate"]) == pytest.approx(math.sqrt(max(-lam2, 0.0)), rel=1e-9, abs=1e-9)
        # undamped: 0 on the stable branches, −1 (a real root growing) beyond the critical rate
        assert float(r["damping_ratio"]) == pytest.approx(0.0 if lam2 >= 0 else -1.0, abs=1e-9)
    # a scene's beam: a stiffer beam (E x 4) doubles the frequencies at rest
    out2 = tmp_path / "s.csv"
    assert main(["campbell", "freespin", "--set", "beam.youngs_modulus=7.2688e8", "--model", "Sz",
                 "--n-bending", "2", "--spin-rates", "0", "--out", str(out2)]) == 0
    rows2 = list(csv.DictReader(io.StringIO(out2.read_text())))
    assert float(rows2[0]["frequency"]) == pytest.approx(2 * float(rows[0]["frequency"]), rel=1e-9)


@pytest.mark.parametrize("argv,match", [
    (["--spin-rates", "0:-1:3"], "spin rates must be finite and >= 0"),
    (["--spin-rates", "fast"], "START:STOP:COUNT"),
    (["--plot", "x.svg"], "ending in .png"),
    (["nosuchscene"], "unknown scene"),
])
def test_cli_campbell_bad_input(tmp_path, capsys, argv, match):
    code = main(["campbell", "--model", "Sz", "--n-bending", "2", "--out", str(tmp_path / "c.csv")] + argv)
    assert code == 2
    assert match in capsys.readouterr().err


def test_linear_and_control_do_not_import_sympy():
    import subprocess
    import sys

    code = ("import sys, flexbeam, flexbeam.tools.linear\n"
            "lin = flexbeam.linearize('F', 1.0, n_axial=1, n_bending=2)\n"
            "flexbeam.tools.linear.campbell('Sz', [0.0, 1.5], n_bending=2)\n"
            "try:\n    lin.to_control()\nexcept flexbeam.OptionError:\n    pass\n"
            "print('sympy' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**__import__('os').environ, "FLEXBEAM_BACKEND": "numpy"})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_cli_campbell_takes_the_load_adapted_basis_and_says_what_it_leaves_out(tmp_path, capsys):
    """`flexbeam campbell slew --basis load-adapted`: the branches at rest are the Ritz frequencies of
    the scene's load-adapted basis (its wheel station), and the note names the scene's controller."""
    from flexbeam.runtime.options import scene_basis
    from flexbeam.scenes import builtin_scene

    out = tmp_path / "c.csv"
    sc = builtin_scene("slew", **{"sensor_x": 0.0})
    assert main(["campbell", "slew", "--effects", "inertial,centrifugal,coriolis", "--n-bending", "3", "--spin-rates", "0",
                 "--out", str(out)]) == 0
    note = capsys.readouterr().err
    assert "leaves out" in note and "controller" in note
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    eff = ["inertial", "centrifugal", "coriolis"]  # no section rotary inertia: the shapes' own frequencies at rest
    mdl = flexbeam.load_model(effects=eff, n_bending=3, beam=sc.beam)
    np.testing.assert_allclose([float(r["frequency"]) for r in rows], mdl.frequencies["bending"], rtol=1e-8)
    pm = tmp_path / "wheel.toml"
    pm.write_text('name = "wheel"\nt_end = 10.0\n[[load]]\ntype = "point_moment"\nx = 20.0\n'
                  'moment = {kind = "constant", value = 10.0}\n')
    out2 = tmp_path / "w.csv"
    assert main(["campbell", str(pm), "--basis", "load-adapted", "--effects", "inertial,centrifugal,coriolis", "--n-bending", "3",
                 "--spin-rates", "0", "--out", str(out2)]) == 0
    from flexbeam.scenes import load_scene

    la = flexbeam.load_model(effects=eff, n_bending=3, basis=scene_basis(load_scene(pm), "load-adapted"))
    rows2 = list(csv.DictReader(io.StringIO(out2.read_text())))
    np.testing.assert_allclose([float(r["frequency"]) for r in rows2], la.frequencies["bending"], rtol=1e-8)
    assert abs(la.frequencies["bending"][-1] - mdl.frequencies["bending"][-1]) > 1e-3  # a different basis
    assert "1 load" in capsys.readouterr().err
