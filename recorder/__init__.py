"""recorder: rovlock's MCAP recorder, reader, naming and recovery."""

#: rovlock's own package, not another distribution's ``recorder`` (lockctl/distribution.py)
ROVLOCK_DISTRIBUTION = "rovlock"
