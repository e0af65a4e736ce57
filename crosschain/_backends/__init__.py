"""Other ways to run the generated code: CasADi Functions and batches, the C build chain (generate ->
compile -> ctypes) with CFeedback, and the python-control adaptor."""
