"""CasADi helpers for the generated functions.

Every function derive/ emits exists three times in generated/: as NumPy code
(``crosschain._generated.numpy_kernels``), as a serialised ``casadi.Function``
(``generated/casadi/<name>.casadi``) and as C (``generated/c/crosschain.c``,
built and called by :mod:`crosschain._backends.build`). This module serves the second:

- :func:`load_function`, :func:`feedback_function`: the serialised Functions;
- :func:`casadi_batch`: any of the Functions (serialised, or compiled through
  :func:`crosschain.compiled_function`) on a batch of states via ``Function.map``;
- :func:`manifest`: the table of generated functions (generated/MANIFEST.json).

The runtime needs NumPy, CasADi and the standard library only.
"""

from __future__ import annotations

import importlib.resources
import math
import threading
from pathlib import Path

import casadi
import numpy as np

from crosschain._backends.build import compile_library, compiled_function
from crosschain._core.kernels import check_name, manifest
from crosschain._core.modes import Gamma
from crosschain._core.validate import choice, flag, path_like, real_array

CHUNK = 4096  # largest Function.map size built by casadi_batch (building a map costs O(n))

_LOCK = threading.Lock()
_FUNCTIONS: dict[str, casadi.Function] = {}
_MAPS: dict[tuple[str, str | None, int, str], _MappedBuffers] = {}


def load_function(name: str) -> casadi.Function:
    """The serialised CasADi Function ``generated/casadi/<name>.casadi`` (loaded once, then cached).

    Parameters
    ----------
    name : str
        A function listed in generated/MANIFEST.json, e.g. ``"crosschain_f"``.

    Returns
    -------
    casadi.Function
        Inputs and the single output ``out`` as listed in the manifest; matrix
        outputs are flattened row by row (as the NumPy kernels' last axes).

    Raises
    ------
    ValueError
        If ``name`` is not a generated function.
    """
    check_name(name)
    with _LOCK:
        fn = _FUNCTIONS.get(name)
        if fn is None:
            res = importlib.resources.files("crosschain._generated") / "casadi" / manifest()[name]["file"]
            with importlib.resources.as_file(res) as path:
                fn = casadi.Function.load(str(path))
            _FUNCTIONS[name] = fn
    return fn


