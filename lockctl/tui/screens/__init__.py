"""The terminal UI's screens, one per module."""
