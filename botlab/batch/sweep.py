"""A whole sweep: expand the jobs, take what the cache holds, run the rest, write the table and plots.

Results enter the cache as each job ends, so a sweep killed halfway resumes with only the missing
jobs. Jobs that time out or whose worker dies are recorded in the table but not cached (the next
run tries them again); a job that raised is cached as an error unless retry_failed.
"""

from __future__ import annotations

import csv
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Callable

from botlab.batch.cache import ResultCache
from botlab.batch.jobs import Job, expand_jobs
from botlab.batch.kinds import KINDS
from botlab.batch.spec import Spec
from botlab.batch.table import Table, build_table, write_csv, write_markdown
from botlab.errors import BotlabError

CACHED_STATUSES = ("ok", "error")


@dataclass
class SweepResult:
    jobs: list[Job]
    table: Table
    distinct: int  # distinct runnable jobs (by key)
    cached: int  # of those, found in the cache
    ran: int  # run in this sweep
    failed: int  # run in this sweep and not ok
    missing: int  # rows whose input is missing
    wall_s: float
    runner: str
    outputs: dict[str, Path] = field(default_factory=dict)
    interrupted: bool = False

    def summary(self) -> str:
        return (f"{len(self.jobs)} job rows, {self.distinct} distinct jobs: {self.cached} from the cache, "
                f"{self.ran} run ({self.failed} failed), {self.missing} with a missing input; "
                f"{self.wall_s:.1f} s wall on {self.runner}")


class _Progress:
    """tqdm bar of the jobs this run executes: done, failed, time left. Not on a terminal (a batch
    system's log file), a plain line at every tenth of the jobs instead."""

    def __init__(self, total: int, enabled: bool, say: Callable[[str], None]):
        self.failed = self.count = 0
        self.total, self.say, self.enabled = total, say, enabled and total > 0
        self.bar = None
        self.start = time.perf_counter()
        if self.enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="job", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)
            self.bar.set_postfix(failed=0)

    def done(self, ok: bool) -> None:
        self.failed += not ok
        self.count += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed)
        elif self.enabled and (self.count * 10 // self.total > (self.count - 1) * 10 // self.total):
            elapsed = time.perf_counter() - self.start
            left = elapsed / self.count * (self.total - self.count)
            self.say(f"{self.count}/{self.total} jobs done, {self.failed} failed, {elapsed:.0f} s elapsed, "
                     f"about {left:.0f} s left")

    def write(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            self.say(text)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _sigterm_as_interrupt(signum, frame):
    raise KeyboardInterrupt


def run_sweep(spec: Spec, runner, *, cache_dir: Path | None = None, progress: bool = True,
              retry_failed: bool = False, plots: bool = True,
              say: Callable[[str], None] = lambda s: print(s, file=sys.stderr)) -> SweepResult:
    """Run every job of the spec not in the cache on `runner`; write table.csv, table.md, timing.csv, plots."""
    start = time.perf_counter()
    jobs = expand_jobs(spec)
    out = spec.out
    cache = ResultCache(cache_dir or out / "cache")
    records: dict[str, dict[str, Any]] = {}
    todo: dict[str, Job] = {}
    for job in jobs:
        if not job.runnable or job.key in records or job.key in todo:
            continue
        rec = cache.get(job.key)
        if rec is not None and rec.get("status") in CACHED_STATUSES and not (retry_failed and rec["status"] != "ok"):
            records[job.key] = rec
        else:
            todo[job.key] = job
    missing = sum(not j.runnable for j in jobs)
    for problem in sorted({j.input.problem for j in jobs if not j.runnable}):
        say(f"missing input: {problem}")
    distinct = len(records) + len(todo)
    if distinct == 0:
        raise BotlabError("no job can run: every input is missing (see above)")
    out.mkdir(parents=True, exist_ok=True)
    say(f"{spec.name}: {len(spec.param_sets)} parameter set(s), {len(jobs)} job rows, {distinct} distinct jobs: "
        f"{len(records)} in the cache, {len(todo)} to run on {runner.describe() if todo else 'nothing'}")
    bar = _Progress(len(todo), progress, say)
    ran = failed = 0

    def on_done(job: Job, record: dict[str, Any]) -> None:
        nonlocal ran, failed
        ran += 1
        ok = record["status"] == "ok"
        failed += not ok
        records[job.key] = record
        if record["status"] in CACHED_STATUSES:
            cache.put(job.key, record)
        bar.done(ok)
        if not ok:
            bar.write(f"{record['status']}: {job.kind} {job.input.label} (set s{job.set_index:02d}"
                      f"{'' if job.seed is None else f', seed {job.seed}'}): {record.get('error', '')}")

    interrupted = False
    previous = signal.signal(signal.SIGTERM, _sigterm_as_interrupt) if _main_thread() else None
    try:
        runner.run(list(todo.values()), on_done)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    table = build_table(jobs, records, KINDS, spec.space.keys)
    outputs = {"table": out / "table.csv", "markdown": out / "table.md", "timing": out / "timing.csv"}
    write_csv(table, outputs["table"])
    write_markdown(table, outputs["markdown"], spec.name)
    _write_timing(outputs["timing"], jobs, records)
    if plots and not interrupted:
        from botlab.batch.plots import plot_sweep

        outputs.update(plot_sweep(table, spec, out))
    result = SweepResult(jobs, table, distinct, distinct - len(todo), ran, failed, missing,
                         time.perf_counter() - start, runner.describe(), outputs, interrupted)
    return result


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _write_timing(path: Path, jobs: list[Job], records: dict[str, dict]) -> None:
    """Wall seconds of each distinct job (from whichever run computed it): the bench's raw material."""
    seen = set()
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["key", "kind", "input", "status", "wall_s", "host"])
        for job in jobs:
            rec = records.get(job.key)
            if rec is None or job.key in seen:
                continue
            seen.add(job.key)
            writer.writerow([job.key, job.kind, job.input.label, rec["status"], f"{rec.get('wall_s', float('nan')):.3f}",
                             rec.get("host", "")])
