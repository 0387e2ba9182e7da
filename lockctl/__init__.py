"""rovlock live locking controller."""

from __future__ import annotations

__version__ = "0.1.0"
#: the distribution this package belongs to (lockctl/distribution.py checks the others)
ROVLOCK_DISTRIBUTION = "rovlock"
