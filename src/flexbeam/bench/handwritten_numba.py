"""Baseline (b′): the hand-written right-hand side of (b), compiled with numba, run by the same
compiled DOP853 as flexbeam (the step loop of the generated driver, with the kernels swapped).

The right-hand side is the Sz part of :meth:`flexbeam.bench.handwritten.HandwrittenBeam.rhs`
(written as a user would, with NumPy array operations) in the signature of the generated loop
kernels, and its modal data and mode shapes at the load points are the hand-written ones
(:class:`~flexbeam.bench.handwritten.HandwrittenBeam`). The ratio to flexbeam therefore shows what
the generation (allocation-free scalar loops of the derived terms) buys beyond compilation.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

MODULE = "eom_ickr"  # Sz: the driver whose step loop is reused


def _rhs_into(nu, nud, Mb, J0, Sxpsi, Sxphi, Mpsipsi, Mpsiphi, Mphiphi, Rphiphi, G, Kpsi, Kphi, Dpsi, Dphi, Jphi,
              Jphiphi, M, f):
    """Sz (inertial, centrifugal, Coriolis, rotary; no axial dofs) as in HandwrittenBeam.rhs. The
    damping (Dpsi, Dphi) and attached-body (Jphi, Jphiphi) integrals of the generated kernels'
    signature are zero for the plain undamped beam of (b) and not used."""
    nb = Mphiphi.shape[0]
    eta = np.ascontiguousarray(nu[3:3 + nb])
    etad = np.ascontiguousarray(nud[3:3 + nb])
    thd = nud[2]
    Mee = Mphiphi + Rphiphi
    M[:, :] = 0.0
    M[0, 0] = Mb
    M[1, 1] = Mb
    M[2, 2] = J0 + eta @ Mee @ eta
    M[2, 3:] = Sxphi
    M[3:, 2] = Sxphi
    M[3:, 3:] = Mee
    K55 = Kphi - thd ** 2 * Mee
    f[:] = 0.0
    f[2] = -2.0 * thd * (eta @ Mee @ etad)
    f[3:] = -(K55 @ eta)


def _load_projection_body_into(nu, xP, psiP, phiP, C, bx, by, F):
    """Point loads with body components (bx, by) as in HandwrittenBeam.rhs (SPEC §5), no axial dofs."""
    nb = phiP.shape[1]
    th = nu[2]
    c, s = math.cos(th), math.sin(th)
    eta = np.ascontiguousarray(nu[3:3 + nb])
    F[:] = 0.0
    for j in range(xP.shape[0]):
        fx = c * bx[j] - s * by[j]
        fy = s * bx[j] + c * by[j]
        F[0] += fx
        F[1] += fy
        u2 = np.ascontiguousarray(phiP[j]) @ eta
        F[2] += xP[j] * by[j] - u2 * bx[j]
        F[3:] += phiP[j] * by[j]


def driver(cache: Path):
    """The generated Sz driver with the hand-written kernels in place of the generated ones
    (written into `cache` and imported once; numba caches its compiled code there)."""
    name = "flexbeam_bench_handwritten_driver"
    if name in sys.modules:
        return sys.modules[name]
    import flexbeam_generated

    src = (Path(flexbeam_generated.__file__).parent / f"fast_{MODULE[4:]}.py").read_text()
    lines = []
    for line in src.splitlines():
        if line.startswith(f"from .{MODULE} import"):
            line = line.replace(f"from .{MODULE} import", f"from flexbeam_generated.{MODULE} import")
            names = [x.strip() for x in line.split("import", 1)[1].split(",")]
            keep = [x for x in names if x not in ("_rhs_into", "_load_projection_body_into")]
            line = f"from flexbeam_generated.{MODULE} import " + ", ".join(keep) if keep else ""
        lines.append(line)
    text = "\n".join(lines).replace(
        "import numpy as np\n",
        "import numpy as np\nfrom flexbeam.bench.handwritten_numba import _rhs_into, _load_projection_body_into\n", 1)
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{name}.py"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    import numba

    old = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(cache)
    try:
        spec.loader.exec_module(mod)
    finally:
        numba.config.CACHE_DIR = old
    sys.modules[name] = mod
    return mod


def simulate(scene, n_bending, rtol, cache: Path) -> dict:
    """Run transport-like scenes (point forces only) with the hand-written compiled kernels in the
    compiled DOP853. Returns t, l, r (end trajectories), cpu_s (the step loop only), nfev."""
    import time

    from flexbeam.runtime import fast
    from flexbeam.runtime.model import load_model

    from flexbeam.bench.handwritten import HandwrittenBeam

    drv = driver(cache)
    hb = HandwrittenBeam(scene.beam, n_bending, 0, False)
    nb = n_bending
    z = np.zeros((0, 0))
    I = (float(hb.Mb), float(hb.J0), np.zeros(0), np.ascontiguousarray(hb.Sxphi, float), z, np.zeros((0, nb)),
         np.ascontiguousarray(hb.Mphiphi), np.ascontiguousarray(hb.Rphiphi), np.ascontiguousarray(hb.G), z,
         np.ascontiguousarray(hb.Kphi), z, np.zeros((nb, nb)), np.zeros(nb), np.zeros((nb, nb)))
    m = load_model("Sz", n_bending=nb, beam=scene.beam)
    LD = list(fast.load_tuple(fast.compile_loads(scene, m)))
    xs = np.ascontiguousarray(LD[11])
    phi, _, _ = hb._bending(xs)
    LD[12] = np.zeros((len(xs), 0))
    LD[13] = np.ascontiguousarray(phi)
    LD = tuple(LD)
    n = 3 + nb
    ic = scene.initial
    y0 = np.zeros(2 * n)
    y0[:3] = ic.x, ic.y, ic.theta
    y0[n:n + 3] = ic.vx, ic.vy, ic.omega
    tip, _, _ = hb._bending(np.array([0.5 * hb.L]))
    for mode, d in ic.bending:
        y0[3 + mode - 1] = d / tip[0, mode - 1]
    ts = np.asarray(scene.output_times(), float)
    Y = np.full((len(ts), 2 * n), np.nan)
    Y[0] = y0
    tipphi = np.ascontiguousarray(hb._bending(np.array([-0.5 * hb.L, 0.0, 0.5 * hb.L]))[0])
    co = fast.coefficients()
    args = (n, 0, I, LD, tipphi, 3, hb.L, 1e300, False, 10**9) + tuple(co)
    edges = [0.0] + [b for b in scene.breakpoints() if 0 < b < ts[-1]] + [float(ts[-1])]
    # compile / load outside the timing
    drv.run(y0.copy(), 0.0, 1e-3, 0.0, np.zeros(1), 0, np.zeros((1, 2 * n)), 1e-6, 1e-6, math.inf, *args)
    c0 = time.process_time()
    y, t, h, k, nfev = y0.copy(), 0.0, 0.0, 1, 0
    for a, b in zip(edges[:-1], edges[1:]):
        t, y, h, k, st, nf, ns, nrej, tinv = drv.run(y, t, b, h, ts, k, Y, rtol, rtol, math.inf, *args)
        nfev += nf
        if st != 0:
            break
    cpu = time.process_time() - c0
    endp = hb.end_points(Y[:k], hb.prepare_points([-0.5 * hb.L, 0.5 * hb.L]))
    return {"t": ts[:k], "l": endp[0], "r": endp[1], "cpu_s": cpu, "nfev": int(nfev),
            "status": "success" if k == len(ts) else f"stopped (status {st})"}
