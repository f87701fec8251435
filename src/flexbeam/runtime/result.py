"""What a run returns: :class:`Result` (columns, meta), the dissipated work, the run record."""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate

from flexbeam.errors import OptionError, SolverError
from flexbeam.runtime.model import EFFECTS, Model, ModelWarning, load_model
from flexbeam.structure.modes import Basis



@dataclass
class Result:
    """Trajectory and bookkeeping of one run (like SciPy's OdeResult)."""

    scene: object
    model: Model
    method: str
    method_reason: str
    rtol: float
    atol: float
    t: np.ndarray
    nu: np.ndarray
    nud: np.ndarray
    points: dict
    energy: np.ndarray
    angular_momentum: np.ndarray
    status: str = "success"
    message: str = ""
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    nsteps: int = 0
    cpu_time: float = 0.0
    wall_time: float = 0.0
    warnings: list = field(default_factory=list)
    backend: str = "numpy"
    compile_time: float = 0.0
    output_foreshortening: bool = False
    advice: dict | None = None
    control: object = None  #: a flexbeam.runtime.control.ControlRecord for closed-loop runs
    #: how the axial dofs were treated: 'dynamic', 'dynamic-equilibrium', 'reduced', 'quasistatic'
    #: ('none' without axial dofs); axial='auto' resolves to 'reduced' or 'dynamic'
    axial: str = "dynamic"
    #: work done by the structural damping from t = 0 [J] (None for an undamped model): E(t) +
    #: dissipated(t) = E(0) + the loads' work. From the dissipated power ν̇ᵀDν̇ at the output samples
    #: by the cumulative Simpson rule (its error falls as (ω dt_out)⁴; docs/structure.md)
    dissipated: np.ndarray | None = None
    #: a hub scene's run: (n_t, n_appendages, 2) tip (u, v) in each appendage's mount frame [m] (None otherwise)
    tips: np.ndarray | None = None
    #: a hub scene's run: the hub torque [N m] (prescribed: what the drive supplies; free: the applied one)
    torque: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == "success"

    @property
    def is_hub(self) -> bool:
        return getattr(self.model, "description", "free") == "hub"

    def _hub_columns(self) -> dict:
        """t, theta, theta_dot, tip_u, tip_v (first appendage; tip_u_k, tip_v_k for the others), xtip, ytip
        (inertial; xtip_k, ytip_k), torque, energy, dissipated, angmom, xc, yc (a free hub), the modal coordinates, the held commands."""
        cols = {"t": self.t, "theta": self.nu[:, 2], "theta_dot": self.nud[:, 2]}
        for k in range(self.tips.shape[1]):
            sfx = "" if k == 0 else f"_{k + 1}"
            cols["tip_u" + sfx] = self.tips[:, k, 0]
            cols["tip_v" + sfx] = self.tips[:, k, 1]
        for nm, xy in self.points.items():  # the tips' inertial positions
            cols["x" + nm], cols["y" + nm] = xy[:, 0], xy[:, 1]
        cols["torque"] = self.torque
        cols["energy"] = self.energy
        if self.dissipated is not None:
            cols["dissipated"] = self.dissipated
        cols["angmom"] = self.angular_momentum
        if not self.scene.prescribed:
            cols["xc"], cols["yc"] = self.nu[:, 0], self.nu[:, 1]
        for i, nm in enumerate(self.model.coordinate_names()[3:]):
            cols[nm] = self.nu[:, 3 + i]
        if self.control is not None:
            for nm, v in self.control.held(self.t).items():
                cols["u_" + nm] = v
        return cols

    def columns(self) -> dict:
        """Output columns: SPEC §6 first (t, xl, yl, xm, ym, xr, yr, xc, yc, theta), then extras
        (a hub scene: :meth:`_hub_columns`)."""
        if self.is_hub:
            return self._hub_columns()
        cols = {"t": self.t}
        for name in ("l", "m", "r"):
            cols["x" + name] = self.points[name][:, 0]
            cols["y" + name] = self.points[name][:, 1]
        cols["xc"], cols["yc"], cols["theta"] = self.nu[:, 0], self.nu[:, 1], self.nu[:, 2]
        for name, xy in self.points.items():
            if name not in ("l", "m", "r"):
                cols["x" + name] = xy[:, 0]
                cols["y" + name] = xy[:, 1]
        cols["energy"] = self.energy
        if self.dissipated is not None:
            cols["dissipated"] = self.dissipated
        cols["angmom"] = self.angular_momentum
        cols["omega"] = self.nud[:, 2]
        for i, nm in enumerate(self.model.coordinate_names()[3:]):
            cols[nm] = self.nu[:, 3 + i]
        if self.control is not None:  # the held commands (zero-order hold, right-continuous)
            for nm, v in self.control.held(self.t).items():
                cols["u_" + nm] = v
        return cols

    def meta(self) -> dict:
        sc = self.scene
        if self.is_hub:
            import dataclasses

            m = self.model
            return {
                **run_record(self), "scene": sc.name, "params": dict(sc.params), "configuration": "hub",
                "model": m.name, "effects": [e for e in EFFECTS if e in m.effects], "n_axial": m.n_axial,
                "n_bending": m.n_bending, "appendages": len(m.appendages), "hub": dataclasses.asdict(sc.hub),
                "motion": sc.motion.describe() if hasattr(sc.motion, "describe") else (
                    "free" if sc.motion is None else "prescribed"),
                "basis": m.describe_basis(), **({"stations": [list(st) for st in m.stations]} if any(m.stations) else {}),
                "axial": self.axial, "output_foreshortening": self.output_foreshortening,
                "scene_toml": _hub_toml(sc),
                **({"controllers": list(self.control.controllers), "control_samples": int(len(self.control.t))}
                   if self.control is not None else {}),
            }
        return {
            **run_record(self),
            "scene": getattr(sc, "name", str(sc)),
            "params": dict(getattr(sc, "params", {})),
            "model": self.model.name,
            "effects": [e for e in EFFECTS if e in self.model.effects],
            "n_axial": self.model.n_axial,
            "n_bending": self.model.n_bending,
            "basis": self.model.basis.to_dict() | {"description": self.model.basis.describe()},
            **({"member": self.model.member.to_dict()} if self.model.member is not None else {}),
            **({"damping": {"beta": self.model.beam.damping, "modal": list(self.model.beam.modal_damping)}}
               if self.model.is_damped else {}),
            "axial": self.axial,
            "compile_time": self.compile_time,
            "output_foreshortening": self.output_foreshortening,
            **({"advice": self.advice} if self.advice is not None else {}),
            **({"controllers": list(self.control.controllers), "control_samples": int(len(self.control.t))}
               if self.control is not None else {}),
        }


