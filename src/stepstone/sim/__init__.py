"""stepstone.sim."""
