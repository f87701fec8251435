"""The C backend (issue 23): generated C kernels + one C integrator, built by the system compiler.

``make derive`` writes, beside each free-beam NumPy module, the C99 source of its kernels
(``generated/eom_<letters>.c``: ``fb_rhs_into``, ``fb_load_projection_body_into``, ... the C twins of
the loop kernels, derive/loops.py). The integrator is written once, ``csrc/dop853.c`` (DOP853 with
SciPy's tableau and step control, dense output at the output times, the loads as data, the
deflection and non-finite checks, the reduced axial dofs). On first use of a model the two are
compiled in one translation unit by the system C compiler (``$CC``, else ``cc``, ``gcc`` or
``clang``; ``-O2 -shared -fPIC -std=c99 -lm``) into one shared library per model, cached by content
hash (generated C + integrator source + compiler + flags) under ``$FLEXBEAM_CACHE/c`` (default
``~/.cache/flexbeam/c``): a change of either source builds a new library, an unchanged one is
loaded in milliseconds. Builds go to a temporary name in the cache folder and are renamed
atomically (``os.replace``), so several processes building the same model at once are safe.

The library is called through :mod:`ctypes` (the standard library: no new dependency, no
compilation step at install time, and one call per integration segment makes the call overhead
irrelevant). The run's arrays are passed as pointers into the NumPy arrays, so the placeholder loads
that the closed loop rewrites between segments (flexbeam.runtime.control, ``bind_compiled``) are seen by C.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from flexbeam.runtime import fast
from flexbeam.errors import FlexbeamError

HERE = Path(__file__).resolve().parent
INTEGRATOR = HERE / "csrc" / "dop853.c"
#: the entry point of the hub description's kernels (flexbeam.runtime.hub assembles the appendages)
HUB_ENTRY = HERE / "csrc" / "hub.c"
#: compiler flags of every build (part of the content hash)
FLAGS = ("-std=c99", "-O2", "-shared", "-fPIC")
LIBS = ("-lm",)
ABI = 5
#: status codes of fb_run (csrc/dop853.c)
STATUS = {0: "reached", 1: "diverged", 2: "non-finite state", 3: "step size too small", 4: "invalid",
          5: "too many steps", 6: "singular mass matrix", 7: "out of memory"}


class CBuildError(FlexbeamError, RuntimeError):
    """The C compiler failed on a model's library (the message carries the tail of its stderr)."""


def cache_dir() -> Path:
    """Folder of the built libraries ($FLEXBEAM_CACHE or ~/.cache/flexbeam, /c)."""
    base = os.environ.get("FLEXBEAM_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "flexbeam")
    return Path(base) / "c"


def find_compiler() -> str | None:
    """Path of the C compiler: $CC, else the first of cc, gcc, clang on PATH (None: none found)."""
    env = os.environ.get("CC")
    if env:
        return shutil.which(env)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def kernel_source(module_name: str) -> Path:
    """generated/eom_<letters>.c of a generated model module (NotCompilable if there is none)."""
    short = module_name.rsplit(".", 1)[-1]
    import flexbeam_generated

    path = Path(flexbeam_generated.__file__).resolve().parent / f"{short}.c"
    if not path.exists():
        raise fast.NotCompilable(f"no C kernels for flexbeam_generated.{short} ({path.name}): run `make derive`")
    return path


def source_text(module_name: str) -> str:
    """The translation unit of a model's library: its generated kernels, then the integrator."""
    kp = kernel_source(module_name)
    entry = HUB_ENTRY if kp.name.startswith("eom_hub_") else INTEGRATOR
    return (f"/* flexbeam C backend: {kp.name} + csrc/{entry.name} */\n" + kp.read_text()
            + f'\n#line 1 "{entry.name}"\n' + entry.read_text())


def library_path(module_name: str, compiler: str) -> tuple[Path, str]:
    """(path of the cached library, its translation unit) for a model and compiler."""
    src = source_text(module_name)
    h = hashlib.sha256()
    for part in (src, os.path.basename(compiler), " ".join(FLAGS + LIBS), f"abi {ABI}"):
        h.update(part.encode())
        h.update(b"\0")
    short = module_name.rsplit(".", 1)[-1]
    return cache_dir() / f"{short}-{h.hexdigest()[:16]}.so", src


def build(module_name: str, compiler: str, notice: bool = True) -> Path:
    """Build (or find) the library of a model; returns its path. Atomic and safe to race."""
    path, src = library_path(module_name, compiler)
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    if notice and os.environ.get("FLEXBEAM_PROGRESS", "").strip().lower() not in ("0", "no", "false", "off"):
        print(f"flexbeam: building the C backend of {path.name.rsplit('-', 1)[0]} with {os.path.basename(compiler)} "
              f"(once per model; cached in {path.parent})", file=sys.stderr, flush=True)
    fd, tmp_c = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".c")
    with os.fdopen(fd, "w") as fh:
        fh.write(src)
    tmp_so = tmp_c[:-2] + ".so"
    try:
        cmd = [compiler, *FLAGS, "-o", tmp_so, tmp_c, *LIBS]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise CBuildError(f"the C compiler {compiler} could not build {path.name}: {exc}") from None
        if proc.returncode != 0:
            tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-12:])
            raise CBuildError(f"the C compiler failed on {path.name} (exit {proc.returncode}):\n{tail}")
        os.replace(tmp_so, path)  # atomic: a concurrent build of the same text writes the same bytes
    finally:
        for p in (tmp_c, tmp_so):
            try:
                os.unlink(p)
            except FileNotFoundError:
                pass
    return path


