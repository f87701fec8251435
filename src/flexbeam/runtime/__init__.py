"""The runtime: models bound to their modal integrals, the integrators (NumPy/SciPy, C), hub
models, the closed loop. Imports the structure and the scenes, never SymPy."""
