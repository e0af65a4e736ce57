"""The vocabulary every layer shares: the modes and Gamma, the Design, argument validation, access to the
generated kernels (NumPy by gamma, plain-float ones for one state) and the unit-input normalisation."""
