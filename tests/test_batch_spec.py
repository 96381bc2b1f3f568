"""botlab eval: spec checks before anything runs, parameter sets, cache keys, the table and `eval best`."""

from __future__ import annotations

import json
import math

import pytest

from botlab.batch import ParamSpace, ResultCache, build_table, config_text, expand_jobs, parse_spec, pick_best, read_csv
from botlab.batch.kinds import KINDS
from botlab.batch.table import write_csv
from botlab.cli import main as cli_main
from botlab.config import load_toml
from botlab.errors import BotlabError
from test_replay import write_log


def write_spec(tmp_path, text: str, name: str = "spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture
def logs(tmp_path):
    folder = tmp_path / "logs"
    folder.mkdir()
    write_log(folder / "a.log", seconds=1.0)
    write_log(folder / "b.log", seconds=1.5)
    return folder


SPEC = """
[sweep]
name = "t"
[[jobs]]
kind = "replay"
inputs = ["logs/*.log"]
seeds = [0, 1]
[params]
slam.num_particles = 50
[grid]
slam.sensor_sigma = [0.05, 0.1]
slam.k1 = [0.001, 0.01, 0.1]
"""


def test_grid_gives_every_combination_and_jobs_every_input_and_seed(tmp_path, logs):
    spec = parse_spec(write_spec(tmp_path, SPEC))
    assert len(spec.param_sets) == 6
    assert spec.param_sets[0] == {"slam.num_particles": 50, "slam.sensor_sigma": 0.05, "slam.k1": 0.001}
    assert [p["slam.k1"] for p in spec.param_sets[:3]] == [0.001, 0.01, 0.1]
    jobs = expand_jobs(spec)
    assert len(jobs) == 6 * 2 * 2
    assert len({j.key for j in jobs}) == 24
    assert [j.input.label for j in jobs[:4]] == ["logs/a.log", "logs/a.log", "logs/b.log", "logs/b.log"]
    assert jobs[0].payload["config"] == {"slam": {"num_particles": 50, "sensor_sigma": 0.05, "k1": 0.001}}


def test_keys_follow_input_content_code_and_parameters_only(tmp_path, logs):
    path = write_spec(tmp_path, SPEC)
    keys = [j.key for j in expand_jobs(parse_spec(path))]
    assert keys == [j.key for j in expand_jobs(parse_spec(path, out=tmp_path / "elsewhere"))]
    write_log(logs / "b.log", seconds=2.0)  # new content, same name
    changed = [j.key for j in expand_jobs(parse_spec(path))]
    assert [a == b for a, b in zip(keys, changed)] == [j.input.label == "logs/a.log" for j in expand_jobs(parse_spec(path))]


def test_a_kind_that_ignores_a_swept_parameter_runs_once(tmp_path, logs):
    astar = tmp_path / "astar"
    astar.mkdir()
    (astar / "x.map").write_text("")
    text = SPEC + '\n[[jobs]]\nkind = "plan"\ninputs = ["astar"]\n'
    jobs = [j for j in expand_jobs(parse_spec(write_spec(tmp_path, text))) if j.kind == "plan"]
    assert len(jobs) == 6 and len({j.key for j in jobs}) == 1 and jobs[0].seed is None


@pytest.mark.parametrize("text, message", [
    (SPEC + "\n[extra]\n", "unknown key(s) extra"),
    (SPEC.replace('name = "t"', 'nmae = "t"'), "[sweep]: unknown key(s) nmae"),
    (SPEC.replace('seeds = [0, 1]', 'seeds = [0, 1]\nmdoe = "full"'), "unknown key(s) mdoe"),
    (SPEC.replace("slam.k1 =", "slam.k_one ="), "unknown parameter [slam] 'k_one'"),
    (SPEC.replace("slam.k1 = [0.001", "slam.k1 = [-1.0"), "parameter set 0"),
    (SPEC.replace("slam.num_particles = 50", "slam.num_particles = \"many\""), "must be an integer"),
    (SPEC.replace("slam.num_particles = 50", "planner.robot_radius = 0.2"), "no job of this spec reads [planner]"),
    (SPEC.replace('kind = "replay"', 'kind = "replya"'), "unknown job kind 'replya'"),
    (SPEC.replace("seeds = [0, 1]", "seeds = [0, 0]"), "a seed is listed twice"),
    (SPEC.replace("[0.05, 0.1]", "0.05"), "non-empty list"),
    (SPEC + "\n[random]\nsamples = 3\n[random.space]\nslam.k1 = {low = 0.1, high = 0.2}\n", "given twice"),
    ("[sweep]\nname = 'x'\n", "no [[jobs]]"),
    ("[[jobs]\n", "spec.toml"),
])
def test_spec_errors_stop_before_anything_runs(tmp_path, logs, text, message):
    with pytest.raises(BotlabError) as err:
        parse_spec(write_spec(tmp_path, text))
    assert message in str(err.value)


def test_cli_exit_2_on_a_rejected_parameter_with_nothing_written(tmp_path, logs, capsys):
    path = write_spec(tmp_path, SPEC.replace("slam.k1 = [0.001", "slam.k1 = [-1.0"))
    assert cli_main(["eval", "run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "rejected for replay jobs" in err and "Traceback" not in err
    assert not (tmp_path / "spec_eval").exists()


def test_missing_inputs_are_rows_and_nothing_to_run_is_exit_2(tmp_path, logs, capsys):
    spec = parse_spec(write_spec(tmp_path, SPEC.replace('["logs/*.log"]', '["logs/a.log", "logs/gone.log"]')))
    jobs = expand_jobs(spec)
    gone = [j for j in jobs if not j.runnable]
    assert len(gone) == 12 and all("gone.log: no such file" in j.input.problem for j in gone)
    table = build_table(jobs, {}, KINDS, spec.space.keys)
    assert {r["status"] for r in table.job_rows() if r["input"] == "logs/gone.log"} == {"missing"}
    path = write_spec(tmp_path, SPEC.replace('["logs/*.log"]', '["nowhere/*.log"]'))
    assert cli_main(["eval", "run", str(path), "-q"]) == 2
    assert "no job can run" in capsys.readouterr().err
    assert not (tmp_path / "spec_eval").exists()


def test_random_search_is_seeded_within_its_ranges(tmp_path, logs):
    text = SPEC.split("[params]")[0] + """
[random]
samples = 8
seed = 3
[random.space]
slam.sensor_sigma = {low = 0.02, high = 0.5, log = true}
slam.num_particles = {low = 20, high = 80, int = true}
slam.interpolate_likelihood = {choices = [true, false]}
"""
    a = parse_spec(write_spec(tmp_path, text)).param_sets
    assert a == parse_spec(write_spec(tmp_path, text)).param_sets and len(a) == 8
    assert all(0.02 <= s["slam.sensor_sigma"] <= 0.5 and 20 <= s["slam.num_particles"] <= 80 for s in a)
    assert all(isinstance(s["slam.num_particles"], int) for s in a)
    assert len({s["slam.sensor_sigma"] for s in a}) == 8
    with pytest.raises(BotlabError, match="low <= high"):
        ParamSpace.parse(None, None, {"samples": 2, "space": {"slam.k1": {"low": 1, "high": 0}}})


def test_cache_round_trip_and_a_damaged_entry_is_missing(tmp_path):
    cache = ResultCache(tmp_path / "c")
    cache.put("k1", {"status": "ok", "metrics": {"m": 1.5}})
    assert cache.get("k1")["metrics"] == {"m": 1.5}
    (tmp_path / "c" / "k2.json").write_text("{trunc")
    assert cache.get("k2") is None and cache.get("k3") is None


def _table(tmp_path, logs):
    spec = parse_spec(write_spec(tmp_path, SPEC))
    jobs = expand_jobs(spec)
    records = {}
    for j in jobs:
        sigma, k1 = j.params["slam.sensor_sigma"], j.params["slam.k1"]
        rms = sigma + k1 + (0.01 if j.input.label.endswith("b.log") else 0) + 0.001 * j.seed
        records[j.key] = {"status": "ok", "metrics": {"rms_position_m": rms, "rms_heading_rad": 0.1}}
    broken = next(j for j in jobs if j.params["slam.sensor_sigma"] == 0.05 and j.params["slam.k1"] == 0.001)
    records[broken.key] = {"status": "error", "metrics": {}, "error": "boom |x"}
    return spec, jobs, build_table(jobs, records, KINDS, spec.space.keys)


def test_summary_rows_mean_spread_worst_per_set(tmp_path, logs):
    spec, jobs, table = _table(tmp_path, logs)
    s01 = {r["row"]: r for r in table.rows if r["set"] == "s01" and r["row"] != "job"}
    values = [0.05 + 0.01 + d + 0.001 * s for d in (0, 0.01) for s in (0, 1)]
    assert float(s01["mean"]["rms_position_m"]) == pytest.approx(sum(values) / 4, rel=1e-5)
    assert float(s01["worst"]["rms_position_m"]) == pytest.approx(max(values), rel=1e-5)
    assert float(s01["std"]["rms_position_m"]) > 0
    assert s01["mean"]["status"] == "4/4 ok"
    s00 = next(r for r in table.rows if r["set"] == "s00" and r["row"] == "mean")
    assert s00["status"] == "3/4 ok"
    assert any(r["status"] == "error" and r["error"] == "boom |x" for r in table.job_rows())


def test_best_skips_sets_with_a_failed_job_and_writes_a_config_replay_reads(tmp_path, logs, capsys):
    spec, jobs, table = _table(tmp_path, logs)
    write_csv(table, tmp_path / "table.csv")
    best = pick_best(read_csv(tmp_path / "table.csv"), "rms_position_m")
    assert best.set == "s01" and best.excluded == ["s00"]  # s00 would win but lost a job
    assert best.params == {"slam.num_particles": 50, "slam.sensor_sigma": 0.05, "slam.k1": 0.01}
    out = tmp_path / "best.toml"
    assert cli_main(["eval", "best", str(tmp_path / "table.csv"), "--metric", "rms_position_m", "-o", str(out)]) == 0
    assert "best: set s01" in capsys.readouterr().out
    assert load_toml(out)["slam"] == {"num_particles": 50, "sensor_sigma": 0.05, "k1": 0.01}
    replay_out = tmp_path / "r.log"
    assert cli_main(["replay", str(logs / "a.log"), "--config", str(out), "-o", str(replay_out), "--no-png", "-q"]) == 0
    assert replay_out.is_file()
    worst = pick_best(read_csv(tmp_path / "table.csv"), "rms_position_m", stat="worst", maximize=True)
    assert worst.set == "s05"


def test_best_errors_are_clear(tmp_path, capsys):
    assert cli_main(["eval", "best", str(tmp_path / "none.csv"), "--metric", "m"]) == 2
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    assert cli_main(["eval", "best", str(tmp_path / "x.csv"), "--metric", "m"]) == 2
    err = capsys.readouterr().err
    assert "not found" in err and "not a `botlab eval run` table" in err


def test_config_text_round_trips_through_toml():
    params = {"slam.k1": 0.001, "slam.num_particles": 10, "slam.interpolate_likelihood": True,
              "slam_node.lidar_direction": "cw", "slam.sensor_sigma": 1e-05, "slam.beam_weight": 2.0}
    import tomllib

    back = tomllib.loads(config_text(params, "a header\nline two"))
    flat = {f"{s}.{k}": v for s, t in back.items() for k, v in t.items()}
    assert flat == params and isinstance(back["slam"]["beam_weight"], float)
    assert math.isnan(tomllib.loads(config_text({"a.b": float("nan")}))["a"]["b"])
    assert json.loads(json.dumps(params)) == params


def test_ray_not_installed_is_a_clear_error(tmp_path, logs, monkeypatch, capsys):
    monkeypatch.setitem(__import__("sys").modules, "ray", None)  # import ray -> ImportError
    assert cli_main(["eval", "run", str(write_spec(tmp_path, SPEC)), "--ray", "local", "-q", "--no-plots"]) == 2
    assert "pip install 'botlab[ray]'" in capsys.readouterr().err


def test_dry_run_lists_jobs_and_kinds_lists_metrics(tmp_path, logs, capsys):
    path = write_spec(tmp_path, SPEC.replace('["logs/*.log"]', '["logs/a.log", "logs/gone.log"]'))
    assert cli_main(["eval", "run", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "24 job rows, 12 distinct jobs, 0 cached, 12 to run" in out
    assert "logs/gone.log seed 0: missing: logs/gone.log: no such file" in out
    assert not (tmp_path / "spec_eval" / "table.csv").exists()
    assert cli_main(["eval", "kinds"]) == 0
    out = capsys.readouterr().out
    assert "relations:" in out and "rms_position_m" in out and "reads [planner]" in out


def test_relations_jobs_need_their_relations_file(tmp_path, logs):
    clf = tmp_path / "x.clf"
    clf.write_text("FLASER 0\n")
    text = '[[jobs]]\nkind = "relations"\ninputs = ["x.clf"]\nrelations = "none.relations"\n'
    with pytest.raises(BotlabError, match="none.relations'?: no such file"):
        parse_spec(write_spec(tmp_path, text))
    with pytest.raises(BotlabError, match="need relations"):
        parse_spec(write_spec(tmp_path, text.replace('relations = "none.relations"\n', "")))


def test_a_relations_job_converts_replays_and_scores_a_carmen_log(tmp_path):
    from test_carmen import T, _flaser, _write

    poses = [(0.1 * k, 0.0, 0.0) for k in range(12)]
    clf = _write(tmp_path / "run.clf", [_flaser(T + k, pose) for k, pose in enumerate(poses)])
    rel = tmp_path / "run.relations"
    rel.write_text("".join(f"{T + k:.6f} {T + k + 2:.6f} 0.2 0 0 0 0 0\n" for k in range(2, 9)))
    spec = parse_spec(write_spec(tmp_path, '[[jobs]]\nkind = "relations"\ninputs = ["run.clf"]\n'
                                 'relations = "run.relations"\n[params]\nslam.num_particles = 50\n'))
    job = expand_jobs(spec)[0]
    metrics = KINDS["relations"].run(clf, job.payload["config"], 0, job.payload["options"], tmp_path)
    assert metrics["relations_used"] == 7
    assert 0 <= metrics["translation_m"] < 0.2 and math.isfinite(metrics["rotation_deg"])
    rel.write_text(rel.read_text() + f"{T:.6f} {T + 1:.6f} 0.1 0 0 0 0 0\n")
    assert expand_jobs(spec)[0].key != job.key  # the relations file's content is part of the key
