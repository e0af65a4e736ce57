"""The code generators of derive/: SymPy expressions -> the files of generated/.

``spec`` holds what a generated function is (:class:`~derive.codegen.spec.Spec`, its
:class:`~derive.codegen.spec.Arg`); ``printing`` what every backend shares (the rewrites
before printing, the CSE, the power rule, the fold of n-ary operators, the provenance
header); one module per backend writes its files with ``emit(out, specs, ...)``.
README.md says how to add a backend. This package knows nothing of the paper: the
derivations build Specs, ``derive.pipeline`` hands them to the emitters.
"""
