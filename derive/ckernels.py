"""C99 source of a generated model's kernels (the C backend, issue 23), beside its NumPy module.

``generated/eom_<letters>.c`` (and ``eom_hub_<letters>.c``: the hub description's fb_rhs_into only)
holds the C twins of the module's loop kernels (derive/loops.py
``c_kernel``: the same CSE'd coefficients, loop nests and term order as ``_rhs_into`` and friends):

    fb_rhs_into                    M and f of M ν̈ = f (no external loads)
    fb_load_projection_body_into   generalized forces of point forces with body components
    fb_load_projection_moment_into generalized forces of point moments
    fb_point_uv_into               body-frame coordinates (u, v) of points (output positions)
    fb_energy_into                 kinetic and strain energy (outputs)
    fb_reduced_system_into,        the reduced axial system and stretch (axial models only,
    fb_stretch_into                derive/axial.py; FB_AXIAL is 1)

With `relief` (FB_RELIEF 1) the load and point kernels take C̄ too (after C), and the file has no
Python loop twin in its NumPy module (the numba drivers do not serve relief).

Only data arrays in and out (row-major, M is n x n with n = 3 + na + nb), no allocation and no
integrator: the one integrator of the C backend is src/flexbeam/runtime/csrc/dop853.c, which the runtime
(flexbeam.runtime.cbackend) compiles in one translation unit after this file.
"""

from __future__ import annotations


def c_name(module: str) -> str:
    """File name of the C kernels of generated module `module` (eom_<letters> -> eom_<letters>.c)."""
    return module + ".c"


def c_module(module: str, parts: list[str], axial: bool, header: str, hub: bool = False, relief: bool = False) -> str:
    """Text of generated/<module>.c from the C kernels `parts` (in the order the module has them).

    A hub description's file (hub) has only fb_rhs_into with the hub integrals; its entry point is
    src/flexbeam/runtime/csrc/hub.c (flexbeam.runtime.hub assembles the appendages)."""
    lines = [
        f"// C99 kernels of flexbeam_generated.{module} (the C backend: flexbeam.runtime.cbackend).",
        *("// " + ln if ln else "//" for ln in header.splitlines()),
        "//",
        *(("// Same expressions as the loop kernels of the NumPy module; the integrator is",
           "// src/flexbeam/runtime/csrc/dop853.c (compiled after this file).") if not hub else
          ("// The appendage kernel of the hub description (the expressions of its NumPy rhs); the entry",
           "// point is src/flexbeam/runtime/csrc/hub.c (compiled after this file).")),
        "#include <math.h>",
        "",
        f'#define FB_MODULE "{module}"',
        f"#define FB_AXIAL {1 if axial else 0}",
        f"#define FB_HUB {1 if hub else 0}",
        *([f"#define FB_RELIEF 1  /* the load and point kernels take C̄ (the mean of w_c) */"] if relief else []),
        "",
    ]
    return "\n".join(lines) + "\n" + "\n".join(p.rstrip("\n") + "\n" for p in parts)
