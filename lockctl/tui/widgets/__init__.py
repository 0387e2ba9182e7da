"""The terminal UI's widgets and panels, one per module."""