def _hub_toml(scene) -> str | None:
    """The hub scene as TOML (what `flexbeam animate` rebuilds the structure from); None when it has
    no TOML form (a Python callable as its motion)."""
    try:
        return scene.to_toml()
    except OptionError:
        return None


def dissipated_work(model, t, nud) -> np.ndarray | None:
    """W_d(t) = ∫₀ᵗ ν̇ᵀ D ν̇ dτ [J] at the output times (None when the model is undamped): the
    generated dissipated power at each sample, integrated by the cumulative Simpson rule."""
    if not model.is_damped:
        return None
    t = np.asarray(t, float)
    if t.size == 0:
        return np.zeros(0)
    power = np.array([model.dissipation(v) for v in nud])
    if t.size < 3:
        return np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (power[1:] + power[:-1]))])
    from scipy.integrate import cumulative_simpson

    return cumulative_simpson(power, x=t, initial=0.0)


def run_record(res) -> dict:
    """The bookkeeping every run's meta file starts with (flexbeam.runtime.simulate.Result,
    hub runs included): status and message, method and its reason, backend, tolerances,
    counters, CPU and wall time, the time reached, the warnings."""
    return {
        "status": res.status, "message": res.message,
        "method": res.method, "method_reason": res.method_reason, "backend": res.backend,
        "rtol": res.rtol, "atol": res.atol, "nfev": res.nfev, "njev": res.njev, "nlu": res.nlu,
        "nsteps": res.nsteps, "cpu_time": res.cpu_time, "wall_time": res.wall_time,
        "t_reached": float(res.t[-1]) if len(res.t) else 0.0,
        "warnings": [{"t": t, "message": m} for t, m in res.warnings],
    }


