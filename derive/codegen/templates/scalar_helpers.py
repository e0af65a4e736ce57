"""The helpers of the generated plain-float kernels (generated/scalar_kernels.py, digital_scalar.py):
NumPy's semantics where plain Python floats differ (derive/codegen/scalar_python.py)."""

from math import ceil, copysign, floor, inf, nan, sqrt

__all__ = ["_cbrt", "_ceil", "_div", "_floor", "_fmax", "_fmin", "_pow", "_sign", "_sqrt"]


def _div(a, b):
    """a / b with NumPy's IEEE semantics for b = 0 (+-inf, or nan for 0/0 and nan/0)."""
    if b:
        return a / b
    if a != a or a == 0:
        return nan
    return copysign(inf, a) * copysign(1.0, b)


def _pow(b, e):
    """b ** e for a non-integer or negative e with NumPy's semantics (nan for b < 0, inf for 0 ** -e)."""
    if b > 0:
        return b ** e
    if b == 0:
        return 0.0 if e > 0 else inf
    return nan


def _sqrt(a):
    """numpy.sqrt: nan below 0."""
    return sqrt(a) if a >= 0 else nan


try:
    from math import cbrt as _cbrt
except ImportError:  # Python < 3.11
    def _cbrt(a):
        """numpy.cbrt: the real cube root."""
        return copysign(abs(a) ** (1 / 3), a)


def _fmin(a, b):
    """numpy.minimum: nan if either is nan, the second argument on ties."""
    return a if (a < b or a != a) else b


def _fmax(a, b):
    """numpy.maximum: nan if either is nan, the second argument on ties."""
    return a if (a > b or a != a) else b


def _ceil(a):
    """numpy.ceil: a float; nan and +-inf unchanged (math.ceil raises on them)."""
    return float(ceil(a)) if a - a == 0 else a


def _floor(a):
    """numpy.floor: a float; nan and +-inf unchanged (math.floor raises on them)."""
    return float(floor(a)) if a - a == 0 else a


def _sign(a):
    """numpy.sign: -1, 0 or 1, nan for nan."""
    return 1.0 if a > 0 else (-1.0 if a < 0 else (0.0 if a == 0 else nan))
