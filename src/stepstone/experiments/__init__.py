"""stepstone.experiments."""
