"""Batch evaluation and parameter sweeps (`botlab eval run|best`): many logs x many settings, cached.

The package is named batch, not eval, to keep clear of botlab.evaluation (the metrics it calls).
"""

from botlab.batch.best import Best, config_text, pick_best, write_config
from botlab.batch.cache import ResultCache, code_version, job_key
from botlab.batch.jobs import Job, expand_jobs
from botlab.batch.kinds import KINDS, JobKind, Metric, get_kind, register
from botlab.batch.local import LocalRunner
from botlab.batch.ray_runner import RayRunner
from botlab.batch.space import ParamSpace, Range
from botlab.batch.spec import Spec, parse_spec
from botlab.batch.sweep import SweepResult, run_sweep
from botlab.batch.table import Table, build_table, read_csv

__all__ = [
    "KINDS",
    "Best",
    "Job",
    "JobKind",
    "LocalRunner",
    "Metric",
    "ParamSpace",
    "Range",
    "RayRunner",
    "ResultCache",
    "Spec",
    "SweepResult",
    "Table",
    "build_table",
    "code_version",
    "config_text",
    "expand_jobs",
    "get_kind",
    "job_key",
    "parse_spec",
    "pick_best",
    "read_csv",
    "register",
    "run_sweep",
    "write_config",
]