def feedback_function(gamma=math.pi, *, unit_input: bool = False) -> casadi.Function:
    """The complete static feedback u = K(x) as a CasADi Function.

    Parameters
    ----------
    gamma : {0, pi} or {"0", "pi"}
        Final reference of phi (43).
    unit_input : bool
        False: the paper's law, the generated Function itself. True: the unit-input law
        u = K(x) / ||K(x)||_2, 0 where K(x) = 0 (``Design(unit_input=True)``), a Function
        ``crosschain_feedback_<g>_unit`` wrapping the generated one.

    Returns
    -------
    casadi.Function
        ``crosschain_feedback_g0`` or ``crosschain_feedback_gpi`` (or its ``_unit`` wrapper):
        inputs x (5), alpha, theta, eps_phi, eps_r, eps_z, direction, d2_point; output u (2).
    """
    fn = load_function(f"crosschain_feedback_{Gamma.of(gamma).suffix}")
    if not flag(unit_input, "unit_input"):
        return fn
    args = [casadi.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    u = fn(*args)
    n = casadi.norm_2(u)
    # if_else(c, a, b) selects without mixing: a = u / n is never taken where n = 0
    return casadi.Function(f"{fn.name()}_unit", args, [casadi.if_else(n > 0, u / n, casadi.DM.zeros(2))],
                           [fn.name_in(i) for i in range(fn.n_in())], [fn.name_out(0)])


# --- batches through Function.map ---------------------------------------------------------


class _MappedBuffers:
    """A ``Function.map`` of m states bound to NumPy buffers (``Function.buffer``).

    The map reads its inputs from and writes its output to these arrays without
    conversion: an input of k rows over m states is k x m column-major, which is the
    C-order array of shape (m, k). Converting each chunk to ``casadi.DM`` instead costs
    ~45 ns per number, more than evaluating the compiled law. One set of buffers per
    map, guarded by ``lock`` (evaluations of the same map are serialised).
    """

    def __init__(self, fn: casadi.Function) -> None:
        self.fn = fn
        self.ins = [np.zeros((fn.size2_in(i), fn.size1_in(i))) for i in range(fn.n_in())]
        self.out = np.zeros((fn.size2_out(0), fn.size1_out(0)))
        self.lock = threading.Lock()
        self.buf, self.trigger = fn.buffer()
        for i, arr in enumerate(self.ins):
            self.buf.set_arg(i, memoryview(arr))
        self.buf.set_res(0, memoryview(self.out))


def _mapped(name: str, library: str | None, m: int, parallelization: str) -> _MappedBuffers:
    key = (name, library, m, parallelization)
    mapped = _MAPS.get(key)
    if mapped is None:
        base = load_function(name) if library is None else compiled_function(name, library)
        if not all(base.sparsity_in(i).is_dense() for i in range(base.n_in())) or not base.sparsity_out(0).is_dense():
            raise RuntimeError(f"{name}: casadi_batch needs dense inputs and output")
        fn = base.map(m, parallelization, 2) if parallelization == "thread" else base.map(m, parallelization)
        mapped = _MappedBuffers(fn)
        with _LOCK:
            mapped = _MAPS.setdefault(key, mapped)
    return mapped


def casadi_batch(name: str, *inputs, compiled: bool = False, library: str | Path | None = None,
                 parallelization: str = "serial") -> np.ndarray:
    """Evaluate a generated CasADi Function on a batch, with the batch as the leading axis.

    Each input is either batched, shape (n, k) (or (n,) for a scalar input),
    or shared by the whole batch, shape (k,) or a scalar. The batch is cut into
    chunks of at most ``CHUNK`` states, each evaluated by a cached
    ``Function.map`` that reads and writes NumPy buffers directly. Safe to call
    from several threads: evaluations of the same cached map take turns.

    Parameters
    ----------
    name : str
        A function listed in generated/MANIFEST.json.
    *inputs : array_like
        One per input of the function, in the manifest's order.
    compiled : bool
        Use the compiled C library (:func:`compiled_function`) instead of the
        serialised Function (CasADi's virtual machine).
    library : str or Path, optional
        With ``compiled``: the shared library; default :func:`compile_library` ``()``.
    parallelization : {"serial", "thread"}
        Passed to ``Function.map`` ("thread" uses 2 threads).

    Returns
    -------
    numpy.ndarray, shape (n, *out_shape)
        out_shape as in the manifest (e.g. (5, 5) for the Jacobians, () for
        scalars), the same layout as the NumPy kernels.
    """
    check_name(name)
    choice(parallelization, "parallelization", ("serial", "thread"))
    compiled = flag(compiled, "compiled")
    lib = None
    if compiled:
        lib = str(compile_library() if library is None else Path(path_like(library, "library")))
    spec = manifest()[name]
    sizes, names = spec["input_sizes"], spec["inputs"]
    if len(inputs) != len(sizes):
        raise ValueError(f"inputs: {name} takes {len(sizes)} inputs ({', '.join(names)}), got {len(inputs)}")
    n = None
    cols: list[tuple[bool, np.ndarray]] = []
    for value, k, nm in zip(inputs, sizes, names, strict=True):
        arr = real_array(value, nm)
        if k == 1 and arr.ndim == 1 and arr.shape != (1,):
            arr = arr[:, None]
        if arr.ndim == 2 and arr.shape[1] == k:
            if n is not None and arr.shape[0] != n:
                raise ValueError(f"{nm}: batch of {arr.shape[0]} rows, but an earlier input has {n}")
            n = arr.shape[0]
            cols.append((True, arr))
        elif arr.size == k and arr.ndim <= 1:
            cols.append((False, arr.reshape(k, 1)))
        else:
            raise ValueError(f"{nm}: expected shape (n, {k}) or ({k},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{nm}: contains NaN or infinity")
    if n is None:
        raise ValueError(f"inputs: none of the inputs of {name} is a batch (shape (n, k))")
    out_shape = tuple(spec["out_shape"])
    n_out = math.prod(out_shape)
    result = np.empty((n, n_out))
    start = 0
    while start < n:
        rest = n - start
        m = CHUNK if rest >= CHUNK else 1 << (rest - 1).bit_length()  # pad the tail to a power of 2
        stop = min(start + m, n)
        rows = stop - start
        mapped = _mapped(name, lib, m, parallelization)
        with mapped.lock:
            for (batched, arr), buf in zip(cols, mapped.ins, strict=True):
                if batched:
                    buf[:rows] = arr[start:stop]
                    buf[rows:] = arr[stop - 1]  # the padding repeats the last state
                else:
                    buf[:] = arr.reshape(1, -1)  # a shared input, repeated for every state
            mapped.trigger()
            result[start:stop] = mapped.out[:rows]
        start = stop
    return result.reshape((n, *out_shape))


__all__ = ["casadi_batch", "feedback_function", "load_function", "manifest"]
