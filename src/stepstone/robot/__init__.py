"""stepstone.robot."""