# -- ctypes structs (csrc/dop853.c) ------------------------------------------------------------------
_P = ctypes.POINTER(ctypes.c_double)
_L = ctypes.POINTER(ctypes.c_long)


class Model(ctypes.Structure):
    _fields_ = [("na", ctypes.c_long), ("nb", ctypes.c_long), ("n", ctypes.c_long), ("Mb", ctypes.c_double),
                ("J0", ctypes.c_double)] + [(k, _P) for k in ("Sxpsi", "Sxphi", "Mpsipsi", "Mpsiphi", "Mphiphi",
                                                              "Rphiphi", "G", "Kpsi", "Kphi", "Dpsi", "Dphi", "Jphi", "Jphiphi")]


class Loads(ctypes.Structure):
    _fields_ = ([("nf", ctypes.c_long), ("npts", ctypes.c_long), ("ngen", ctypes.c_long)]
                + [(k, _L) for k in ("point_of", "is_body", "gen_dof", "ch_start", "kind")]
                + [(k, _P) for k in ("par", "tab_t", "tab_v", "xP", "psiP", "phiP", "CP", "Cbar")])


def cbar(mdl) -> np.ndarray:
    """C̄ = (1/M_b) ∫γ C dV of a model with `relief` (the point kernels' extra matrix, nb x nb); a
    one-element placeholder without it (the C kernels then do not read it)."""
    if "relief" not in getattr(mdl, "effects", ()):
        return np.zeros(1)
    I = mdl.integrals
    return np.ascontiguousarray(np.asarray(I.Cmean, dtype=np.float64) / float(I.Mb))


class Tableau(ctypes.Structure):
    _fields_ = [(k, _P) for k in ("A", "B", "C", "E3", "E5", "D", "AX", "CX")]


class RunArgs(ctypes.Structure):
    _fields_ = ([(k, ctypes.c_double) for k in ("rtol", "atol", "max_step", "defl_div", "defl_valid")]
                + [(k, ctypes.c_long) for k in ("reduced", "qs", "m", "ie", "ntip", "nts", "stop_valid", "max_steps")]
                + [("tipphi", _P), ("ts", _P), ("Ys", _P), ("t", ctypes.c_double), ("h_abs", ctypes.c_double),
                   ("k", ctypes.c_long), ("t_invalid", ctypes.c_double)]
                + [(k, ctypes.c_long) for k in ("status", "nfev", "nsteps", "nrej")])


