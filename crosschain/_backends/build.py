"""The compiled-C backend: the build chain generate -> compile -> ctypes.

derive/ writes every generated function as C into ``generated/c/crosschain.c``
(casadi's code generator) beside a small batch driver. This module

- :func:`compile_library`: builds that source with gcc into a shared library,
  cached by the digest of the source and the flags;
- :func:`compiled_function`: wraps one function of the library as a
  ``casadi.Function`` (``casadi.external``);
- :func:`cdll`: the library loaded once per process for ctypes callers
  (``crosschain._backends.cfeedback``, the digital controller's C struct).

The runtime needs NumPy, the standard library and gcc here (CasADi only for
:func:`compiled_function`).
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.resources
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from crosschain._core.kernels import check_name
from crosschain._core.validate import path_like

if TYPE_CHECKING:
    import casadi

GCC = "gcc"  # the compiler; a module attribute so that tests can point it elsewhere
CFLAGS = ("-O2", "-fPIC", "-shared", "-fno-semantic-interposition")  # no PLT between the functions of the library
LIBS = ("-lm",)

_LOCK = threading.Lock()
_EXTERNAL: dict = {}  # (name, library) -> casadi.Function
_CDLL: dict[str, ctypes.CDLL] = {}
_LIBS: dict[str, Path] = {}  # build_dir -> library compiled (or found) by this process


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
    """Compile the C of generated/c (crosschain.c and its companions) into a shared library, once per source digest.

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
    # the functions, the batch driver, the digital controller's state struct, the branching feedback (generated/c)
    sources = [cdir / "crosschain.c", cdir / "crosschain_batch.c", cdir / "crosschain_digital.c",
               cdir / "crosschain_feedback.c"]
    # the digest covers every header the sources include (crosschain_helpers.h among them): an edited
    # helper must not reuse a library built from the old one
    headers = sorted((p for p in cdir.iterdir() if p.name.endswith(".h")), key=lambda p: p.name)
    code = b"".join(p.read_bytes() for p in [*sources, *headers])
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


def cdll(lib: Path) -> ctypes.CDLL:
    key = str(lib)
    with _LOCK:
        if key not in _CDLL:
            _CDLL[key] = ctypes.CDLL(key)
        return _CDLL[key]




__all__ = ["CFLAGS", "GCC", "LIBS", "cdll", "compile_library", "compiled_function", "default_build_dir"]
