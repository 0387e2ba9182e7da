from __future__ import annotations

import sys

from lockctl.cli.main import main

sys.exit(main())
