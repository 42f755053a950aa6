"""stepstone.estimation."""
