"""Run every performance benchmark and write one JSON file of figures and ratios.

Usage: python perf/run.py [--out perf-results.json] [--only NAME,...]

Each ``perf/perf_*.py`` module has ``run() -> dict``.  Figures that depend
on machine load are reported beside a baseline measured in the same process,
so ratios, not absolute times, are what to compare across machines.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    # registered under its name, so that a process pool can unpickle its functions
    # (perf_replay's warm_worker) by name
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("perf-results.json"))
    parser.add_argument(
        "--only",
        default="",
        help="comma-separated benchmark names (perf_NAME.py), e.g. recorder,sim",
    )
    args = parser.parse_args(argv)
    only = {n.strip() for n in args.only.split(",") if n.strip()}
    results: dict[str, object] = {
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    failed = []
    for path in sorted(HERE.glob("perf_*.py")):
        name = path.stem.removeprefix("perf_")
        if only and name not in only:
            continue
        print(f"== {name}", flush=True)
        t0 = time.perf_counter()
        try:
            figures = _load(path).run()
        except Exception as exc:  # noqa: BLE001 - one failing benchmark must not hide the others
            figures = {"error": f"{type(exc).__name__}: {exc}"}
            failed.append(name)
        figures["wall_s"] = round(time.perf_counter() - t0, 2)
        results[name] = figures
        print(json.dumps(figures, indent=2, default=str), flush=True)
    args.out.write_text(json.dumps(results, indent=2, default=str) + "\n")
    print(f"wrote {args.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
