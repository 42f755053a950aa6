"""stepstone.perception."""
