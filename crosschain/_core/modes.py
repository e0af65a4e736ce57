"""The law's vocabulary: the final reference gamma in {0, pi} of (43) and the law's modes.

``Gamma`` is the one value type for gamma: every other module asks it for the value, the
branch centre of phi (44) and the suffix of the generated functions, instead of keeping its
own map. ``Mode`` is built from the mode table that derive/law.py emits into generated/
(``MODE_TABLE``): the modes, their case of Section III-D and the events on entering and
leaving them are written once, where the law is derived.
"""

from __future__ import annotations

import enum
import math
import numbers

import numpy as np

from crosschain._generated import numpy_kernels as _K

__all__ = ["MODE_NAMES", "REVERSAL", "Gamma", "Mode", "event_name"]


class Gamma(float, enum.Enum):
    """Final reference gamma of phi (43): 0 or pi.

    A float (``Gamma.PI == math.pi``), so it goes wherever a gamma value does.

    Attributes
    ----------
    value : float
        0.0 or math.pi.
    index : int
        0 or 1 (the order of the generated functions: g0, gpi).
    center : float
        Branch centre gamma_c of phi: 0.0 (phi in (-pi, pi]) or -pi (phi in (-2 pi, 0]) (44).
    suffix : str
        "g0" or "gpi", the suffix of the generated function crosschain_<quantity>_<suffix>.
    """

    ZERO = 0.0
    PI = math.pi

    @classmethod
    def of(cls, value) -> Gamma:
        """The Gamma of 0, 0.0, math.pi, "0", "pi" (any case, spaces stripped) or a Gamma.

        Raises
        ------
        ValueError
            Naming ``gamma`` for any other value.
        """
        if isinstance(value, Gamma):
            return value
        if isinstance(value, str):
            key = value.strip().lower()
            if key in ("0", "pi"):
                return cls.ZERO if key == "0" else cls.PI
            raise ValueError(f"gamma: must be 0 or pi, got {value!r}")
        if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
            value = value.item()
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise ValueError(f"gamma: must be 0 or pi (43), got {value!r}")
        try:
            g = float(value)
        except (OverflowError, ValueError):
            raise ValueError(f"gamma: must be 0 or pi (43), got {value!r}") from None
        if g == 0.0:
            return cls.ZERO
        if abs(g - math.pi) <= 1e-12:
            return cls.PI
        raise ValueError(f"gamma: must be 0 or pi (43), got {g}")

    @property
    def index(self) -> int:
        return 0 if self is Gamma.ZERO else 1

    @property
    def center(self) -> float:
        return 0.0 if self is Gamma.ZERO else -math.pi

    @property
    def suffix(self) -> str:
        return "g0" if self is Gamma.ZERO else "gpi"

    def __str__(self) -> str:
        return "0" if self is Gamma.ZERO else "pi"

    def __format__(self, spec: str) -> str:
        # a number when formatted as one (f"{g:g}"), its name otherwise (f"{g}")
        return format(self.value, spec) if spec else str(self)

    def __repr__(self) -> str:
        return f"Gamma.{self.name}"


_ROWS = {row[0]: row for row in _K.MODE_TABLE}  # value -> (value, name, case, on enter, on leave, label)


class Mode(enum.IntEnum):
    """A mode of the switched law (the ``mode`` output of the generated law), from MODE_TABLE.

    ORIGIN (Case 0), D_TO_ZERO (Case 1), R_TO_ZERO (Case 2), Z1_AT_FAR_END, Z2_AT_D2, TRAVEL,
    ENLARGE_R (Case 3), EXIT_D (Case 4).

    Attributes
    ----------
    case : int
        The case 0-4 of Section III-D.
    label : str
        Short description, e.g. "z2 -> 0 at D2".
    on_enter, on_leave : str
        Event names of the timeline when the mode starts (what was reached) and when it ends
        (what it achieved; "" when it has none).
    """

    _ignore_ = "_row"
    for _row in _K.MODE_TABLE:
        vars()[_row[1]] = _row[0]

    @property
    def case(self) -> int:
        return int(_ROWS[int(self)][2])

    @property
    def on_enter(self) -> str:
        return _ROWS[int(self)][3]

    @property
    def on_leave(self) -> str:
        return _ROWS[int(self)][4]

    @property
    def label(self) -> str:
        return _ROWS[int(self)][5]

    def __str__(self) -> str:
        return f"Mode.{self.name}"

    def __format__(self, spec: str) -> str:
        # a number when formatted as one (f"{m:d}"), its name otherwise (f"{m}", print(m))
        return format(int(self), spec) if spec else str(self)

    __repr__ = __str__


def event_name(old: int, new: int) -> str:
    """What a change of mode from old to new means on the paper's timeline (MODE_TABLE).

    The leaving event of old when it has one (z1 = 0, z2 = 0, left D, loop enlarged), else
    the entering event of new (what was reached).
    """
    return Mode(old).on_leave or Mode(new).on_enter


# the event of a travel that turns back within its mode (counted by n_switches like a mode change)
REVERSAL = "travel reversed"

# the long names of the modes, "label (Case n)", indexed by mode value
MODE_NAMES = tuple(f"{m.label} (Case {m.case})" for m in Mode)
