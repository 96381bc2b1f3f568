"""Run a sweep spec: every job not in the cache (local pool or Ray), then the table and plots.

  botlab eval run sweep.toml                       every job of the spec not in its cache, on all cores
  botlab eval run sweep.toml --ray local           the same jobs on a Ray cluster started here
  botlab eval run sweep.toml --ray ray://head:10001 --ship store
  botlab eval run sweep.toml --dry-run             list the jobs and what the cache already holds

A spec names inputs, job kinds and a parameter grid or random search (see botlab.batch.spec and
`botlab eval kinds`). Results are cached by input content, code version and parameters: a re-run,
or a run after a crash or a kill, does only what is missing. Output: OUT/table.csv, OUT/table.md,
OUT/timing.csv and a plot per job kind. Exit 0 when every job succeeded, 1 when some failed or had
no input, 2 when nothing can run (a bad spec, a parameter the config rejects, no input at all).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="the sweep's TOML spec")
    p.add_argument("--out", metavar="DIR", help="output folder (default: the spec's [sweep] out, else SPEC_eval)")
    p.add_argument("--cache", metavar="DIR", help="result cache folder (default OUT/cache); share it between sweeps")
    p.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    p.add_argument("--ray", metavar="local|auto|ADDRESS", nargs="?", const="auto",
                   help="run on Ray: local (start a cluster here), auto (the running one, else local), or an address")
    p.add_argument("--ship", choices=["path", "store"], default="path",
                   help="with --ray: inputs by path (shared file system, default) or through Ray's object store")
    p.add_argument("--retry-failed", action="store_true", help="run again the jobs cached with an error")
    p.add_argument("--dry-run", action="store_true", help="list the jobs and the cache's hits; run nothing")
    p.add_argument("--no-plots", action="store_true", help="no PNG plots")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from botlab.batch import LocalRunner, RayRunner, parse_spec, run_sweep
    from botlab.errors import BotlabError

    if args.workers is not None and args.workers < 1:
        raise BotlabError("--workers must be at least 1")
    spec = parse_spec(args.spec, out=args.out)
    if args.dry_run:
        return _dry_run(spec, Path(args.cache) if args.cache else None)
    runner = RayRunner(args.ray, args.ship, args.workers) if args.ray else LocalRunner(args.workers)
    result = run_sweep(spec, runner, cache_dir=Path(args.cache) if args.cache else None,
                       progress=not args.quiet, retry_failed=args.retry_failed, plots=not args.no_plots)
    print(result.summary())
    for name, path in result.outputs.items():
        print(f"wrote {name}: {path}")
    if result.interrupted:
        print("interrupted: the finished jobs are cached; run the same command again to resume", file=sys.stderr)
        return 130
    bad = sum(r["status"] != "ok" for r in result.table.job_rows())
    if bad:
        print(f"{bad} job row(s) not ok: see the status and error columns of {result.outputs['table']}", file=sys.stderr)
    return 1 if bad else 0


def _dry_run(spec, cache_dir) -> int:
    from botlab.batch import ResultCache, expand_jobs

    cache = ResultCache(cache_dir or spec.out / "cache")
    jobs = expand_jobs(spec)
    keys = {j.key for j in jobs if j.runnable}
    hits = {k for k in keys if cache.get(k) is not None}
    for j in jobs:
        state = "missing: " + j.input.problem if not j.runnable else ("cached" if j.key in hits else "to run")
        seed = "" if j.seed is None else f" seed {j.seed}"
        print(f"s{j.set_index:02d} {j.kind:<8} {j.input.label}{seed}: {state}")
    print(f"{len(jobs)} job rows, {len(keys)} distinct jobs, {len(hits)} cached, {len(keys) - len(hits)} to run")
    return 0
