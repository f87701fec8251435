"""The symbolic derivation (derive/): print corrections of the seed, reproducibility, layering."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

sp = pytest.importorskip("sympy")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from derive import __main__ as derive_main  # noqa: E402
from derive import codegen, modal  # noqa: E402
from derive.beam import FloatingBeam, t, x  # noqa: E402
from derive.virtual_work import VirtualWork  # noqa: E402


@pytest.fixture(scope="module")
def derivation():
    return VirtualWork().derive()


@pytest.fixture(scope="module")
def blocks(derivation):
    return codegen.equation_blocks(derivation, codegen.PRESETS["F"])


def names(expr):
    """Names of the integrals, coordinates and rigid quantities in an expression (not the sizes)."""
    found = {a.name for a in expr.atoms(sp.MatrixSymbol)} | {a.name for a in expr.atoms(sp.Symbol)}
    return found - {"n_a", "n_b", "n_p"}


def test_acceleration_eq5_corrected():
    """(5): a = r̈0 + AE(ρ0+u)θ̈ − A(ρ0+u)θ̇² + 2AEů θ̇ + Aü (the OCR swaps θ̇² and θ̈)."""
    b = FloatingBeam()
    j = b.jets
    th, thd, thdd = j["theta"].symbols
    A = b.rotation(th)
    E = sp.Matrix([[0, -1], [1, 0]])
    u = b.to_symbols(b.displacement())
    ud = b.to_symbols(b.displacement().diff(t))
    udd = b.to_symbols(b.displacement().diff(t, 2))
    rho = sp.Matrix([x, 0]) + u
    r0dd = sp.Matrix([j["x_b"][2], j["y_b"][2]])
    corrected = r0dd + A * E * rho * thdd - A * rho * thd**2 + 2 * A * E * ud * thd + A * udd
    printed = r0dd - A * rho * thdd**2 + A * E * rho * thd + 2 * A * E * ud * thd + A * udd
    assert sp.simplify(b.acceleration() - corrected) == sp.zeros(2, 1)
    assert sp.simplify(b.acceleration() - printed) != sp.zeros(2, 1)


def test_translation_rows_carry_second_derivatives(blocks):
    """(12)-(13), (25): the translation rows are M_b ẍ_b, M_b ÿ_b (printed with one dot)."""
    assert blocks.M[("x", "x")] == modal.Mb and blocks.M[("y", "y")] == modal.Mb
    assert names(blocks.R["x"]) == {"Mb", "x_b_tt"}


def test_rotary_x2_multiplies_theta_ddot(blocks):
    """(13): the x² term multiplies θ̈: J0 = ∫γx²dV is in m33, the coefficient of θ̈."""
    m33 = blocks.M[("theta", "theta")]
    assert "J0" in names(m33)
    assert "J0" not in names(blocks.Q["theta"])


def test_variation_of_foreshortening_eq23():
    """(23): δw_c = −ηᵀ C(x) δη with C = ∫φ'ᵀφ' (checked on two modes with generic shapes)."""
    xi = sp.Symbol("xi")
    p1, p2 = sp.Function("p1")(xi), sp.Function("p2")(xi)
    e1, e2 = sp.symbols("eta1 eta2")
    wc_integrand = -sp.Rational(1, 2) * (p1 * e1 + p2 * e2) ** 2
    grad = sp.Matrix([sp.diff(wc_integrand, e) for e in (e1, e2)])
    C = sp.Matrix([[p1 * p1, p1 * p2], [p2 * p1, p2 * p2]])
    assert sp.expand(grad - (-(sp.Matrix([[e1, e2]]) * C).T)) == sp.zeros(2, 1)


def test_m34_carries_phi_not_phi_prime(blocks):
    """(26) m34 = −∫γ ηᵀφᵀψ dV = −ηᵀMφψ (printed with φ')."""
    m34 = blocks.M[("theta", "q")]
    assert names(m34) == {"eta", "Mpsiphi"}
    assert "Rphiphi" not in names(m34)


def test_Q_theta_factor_is_two_theta_dot(blocks):
    """(26) Q_θ = F_θ − 2θ̇[...] (printed 2θ): every term is linear in θ̇, none has θ."""
    Qth = blocks.Q["theta"]
    thd = sp.Symbol("theta_t", real=True)
    assert "theta" not in names(Qth)
    for term in Qth.args:
        coeff = sp.Mul(*[a for a in term.args if not isinstance(a, sp.MatrixExpr)])
        assert sp.degree(coeff, thd) == 1


def test_stiffness_integrals_K44_K55(derivation):
    """(26) K44 = ∫EF ψ'ᵀψ' dx (printed EI ψᵀψ'), K55 = ∫EI φ''ᵀφ'' dx: from E y⁰ w1'δw1' and E y² w2''δw2''."""
    strain = [tm for tm in derivation.terms if tm.source == "strain" and not tm.monomial.startswith("damping")]
    by_row = {tm.row: tm for tm in strain}
    assert set(by_row) == {"q", "eta"}
    assert "w1x" in by_row["q"].monomial and "y" not in by_row["q"].monomial
    assert "w2xx" in by_row["eta"].monomial and "y**2" in by_row["eta"].monomial
    assert names(by_row["q"].form) == {"Kpsi", "q"}
    assert names(by_row["eta"].form) == {"Kphi", "eta"}


def test_damping_is_the_virtual_work_of_the_kelvin_voigt_stress(derivation, blocks):
    """Issue 21: σ_d = E β ε̇ gives, at the truncation order of the strain, E β ẇ1'δw1' and
    E β y² ẇ2''δw2'' only (nothing from the foreshortening's ½w2'² at O(ε²)): rows −Dψ q̇ and −Dφ η̇
    of Q, in every effect set (the q row with `axial`)."""
    damp = [tm for tm in derivation.terms if tm.monomial.startswith("damping")]
    by_row = {tm.row: tm for tm in damp}
    assert len(damp) == 2 and set(by_row) == {"q", "eta"}
    assert "w1x_t" in by_row["q"].monomial and "beta" in by_row["q"].monomial and "y" not in by_row["q"].monomial
    assert "w2xx_t" in by_row["eta"].monomial and "y**2" in by_row["eta"].monomial
    assert names(by_row["q"].form) == {"Dpsi", "qd"} and by_row["q"].effects == frozenset({"axial"})
    assert names(by_row["eta"].form) == {"Dphi", "etad"} and by_row["eta"].effects == frozenset()
    assert "Dphi" in names(blocks.Q["eta"]) and "Dpsi" in names(blocks.Q["q"])


def test_boxed_term_is_x_times_C(blocks):
    """(26) K55: the boxed 'x □ C' is x C: +θ̇² G with G = ∫γ x C dV (foreshortening)."""
    K55 = blocks.K[("eta", "eta")]
    thd = sp.Symbol("theta_t", real=True)
    G_terms = [a for a in K55.args if "G" in names(a)]
    assert len(G_terms) == 1
    coeff = sp.Mul(*[a for a in G_terms[0].args if not isinstance(a, sp.MatrixExpr)])
    assert coeff == thd**2


def test_terms_carry_effects_not_typed_in(derivation):
    """Spot checks of the effect tags the derivation assigns from the structure of each term."""
    def find(row, source, must):
        return [tm for tm in derivation.terms if tm.row == row and tm.source == source and must <= names(tm.form) | names(tm.coeff)]

    (g_theta,) = [tm for tm in find("theta", "inertia", {"G", "theta_t"})]
    assert g_theta.effects == {"coriolis", "foreshortening"}
    (r_m33,) = [tm for tm in find("theta", "inertia", {"Rphiphi", "theta_tt"})]
    assert r_m33.effects == {"inertial", "rotary"}
    (cent_q,) = [tm for tm in find("q", "inertia", {"Sxpsi", "theta_t"})]
    assert cent_q.effects == {"axial", "centrifugal"}


def test_source_hash_matches_sources():
    """Fast check: the committed generated/ was made from the current derive/ sources."""
    import flexbeam_generated as gen

    assert gen.SOURCE_HASH == derive_main.source_hash(), "generated/ is stale: run `make derive` and commit"
    assert gen.SYMPY_VERSION == sp.__version__, "generated with another SymPy version than the pinned one"


def test_regeneration_is_byte_identical(tmp_path):
    """Full re-derivation into a temporary folder equals the committed tree (make derive is byte-stable)."""
    env = dict(os.environ, PYTHONHASHSEED="0")
    r = subprocess.run([sys.executable, "-m", "derive", "--out", str(tmp_path), "--quiet"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    made = sorted(tmp_path.glob("*.py")) + sorted(tmp_path.glob("*.c"))  # the C kernels too (issue 23)
    assert any(p.suffix == ".c" for p in made)
    diffs = derive_main.compare({p.name: p.read_text() for p in made}, ROOT / "generated")
    assert not diffs, "".join(diffs)[:4000]


def test_runtime_never_imports_sympy():
    code = (
        "import sys, flexbeam\n"
        "from flexbeam.scenes import builtin_scene\n"
        "r = flexbeam.simulate(builtin_scene('freespin', t_end=0.5), 'F', n_axial=1, n_bending=2)\n"
        "assert r.ok, r.message\n"
        "import flexbeam_generated, importlib\n"
        "[importlib.import_module('flexbeam_generated.' + m) for m in flexbeam_generated.MODULES.values()]\n"
        "print('sympy' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_unknown_monomial_fails_loudly():
    with pytest.raises(modal.IntegrationError):
        modal.integrate(2, 0, (modal.Factor("w1", 0), modal.Factor("w2", 0)), None)


def test_model_files_carry_their_own_content_hash():
    """Each model file and driver is stamped with the hash of its own text (placeholder in place of
    the stamp), so an unrelated edit of derive/ leaves unchanged models (and numba's cache) alone."""
    import hashlib

    gen_dir = Path(__file__).resolve().parents[1] / "generated"
    files = sorted(gen_dir.glob("eom_*.py")) + sorted(gen_dir.glob("fast_*.py")) + sorted(gen_dir.glob("eom_*.c"))
    assert len(files) >= 192
    for p in files[::9]:
        text = p.read_text()
        m = re.search(r"content hash ([0-9a-f]{16})", text)
        assert m, p.name
        h = m.group(1)
        blank = text.replace(h, derive_main.CONTENT)
        assert hashlib.sha256(blank.encode()).hexdigest()[:16] == h, f"{p.name}: stale or edited by hand"
