"""Evaluate SLAM estimates and run sweeps: `botlab eval relations|run|best|kinds`.

Each subcommand lives in its own module, botlab.cli.eval_<name>, with the usual
add_arguments(parser) / run(args) pair and a docstring whose first line is its help;
a subcommand whose module is not built yet is left out. Add a subcommand by adding its
module and its name below, nothing else.

examples:
  botlab eval relations /tmp/intel_botlab.log ../shared/data/carmen/intel_90subset.relations
  botlab eval relations poses.txt intel.relations --squared
  botlab eval run sweep.toml                      a parameter sweep over many logs, cached, on all cores
  botlab eval run sweep.toml --ray local          the same on a Ray cluster
  botlab eval best sweep_eval/table.csv --metric rms_position_m -o best.toml
"""

from __future__ import annotations

import argparse
import importlib

# subcommand -> module under botlab.cli
SUBCOMMANDS = {
    "relations": "eval_relations",  # the Kuemmerle et al. 2009 relations metric (#18)
    "run": "eval_run",  # batch evaluation (#19)
    "best": "eval_best",  # batch evaluation (#19)
    "kinds": "eval_kinds",  # batch evaluation: the job kinds (#19)
}


def _load(module: str):
    try:
        return importlib.import_module(f"botlab.cli.{module}")
    except ModuleNotFoundError as exc:
        if exc.name == f"botlab.cli.{module}":
            return None
        raise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="eval_command", metavar="<subcommand>", required=True)
    for name, module_name in SUBCOMMANDS.items():
        module = _load(module_name)
        if module is None:
            continue
        doc = (module.__doc__ or name).strip().splitlines()[0]
        cmd = sub.add_parser(name, help=doc, description=module.__doc__,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(cmd)
        cmd.set_defaults(_eval_run=module.run)


def run(args: argparse.Namespace) -> int:
    return int(args._eval_run(args) or 0)
