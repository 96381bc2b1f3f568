"""Run the same jobs on a Ray cluster: `--ray local` (start one here), `auto` (the running cluster,
else a local one) or an ADDRESS (`ray://head:10001` or `head:6379`).

Inputs travel by path (the cluster shares a file system) or, with ship="store", through Ray's
object store: each input's bytes are put once and every job on it reads them. At most as many jobs
are in flight as the cluster has CPUs, so a job's time since submission is its running time and the
per-job timeout can cancel it (ray.cancel force=True kills its worker). Ray does the scheduling.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from botlab.batch.jobs import Job, shipped_files
from botlab.batch.local import OnDone, crash_record, timeout_record
from botlab.errors import BotlabError

POLL_S = 0.2


def _ray_job(payload: dict[str, Any], files: dict[str, bytes] | None) -> dict[str, Any]:
    from botlab.batch.worker import run_job

    return run_job(payload, files)


class RayRunner:
    name = "ray"

    def __init__(self, address: str = "auto", ship: str = "path", workers: int | None = None):
        if ship not in ("path", "store"):
            raise BotlabError(f"--ship must be path or store, not {ship!r}")
        self.address, self.ship, self.workers = address, ship, workers
        self.cpus = 0
        self.how = ""

    def describe(self) -> str:
        if not self.cpus:
            return f"Ray ({self.address}, inputs by {self.ship})"
        return f"Ray ({self.how}, {self.cpus} CPU(s), inputs by {self.ship})"

    def _connect(self):
        try:
            import ray
        except ImportError:
            raise BotlabError("--ray needs Ray: pip install 'botlab[ray]' (or pip install ray)") from None
        started = False
        if ray.is_initialized():
            self.how = "the session already running in this process"
        else:
            kwargs: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False, logging_level="ERROR")
            if self.address in ("local", "auto"):
                if self.address == "auto":
                    try:
                        ray.init(address="auto", **kwargs)
                        self.how = "the running cluster"
                    except ConnectionError:
                        self.address = "local"
                if self.address == "local":
                    ray.init(num_cpus=self.workers, **kwargs)
                    self.how = "a local cluster started for this run"
                    started = True
            else:
                import botlab
                import firmware_bridge

                modules = [str(Path(m.__file__).parent) for m in (botlab, firmware_bridge)]
                try:
                    ray.init(address=self.address, runtime_env={"py_modules": modules}, **kwargs)
                except ConnectionError as exc:
                    raise BotlabError(f"cannot reach the Ray cluster at {self.address}: {exc}") from None
                self.how = f"the cluster at {self.address}"
        self.cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        return ray, started

    def run(self, jobs: list[Job], on_done: OnDone) -> None:
        if not jobs:
            return
        ray, started = self._connect()
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_job)
        stored: dict[str, Any] = {}
        pending = list(reversed(jobs))
        inflight: dict[Any, tuple[Job, float]] = {}
        try:
            while pending or inflight:
                while pending and len(inflight) < self.cpus:
                    job = pending.pop()
                    files = None
                    if self.ship == "store" and job.payload["path"] is not None:
                        path = job.payload["path"]
                        if path not in stored:
                            stored[path] = ray.put(shipped_files(job))
                        files = stored[path]
                    inflight[remote.remote(job.payload, files)] = (job, time.monotonic())
                ready, _ = ray.wait(list(inflight), num_returns=1, timeout=POLL_S)
                for ref in ready:
                    job, _ = inflight.pop(ref)
                    try:
                        record = ray.get(ref)
                    except ray.exceptions.TaskCancelledError:
                        record = timeout_record(job)
                    except ray.exceptions.RayError as exc:
                        record = crash_record(f"{type(exc).__name__}: {str(exc).splitlines()[0]}")
                    on_done(job, record)
                now = time.monotonic()
                for ref, (job, t0) in list(inflight.items()):
                    if now - t0 > job.timeout_s:
                        ray.cancel(ref, force=True)
                        del inflight[ref]
                        on_done(job, timeout_record(job))
        except BaseException:
            for ref in inflight:
                ray.cancel(ref, force=True)
            raise
        finally:
            if started:
                ray.shutdown()
