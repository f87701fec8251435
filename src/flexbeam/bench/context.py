"""State shared by the sections of one benchmark run: configuration, log, scenes, references."""

from __future__ import annotations

from dataclasses import dataclass, field

from flexbeam.bench.common import Config, Log, ModelSpec, SceneSpec, end_error, ends, run_sim


@dataclass
class Context:
    cfg: Config
    log: Log
    _refs: dict = field(default_factory=dict)
    _scenes: dict = field(default_factory=dict)
    references: dict = field(default_factory=dict)  # key -> summary row

    def scene(self, spec: SceneSpec):
        key = (spec.key, spec.params)
        if key not in self._scenes:
            self._scenes[key] = spec.build()
        return self._scenes[key]

    def reference(self, spec: SceneSpec, second: bool = False):
        """End trajectories of the converged reference of a scene (F, many modes, tight rtol, DOP853).

        With second=True the finer second reference (for the convergence statement)."""
        key = (spec.key, spec.params, second)
        if key in self._refs:
            return self._refs[key]
        nb, na, rtol = self.cfg.ref2 if second else self.cfg.ref
        scene = self.scene(spec)
        which = "second reference" if second else "reference"
        self.log("reference", f"{spec.key}: {which} F n_b={nb} n_a={na} rtol={rtol:g} (DOP853, {self.cfg.backend}) ...")
        res = run_sim(scene, ModelSpec("F", "F", True), nb, na, rtol=rtol, backend=self.cfg.backend)
        if not res.ok:
            raise RuntimeError(f"the {which} run of {spec.key} did not succeed: {res.status} {res.message}")
        e = ends(res)
        self._refs[key] = e
        row = self.references.setdefault(spec.key, {"scene": spec.key, "label": spec.label})
        tag = "ref2" if second else "ref"
        row.update({f"{tag}_n_b": nb, f"{tag}_n_a": na, f"{tag}_rtol": rtol, f"{tag}_cpu": res.cpu_time,
                    f"{tag}_nfev": res.nfev, f"{tag}_compile": res.compile_time})
        self.log("reference", f"{spec.key}: {which} done, cpu {res.cpu_time:.2f} s, nfev {res.nfev}")
        if second or (spec.key, spec.params, True) in self._refs:
            other = self._refs.get((spec.key, spec.params, not second))
            if other is not None:
                d, _ = end_error(e, other)
                row["ref_vs_ref2_m"] = d
        return e
