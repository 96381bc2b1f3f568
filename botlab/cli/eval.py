"""Evaluate at scale: `botlab eval run SPEC.toml` (sweeps over logs, A* cases, worlds), `eval best TABLE`.

  botlab eval run sweep.toml                       every job of the spec not in its cache, on all cores
  botlab eval run sweep.toml --ray local           the same jobs on a Ray cluster started here
  botlab eval run sweep.toml --ray ray://head:10001 --ship store
  botlab eval run sweep.toml --dry-run             list the jobs and what the cache already holds
  botlab eval best sweep_eval/table.csv --metric rms_position_m -o best.toml
  botlab eval kinds                                the job kinds and their metrics

A spec names inputs, job kinds and a parameter grid or random search (see botlab.batch.spec).
Results are cached by input content, code version and parameters: a re-run, or a run after a
crash, does only what is missing. Output: OUT/table.csv, OUT/table.md, OUT/timing.csv, plots.
Exit 0 when every job succeeded, 1 when some failed or had no input, 2 when nothing can run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

def _run_arguments(p: argparse.ArgumentParser) -> None:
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


def _run(args: argparse.Namespace) -> int:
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


def _best_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("table", help="table.csv written by botlab eval run")
    p.add_argument("--metric", required=True, help="metric column, e.g. rms_position_m")
    p.add_argument("--stat", choices=["mean", "worst"], default="mean", help="which summary row to rank (default mean)")
    p.add_argument("--kind", help="job kind, when several report the metric")
    direction = p.add_mutually_exclusive_group()
    direction.add_argument("--maximize", action="store_true", help="larger is better (default: the metric's own sense)")
    direction.add_argument("--minimize", action="store_true", help="smaller is better")
    p.add_argument("--output", "-o", metavar="FILE.toml", help="config to write (default: best_METRIC.toml beside TABLE)")


def _best(args: argparse.Namespace) -> int:
    from botlab.batch import pick_best, read_csv, write_config

    table = read_csv(args.table)
    maximize = True if args.maximize else (False if args.minimize else None)
    best = pick_best(table, args.metric, args.stat, args.kind, maximize)
    print(f"best: set {best.set}, {best.stat} {best.metric} = {best.value:.6g} over its {best.kind} jobs")
    for key, value in best.params.items():
        print(f"  {key} = {value!r}")
    runner_up = best.ranking[1:4]
    if runner_up:
        print("next: " + ", ".join(f"{s} {v:.6g}" for s, v in runner_up))
    if best.excluded:
        print(f"left out (a job failed): {', '.join(best.excluded)}")
    out = Path(args.output) if args.output else Path(args.table).with_name(f"best_{best.metric}.toml")
    write_config(best, out, args.table)
    print(f"wrote {out}")
    return 0


def _kinds_arguments(p: argparse.ArgumentParser) -> None:
    pass


def _kinds(args: argparse.Namespace) -> int:
    from botlab.batch import KINDS

    for kind in KINDS.values():
        tables = "every table" if kind.sections is None else ", ".join(f"[{s}]" for s in kind.sections) or "none"
        print(f"{kind.name}: {kind.doc}")
        print(f"  reads {tables}; options: {', '.join(f'{k} = {v!r}' for k, v in kind.options.items()) or 'none'}")
        for m in kind.metrics:
            print(f"  {m.name:<18} {'higher' if m.higher_is_better else 'lower'} is better{': ' + m.doc if m.doc else ''}")
    return 0


# subcommand -> (add_arguments, run, help): each subcommand is a pair of functions, as commands are
SUBCOMMANDS = {
    "run": (_run_arguments, _run, "run a sweep spec: every job not in the cache, then the table and plots"),
    "best": (_best_arguments, _best, "print the best parameter set of a table and write it as a config"),
    "kinds": (_kinds_arguments, _kinds, "list the job kinds, their options, config tables and metrics"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="eval_command", metavar="<subcommand>")
    for name, (add, run, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add(p)
        p.set_defaults(_eval_run=run)


def run(args: argparse.Namespace) -> int:
    from botlab.errors import BotlabError

    if not getattr(args, "_eval_run", None):
        raise BotlabError(f"give a subcommand: {', '.join(SUBCOMMANDS)} (botlab eval --help)")
    return args._eval_run(args)
