"""The paper check: the formulas as printed (``printed``), one row per checkable equation against its
derivation (``verify``, on the helpers of ``check``), written to generated/paper_check.json and
generated/ERRATA.md by derive/codegen/reports.py. Nothing here builds code: the derivations never
read the print, they are compared with it.
"""
