"""replay: rovlock's replay, reports, export, dataset tools and ``rovlock bench``."""

#: rovlock's own package, not another distribution's ``replay`` (lockctl/distribution.py)
ROVLOCK_DISTRIBUTION = "rovlock"
