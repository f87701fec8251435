"""Independent references: the Exudyn ANCF models and the cross-check against them."""
