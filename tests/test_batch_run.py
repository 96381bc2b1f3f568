"""botlab eval run executing jobs: the local process pool (errors, crashes, hangs, resumption after a
kill, one numba thread per worker), a real replay job, and the same sweep on a Ray cluster."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from botlab.batch import LocalRunner, RayRunner, parse_spec, run_sweep
from botlab.cli import main as cli_main
from test_replay import write_log

REPO = Path(__file__).resolve().parents[1]

JOBS_MODULE = '''
import os, sys, time

def value(path, config, seed, workdir):
    a = config["x"]["a"]
    time.sleep(config["x"].get("sleep", 0.0))
    if a == 3:
        raise ValueError("a is three")
    if a == 4:
        os._exit(7)
    if a == 5:
        time.sleep(120)
    size = os.path.getsize(path) if path else 0
    return {"score": 10 * a + seed + size % 7, "threads_env": float(os.environ.get("NUMBA_NUM_THREADS", "0"))}

def numba_threads(path, config, seed, workdir):
    import numba
    return {"threads": numba.get_num_threads()}
'''


@pytest.fixture
def jobs_module(tmp_path, monkeypatch):
    """A module of job functions that the spawned workers (and Ray's) can import."""
    folder = tmp_path / "mods"
    folder.mkdir()
    (folder / "batchjobs_fixture.py").write_text(JOBS_MODULE)
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(folder), str(REPO), os.environ.get("PYTHONPATH", "")]))
    return folder


def spec_file(tmp_path, grid: str, timeout_s: float = 20.0, seeds: str = "[0, 1]", name: str = "spec.toml") -> Path:
    (tmp_path / "in").mkdir(exist_ok=True)
    for n, text in (("one.txt", "abc"), ("two.txt", "abcdefghij")):
        (tmp_path / "in" / n).write_text(text)
    path = tmp_path / name
    path.write_text(f"""
[sweep]
timeout_s = {timeout_s}
seeds = {seeds}
[[jobs]]
kind = "python"
function = "batchjobs_fixture:value"
inputs = ["in/*.txt"]
[grid]
{grid}
""")
    return path


def statuses(result):
    return {(r["x.a"], r["input"], r["seed"]): (r["status"], r["score"], r["error"]) for r in result.table.job_rows()}


def test_failed_crashed_and_hung_jobs_are_rows_and_the_sweep_goes_on(tmp_path, jobs_module):
    spec = parse_spec(spec_file(tmp_path, "x.a = [1, 3, 4, 5]", timeout_s=8.0, seeds="[1]"))
    start = time.perf_counter()
    result = run_sweep(spec, LocalRunner(2), progress=False, plots=False)
    took = time.perf_counter() - start
    rows = statuses(result)
    assert len(rows) == 8
    assert rows[("1", "in/one.txt", "1")] == ("ok", "14", "")
    assert rows[("1", "in/two.txt", "1")] == ("ok", "14", "")
    assert {rows[("3", i, "1")][0] for i in ("in/one.txt", "in/two.txt")} == {"error"}
    assert "ValueError: a is three" in rows[("3", "in/one.txt", "1")][2]
    assert {rows[("4", i, "1")][0] for i in ("in/one.txt", "in/two.txt")} == {"crashed"}
    assert "exit code 7" in rows[("4", "in/one.txt", "1")][2]
    assert {rows[("5", i, "1")][0] for i in ("in/one.txt", "in/two.txt")} == {"timeout"}
    assert took < 60  # the hung jobs were stopped at their 8 s timeout (room for a worker to start on a loaded machine), not after their 120 s
    assert result.ran == 8 and result.failed == 6
    # errors are cached, crashes and timeouts are not: a re-run tries only those again
    again = run_sweep(parse_spec(spec_file(tmp_path, "x.a = [1, 3, 4]", timeout_s=8.0, seeds="[1]")), LocalRunner(2),
                      progress=False, plots=False)
    assert again.cached == 4 and again.ran == 2


