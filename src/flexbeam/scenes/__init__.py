"""Scenes: beam, loads, initial conditions, duration and output points of a simulation.

A :class:`Scene` is a frozen description consumed by the runtime (``flexbeam.simulate``).  Scenes
come from the built-in registry :data:`BUILTINS` (SPEC §6: ``transport``, ``spinup``,
``freespin``, ``endpulse``) or from a TOML file; :func:`load_scene` accepts either, plus the
``--set key=value`` overrides of the command line.  Every problem is reported, before any
integration, as a :class:`flexbeam.errors.SceneError` whose message names the field (as a dotted
path such as ``load[2].fy.t1``), the offending value and what is allowed; a scene with several
mistakes gets all of them in one message (``err.problems`` lists them).

One validation layer: the value rules are :class:`_Checks` (numbers, choices, positions on the
beam, mode lists), used by the dataclasses' ``__post_init__`` (and the profiles' own checks); the
TOML reader :class:`_Reader` checks the structure only and maps the dataclasses' problems back to
document paths.  (pydantic was considered: its discriminated unions would give the field paths,
but not today's messages -- the suggestions, the units, the --set attribution -- without a custom
error layer of the same size, and the dataclasses are the public API.)

Conventions
-----------
SI units.  Material coordinate x ∈ [−L/2, L/2] (centroid at 0, right end +L/2).  Point forces are
either *inertial* (dead forces: components along the inertial X, Y axes) or *body* (components
along the floating-frame axes A·(1,0), A·(0,1); they turn with the beam).  Generalized loads act
directly on one generalized coordinate: ``x``, ``y``, ``theta``, ``q1``.., ``eta1``...
Initial modal perturbations are given physically: the end deflection (bending) or end axial
displacement at x = +L/2 in metres, mode indices 1-based.

TOML schema (full reference and example in docs/scenes.md)
----------------------------------------------------------
Top level::

    name = "my_scene"            # optional, default: the file name without .toml
    description = "..."          # optional
    t_end = 60.0                 # required, s, > 0
    dt_out = 0.1                 # optional, s, 0 < dt_out <= t_end (default 0.1)
    window = [40.0, 60.0]        # optional plot window [t0, t1], 0 <= t0 < t1 (clipped to t_end)

    [beam]                       # optional overrides of the paper's beam (all > 0)
    length = 200.0               # m
    mass = 600.0                 # kg
    area = 1.0                   # m^2
    inertia = 0.0833333333       # m^4
    youngs_modulus = 181.72e6    # Pa

    [initial]                    # optional, all default 0 (straight beam at rest at the origin)
    x = 0.0, y = 0.0, theta = 0.0, vx = 0.0, vy = 0.0, omega = 0.0   # m, rad, m/s, rad/s
    bending = [{mode = 1, end_deflection = 0.1}]     # m at x = +L/2, mode >= 1
    axial = [{mode = 1, end_displacement = 0.001}]   # m at x = +L/2, mode >= 1

    [[load]]                     # any number of loads; type selects the other keys
    type = "point_force"         # x (m or "left"/"middle"/"right"), frame ("inertial" | "body",
    x = "right"                  # default "inertial"), fx, fy (profiles, default 0; at least one)
    frame = "inertial"
    fy = {kind = "pulse", value = 50.0, t0 = 0.0, t1 = 4.0}
    label = "thruster"           # optional, every load type

    [[load]]
    type = "couple"              # moment (profile, N·m): end forces ±M/L along the body y axis
    moment = {kind = "cosine_torque", amplitude = 1.0e5, T_e = 20.0}

    [[load]]
    type = "torque"              # profile (N·m): a generalized load on theta
    profile = 100.0

    [[load]]
    type = "generalized"         # dof ("x", "y", "theta", "q<k>", "eta<k>") and profile
    dof = "eta1"
    profile = {kind = "table", t = [0.0, 1.0, 2.0], value = [0.0, 5.0, 0.0]}

    [[load]]
    type = "point_moment"        # x (m or "left"/"middle"/"right"), moment (profile, N·m,
    x = 0.0                      # counter-clockwise) on the cross-section: a wheel or a CMG
    moment = 10.0

    [[point]]                    # extra output points (columns x<name>, y<name>)
    name = "q1"
    x = 50.0

Profiles are a number (a constant) or an inline table with ``kind``: ``constant`` (value),
``pulse`` (value, t0 = 0, t1), ``ramp_acceleration`` (V, tau, T_e), ``cosine_torque``
(amplitude, T_e), ``table`` (t, value), ``scaled`` (factor, profile), ``sum`` (terms); every kind
also takes an optional ``scale`` factor (default 1).  Array elements are numbered from 1 in
messages and in ``--set`` keys: ``load[1]`` is the first ``[[load]]`` table.

Overrides (``--set key=value``): for built-ins, the keys of the scene's parameters (see
:data:`BUILTINS`) and ``beam.length`` .. ``beam.youngs_modulus``; for TOML scenes, the dotted path
of any key of the document (``t_end``, ``beam.mass``, ``load[2].fy.t1``, ``initial.omega``),
applied before validation.  Values are TOML literals (``1.2``, ``true``, ``[0, 1]``, ``"body"``),
simple arithmetic with ``pi`` and ``e`` (``pi/2``, ``1.2*1.25667``) or a bare word (``body``).
"""


