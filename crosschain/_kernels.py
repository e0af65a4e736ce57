"""Access to the generated kernels, by gamma (one naming scheme for all backends)."""

from __future__ import annotations

from crosschain._generated import numpy_kernels as K

SUFFIX = ("g0", "gpi")


def by_gamma(quantity: str, gi: int):
    """The generated NumPy function crosschain_<quantity>_<g0|gpi>."""
    return getattr(K, f"crosschain_{quantity}_{SUFFIX[gi]}")


LAW_FIELDS = K.LAW_OUTPUTS  # order of the law outputs, emitted by derive/law.py
MODE_CASE = K.MODE_CASE  # the paper's case of each mode, emitted by derive/law.py
