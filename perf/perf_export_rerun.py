"""Rerun export speed: ``rovlock export --to rerun`` against Rerun's own MCAP converter.

The recording of ``perf_export`` (20 s, 30 fps, 640x480 JPEG frames, the lock topics, a
200 Hz IMU) is exported by ``replay.export.rerun.export_rerun`` and by ``rerun mcap
convert`` (rerun-sdk's own command, which decodes the same MCAP file but logs the lock
topics as opaque messages), alternating, ``REPEATS`` times; the fastest runs are
compared.  ``speed_ratio`` = Rerun's converter time / rovlock's time (above 1: rovlock is
faster).  Needs rerun-sdk (``pip install 'rovlock[rerun]'``).

Run: ``python perf/run.py --only export_rerun`` or ``python perf/perf_export_rerun.py``.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 3


def _perf_export() -> object:
    spec = importlib.util.spec_from_file_location(
        "perf_export", Path(__file__).with_name("perf_export.py")
    )
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else shutil.which("rerun") or "rerun"


def run() -> dict:
    from replay.export.rerun import export_rerun

    figures: dict[str, object] = {"repeats": REPEATS}
    with tempfile.TemporaryDirectory(prefix="rovlock-perf-rerun-") as tmp:
        folder = Path(tmp)
        src = _perf_export().write_recording(folder)  # type: ignore[attr-defined]
        size = src.stat().st_size
        figures["recording_mb"] = round(size / 1e6, 1)
        ours: list[float] = []
        theirs: list[float] = []
        for i in range(REPEATS + 1):  # the first round warms caches and imports
            a, b = folder / f"ours{i}.rrd", folder / f"theirs{i}.rrd"
            t = time.perf_counter()
            res = export_rerun(src, a)
            t_ours = time.perf_counter() - t
            t = time.perf_counter()
            subprocess.run(
                [_rerun_cli(), "mcap", "convert", str(src), "-o", str(b)],
                check=True,
                capture_output=True,
                timeout=600,
            )
            t_theirs = time.perf_counter() - t
            if i:
                ours.append(t_ours)
                theirs.append(t_theirs)
                figures["rovlock_rrd_mb"] = round(a.stat().st_size / 1e6, 1)
                figures["rerun_convert_rrd_mb"] = round(b.stat().st_size / 1e6, 1)
                figures["rovlock_logged"] = res.messages
            a.unlink()
            b.unlink()
        mo, mt = min(ours), min(theirs)
        figures.update(
            rovlock_s=round(mo, 3),
            rerun_mcap_convert_s=round(mt, 3),
            rovlock_median_s=round(statistics.median(ours), 3),
            rerun_mcap_convert_median_s=round(statistics.median(theirs), 3),
            rovlock_mb_per_s=round(size / 1e6 / mo, 1),
            speed_ratio=round(mt / mo, 2),
        )
    return figures


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
