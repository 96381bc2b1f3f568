"""What runs in a worker process (local pool or Ray): one job, single-threaded, its error caught.

Workers start with NUMBA_NUM_THREADS=1 (set before numba is imported) so that N jobs on N cores
do not each spawn N scoring threads and fight. An exception inside a job is its result (status
`error`, with the message); only a dead or hung worker is the runner's business. The nodes' log
warnings (odometry re-based, scans dropped: counted in their own counters) are silenced in workers,
where a hundred jobs would bury the progress bar under them.
"""

from __future__ import annotations

import logging
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

SINGLE_THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                     "MKL_NUM_THREADS": "1"}


def init_worker() -> None:
    """Make this process single-threaded for numba and BLAS (before either is imported)."""
    os.environ.update(SINGLE_THREAD_ENV)
    logging.disable(logging.WARNING)
    if "numba" in sys.modules:  # too late for the environment: set the thread count directly
        import numba

        numba.set_num_threads(1)


def _materialize(files: dict[str, bytes], original: str, into: Path) -> Path:
    """Write shipped input files into a folder here; the path standing for the original input."""
    target = into / "input"
    target.mkdir()
    for name, data in files.items():
        (target / name).write_bytes(data)
    original_path = Path(original)
    if len(files) == 1 and original_path.name in files and not original_path.is_dir():
        return target / original_path.name
    return target


def run_job(payload: dict[str, Any], files: dict[str, bytes] | None = None) -> dict[str, Any]:
    """Run one job; {'status': 'ok', 'metrics': {...}} or {'status': 'error', 'error': '...'}, plus wall_s."""
    init_worker()
    from botlab.batch.kinds import get_kind
    from botlab.errors import BotlabError

    start = time.perf_counter()
    record: dict[str, Any] = {"host": os.uname().nodename, "pid": os.getpid()}
    with tempfile.TemporaryDirectory(prefix="botlab-eval-") as tmp:
        workdir = Path(tmp)
        try:
            kind = get_kind(payload["kind"])
            path = payload["path"]
            if files is not None and path is not None:
                path = _materialize(files, path, workdir)
            metrics = kind.run(None if path is None else Path(path), payload["config"], payload["seed"],
                               payload["options"], workdir)
            record.update(status="ok", metrics=metrics, error="")
        except BotlabError as exc:
            record.update(status="error", metrics={}, error=str(exc))
        except Exception as exc:  # a bug or a bad input deep in a job: recorded, the sweep goes on
            where = traceback.extract_tb(exc.__traceback__)[-1]
            record.update(status="error", metrics={},
                          error=f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})")
    record["wall_s"] = time.perf_counter() - start
    if "numba" in sys.modules:
        record["numba_threads"] = sys.modules["numba"].get_num_threads()
    return record
