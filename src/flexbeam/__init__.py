"""flexbeam: rigid-flexible coupled dynamics of free-floating slender beams.

Public API::

    import flexbeam
    model = flexbeam.load_model("F", n_axial=2, n_bending=4)     # or effects={...}
    result = flexbeam.simulate("transport", "Sz", n_bending=4)    # a Result (status, columns, counters)

The equations are derived with SymPy in ``derive/`` and generated into the package
``flexbeam_generated``; this runtime never imports SymPy.
"""

from flexbeam.errors import FlexbeamError, OptionError, ParameterError, SceneError, SolverError
from flexbeam.runtime.model import EFFECTS, PRESETS, Model, load_model, resolve_effects
from flexbeam.structure.modes import Beam, modal_integrals, point_eval
from flexbeam.runtime.simulate import METHODS, Result, simulate

__all__ = [
    "EFFECTS", "PRESETS", "METHODS", "Beam", "Model", "Result", "FlexbeamError", "OptionError",
    "ParameterError", "SceneError", "SolverError", "load_model", "modal_integrals", "point_eval",
    "resolve_effects", "simulate", "advise", "linearize",
]


def advise(scene, **kwargs):
    """The cheapest configuration a scene needs to a tolerance: an :class:`flexbeam.tools.advisor.Advice`
    (effects, mode counts, method, predicted errors and cost, reasons). See flexbeam.tools.advisor."""
    from flexbeam.tools.advisor import advise as _advise

    return _advise(scene, **kwargs)


def linearize(model="Sz", spin_rate=0.0, *args, **kwargs):
    """A linearised state-space model (A, B, C, D with named states, inputs, outputs) about the
    steady spin at `spin_rate` [rad/s]: a :class:`flexbeam.tools.linear.LinearModel` (a free beam, a
    member or a hub model; the defaults of inputs and outputs are each structure's). See flexbeam.tools.linear."""
    from flexbeam.tools.linear import linearize as _linearize

    return _linearize(model, spin_rate, *args, **kwargs)
