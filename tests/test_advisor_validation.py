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

The held-out kinds (point moments, closed loops; issue 25 item 1) have short variants of their own,
checked the same way against recomputed references (under point moments the converged answer), with
two mutations: halved predictions (the closed loops fail) and the moments dropped from the modal
truncation channel (the point-moment cases fail).
"""

from __future__ import annotations

import pytest

import flexbeam
from flexbeam.tools import advisor
from flexbeam.tools.advisor import REFERENCE_AXIAL, REFERENCE_BENDING, advise
from flexbeam.scenes import builtin_scene
from flexbeam.tools.advisor_check import VALIDATION, tracked_error, wheel_scene, wheel_slew_scene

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


# --------------------------------------------------------------------------------------------
# held-out kinds (issue 25 item 1): point moments and a closed loop, short variants of the cases of
# advisor_check.HELD_OUT, against recomputed references (under point moments the converged answer,
# F with PM_CHECK_BENDING free-free modes)
# --------------------------------------------------------------------------------------------

HELD_OUT_QUICK = {
    "wheel at the centre, 10 s slew": lambda: wheel_scene(0.0, 3500.0, t_slew=10.0, t_end=15.0),
    "moment at the right end, 10 s": lambda: wheel_scene(100.0, 2000.0, t_slew=10.0, t_end=15.0),
    "slew PD on the end couple, 30 s": lambda: builtin_scene("slew", t_slew=20.0, t_end=30.0, bandwidth=0.5),
    "wheel slew PD, 30 s": lambda: wheel_slew_scene(0.0, t_end=30.0, t_slew=20.0, bandwidth=0.5),
}


def _held_out_bound(label) -> tuple[bool, str]:
    scene = HELD_OUT_QUICK[label]()
    has_pm = bool(scene.point_moments) or any(c.actuator == "point_moment" for c in scene.controllers)
    adv = advise(scene, backend="c")
    run = flexbeam.simulate(scene, **adv.simulate_kwargs(), backend="c")
    nb = advisor.PM_CHECK_BENDING if has_pm else REFERENCE_BENDING
    ref = flexbeam.simulate(scene, "F", n_axial=REFERENCE_AXIAL, n_bending=nb, axial="dynamic", backend="c")
    assert run.ok and ref.ok
    err = tracked_error(run, ref)
    ok = err <= adv.tolerance and err <= adv.predicted_error
    return ok, (f"{label}: advised {adv.model_name} n_a={adv.n_axial} n_b={adv.n_bending}: measured {err:.3g} m "
                f"(against F n_b={nb}), predicted {adv.predicted_error:.3g} m, tolerance {adv.tolerance:.3g} m")


@pytest.mark.parametrize("label", list(HELD_OUT_QUICK))
def test_held_out_advice_within_the_tolerance_and_under_its_prediction(label):
    ok, msg = _held_out_bound(label)
    assert ok, msg


def test_halved_predictions_fail_the_held_out_bound_check_on_the_closed_loops(monkeypatch):
    """The mutation of issue 25 on the closed loops: with every prediction halved the bound fails on both
    (their measured/predicted ratio is close to 1). On the point-moment cases halving is not enough (their
    predictions are about twice the measured error): the next test mutates their channel instead."""
    monkeypatch.setattr(advisor, "PREDICTION_SCALE", 0.5)
    res = [_held_out_bound(k) for k in ("slew PD on the end couple, 30 s", "wheel slew PD, 30 s")]
    assert not any(ok for ok, _ in res), [m for _, m in res]


def test_point_moments_dropped_from_the_truncation_channel_fail_the_bound_check(monkeypatch):
    """The mutation of the point-moment channel: the moments' η-loads (φ'(x)M) and the response of the modes
    beyond the reference removed from the modal truncation (the pilot still flies them). The advice then
    keeps too few modes and both point-moment cases fail."""
    orig = advisor._Along.__init__

    def drop(self, *a, **k):
        orig(self, *a, **k)
        self.gen_eta = self.gen_eta - self.hist_eta
        self.hist_eta = 0.0 * self.hist_eta
        self.pm_tail = 0.0 * self.pm_tail

    monkeypatch.setattr(advisor._Along, "__init__", drop)
    res = [_held_out_bound(k) for k in ("wheel at the centre, 10 s slew", "moment at the right end, 10 s")]
    assert not any(ok for ok, _ in res), [m for _, m in res]