def test_workers_run_numba_single_threaded(tmp_path, jobs_module):
    path = tmp_path / "s.toml"
    path.write_text('[[jobs]]\nkind = "python"\nfunction = "batchjobs_fixture:numba_threads"\n[sweep]\nseeds = [0, 1]\n')
    result = run_sweep(parse_spec(path), LocalRunner(2), progress=False, plots=False)
    assert [r["threads"] for r in result.table.job_rows()] == ["1", "1"]


def test_a_sweep_killed_halfway_resumes_with_only_the_missing_jobs(tmp_path, jobs_module):
    spec = spec_file(tmp_path, "x.a = [1, 2, 6]\nx.sleep = [0.3]")  # 12 jobs of 0.3 s
    cmd = [sys.executable, "-m", "botlab", "eval", "run", str(spec), "--workers", "2", "-q", "--no-plots"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cache = tmp_path / "spec_eval" / "cache"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(cache.glob("*.json"))) < 4:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    done = len(list(cache.glob("*.json")))
    assert 4 <= done < 12
    resumed = run_sweep(parse_spec(spec), LocalRunner(2), progress=False, plots=False)
    assert resumed.cached == done and resumed.ran == 12 - done and resumed.failed == 0
    clean = run_sweep(parse_spec(spec, out=tmp_path / "clean"), LocalRunner(2), progress=False, plots=False)
    assert clean.ran == 12
    assert (tmp_path / "spec_eval" / "table.csv").read_bytes() == (tmp_path / "clean" / "table.csv").read_bytes()
    assert (tmp_path / "clean" / "table.md").read_text().count("| job |") == 12


def test_replay_jobs_give_botlab_replay_rms_figures(tmp_path, capsys):
    logs = tmp_path / "logs"
    logs.mkdir()
    write_log(logs / "a.log", seconds=2.0)
    spec = tmp_path / "spec.toml"
    spec.write_text('[[jobs]]\nkind = "replay"\ninputs = ["logs"]\n[params]\nslam.num_particles = 100\n'
                    '[grid]\nslam.sensor_sigma = [0.05, 0.2]\n')
    assert cli_main(["eval", "run", str(spec), "--workers", "2", "-q"]) == 0
    out = tmp_path / "spec_eval"
    table = (out / "table.csv").read_text().splitlines()
    assert len(table) == 1 + 2 + 2 * 3
    assert (out / "plot_replay_rms_position_m.png").stat().st_size > 1000
    # the same figure as `botlab replay --config ... --rms` on that log
    (tmp_path / "c.toml").write_text("[slam]\nnum_particles = 100\nsensor_sigma = 0.2\n")
    capsys.readouterr()
    assert cli_main(["replay", str(logs / "a.log"), "--config", str(tmp_path / "c.toml"), "-o",
                     str(tmp_path / "r.log"), "--rms", "--no-png", "-q"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "botlab SLAM" in ln)
    rms = float(line.split("position RMS ")[1].split(" m")[0])
    row = next(r for r in table if r.startswith("job,s01,"))
    header = table[0].split(",")
    assert float(row.split(",")[header.index("rms_position_m")]) == pytest.approx(rms, abs=6e-5)


@pytest.fixture
def ray_cluster(jobs_module):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_the_same_sweep_on_ray_gives_the_same_table(tmp_path, ray_cluster):
    spec = spec_file(tmp_path, "x.a = [1, 2, 5]", timeout_s=8.0, seeds="[0]")
    run_sweep(parse_spec(spec, out=tmp_path / "local"), LocalRunner(2), progress=False, plots=False)
    on_ray = run_sweep(parse_spec(spec, out=tmp_path / "ray"), RayRunner("auto", ship="store"), progress=False,
                       plots=False)
    assert "Ray" in on_ray.runner and on_ray.ran == 6
    assert (tmp_path / "local" / "table.csv").read_bytes() == (tmp_path / "ray" / "table.csv").read_bytes()
    assert {r["status"] for r in on_ray.table.job_rows() if r["x.a"] == "5"} == {"timeout"}
    assert (tmp_path / "ray" / "timing.csv").read_text().count(",ok,") == 4
    again = run_sweep(parse_spec(spec, out=tmp_path / "ray"), RayRunner("auto", ship="path"), progress=False,
                      plots=False)
    assert again.cached == 4 and again.ran == 2  # the timed-out jobs only
