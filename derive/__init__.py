"""SymPy derivation of the cross-chained system (Ishikawa & Astolfi).

Run ``python -m derive`` (or ``make generate``) to rebuild ``generated/``.
Each stage derives a quantity from the vector fields of (1), compares it
with the formula as printed in the paper (``derive/paper/``) and hands
the derived expression, as a Spec of the catalogue (``derive/specs.py``),
to the emitters of ``derive/codegen/`` (``derive/pipeline.py`` runs them).
"""
