"""The compiled-C backend: the build chain generate -> compile -> ctypes.

derive/ writes every generated function as C into ``generated/c/crosschain.c``
(casadi's code generator) beside a small batch driver. This module

- :func:`compile_library`: builds that source with gcc into a shared library,
  cached by the digest of the source and the flags;
- :func:`compiled_function`: wraps one function of the library as a
  ``casadi.Function`` (``casadi.external``);
- :class:`CFeedback`: calls the complete static feedback u = K(x) directly
  through ctypes (about a microsecond a call), thread-safe.

The runtime needs NumPy, the standard library and gcc here (CasADi only for
:func:`compiled_function`).
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.resources
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from crosschain._design import Design, design_from
from crosschain._kernels import check_name
from crosschain._unit import unit_inputs
from crosschain._validate import as_array, check_switching_tol, path_like, positive

if TYPE_CHECKING:
    import casadi

GCC = "gcc"  # the compiler; a module attribute so that tests can point it elsewhere
CFLAGS = ("-O2", "-fPIC", "-shared", "-fno-semantic-interposition")  # no PLT between the functions of the library
LIBS = ("-lm",)

_LOCK = threading.Lock()
_EXTERNAL: dict = {}  # (name, library) -> casadi.Function
_CDLL: dict[str, ctypes.CDLL] = {}
_LIBS: dict[str, Path] = {}  # build_dir -> library compiled (or found) by this process
_SCALAR_TYPES = (float, int, np.float64)  # list or tuple entries CFeedback copies without as_array
_F64 = np.dtype(np.float64)  # native-order float64: the dtype CFeedback copies without as_array
_isfinite = math.isfinite
_CINT = ctypes.c_longlong  # casadi_int of the generated header (checked against the library)


def _lib_suffix() -> str:
    return {"darwin": ".dylib", "win32": ".dll", "cygwin": ".dll"}.get(sys.platform, ".so")


def _user_tag() -> str:
    if hasattr(os, "getuid"):
        return str(os.getuid())
    import getpass

    return getpass.getuser()


def default_build_dir() -> Path:
    """The per-user cache folder of the compiled library: ``<tmp>/crosschain-<uid>``."""
    return Path(tempfile.gettempdir()) / f"crosschain-{_user_tag()}"


def _private_dir(path: Path) -> None:
    """Create path (mode 0700); refuse a folder owned by another user (a shared /tmp)."""
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    if hasattr(os, "getuid") and path.stat().st_uid != os.getuid():
        raise RuntimeError(f"build_dir: {path} belongs to another user; pass a build_dir of your own")


def compile_library(build_dir: str | Path | None = None) -> Path:
    """Compile generated/c/crosschain.c into a shared library, once per source digest.

    The library is ``<build_dir>/<sha256[:16]>/libcrosschain.so``, where the
    digest covers the C source and the compiler flags; when that file exists it
    is returned without invoking the compiler. The compiler writes to a
    temporary file that is renamed into place, so concurrent calls are safe.
    The default folder is created with mode 0700 and refused if another user
    owns it.

    Parameters
    ----------
    build_dir : str or Path, optional
        Cache folder; default :func:`default_build_dir`.

    Returns
    -------
    Path
        The shared library.

    Raises
    ------
    RuntimeError
        If gcc is not on PATH or fails (its stderr is included).
    """
    base = default_build_dir() if build_dir is None else Path(path_like(build_dir, "build_dir"))
    known = _LIBS.get(str(base))
    if known is not None and known.is_file():
        return known
    if build_dir is None:  # a shared temporary folder: never trust one another user created
        _private_dir(base)
    cdir = importlib.resources.files("crosschain._generated") / "c"
    # the functions, the batch driver and the digital controller's state struct (generated/c)
    sources = [cdir / "crosschain.c", cdir / "crosschain_batch.c", cdir / "crosschain_digital.c"]
    code = b"".join(p.read_bytes() for p in sources)
    digest = hashlib.sha256(code + "\0".join((*CFLAGS, *LIBS)).encode()).hexdigest()
    folder = base / digest[:16]
    lib = folder / f"libcrosschain{_lib_suffix()}"
    if lib.is_file():
        _LIBS[str(base)] = lib
        return lib
    gcc = shutil.which(GCC)
    if gcc is None:
        raise RuntimeError(f"compile_library: the C compiler {GCC!r} is not on PATH; install gcc to use the "
                           "compiled backend (the NumPy and CasADi backends do not need it)")
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".build-", suffix=_lib_suffix())
    os.close(fd)
    try:
        # an installed package is a folder on disk (pip never installs crosschain zipped)
        cmd = [gcc, *CFLAGS, f"-I{cdir}", *(str(p) for p in sources), "-o", tmp, *LIBS]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"compile_library: `{' '.join(cmd)}` failed with exit code {proc.returncode}:\n"
                               f"{proc.stderr.strip()}")
        os.replace(tmp, lib)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    _LIBS[str(base)] = lib
    return lib


def compiled_function(name: str, library: str | Path | None = None) -> casadi.Function:
    """A generated function from the compiled C library, as ``casadi.external`` (cached).

    Parameters
    ----------
    name : str
        A function listed in generated/MANIFEST.json.
    library : str or Path, optional
        The shared library; default :func:`compile_library` ``()``.

    Returns
    -------
    casadi.Function
        Same inputs and output as :func:`crosschain.load_function` ``(name)``.
    """
    check_name(name)
    lib = str(compile_library() if library is None else Path(path_like(library, "library")))
    import casadi  # only this wrapper needs CasADi; CFeedback calls the library through ctypes

    with _LOCK:
        fn = _EXTERNAL.get((name, lib))
        if fn is None:
            fn = casadi.external(name, lib)
            _EXTERNAL[(name, lib)] = fn
    return fn


def _cdll(lib: Path) -> ctypes.CDLL:
    key = str(lib)
    with _LOCK:
        if key not in _CDLL:
            _CDLL[key] = ctypes.CDLL(key)
        return _CDLL[key]


class _Workspace:
    """One thread's buffers for a CFeedback: x, u, casadi's work vectors and the pointer tables.

    ctypes releases the GIL during the call, so two threads sharing these buffers would
    overwrite each other's x or u mid-call (issue 9 item 7); each thread gets its own.
    """

    __slots__ = ("arg", "base", "call_args", "iw", "res", "u", "w", "x")

    def __init__(self, par: np.ndarray, n_arg: int, n_res: int, n_iw: int, n_w: int) -> None:
        self.x = np.zeros(5)
        self.u = np.zeros(2)
        self.iw = (_CINT * n_iw)()
        self.w = (ctypes.c_double * n_w)()
        self.arg = (ctypes.c_void_p * n_arg)()
        self.res = (ctypes.c_void_p * n_res)()
        self.arg[0] = self.x.ctypes.data
        for i in range(par.size):
            self.arg[1 + i] = par.ctypes.data + 8 * i
        self.res[0] = self.u.ctypes.data
        self.call_args = (self.arg, self.res, self.iw, self.w, 0)  # mem = 0: the generated code keeps no memory
        # batch driver: input i of state k at base[i] + k * stride[i] (x batched, the parameters shared)
        self.base = (ctypes.c_void_p * (1 + par.size))(0, *[par.ctypes.data + 8 * i for i in range(par.size)])


class CFeedback:
    """The static switched feedback u = K(x) of Section III-D, called directly in compiled C.

    The same law as :class:`crosschain.SwitchedFeedback` (the generated
    ``crosschain_feedback_<g0|gpi>``), called through ctypes with preallocated
    buffers, so one call costs about a microsecond. Thread-safe: each thread
    calling an instance gets its own buffers (created on its first call).
    The parameters are keyword-only, with the names of SwitchedFeedback.

    Parameters
    ----------
    design : Design, optional
        The law's design choices in one frozen object (theta fixed, e.g. by
        ``Design.for_state(x0)``); exclusive with the loose keywords below.
    alpha : float
        Aspect ratio of the figure-8 loop (14), in ``crosschain.ALPHA_RANGE``.
    gamma : {0, pi}
        Final reference of phi (43).
    theta : float
        Pre-rotation angle (34).
    direction, d2_point : {0, 1, -1}
        The law's plan inputs, as in SwitchedFeedback (0: the law's cost chooses).
    tol, scale : float
        Switching-set tolerances as in SwitchedFeedback:
        eps = (tol, tol * scale, tol * scale**3) for (phi, r, z).
    library : str or Path, optional
        The compiled library; default :func:`compile_library` ``()``.

    With ``design.unit_input`` the wrapper returns K(x) / ||K(x)||_2 after the C call (0 at
    the origin). A C user calling ``crosschain_feedback_<g>`` directly adds one line after it:
    ``double n = hypot(u[0], u[1]); if (n > 0) { u[0] /= n; u[1] /= n; }``.

    Examples
    --------
    >>> K = CFeedback(alpha=1.0, gamma=0.0)  # doctest: +SKIP
    >>> K([1.0, 0.0, 0.0, 0.0, 0.0])  # doctest: +SKIP
    array([-1.,  0.])
    """

    def __init__(self, *, design: Design | None = None, alpha: float = 1.0, gamma: float = math.pi,
                 theta: float = 0.0, direction: int = 0, d2_point: int = 0, tol: float = 1e-9, scale: float = 1.0,
                 library: str | Path | None = None) -> None:
        if design is None and theta is None:
            raise ValueError("theta: CFeedback needs a fixed angle (Design.for_state(x0) gives (34))")
        design = design_from(design, alpha=alpha, gamma=gamma, theta=theta, direction=direction,
                             d2_point=d2_point, theta_default=0.0)
        if design.theta is None:
            raise ValueError("design: theta is None; fix the angle with design.for_state(x0)")
        self.design = design
        # the scalar inputs of crosschain_feedback_*, in order: alpha, theta, eps (3), direction, d2_point
        self._par = np.array([design.alpha, design.theta, 0.0, 0.0, 0.0, design.direction, design.d2_point],
                             dtype=float)
        self.tol = check_switching_tol(tol)
        self.scale = positive(scale, "scale")
        self.name = f"crosschain_feedback_{design.gamma.suffix}"
        self.library = compile_library() if library is None else Path(path_like(library, "library"))
        cdll = _cdll(self.library)
        # int name(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem),
        # called with the ctypes arrays of a _Workspace (passed as pointers) and a Python int for mem: a
        # private prototype without argtypes, which skips ctypes' per-argument conversion (~0.3 us a call)
        self._fn_addr = ctypes.cast(getattr(cdll, self.name), ctypes.c_void_p).value
        self._fn = ctypes.CFUNCTYPE(ctypes.c_int)(self._fn_addr)
        if cdll.crosschain_casadi_int_size() != ctypes.sizeof(_CINT):
            raise RuntimeError("CFeedback: casadi_int of the library is not long long int")
        sz = [_CINT() for _ in range(4)]
        work = getattr(cdll, f"{self.name}_work")
        work.argtypes = [ctypes.POINTER(_CINT)] * 4
        work.restype = ctypes.c_int
        if work(*sz) != 0:
            raise RuntimeError(f"CFeedback: {self.name}_work failed")
        self._sizes = tuple(max(int(s.value), 1) for s in sz)  # n_arg, n_res, n_iw, n_w
        n_arg, n_res = self._sizes[:2]
        n_par = self._par.size
        if n_arg < 1 + n_par or n_res < 1:
            raise RuntimeError(f"CFeedback: {self.name} expects {n_arg} inputs and {n_res} outputs, "
                               f"not {1 + n_par} and 1")
        for fname in ("incref", "checkout"):  # no-ops for this generated code, kept for the C API contract
            getattr(cdll, f"{self.name}_{fname}")()
        batch = self._batch = cdll.crosschain_batch
        batch.argtypes = [ctypes.c_void_p, _CINT, ctypes.c_void_p, ctypes.c_void_p, _CINT, ctypes.c_void_p, _CINT,
                          ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        batch.restype = ctypes.c_int
        self._n_in = 1 + n_par
        self._stride = (_CINT * self._n_in)(5, *[0] * n_par)
        self._local = threading.local()
        self.eps = (self.tol, self.tol * self.scale, self.tol * self.scale**3)

    def _workspace(self) -> _Workspace:
        """This thread's buffers (created on its first call)."""
        try:
            return self._local.ws
        except AttributeError:
            ws = self._local.ws = _Workspace(self._par, *self._sizes)
            return ws

    alpha = property(lambda self: self.design.alpha, doc="Aspect ratio of the loop (14).")
    gamma = property(lambda self: self.design.gamma, doc="Final reference of phi (43), a Gamma.")
    theta = property(lambda self: self.design.theta, doc="Pre-rotation angle (34).")
    direction = property(lambda self: self.design.direction, doc="Plan input: direction of travel.")
    d2_point = property(lambda self: self.design.d2_point, doc="Plan input: point of D2.")
    gamma_index = property(lambda self: self.design.gamma.index, doc="0 for gamma = 0, 1 for pi.")

    @property
    def eps(self) -> tuple[float, float, float]:
        """(eps_phi, eps_r, eps_z) passed to the generated law (set them before sharing the instance)."""
        return tuple(float(v) for v in self._par[2:5])

    @eps.setter
    def eps(self, value) -> None:
        try:
            items = list(value)
        except TypeError:
            raise ValueError(f"eps: expected (eps_phi, eps_r, eps_z), got {value!r}") from None
        if len(items) != 3:
            raise ValueError(f"eps: expected 3 tolerances (eps_phi, eps_r, eps_z), got {len(items)}")
        self._par[2:5] = [positive(v, n) for v, n in zip(items, ("eps_phi", "eps_r", "eps_z"), strict=True)]

    @classmethod
    def from_feedback(cls, feedback, *, library: str | Path | None = None) -> CFeedback:
        """The compiled twin of a :class:`crosschain.SwitchedFeedback` (same alpha, gamma, theta, eps, plan)."""
        out = cls(design=feedback.design, tol=feedback.tol, scale=feedback.scale, library=library)
        out.eps = feedback.eps
        return out

    def __call__(self, x) -> np.ndarray:
        """u = K(x) for one state x of shape (5,); returns a new array of shape (2,)."""
        try:
            ws = self._local.ws
        except AttributeError:
            ws = self._workspace()
        xb = ws.x
        if type(x) is np.ndarray and x.shape == (5,) and x.dtype is _F64:
            xb[:] = x
        elif type(x) in (list, tuple) and len(x) == 5 and all(type(v) in _SCALAR_TYPES for v in x):
            xb[:] = x
        else:
            xs, single = as_array(x, "x", 5)
            if not single:
                raise ValueError(f"x: expected one state of shape (5,), got {xs.shape}; use call_batch")
            xb[:] = xs
        if not all(map(_isfinite, xb.tolist())):
            raise ValueError("x: contains NaN or infinity")
        if self._fn(*ws.call_args):
            raise RuntimeError(f"{self.name} returned an error")
        return self._scaled(ws.u.copy())

    def call_batch(self, X) -> np.ndarray:
        """u = K(x) for a batch X of shape (n, 5); returns shape (n, 2).

        One ctypes call: the loop over the states runs in C
        (generated/c/crosschain_batch.c).
        """
        xs, single = as_array(X, "X", 5)
        if single:
            raise ValueError(f"X: expected a batch of shape (n, 5), got {xs.shape}")
        xs = np.ascontiguousarray(xs)
        out = np.empty((xs.shape[0], 2))
        ws = self._workspace()
        ws.base[0] = xs.ctypes.data
        try:
            if self._batch(self._fn_addr, self._n_in, ws.base, self._stride, xs.shape[0], out.ctypes.data, 2,
                           ws.arg, ws.res, ws.iw, ws.w):
                raise RuntimeError(f"{self.name} returned an error")
        finally:  # the driver re-points arg[0] and res[0]; single calls read x and u from the workspace
            ws.arg[0] = ws.x.ctypes.data
            ws.res[0] = ws.u.ctypes.data
        return self._scaled(out)

    def _scaled(self, u: np.ndarray) -> np.ndarray:
        """The paper's u, or u / ||u|| for a unit-input design (Design.unit_input)."""
        return unit_inputs(u) if self.design.unit_input else u

    def __repr__(self) -> str:
        return f"CFeedback(design={self.design!r}, tol={self.tol}, scale={self.scale})"


__all__ = ["CFLAGS", "GCC", "LIBS", "CFeedback", "compile_library", "compiled_function", "default_build_dir"]
