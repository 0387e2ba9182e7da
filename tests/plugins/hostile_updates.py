"""Plugin trackers that attack their host (module:attribute factories for the tests).

Each holds the init box for its first ``good`` updates, then does what its name says:
exits the interpreter, raises KeyboardInterrupt, blocks for ever, sleeps 5 s, returns
NaN, prints on stdout, or ends its process with ``os._exit``.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from typing import Any

from faulty_trackers import Holding  # tests/plugins is on the plugins' path


class _Base(Holding):
    good = 3


class Exits(_Base):
    name = "exits"

    def bad(self) -> Any:
        sys.exit(3)


class Interrupts(_Base):
    name = "interrupts"

    def bad(self) -> Any:
        raise KeyboardInterrupt


class Blocks(_Base):
    """Never returns (waits on an event nobody sets)."""

    name = "blocks"

    def bad(self) -> Any:
        threading.Event().wait()
        return True, self.box


class Sleeps(_Base):
    name = "sleeps"

    def bad(self) -> Any:
        time.sleep(5)
        return True, self.box


class NaNs(_Base):
    name = "nans"

    def bad(self) -> Any:
        return True, (math.nan, math.nan, math.nan, math.nan)


class Prints(_Base):
    """Right every frame, and chatty on stdout."""

    name = "prints"
    good = 10**9

    def update(self, frame: Any) -> Any:
        print("HELLO FROM THE PLUGIN", flush=True)
        return super().update(frame)


class Vanishes(_Base):
    name = "vanishes"

    def bad(self) -> Any:
        os._exit(7)
