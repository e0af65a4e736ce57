"""Access to the generated kernels, by gamma (one naming scheme for all backends)."""

from __future__ import annotations

from crosschain._generated import numpy_kernels as K

SUFFIX = ("g0", "gpi")


def by_gamma(quantity: str, gi: int):
    """The generated NumPy function crosschain_<quantity>_<g0|gpi>."""
    return getattr(K, f"crosschain_{quantity}_{SUFFIX[gi]}")


LAW_FIELDS = ("case", "mode", "mu1", "mu2", "u1", "u2", "psi", "r", "d", "z1", "z2", "branch", "r_target")
