"""stepstone.planning."""
