"""Writing what a command computed: a time series (a trajectory, a plan) as CSV, JSON or NPZ.

One writer for every subcommand (``simulate --out``, ``sphere --out``): the columns are named
arrays of equal length (2-D ones become ``name1 .. nameK`` in CSV), the metadata a flat dict of
plain values (what the series is, the tolerance "reached" was judged by, the meaning of each
column). CSV: the header line, then the metadata as ``# key: value`` comment lines, then the
rows, so that ``numpy.genfromtxt(path, delimiter=",", names=True)``, ``numpy.loadtxt(path,
delimiter=",", skiprows=1)`` and ``pandas.read_csv(path, comment="#")`` read it as it is; JSON
is one object ``{"meta": ..., "<column>": [...]}``; NPZ holds the arrays under their names and
the metadata as the JSON string ``meta``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FORMATS = (".csv", ".json", ".npz")


def check_path(path) -> Path:
    """The output path; ValueError naming ``--out`` unless it ends in one of FORMATS."""
    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise ValueError(f"--out: the file must end in {', '.join(FORMATS)}, got {str(path)!r}")
    return p


def _csv_names(name: str, a: np.ndarray) -> list[str]:
    return [name] if a.ndim == 1 else [f"{name}{k + 1}" for k in range(a.shape[1])]


def write_series(path, columns: dict[str, np.ndarray], meta: dict) -> Path:
    """Write named columns of equal length and their metadata to path (.csv, .json or .npz).

    Parameters
    ----------
    path : str or pathlib.Path
        Output file; its suffix chooses the format.
    columns : dict of str to array_like
        Each of shape (n,) or (n, k); integer arrays stay integers.
    meta : dict
        JSON-able values describing the series.

    Returns
    -------
    pathlib.Path
    """
    p = check_path(path)
    cols = {k: np.asarray(v) for k, v in columns.items()}
    lengths = {len(v) for v in cols.values()}
    if len(lengths) != 1:
        raise ValueError(f"columns: expected equal lengths, got { {k: len(v) for k, v in cols.items()} }")
    p.parent.mkdir(parents=True, exist_ok=True)
    suffix = p.suffix.lower()
    if suffix == ".npz":
        np.savez(p, **cols, meta=np.array(json.dumps(meta)))
    elif suffix == ".json":
        doc = {"meta": meta, **{k: v.tolist() for k, v in cols.items()}}
        p.write_text(json.dumps(doc, allow_nan=False) + "\n")
    else:
        names = [n for k, v in cols.items() for n in _csv_names(k, v)]
        table = np.column_stack([v.reshape(len(v), -1) for v in cols.values()])
        ints = [np.issubdtype(v.dtype, np.integer) for k, v in cols.items() for _ in _csv_names(k, v)]
        lines = [",".join(names)] + [f"# {k}: {json.dumps(v)}" for k, v in meta.items()]
        lines += [",".join(str(int(x)) if is_int else repr(float(x)) for x, is_int in zip(row, ints, strict=True))
                  for row in table]
        p.write_text("\n".join(lines) + "\n")
    return p


__all__ = ["FORMATS", "check_path", "write_series"]
