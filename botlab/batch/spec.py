"""`botlab eval run SPEC.toml`: the spec file, read and checked before anything runs.

    [sweep]                      # how to run (all optional)
    name = "slam-tuning"
    out = "slam_eval"            # output folder, relative to the spec (default: SPEC_eval beside it)
    timeout_s = 600              # per job
    seeds = [0]                  # default seeds of every job

    [[jobs]]                     # one entry per job kind and input list
    kind = "replay"              # replay | plan | demo | relations | python (botlab eval kinds)
    inputs = ["../shared/data/botlab_logs/*.log"]   # files, globs, folders (relative to the spec)
    seeds = [0, 1]
    mode = "full"                # options of the kind

    [params]                     # fixed for every set
    slam.num_particles = 500

    [grid]                       # every combination
    slam.sensor_sigma = [0.05, 0.1, 0.2]

    [random]                     # and/or a seeded random search
    samples = 20
    seed = 0
    [random.space]
    slam.k1 = {low = 0.001, high = 0.05, log = true}

Unknown keys anywhere are an error, and every parameter set is checked by the same loader
`botlab replay --config` uses, so a typo or an impossible value stops the sweep before it starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from botlab.batch.kinds import JobKind, get_kind
from botlab.batch.space import ParamSpace, nest
from botlab.config import load_toml
from botlab.errors import BotlabError

TOP_KEYS = {"sweep", "jobs", "params", "grid", "random"}
SWEEP_KEYS = {"name", "out", "timeout_s", "seeds"}
JOB_KEYS = {"kind", "inputs", "seeds", "timeout_s"}
DEFAULT_TIMEOUT_S = 1800.0


@dataclass
class InputRef:
    label: str
    path: Path | None
    problem: str = ""  # why the input cannot run ("" when it can)


@dataclass
class JobEntry:
    kind: JobKind
    inputs: list[InputRef]
    seeds: list[int]
    timeout_s: float
    options: dict[str, Any]


@dataclass
class Spec:
    path: Path
    name: str
    out: Path
    entries: list[JobEntry]
    space: ParamSpace
    param_sets: list[dict[str, Any]] = field(default_factory=list)

    @property
    def sections(self) -> set[str]:
        return {key.rpartition(".")[0] for key in self.space.keys}


def _seeds(value: Any, where: str) -> list[int]:
    if not isinstance(value, list) or not value or not all(isinstance(s, int) and not isinstance(s, bool) for s in value):
        raise BotlabError(f"{where}: seeds must be a non-empty list of integers, not {value!r}")
    if len(set(value)) != len(value):
        raise BotlabError(f"{where}: a seed is listed twice")
    return list(value)


def _timeout(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise BotlabError(f"{where}: timeout_s must be a positive number of seconds, not {value!r}")
    return float(value)


def _unknown(table: dict, known: set[str], where: str) -> None:
    extra = set(table) - known
    if extra:
        raise BotlabError(f"{where}: unknown key(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(known))}")


def _entry(raw: Any, k: int, base: Path, seeds: list[int], timeout_s: float) -> JobEntry:
    where = f"[[jobs]] #{k + 1}"
    if not isinstance(raw, dict) or "kind" not in raw:
        raise BotlabError(f"{where}: needs kind = \"replay\" (or plan, demo, relations, python)")
    kind = get_kind(raw["kind"])
    where += f" ({kind.name})"
    _unknown(raw, JOB_KEYS | set(kind.options), where)
    options = {**kind.options, **{k: v for k, v in raw.items() if k in kind.options}}
    for key, default in kind.options.items():
        value = options[key]
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            options[key] = value = float(value)
        if type(value) is not type(default):
            raise BotlabError(f"{where}: {key} must be {type(default).__name__}, not {value!r}")
    for key in kind.file_options:
        if options[key]:
            full = (base / Path(options[key]).expanduser()).resolve()
            if not full.is_file():
                raise BotlabError(f"{where}: {key} = {options[key]!r}: no such file ({full})")
            options[key] = str(full)
    inputs_raw = raw.get("inputs")
    if inputs_raw is None:
        if kind.needs_inputs:
            raise BotlabError(f"{where}: needs inputs = [...] (files, globs or folders)")
        inputs = [InputRef("-", None)]
    else:
        if isinstance(inputs_raw, str):
            inputs_raw = [inputs_raw]
        if not isinstance(inputs_raw, list) or not inputs_raw or not all(isinstance(i, str) for i in inputs_raw):
            raise BotlabError(f"{where}: inputs must be a non-empty list of paths")
        inputs = [InputRef(*found) for entry in inputs_raw for found in kind.expand(entry, base)]
        labels = [i.label for i in inputs]
        if len(set(labels)) != len(labels):
            raise BotlabError(f"{where}: an input is named twice ({', '.join(sorted({label for label in labels if labels.count(label) > 1}))})")
    return JobEntry(kind, inputs, _seeds(raw["seeds"], where) if "seeds" in raw else seeds,
                    _timeout(raw["timeout_s"], where) if "timeout_s" in raw else timeout_s, options)


def parse_spec(path: str | Path, out: str | Path | None = None) -> Spec:
    """Read and check SPEC.toml: keys, kinds, inputs found, every parameter set accepted by the config loader."""
    path = Path(path)
    raw = load_toml(path)
    _unknown(raw, TOP_KEYS, f"spec {path}")
    sweep = raw.get("sweep", {})
    if not isinstance(sweep, dict):
        raise BotlabError("[sweep] must be a table")
    _unknown(sweep, SWEEP_KEYS, "[sweep]")
    base = path.resolve().parent
    seeds = _seeds(sweep["seeds"], "[sweep]") if "seeds" in sweep else [0]
    timeout_s = _timeout(sweep["timeout_s"], "[sweep]") if "timeout_s" in sweep else DEFAULT_TIMEOUT_S
    jobs = raw.get("jobs")
    if not isinstance(jobs, list) or not jobs:
        raise BotlabError(f"spec {path}: no [[jobs]]; add at least one, for example kind = \"replay\" with inputs")
    entries = [_entry(j, k, base, seeds, timeout_s) for k, j in enumerate(jobs)]
    for name in ("params", "grid", "random"):
        if name in raw and not isinstance(raw[name], dict):
            raise BotlabError(f"[{name}] must be a table")
    space = ParamSpace.parse(raw.get("params"), raw.get("grid"), raw.get("random"))
    name = sweep.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise BotlabError("[sweep] name must be a non-empty string")
    out_dir = Path(out) if out is not None else base / sweep.get("out", f"{path.stem}_eval")
    spec = Spec(path, name, out_dir, entries, space, space.sets())
    check_sections(spec)
    check_param_sets(spec)
    return spec


def check_sections(spec: Spec) -> None:
    """Every parameter's section is read by some job kind (else sweeping it changes nothing)."""
    read: set[str] = set()
    for e in spec.entries:
        if e.kind.sections is None:
            return
        read |= set(e.kind.sections)
    unread = sorted(s for s in spec.sections if s not in read)
    if unread:
        keys = [k for k in spec.space.keys if k.rpartition(".")[0] in unread]
        raise BotlabError(f"parameter(s) {', '.join(keys)}: no job of this spec reads [{'], ['.join(unread)}] "
                          f"(the jobs read [{'], ['.join(sorted(read))}])")


def check_param_sets(spec: Spec) -> None:
    """Each kind's loader accepts each parameter set (the first rejection is the error, naming the set)."""
    for index, flat in enumerate(spec.param_sets):
        config = nest(flat)
        for e in spec.entries:
            try:
                e.kind.check(config, e.options)
            except BotlabError as exc:
                shown = ", ".join(f"{k} = {v!r}" for k, v in flat.items()) or "defaults"
                raise BotlabError(f"parameter set {index} ({shown}) rejected for {e.kind.name} jobs: {exc}") from None
