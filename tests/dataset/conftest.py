from __future__ import annotations


# the test recordings of tests/export (which in turn use tests/recorder's writer fixtures)
