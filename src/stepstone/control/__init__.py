"""stepstone.control."""
