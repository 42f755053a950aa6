"""stepstone.library."""
