"""Tools on top of the runtime: the advisor and its validation, linearisation and Campbell
diagrams, parameter sweeps."""