def _d(a, keep):
    """Pointer to a float64 C-contiguous array (kept alive in `keep`); the array itself when it is one."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    keep.append(a)
    return a.ctypes.data_as(_P)


def _i(a, keep):
    a = np.ascontiguousarray(a, dtype=np.int64)
    keep.append(a)
    return a.ctypes.data_as(_L)


class _Staging:
    """A float64 buffer per shape and its ctypes pointer, made once: the per-call arrays of the
    repeated entry points (fb_deriv for SciPy's solvers, fb_reduced_full per sample) without a cast
    per call."""

    def __init__(self):
        self._buf = {}

    def get(self, shape):
        """(buffer, pointer) of ``shape``."""
        shape = tuple(shape)
        if shape not in self._buf:
            b = np.empty(shape)
            self._buf[shape] = (b, b.ctypes.data_as(_P))
        return self._buf[shape]

    def put(self, a):
        """Copy ``a`` into its buffer; its pointer."""
        b, p = self.get(np.shape(a))
        b[...] = a
        return p


class Library:
    """A model's built library with its ctypes entry points and the structs of its arguments."""

    def __init__(self, path: Path):
        self.path = path
        lib = ctypes.CDLL(str(path))
        if lib.fb_abi() != ABI:
            raise CBuildError(f"stale C library {path} (ABI {lib.fb_abi()}, runtime {ABI}): delete it and run again")
        for name in ("fb_run", "fb_deriv", "fb_reduced_full", "fb_reduced_full_many", "fb_samples", "fb_hub_rhs"):
            if hasattr(lib, name):
                getattr(lib, name).restype = ctypes.c_long
        self.lib = lib
        self._keep = []

    def model(self, mdl):
        I, keep = mdl.integrals, []
        s = Model(mdl.n_axial, mdl.n_bending, mdl.n, float(I.Mb), float(I.J0),
                  *[_d(getattr(I, k), keep) for k in ("Sxpsi", "Sxphi", "Mpsipsi", "Mpsiphi", "Mphiphi", "Rphiphi", "G",
                                                      "Kpsi", "Kphi", "Dpsi", "Dphi", "Jphi", "Jphiphi")])
        return s, keep

    @staticmethod
    def loads(LD, mdl=None):
        """The Loads struct of a fast.load_tuple (term_par by pointer: rewritten in place by control);
        ``mdl``: the model, whose C̄ a model with `relief` needs (:func:`cbar`)."""
        (nf, point_of, npts, is_body, gen_dof, ngen, ch_start, kind, par, tab_t, tab_v, xP, psiP, phiP, CP) = LD
        if not (par.flags.c_contiguous and par.dtype == np.float64):
            raise ValueError("term_par must be a C-contiguous float64 array")
        keep = []
        s = Loads(nf, npts, ngen, _i(point_of, keep), _i(np.asarray(is_body, np.int64), keep), _i(gen_dof, keep),
                  _i(ch_start, keep), _i(kind, keep), par.ctypes.data_as(_P), _d(tab_t, keep), _d(tab_v, keep),
                  _d(xP, keep), _d(psiP, keep), _d(phiP, keep), _d(CP, keep), _d(cbar(mdl), keep))
        keep.append(par)
        return s, keep

    def tableau(self):
        keep = []
        return Tableau(*[_d(a, keep) for a in fast.coefficients()]), keep

    def deriv(self, mdl, LD, t, y, reduced=False, t_hi=1e300):
        """(ν̇, ν̈) at y from the C kernels (reduced: the reduced axial dofs)."""
        return self.deriv_fn(mdl, LD, reduced)(t, y, t_hi)

    def deriv_fn(self, mdl, LD, reduced=False):
        """f(t, y, t_hi) -> (ν̇, ν̈) from the C kernels, the structs made once (the load table by pointer:
        a rewritten held command is seen): the right-hand side of SciPy's solvers on the C backend."""
        M, k1 = self.model(mdl)
        L, k2 = self.loads(LD, mdl)
        fn, pM, pL, red = self.lib.fb_deriv, ctypes.byref(M), ctypes.byref(L), int(reduced)
        y_in, out = _Staging(), _Staging()

        def f(t, y, t_hi=1e300):
            _ = (k1, k2, M, L)  # keep the arrays and structs alive
            pb = y_in.put(y)
            o, po = out.get(np.shape(y))
            st = fn(pM, pL, red, ctypes.c_double(t), pb, po, ctypes.c_double(t_hi))
            if st:
                raise np.linalg.LinAlgError(STATUS.get(st, f"status {st}"))
            return o.copy()

        return f

    def samples(self, mdl, Y, k, P):
        """Outputs of the first k full samples Y[i] = (ν, ν̇): positions (k, n_points, 2) of the points
        P (a flexbeam.structure.modes point set), energy T + U (k,) and angular momentum about the centroid (k,)."""
        M, keep = self.model(mdl)
        Y = np.ascontiguousarray(Y[:k], dtype=np.float64)
        npt = len(P.x)
        pos, energy, H = np.empty((k, npt, 2)), np.empty(k), np.empty(k)
        arrs = [np.ascontiguousarray(a, dtype=np.float64) for a in (P.x, P.psi, P.phi, P.C, cbar(mdl))]
        st = self.lib.fb_samples(ctypes.byref(M), k, Y.ctypes.data_as(_P), npt, *[a.ctypes.data_as(_P) for a in arrs],
                                 pos.ctypes.data_as(_P), energy.ctypes.data_as(_P), H.ctypes.data_as(_P))
        if st:
            raise MemoryError(STATUS.get(st, f"status {st}"))
        return pos, energy, H

    def reduced_full_fn(self, mdl, LD, t_hi=1e300):
        """f(t, yr) -> full (ν, ν̇) of the reduced axial system at yr = (ν_r, ν̇_r); the structs are
        made once (the load table by pointer: a rewritten held command is seen)."""
        M, k1 = self.model(mdl)
        L, k2 = self.loads(LD, mdl)
        fn, n = self.lib.fb_reduced_full, mdl.n
        pM, pL, th = ctypes.byref(M), ctypes.byref(L), ctypes.c_double(t_hi)

        nu, nud = np.empty(n), np.empty(n)
        p_nu, p_nud = nu.ctypes.data_as(_P), nud.ctypes.data_as(_P)
        yr_in = _Staging()

        def full(t, yr):
            _ = (k1, k2, M, L)  # keep the arrays and structs alive
            pb = yr_in.put(yr)
            st = fn(pM, pL, ctypes.c_double(t), pb, p_nu, p_nud, th)
            if st:
                raise np.linalg.LinAlgError(STATUS.get(st, f"status {st}"))
            return nu.copy(), nud.copy()

        return full

    def reduced_full_many(self, mdl, LD, t, YR, t_hi=1e300) -> np.ndarray:
        """Full samples (k, 2n) = (ν, ν̇) of the reduced axial system at the reduced states YR (k, nr2)
        at the times t (k,): one C call for all the outputs of a run."""
        M, k1 = self.model(mdl)
        L, k2 = self.loads(LD, mdl)
        YR = np.ascontiguousarray(YR, dtype=np.float64)
        t = np.ascontiguousarray(t, dtype=np.float64)
        k = YR.shape[0]
        Y = np.empty((k, 2 * mdl.n))
        st = self.lib.fb_reduced_full_many(ctypes.byref(M), ctypes.byref(L), k, t.ctypes.data_as(_P),
                                           YR.ctypes.data_as(_P), YR.shape[1], Y.ctypes.data_as(_P),
                                           ctypes.c_double(t_hi))
        if st:
            raise np.linalg.LinAlgError(STATUS.get(st, f"status {st}"))
        return Y

    def reduced_full(self, mdl, LD, t, yr, t_hi=1e300):
        """Full (ν, ν̇) of the reduced axial system at yr = (ν_r, ν̇_r)."""
        return self.reduced_full_fn(mdl, LD, t_hi)(t, yr)


class HubModel(ctypes.Structure):
    _fields_ = (Model._fields_ + [("S0", ctypes.c_double), ("Spsi", _P), ("Sphi", _P), ("Cmean", _P),
                                  ("Mh", ctypes.c_double), ("Jh", ctypes.c_double)])


def hub_rhs(lib: Library, integrals, n_axial: int, n_bending: int):
    """rhs(k, nu_k, nud_k) -> (M_k, f_k) of appendage k from the C kernel of a hub model's library
    (integrals: the appendages' flexbeam.runtime.hub._Integrals); the structs are made once."""
    structs = []
    n = 3 + n_axial + n_bending
    for I in integrals:
        keep = []
        arr = [_d(getattr(I, k), keep) for k in ("Sxpsi", "Sxphi", "Mpsipsi", "Mpsiphi", "Mphiphi", "Rphiphi", "G",
                                                 "Kpsi", "Kphi", "Dpsi", "Dphi", "Jphi", "Jphiphi")]
        s = HubModel(n_axial, n_bending, n, float(I.Mb), float(I.J0), *arr, float(I.S0), _d(I.Spsi, keep),
                     _d(I.Sphi, keep), _d(I.Cmean, keep), float(I.Mh), float(I.Jh))
        structs.append((s, keep))
    fn = lib.lib.fb_hub_rhs

    def rhs(k, nu, nud):
        nu = np.ascontiguousarray(nu, dtype=np.float64)
        nud = np.ascontiguousarray(nud, dtype=np.float64)
        M, f = np.empty((n, n)), np.empty(n)
        fn(ctypes.byref(structs[k][0]), nu.ctypes.data_as(_P), nud.ctypes.data_as(_P), M.ctypes.data_as(_P),
           f.ctypes.data_as(_P))
        return M, f

    return rhs


_LIBS: dict = {}


def library(module_name: str, notice: bool = True) -> Library:
    """The loaded library of a generated model, built on first use (NotCompilable without a compiler)."""
    short = module_name.rsplit(".", 1)[-1]
    compiler = find_compiler()
    if compiler is None:
        raise fast.NotCompilable(NO_COMPILER)
    path, _ = library_path(module_name, compiler)
    lib = _LIBS.get(short)
    if lib is not None and lib.path == path:
        return lib
    lib = Library(build(module_name, compiler, notice))
    _LIBS[short] = lib
    return lib


NO_COMPILER = ("no C compiler found ($CC, cc, gcc or clang): the C backend is off, runs use the NumPy backend "
               "(install gcc or clang, e.g. apt-get install gcc)")