from __future__ import annotations

# The package is its modules, one way: checks (value rules, constants) <- model (the dataclasses)
# <- builtin (the registry) <- overrides (--set) <- files (the TOML reader); writer (TOML out) reads
# scenes by their attributes. This module is their public face.
from flexbeam.scenes.profiles import (  # noqa: F401 (re-exported: the profiles of scene files)
    ZERO, Constant, CosineTorque, Profile, Pulse, Slew, SmoothedRampAcceleration, Sum, Table, as_profile,
)
from flexbeam.scenes.checks import (  # noqa: F401
    _Checks, _NAMED_X, ACTUATORS, BEAM_PARAMETERS, CONTROLLER_TYPES, DERIVATIVES, EXAMPLE_SCENE, FRAMES,
    SENSORS,
)
from flexbeam.scenes.model import (  # noqa: F401
    AttitudeController, breakpoints_of, couple, GeneralizedLoad, Initial, load_profiles, PointForce,
    PointMoment, Scene,
)
from flexbeam.scenes.builtin import (  # noqa: F401
    Builtin, builtin_defaults, builtin_scene, BUILTINS, PARAMETER_HELP,
)
from flexbeam.scenes.overrides import (  # noqa: F401
    parse_set_options, parse_value,
)
from flexbeam.scenes.files import (  # noqa: F401
    _Reader, _scene_from_document, APPENDAGE_KEYS, CONTROLLER_KEYS, DAMPING_KEYS, HUB_KEYS, HUB_LOAD_TYPES,
    HUB_MASS_KEYS, HUB_MOTIONS, HUB_TOP_KEYS, INITIAL_KEYS, load_scene, LOAD_TYPES, MASS_KEYS,
    PROFILE_KINDS, scene_from_toml, scene_with_overrides, SECTION_KEYS, TOP_KEYS,
)
from flexbeam.scenes.writer import (  # noqa: F401
    dumps_toml, scene_to_document, scene_to_toml,
)

__all__ = [
    "Initial",
    "PointForce",
    "GeneralizedLoad",
    "AttitudeController",
    "Scene",
    "couple",
    "BUILTINS",
    "BEAM_PARAMETERS",
    "PARAMETER_HELP",
    "builtin_scene",
    "builtin_defaults",
    "load_scene",
    "parse_set_options",
    "parse_value",
    "scene_to_document",
    "scene_to_toml",
    "dumps_toml",
    "EXAMPLE_SCENE",
    "PointMoment",
    "scene_from_toml",
    "scene_with_overrides",
    "load_profiles",
    "breakpoints_of",
]
