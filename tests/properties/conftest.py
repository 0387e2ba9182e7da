"""Hypothesis profiles of the property tests (every parser of outside bytes).

``quick`` (the default, what ``make test`` and CI run): few examples, derandomized (the
same examples every run, so CI is stable), no example database, no deadline.  ``fuzz``
(``make fuzz``, on demand): 10,000 examples per test, random (a new search each run; a
failure prints the example and the seed that reproduce it).  Choose with the environment
variable ``HYPOTHESIS_PROFILE``.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "quick",
    max_examples=40,
    derandomize=True,
    database=None,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "fuzz",
    max_examples=10_000,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "quick"))
