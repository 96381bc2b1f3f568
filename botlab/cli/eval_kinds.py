"""List the job kinds of `botlab eval run`: what each does, its options, the config tables it reads, its metrics."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    from botlab.batch import KINDS

    for kind in KINDS.values():
        tables = "every table" if kind.sections is None else ", ".join(f"[{s}]" for s in kind.sections) or "none"
        print(f"{kind.name}: {kind.doc}")
        print(f"  reads {tables}; options: {', '.join(f'{k} = {v!r}' for k, v in kind.options.items()) or 'none'}")
        for m in kind.metrics:
            timing = " (a time: varies from run to run)" if m.timing else ""
            print(f"  {m.name:<18} {'higher' if m.higher_is_better else 'lower'} is better"
                  f"{': ' + m.doc if m.doc else ''}{timing}")
    return 0
