"""Reports and figures: the scripts that measure and render docs/ from data, plots, animations."""
