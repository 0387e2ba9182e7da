"""replay.worker_heap: in a process started as Dask's nanny starts workers
(MALLOC_TRIM_THRESHOLD_ set), frame-sized buffers are page-faulted in anew on every
allocation until keep_frames_on_heap() runs; after it they are reused from the heap.

Counted in minor page faults (getrusage), not timed: the count does not depend on load.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.support.heap_probe import probe_in_task
from tests.support.paths import REPO

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc")

# the probe below, run in a fresh interpreter with the nanny's environment
PROBE = """
import sys
from tests.support.heap_probe import probe_in_task
print(probe_in_task(sys.argv[1] == "fix")[1])
"""


def _faults(mode: str) -> int:
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    out = subprocess.run(
        [sys.executable, "-c", PROBE, mode],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return int(out.stdout.strip())


def test_frames_fault_in_anew_under_the_nanny_setting_and_not_after_the_fix() -> None:
    plain, fixed = _faults("plain"), _faults("fix")
    pages = 480 * 640 * 3 * 4 // 4096
    assert plain > 30 * pages  # each of the 60 arrays faults in (most of) its ~900 pages
    assert fixed < plain / 10


def test_a_real_dask_worker_has_the_setting_and_the_fix_undoes_it() -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        env, plain = client.submit(probe_in_task, False, pure=False).result(timeout=60)
        _, fixed = client.submit(probe_in_task, True, pure=False).result(timeout=60)
    assert env == "65536"  # what the nanny gives its workers (if this changes, so may the fix)
    assert fixed < plain / 10
