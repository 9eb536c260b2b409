"""Input at the boundary: the TOML configuration and the checks of user-given numbers."""
