"""Systems whose fields come from a folder of generated functions: the built-in machines and the user's own.

A folder (written by derive/systems/emit.py: ``make generate`` for the machines of Fig. 1 in
generated/systems/<name>/, ``python -m derive system FILE --out DIR`` for a user's system) holds
``kernels.py`` (NumPy), ``casadi/*.casadi``, ``c/<name>.{c,h}`` and ``manifest.json``.
:func:`load` returns a :class:`LoadedSystem` on it; nothing here imports SymPy.
"""

from __future__ import annotations

import importlib.util
import json
import threading
from functools import cached_property
from pathlib import Path

import casadi
import numpy as np

from crosschain._core.validate import real
from crosschain.systems._system import System, wrap

FORMAT = 1  # the folder format written by derive/systems/emit.py
_LOCK = threading.Lock()
_KERNELS: dict[Path, Kernels] = {}


class Kernels:
    """The generated functions of one folder: its manifest, NumPy module and CasADi Functions."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        try:
            self.manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"path: {folder} holds no readable manifest.json ({exc})") from None
        if self.manifest.get("format") != FORMAT:
            raise ValueError(f"path: {folder}/manifest.json has format {self.manifest.get('format')!r}, "
                             f"this runtime reads format {FORMAT} (regenerate it with python -m derive system)")
        name = self.manifest["name"]
        spec = importlib.util.spec_from_file_location(f"crosschain_system_{name}_{abs(hash(folder))}",
                                                      folder / "kernels.py")
        if spec is None or spec.loader is None:
            raise ValueError(f"path: {folder} holds no kernels.py")
        self.numpy = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(self.numpy)
        self.scalar = None
        if (folder / "scalar.py").is_file():
            spec = importlib.util.spec_from_file_location(f"crosschain_system_{name}_{abs(hash(folder))}_scalar",
                                                          folder / "scalar.py")
            self.scalar = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(self.scalar)
        self._casadi: dict[str, casadi.Function] = {}

    def np(self, what: str):
        return getattr(self.numpy, f"{self.manifest['name']}_{what}")

    def has(self, what: str) -> bool:
        return f"{self.manifest['name']}_{what}" in self.manifest["functions"]

    def casadi(self, what: str) -> casadi.Function:
        key = f"{self.manifest['name']}_{what}"
        with _LOCK:
            if key not in self._casadi:
                self._casadi[key] = casadi.Function.load(str(self.folder / self.manifest["functions"][key]["file"]))
            return self._casadi[key]


def kernels(folder) -> Kernels:
    """The (cached) kernels of a folder."""
    folder = Path(folder).resolve()
    with _LOCK:
        k = _KERNELS.get(folder)
    if k is None:
        k = Kernels(folder)
        with _LOCK:
            _KERNELS[folder] = k
    return k


def builtin_folder(name: str) -> Path:
    """generated/systems/<name> (installed as crosschain._generated.systems.<name>)."""
    import crosschain._generated as gen

    return Path(gen.__file__).resolve().parent / "systems" / name


class GeneratedSystem(System):
    """A System on a folder of generated kernels; a subclass (or the instance) names the folder and the
    parameter values in the manifest's order."""

    @property
    def _kernels(self) -> Kernels:
        raise NotImplementedError

    @cached_property
    def _p(self) -> list[np.ndarray]:
        vals = [self.params[p["name"]] for p in self._kernels.manifest["params"]]
        return [np.array(vals, dtype=float)] if vals else []

    @cached_property
    def _scalar_flow(self):
        k = self._kernels
        return getattr(k.scalar, f"{k.manifest['name']}_flow") if k.scalar is not None else None

    @cached_property
    def _plist(self) -> list[float]:
        return [float(v) for v in self._p[0]] if self._p else []

    def _fields_key(self):
        return ("generated", str(self._kernels.folder), tuple(self._plist))

    @property
    def name(self) -> str:  # type: ignore[override]
        return self._kernels.manifest["name"]

    @property
    def state_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return tuple(self._kernels.manifest["state_names"])

    @property
    def input_names(self) -> tuple[str, str]:  # type: ignore[override]
        return tuple(self._kernels.manifest["input_names"])

    @property
    def reference(self) -> str:  # type: ignore[override]
        return self._kernels.manifest["reference"]

    @property
    def singular_set(self) -> str:  # type: ignore[override]
        return self._kernels.manifest["singular_set"]

    @property
    def angles(self) -> tuple[int, ...]:  # type: ignore[override]
        return tuple(self._kernels.manifest["angles"])

    @property
    def flow_tolerance(self) -> float:  # type: ignore[override]
        from crosschain.systems._integrate import STATED_ERROR

        return 0.0 if self._kernels.has("flow") else STATED_ERROR

    def _fields_batch(self, q):
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._kernels.np("fields")(q, *self._p)

    def _hall_batch(self, q):
        if len(q) == 1 and self._kernels.has("hall_frame"):  # one state, the planner's common call: ~5x faster
            return self._hall_one(q[0])[None]
        return self._kernels.np("hall_frame")(q, *self._p)

    def _hall_one(self, q: np.ndarray) -> np.ndarray:
        """The Hall frame (5, 5) at one state: the CasADi Function evaluated into buffers (no conversion)."""
        from crosschain.systems._sqp import Bound
        from crosschain.systems._system import model_of

        def build():
            fn = self._kernels.casadi("hall_frame")
            return Bound(fn, [np.zeros(self.n), *[np.array(p) for p in self._p]]), threading.Lock()

        bound, lock = model_of(self, ("hall_frame_one",), build)
        with lock:  # the buffers are shared
            return bound(q, *self._p)[0].reshape(5, 5).copy()  # (25, 1) column-major: the rows of H in order

    def singular_value(self, q) -> float:
        """The function whose zero set is the singular set (``singular_set``), at one state."""
        return float(self._kernels.np("singular")(self.state(q), *self._p))

    def _bound(self, what: str, names: list[str], sizes: list[int]) -> tuple[casadi.Function, list, list]:
        fn = self._kernels.casadi(what)
        syms = [casadi.SX.sym(n, k) for n, k in zip(names, sizes, strict=True)]
        return fn, syms, [*syms, *self._p]

    def _casadi_chart_fields(self) -> casadi.Function:
        fn, syms, args = self._bound("chart_fields", ["s", "q_ref"], [5, self.n])
        F = casadi.reshape(fn(*args), 2, 5).T  # row-major (5, 2) output
        return casadi.Function(f"{self.name}_chart_fields", syms, [F], ["s", "q_ref"], ["fields"])

    def _casadi_rhs(self) -> casadi.Function:
        fn, syms, args = self._bound("rhs", ["q", "u"], [self.n, 2])
        return casadi.Function(f"{self.name}_rhs", syms, [fn(*args)], ["q", "u"], ["q_dot"])

    def casadi_state_fields(self) -> casadi.Function:
        """casadi.Function q -> (n, 2): the fields in the state coordinates (the parameters bound)."""
        fn, syms, args = self._bound("fields", ["q"], [self.n])
        return casadi.Function(f"{self.name}_fields", syms, [casadi.reshape(fn(*args), 2, self.n).T], ["q"], ["fields"])

    def _to_chart(self, q, q_ref):
        s = self._kernels.np("to_chart")(q, q_ref, *self._p)
        for k in self.angles:  # the translation chart: chart index = state index
            s[:, k] = wrap(s[:, k])
        return s

    def _from_chart(self, s, q_ref):
        return self._kernels.np("from_chart")(s, q_ref, *self._p)

    def _flow(self, q, u, h):
        if self._scalar_flow is not None:  # the closed form on plain floats: a few microseconds a segment
            args = (self._plist,) if self._plist else ()
            return np.array(self._scalar_flow(q.tolist(), u.tolist(), float(h), *args))
        return self._held_flow(q, u, h)


