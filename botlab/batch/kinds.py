"""Job kinds: what one batch job does with one input, one parameter set and one seed.

A kind names the config tables it reads (only those parameters enter its cache key, so a sweep
over SLAM parameters runs each A* case folder once), the options a `[[jobs]]` entry may set, how
an input entry expands (a file, a glob, a folder), the files that identify an input (hashed for
the cache, shipped to Ray workers), its metrics with their direction, and `run`, which executes
in a worker process. Heavy imports stay inside `run`. Adding a kind is one class and `register`;
the built-in ones are in botlab.batch.builtin_kinds.
"""

from __future__ import annotations

import glob
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from botlab.errors import BotlabError


@dataclass(frozen=True)
class Metric:
    name: str
    higher_is_better: bool = False
    doc: str = ""
    timing: bool = False  # a time: varies from run to run, unlike every other metric of a seeded job


class JobKind:
    """Base class: subclasses set the class attributes and override run (and expand/check if needed)."""

    name: str = ""
    doc: str = ""
    sections: tuple[str, ...] | None = ()  # config tables read; None: every table
    options: dict[str, Any] = {}  # option -> default, settable in a [[jobs]] entry
    metrics: tuple[Metric, ...] = ()
    primary: str = ""
    needs_inputs: bool = True
    uses_seed: bool = True  # False: one job per input and parameter set, whatever the seeds
    file_options: tuple[str, ...] = ()  # options naming a file (relative to the spec): found, and hashed into the key
    input_suffixes: tuple[str, ...] = ()  # a folder entry expands to its files with these suffixes

    def metric(self, name: str) -> Metric:
        for m in self.metrics:
            if m.name == name:
                return m
        return Metric(name)

    def expand(self, entry: str, base: Path) -> list[tuple[str, Path | None, str]]:
        """(label, path, problem) for each input an entry names; problem is "" or why it cannot run."""
        path = Path(entry).expanduser()
        full = path if path.is_absolute() else base / path
        if any(ch in entry for ch in "*?["):
            matches = sorted(Path(p) for p in glob.glob(str(full), recursive=True))
            matches = [m for m in matches if self.accepts(m)]
            if not matches:
                return [(entry, None, f"no input matches {entry}")]
            return [(_label(m, base, path.is_absolute()), m, "") for m in matches]
        if full.is_dir() and self.input_suffixes:
            files = sorted(p for p in full.iterdir() if p.is_file() and self.accepts(p))
            if not files:
                return [(entry, None, f"folder {entry} holds no {'/'.join(self.input_suffixes)} input")]
            return [(_label(p, base, path.is_absolute()), p, "") for p in files]
        if not full.exists():
            return [(entry, None, f"{entry}: no such file or folder")]
        return [(entry, full, "")]

    def accepts(self, path: Path) -> bool:
        return path.suffix in self.input_suffixes if self.input_suffixes else path.exists()

    def input_files(self, path: Path) -> list[Path]:
        """The files whose content identifies the input (a folder: its files)."""
        if path.is_dir():
            return sorted(p for p in path.iterdir() if p.is_file())
        return [path]

    def check(self, config: dict[str, Any], options: dict[str, Any]) -> None:
        """Raise BotlabError when the config or the options are something `run` would reject."""

    def run(self, path: Path | None, config: dict[str, Any], seed: int, options: dict[str, Any],
            workdir: Path) -> dict[str, float]:
        raise NotImplementedError


def _label(path: Path, base: Path, absolute: bool) -> str:
    if absolute:
        return str(path)
    try:
        return str(path.relative_to(base))
    except ValueError:
        import os

        return os.path.relpath(path, base)


KINDS: dict[str, JobKind] = {}


def register(kind: JobKind) -> JobKind:
    KINDS[kind.name] = kind
    return kind


def get_kind(name: str) -> JobKind:
    try:
        return KINDS[name]
    except KeyError:
        raise BotlabError(f"unknown job kind {name!r}; known: {', '.join(sorted(KINDS))}") from None


# the built-in kinds register themselves (imported last: they subclass JobKind)
from botlab.batch import builtin_kinds  # noqa: E402,F401
