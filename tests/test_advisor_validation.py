"""The advisor's validation in the default test run, and tests that it can fail (issue 25 §3–4).

Every case here is run in full: the advice, the advised configuration and the converged reference
(F, or F + relief on the towed beam), on the C backend (the advice is cheap to check there). Three
properties, each recomputed, none read from committed results:

- **within the tolerance and under the prediction**: the advised run's tracked points are within the
  tolerance of the reference, and the measured error is at most the advisor's predicted error (the
  prediction is a bound, not an estimate to be multiplied by SAFETY);
- **not wasteful**: the advised configuration costs at most ``COST_FACTOR`` times the cheapest
  adequate configuration found by a search around it (fewer bending modes, or one effect fewer), in
  work units nfev · n² (deterministic, unlike a CPU time on a shared machine);
- **the checks can fail**: with every prediction halved (advisor.PREDICTION_SCALE = 0.5) the bound
  check fails on some case, and with every prediction inflated five times the cost check fails on
  some case.
"""

from __future__ import annotations

import pytest

import flexbeam
from flexbeam.tools import advisor
from flexbeam.tools.advisor import REFERENCE_AXIAL, REFERENCE_BENDING, advise
from flexbeam.tools.advisor_check import VALIDATION, tracked_error

from conftest import requires_cc

pytestmark = requires_cc

BUILD = {label: (build, ref) for label, build, ref in VALIDATION}
#: cases of different kinds in the default run: a side pulse (no coupling needed), a slow free spin
#: (axial dofs), a short axial pull, a spin-up, the paper's transport, the towed beam (relief, FR)
DEFAULT_CASES = ("endpulse", "freespin fac=0.3", "axial pull 5 kN, 0.5 s", "spinup fac=0.8", "transport",
                 "towed 2 kN, 10 s")
#: the cases of the cost search (each runs the advised configuration and a dozen around it)
COST_CASES = ("endpulse", "transport", "towed 2 kN, 10 s", "endpulse duration=0.5")
#: the advised configuration may cost at most this many times the cheapest adequate one found
COST_FACTOR = 2.5


@pytest.fixture
def on_c(monkeypatch):
    """Runs of the backend 'auto' go to C here (the test suite's default is NumPy)."""
    monkeypatch.delenv("FLEXBEAM_BACKEND", raising=False)


def _reference(scene, ref):
    return flexbeam.simulate(scene, ref, n_axial=REFERENCE_AXIAL, n_bending=REFERENCE_BENDING, axial="dynamic")


def _work(run) -> float:
    return float(run.nfev) * run.model.n ** 2


def _case(label):
    build, ref = BUILD[label]
    scene = build()
    adv = advise(scene, reference=ref)
    run = flexbeam.simulate(scene, **adv.simulate_kwargs())
    reference = _reference(scene, ref)
    assert run.ok and reference.ok
    return scene, adv, run, reference


def _bound_holds(label) -> tuple[bool, str]:
    _, adv, run, reference = _case(label)
    err = tracked_error(run, reference)
    ok = err <= adv.tolerance and err <= adv.predicted_error
    return ok, (f"{label}: advised {adv.model_name} n_a={adv.n_axial} n_b={adv.n_bending}: measured {err:.3g} m, "
                f"predicted {adv.predicted_error:.3g} m, tolerance {adv.tolerance:.3g} m")


def _cost_ratio(label) -> tuple[float, str]:
    """(advised work / cheapest adequate work found, what was found)."""
    scene, adv, run, reference = _case(label)
    kw = adv.simulate_kwargs()
    cands = [dict(kw, n_bending=nb) for nb in range(1, adv.n_bending)]
    for e in sorted(adv.effects):
        if e == "foreshortening" and "relief" in adv.effects:
            continue  # relief needs foreshortening
        k2 = dict(kw, effects=adv.effects - {e})
        if e == "axial":
            k2.update(n_axial=0, axial="dynamic")
        cands.append(k2)
    best, what = _work(run), "the advice itself"
    for k2 in cands:
        r = flexbeam.simulate(scene, **k2)
        if r.ok and tracked_error(r, reference) <= adv.tolerance and _work(r) < best:
            best, what = _work(r), f"n_b={k2['n_bending']}, effects {sorted(k2['effects'])}"
    return _work(run) / best, f"{label}: advised n_b={adv.n_bending}, {sorted(adv.effects)}; cheapest adequate: {what}"


@pytest.mark.parametrize("label", DEFAULT_CASES)
def test_advice_within_the_tolerance_and_under_its_prediction(on_c, label):
    ok, msg = _bound_holds(label)
    assert ok, msg


@pytest.mark.parametrize("label", COST_CASES)
def test_advice_costs_at_most_a_factor_more_than_the_cheapest_adequate_configuration(on_c, label):
    ratio, msg = _cost_ratio(label)
    assert ratio <= COST_FACTOR, f"{msg}: {ratio:.2f}x"


def test_halved_predictions_fail_the_bound_check(on_c, monkeypatch):
    """The mutation of issue 25: every prediction × 0.5. The advice then claims errors it does not keep
    to: the bound check above fails on at least one default case."""
    monkeypatch.setattr(advisor, "PREDICTION_SCALE", 0.5)
    results = [_bound_holds(label) for label in DEFAULT_CASES]
    assert not all(ok for ok, _ in results), [m for _, m in results]


def test_inflated_predictions_fail_the_cost_check(on_c, monkeypatch):
    """Every prediction × 5: the advice becomes needlessly dear, and the cost check above fails on at
    least one of its cases (advising the reference everywhere would pass the tolerance, not this)."""
    monkeypatch.setattr(advisor, "PREDICTION_SCALE", 5.0)
    ratios = [_cost_ratio(label) for label in COST_CASES]
    assert max(r for r, _ in ratios) > COST_FACTOR, [m for _, m in ratios]