class LoadedSystem(GeneratedSystem):
    """A system read from a folder written by ``python -m derive system`` (see :func:`load`)."""

    def __init__(self, folder, params: dict[str, float]) -> None:
        self._folder_kernels = kernels(folder)
        known = [p["name"] for p in self._folder_kernels.manifest["params"]]
        unknown = sorted(set(params) - set(known))
        if unknown:
            raise ValueError(f"{unknown[0]}: not a parameter of {self._folder_kernels.manifest['name']} "
                             f"(its parameters: {', '.join(known) or 'none'})")
        values = {p["name"]: p["default"] for p in self._folder_kernels.manifest["params"]}
        for k, v in params.items():
            values[k] = real(v, k)
        self._values = values
        for k, v in values.items():
            setattr(self, k, v)

    @property
    def _kernels(self) -> Kernels:
        return self._folder_kernels

    @property
    def params(self) -> dict[str, float]:
        return dict(self._values)

    @cached_property
    def _chart_fields_function(self) -> casadi.Function:
        return self._casadi_chart_fields()

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"load({str(self._kernels.folder)!r}{', ' if args else ''}{args})"


def load(path, **params) -> LoadedSystem:
    """The system in a folder written by ``python -m derive system FILE --out DIR``.

    Parameters
    ----------
    path : str or os.PathLike
        The folder (holding manifest.json, kernels.py, casadi/, c/).
    **params : float
        Parameter values by name; the others take the defaults written in the file.

    Returns
    -------
    LoadedSystem
        A :class:`~crosschain.systems.System` that ``crosschain.steer`` takes.

    Raises
    ------
    ValueError
        ``path`` without a readable manifest of this format; a parameter it does not have.
    """
    if not isinstance(path, (str, Path)) and not hasattr(path, "__fspath__"):
        raise ValueError(f"path: expected a folder path, got {type(path).__name__}")
    folder = Path(path)
    if not folder.is_dir():
        raise ValueError(f"path: {folder} is not a folder")
    return LoadedSystem(folder, params)


__all__ = ["GeneratedSystem", "Kernels", "LoadedSystem", "builtin_folder", "kernels", "load"]
