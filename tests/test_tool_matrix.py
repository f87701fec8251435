"""Every tool on every structure (issue 24): a matrix of configurations × tools. Each cell either runs
(and its output is checked for what the tool must show) or refuses with an OptionError whose reason is
listed in docs/ARCHITECTURE.md ("What works where, and what refuses"). The runs are short: the
physics of each cell is tested elsewhere; here the point is that no cell is an island."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import flexbeam
from flexbeam.errors import OptionError
from flexbeam.scenes import AttitudeController, PointForce, PointMoment, Scene, load_scene
from flexbeam.scenes.hub import Appendage, Hub, HubScene, kane_beam, kane_scene
from flexbeam.scenes.profiles import Constant, CosineTorque
from flexbeam.structure import LumpedBody, Member, Section
from flexbeam.structure.modes import Beam

ARCH = (Path(__file__).resolve().parents[1] / "docs" / "ARCHITECTURE.md").read_text()
W = Beam(length=20.0, mass=24.0, area=4e-4, inertia=2e-7, youngs_modulus=7e10)


def _damped(beam: Beam, beta: float) -> Beam:
    return dataclasses.replace(beam, damping=beta)


def configurations(damped: bool) -> dict:
    b = 0.002 if damped else 0.0
    paper = _damped(Beam.paper(), b)
    whole = _damped(W, b)
    from flexbeam.structure import Damping

    dmp = Damping(beta=b) if damped else None
    arm = _damped(kane_beam(), b)
    pd = AttitudeController(Constant(0.0), kp=100.0, kd=50.0, sample_rate=10.0, label="pd")
    return {
        "free beam, forces": (Scene(name="forces", description="", beam=paper, t_end=0.5, dt_out=0.05,
                                    point_forces=(PointForce(100.0, "body", fy=CosineTorque(100.0, 0.5)),)), None),
        "point moment": (Scene(name="wheel", description="", beam=paper, t_end=0.5, dt_out=0.05,
                               point_moments=(PointMoment(30.0, CosineTorque(2e4, 0.5)),)), None),
        "controller": (dataclasses.replace(load_scene("slew", ["t_end=0.5"]), beam=paper), None),
        "load-adapted basis": (Scene(name="wheel", description="", beam=paper, t_end=0.5, dt_out=0.05,
                                     point_moments=(PointMoment(30.0, CosineTorque(2e4, 0.5)),)), "load-adapted"),
        "truss, central body and tip masses": (Scene(
            name="truss", description="", beam=whole, t_end=0.5, dt_out=0.05,
            member=Member.uniform(W, bodies=(LumpedBody(10.0, 50.0, 20.0), LumpedBody(0.0, 3.0), LumpedBody(20.0, 3.0)),
                                  damping=dmp),
            point_moments=(PointMoment(0.0, CosineTorque(5.0, 0.5)),)), None),
        "non-uniform member": (Scene(
            name="stepped", description="", beam=whole, t_end=0.5, dt_out=0.05,
            member=Member(20.0, (Section(0.0, 10.0, 1.5, 2.8e7, 2.0e4), Section(10.0, 20.0, 0.9, 2.8e7, 1.2e4)),
                          damping=dmp or Member.uniform(W).damping),
            point_forces=(PointForce(10.0, "body", fy=CosineTorque(2.0, 0.5)),)), None),
        "bus with prescribed motion": (dataclasses.replace(
            kane_scene(2.0, t_s=1.0, t_end=0.5), appendages=(Appendage(arm, 0.0, "beam"),)), None),
        "free bus, two arrays, loads, controller": (HubScene(
            "bus", "", Hub(0.0, 50.0, 20.0), (Appendage(arm, 0.0, "a"), Appendage(arm, math.pi, "b")),
            t_end=0.5, dt_out=0.05, point_forces=(PointForce(10.0, "body", fy=Constant(1.0), member=0),),
            controllers=(pd,)), None),
    }


#: (configuration, tool) -> a phrase of the refusal that docs/ARCHITECTURE.md lists
REFUSED: dict = {}
TOOLS = ("linearize", "campbell", "crosscheck", "sweep", "animate", "plot")


def _is_hub(scene) -> bool:
    return hasattr(scene, "appendages")


def _model(scene, basis):
    if _is_hub(scene):
        from flexbeam.runtime.hub import load_hub_model

        return load_hub_model(scene, "Sz", n_bending=3)
    from flexbeam.runtime.options import scene_basis

    return flexbeam.load_model("Sz", n_bending=4, beam=scene.beam, member=scene.member,
                               basis=scene_basis(scene, basis))


def run_cell(config: str, tool: str, damped: bool, tmp_path: Path):
    scene, basis = configurations(damped)[config]
    if tool == "linearize":
        m = _model(scene, basis)
        kw = {"prescribed": bool(scene.prescribed)} if _is_hub(scene) else {"inputs": [], "outputs": []}
        lam = np.linalg.eigvals(flexbeam.linearize(m, 0.0, **kw).A)
        assert np.all(lam.real <= 1e-6 * np.abs(lam).max())  # a structure at rest does not grow
        if damped:
            assert np.min(lam.real[np.abs(lam.imag) > 1e-3]) < 0  # and the damped one decays
    elif tool == "campbell":
        from flexbeam.tools.linear import campbell

        d = campbell(_model(scene, basis), [0.0, 0.3])
        assert np.all(d.frequency > 0)
    elif tool == "crosscheck":
        from flexbeam.references.ancf import exudyn_available
        from flexbeam.references.crosscheck import crosscheck

        if not exudyn_available():
            pytest.skip("the crosscheck needs the optional extra [crosscheck] (Exudyn)")
        cc = crosscheck(scene, flexbeam.PRESETS["F"] | {"relief"}, n_bending=4, elements=4, refine=False,
                        basis=basis)
        assert cc.ancf.ok and cc.model.result.ok
    elif tool == "sweep":
        from flexbeam.tools import sweep as sw

        p = tmp_path / "scene.toml"
        p.write_text(scene.to_toml() if _is_hub(scene) else __import__("flexbeam.scenes", fromlist=["x"]).scene_to_toml(scene))
        spec = sw.SweepSpec(scene=str(p), models=sw.parse_models("Sz", []), grid=[sw.parse_grid("t_end=0.3,0.5")],
                            backend="numpy", basis=basis or "free-free", n_bending=(3,))
        plan = sw.plan(spec, tmp_path / "out")
        (tmp_path / "out" / "runs").mkdir(parents=True, exist_ok=True)
        rec = sw.run_task(plan.runs[0].task)
        assert rec["status"] == "success", rec
        assert rec["peak_deflection"] is not None and rec["peak_deflection"] > 0
    elif tool in ("animate", "plot"):
        from flexbeam.io import write_result

        res = flexbeam.simulate(scene, "Sz", n_bending=3, basis=basis)
        assert res.ok, res.message
        write_result(res, tmp_path / "run.csv")
        if tool == "animate":
            from flexbeam.reports.animate import build_animation

            fig, info = build_animation([tmp_path / "run.csv"], fps=4.0)
            info["update"](info["frames"] - 1)
            xy = np.column_stack(info["lines"][0].get_data())
            assert np.isfinite(xy).any() and info["frames"] >= 2
        else:
            from flexbeam.reports.plot import plot_runs

            out = plot_runs([tmp_path / "run.csv"], tmp_path / "run.png")
            assert Path(out).stat().st_size > 1000


def _cells(damped: bool):
    for config in configurations(damped):
        for tool in TOOLS:
            yield pytest.param(config, tool, damped, id=f"{'damped ' if damped else ''}{config} x {tool}")


@pytest.mark.parametrize("config, tool, damped", list(_cells(False)) + list(_cells(True)))
def test_every_cell_runs_or_refuses_with_its_documented_reason(config, tool, damped, tmp_path):
    refusal = REFUSED.get((config, tool))
    if refusal is None:
        run_cell(config, tool, damped, tmp_path)
        return
    with pytest.raises(OptionError) as exc:
        run_cell(config, tool, damped, tmp_path)
    assert str(exc.value).strip()
    assert refusal in ARCH, f"docs/ARCHITECTURE.md does not list the refusal of {tool} on {config}"
