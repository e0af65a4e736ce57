"""Input checks shared by the public API: every bad input is a ValueError naming it."""

from __future__ import annotations

import math
import numbers

import numpy as np

from crosschain._core.modes import Gamma


def as_array(value, name: str, last: int) -> tuple[np.ndarray, bool]:
    """A finite float array of shape (last,) or (n, last); returns it and whether it was single."""
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged nested sequences
        raise ValueError(f"{name}: not an array of numbers ({exc})") from None
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise ValueError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if arr.dtype.kind == "b":
        raise ValueError(f"{name}: expected real numbers, got booleans")
    arr = arr.astype(float)
    if arr.ndim not in (1, 2) or arr.shape[-1] != last:
        raise ValueError(f"{name}: expected shape ({last},) or (n, {last}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinity")
    return arr, arr.ndim == 1


def one_state(value, name: str = "x0") -> np.ndarray:
    """One finite state of (1), shape (5,)."""
    arr, single = as_array(value, name, 5)
    if not single:
        raise ValueError(f"{name}: expected one state of shape (5,)")
    return arr


def real(value, name: str) -> float:
    """A finite real scalar."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        try:
            if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
                value = value.item()
            else:
                raise TypeError
        except TypeError:
            raise ValueError(f"{name}: expected a real number, got {value!r}") from None
    try:
        value = float(value)
    except OverflowError:
        raise ValueError(f"{name}: too large for a float") from None
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value}")
    return value


def positive(value, name: str) -> float:
    """A finite real scalar > 0."""
    v = real(value, name)
    if v <= 0:
        raise ValueError(f"{name}: must be > 0, got {v}")
    return v


# Supported aspect ratios of the loop (14), everywhere alpha enters (tests/test_simulate.py
# measures both ends: every state of [-2, 2]^5 tried reaches 1e-3 of its size there)
ALPHA_RANGE = (0.01, 50.0)
# Largest homogeneous size s of a state the closed loop can steer in double precision: a loop of
# size ~s carries x4, x5 ~ s^3, whose rounding (~1.5e-15 s^3, measured from (-s, 0, 0, 0, 0)) must
# stay below the Monte-Carlo criterion's 1e-3 max|x0| >= 1e-3 s: s <~ 8e5; 1e5 leaves a factor 70
# (tests/test_simulate.py: (-1e5, 0, 0, 0, 0) ends 1.45 from the origin, (-1e6, ...) 1460)
MIN_DT = 1e-9  # simulate, DigitalController: below it a run has too many output samples (hybrid) or samples
MAX_REACH_TOL = 1.0  # DigitalController, solve_switched: a done tolerance above unit size steers nothing
MAX_SIZE = 1e5


def check_alpha(value, name: str = "alpha") -> float:
    """alpha as a float in ALPHA_RANGE; ValueError naming ``name`` otherwise."""
    a = positive(value, name)
    lo, hi = ALPHA_RANGE
    if not lo <= a <= hi:
        raise ValueError(f"{name}: must be in the supported range [{lo:g}, {hi:g}], got {a:g}")
    return a


MAX_SWITCHING_TOL = 1e-3  # |phi - phi_set| <= tol: beyond ~1e-3 rad the sets are no longer the law's


def check_switching_tol(value, name: str = "tol") -> float:
    """A switching-set tolerance: a float in (0, MAX_SWITCHING_TOL]; ValueError naming ``name``."""
    t = positive(value, name)
    if t > MAX_SWITCHING_TOL:
        raise ValueError(f"{name}: a switching-set tolerance must be <= {MAX_SWITCHING_TOL:g} (a wider set is "
                         f"another law), got {t:g}")
    return t


def check_tolerance_scale(value, name: str = "scale") -> float:
    """The size factor of a feedback's tolerances: a float in (0, 1 + MAX_SIZE]; ValueError naming ``name``."""
    s = positive(value, name)
    if s > 1.0 + MAX_SIZE:
        raise ValueError(f"{name}: must be <= 1 + {MAX_SIZE:g}, the largest size the law can steer, got {s:g}")
    return s


def homogeneous_size(x) -> float:
    """max(|x1|, |x2|, |x3|^(1/2), |x4|^(1/3), |x5|^(1/3)): the size that matches the
    dilation of (1) (x1, x2 of weight 1, x3 of weight 2, x4, x5 of weight 3)."""
    xs = np.abs(np.asarray(x, dtype=float))
    return float(max(xs[0], xs[1], xs[2] ** 0.5, xs[3] ** (1 / 3), xs[4] ** (1 / 3)))


def steerable_state(value, name: str = "x0") -> np.ndarray:
    """One state of (1) (one_state) whose homogeneous size is at most MAX_SIZE."""
    xs = one_state(value, name)
    s = homogeneous_size(xs)
    if s > MAX_SIZE:
        raise ValueError(f"{name}: homogeneous size {s:.3g} is beyond {MAX_SIZE:g}, the largest the closed loop "
                         "can steer in double precision (rounding grows like size^3)")
    return xs


def gamma_index(gamma) -> int:
    """0 for gamma = 0, 1 for gamma = pi (``Gamma.of(gamma).index``); accepts "0" and "pi" too."""
    return Gamma.of(gamma).index


def plan_sign(value, name: str) -> int:
    """A plan input of the law: -1, 0 or +1 (an int, or a float with that value; not a bool)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.integer, np.floating)):
        raise ValueError(f"{name}: must be -1, 0 or +1, got {value!r}")
    if value not in (-1, 0, 1):
        raise ValueError(f"{name}: must be -1, 0 or +1, got {value!r}")
    return int(value)


def choice(value, name: str, options: tuple[str, ...]) -> str:
    """One of the given strings."""
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name}: must be one of {', '.join(options)}, got {value!r}")
    return value


def as_xi(value, name: str = "xi") -> tuple[np.ndarray, bool]:
    """Figure-8 coordinates (r, d, phi, z1, z2): shape (5,) or (n, 5), with r >= 0."""
    arr, single = as_array(value, name, 5)
    if np.any(arr[..., 0] < 0):
        raise ValueError(f"{name}: r (first component) must be >= 0")
    return arr, single


def flag(value, name: str) -> bool:
    """A boolean option: True or False (numpy booleans too), nothing merely truthy."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name}: expected True or False, got {value!r}")


def positive_int(value, name: str) -> int:
    """An integer >= 1 (not a bool, not a float)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    if value < 1:
        raise ValueError(f"{name}: must be >= 1, got {value}")
    return int(value)


def real_array(value, name: str) -> np.ndarray:
    """A finite float array of any shape, from real numbers only."""
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise ValueError(f"{name}: not an array of numbers ({exc})") from None
    if arr.dtype == object or arr.dtype.kind not in "iuf":
        raise ValueError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinity")
    return arr


def path_like(value, name: str):
    """A str or os.PathLike (returned as given)."""
    import os

    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(f"{name}: expected a path (str or os.PathLike), got {type(value).__name__}")
    return value
