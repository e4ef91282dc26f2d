"""Running sweeps: rows that carry their identity, metrics and versions; one compile for a
traced weight axis; the same rows whatever the chunk size, after a SIGKILL and a restart,
and on Dask (a local cluster, a killed worker, separate scheduler and worker processes)."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import jax
import pytest
import yaml

from gapjax.app.cli import main
from gapjax.episode import Metrics
from gapjax.episode.rollout import advance_episodes
from gapjax.sweep import SweepError, chunks, episodes, load_spec, open_store, read_rows, run_sweep
from gapjax.sweep.execute import run_task
from gapjax.sweep.provenance import provenance

# Two generated narrow-gap worlds, three gap weights: 6 episodes of one group.
SPEC = {
    "scenarios": [{"generator": "narrow_gaps", "count": 2, "seed": 5}],
    "pipelines": ["gap"],
    "weights": {"gap": [0.0, 0.3, 0.6]},
    "static": {"samples": 26, "max_steps": 300},
}
TIMING = ("global_s", "qp_s", "local_s")


def _write_spec(folder: pathlib.Path, body=SPEC) -> pathlib.Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump(body))
    return path


def _measured(folder) -> list[dict]:
    """The rows of a sweep without their timing columns, by row id."""
    return [
        {k: v for k, v in row.items() if k not in TIMING} for row in read_rows(folder).to_pylist()
    ]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """(spec path, folder, traces of the episode step) of one in-process sweep, rows files of
    4 episodes."""
    root = tmp_path_factory.mktemp("sweep")
    spec_path = _write_spec(root)
    before = advance_episodes._cache_size()
    result = run_sweep(load_spec(spec_path), root / "out", chunk_size=4, quiet=True)
    assert result.episodes == result.ran == 6
    return spec_path, root / "out", advance_episodes._cache_size() - before


def test_rows_carry_identity_metrics_and_versions(swept):
    _, folder, _ = swept
    rows = read_rows(folder).to_pylist()
    assert len(rows) == 6 and len({r["row_id"] for r in rows}) == 6
    assert sorted({r["w_gap"] for r in rows}) == [0.0, 0.3, 0.6]
    assert {r["label"] for r in rows} == {"narrow_gaps[0]", "narrow_gaps[1]"}
    mine = provenance()
    for row in rows:
        assert {k: row[k] for k in mine} == mine
        assert row["jax_version"] == jax.__version__ and row["cpu"]
        assert row["status"] in ("OK", "TIMEOUT", "STUCK", "COLLISION")
        assert row["success"] == (row["status"] == "OK")
        assert all(name in row for name in Metrics._fields)
        assert row["s_samples"] == 26 and row["max_steps"] == 300
    assert any(r["success"] for r in rows)


def test_a_traced_weight_axis_compiles_once(swept):
    *_, traces = swept
    assert traces == 1  # three weight points: one program


def test_chunks_of_another_size_give_the_same_rows_through_one_program(swept):
    """The Dask path: tasks of 4 episodes in 4 slots (the last one with 2 idle)."""
    spec_path, folder, _ = swept
    spec = load_spec(spec_path)
    before = advance_episodes._cache_size()
    rows = [row for task in chunks(episodes(spec), 4) for row in run_task(spec, task, task_slots=4)]
    assert advance_episodes._cache_size() - before == 1
    measured = sorted(
        ({k: v for k, v in row.items() if k not in TIMING} for row in rows),
        key=lambda row: row["row_id"],
    )
    assert measured == _measured(folder)


def test_a_second_start_runs_nothing_and_another_spec_is_refused(swept, tmp_path):
    spec_path, folder, _ = swept
    again = run_sweep(load_spec(spec_path), folder, chunk_size=4, quiet=True)
    assert again.ran == 0 and again.episodes == 6
    other = _write_spec(tmp_path, {**SPEC, "weights": {"gap": [0.0, 0.9]}})
    with pytest.raises(SweepError, match="holds the rows of another spec"):
        open_store(folder, load_spec(other))
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(SweepError, match="is a file"):
        open_store(tmp_path / "a_file", load_spec(spec_path))
    with pytest.raises(SweepError, match="not empty and holds no sweep"):
        open_store(tmp_path, load_spec(spec_path))


def test_summary_prints_tables_and_writes_its_files(swept, capsys):
    _, folder, _ = swept
    assert main(["sweep", "--summary", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "w_gap=0.3" in out and "95% CI" in out
    summary = json.loads((folder / "summary.json").read_text())
    assert sum(g["episodes"] for g in summary["groups"]) == 6
    for group in summary["groups"]:
        low, high = group["success_ci95"]
        assert low <= group["success_rate"] <= high
    assert (folder / "summary.png").stat().st_size > 0


def test_a_sweep_missing_some_parts_runs_only_those_again(swept, tmp_path):
    """What a killed sweep leaves (the parts written before the kill, nothing half
    written): started again, it runs the missing episodes only and ends with the rows of the
    uninterrupted run."""
    import shutil

    spec_path, folder, _ = swept
    out = tmp_path / "partial"
    shutil.copytree(folder, out)
    parts = sorted((out / "rows").glob("part-*.parquet"))
    assert len(parts) == 2  # chunks of 4: 4 + 2 episodes
    parts[0].unlink()
    resumed = run_sweep(load_spec(spec_path), out, chunk_size=4, quiet=True)
    assert 0 < resumed.ran < 6 and resumed.episodes == 6
    assert _measured(out) == _measured(folder)


@pytest.mark.slow  # a child process; the in-process resume test above stays
def test_a_sweep_killed_by_sigkill_resumes_to_the_same_rows(swept, tmp_path):
    spec_path, folder, _ = swept
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "gapjax.app.cli", "sweep", str(spec_path), "--out"]
    child = subprocess.Popen(
        [*command, str(out), "--chunk", "1", "--quiet"], stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and child.poll() is None:
        if len(list((out / "rows").glob("part-*.parquet"))) >= 2:
            break
        time.sleep(0.05)
    child.send_signal(signal.SIGKILL)
    child.wait()
    written = len(list((out / "rows").glob("part-*.parquet")))
    assert 0 < written < 6, "the child was to be killed mid-sweep"
    resumed = run_sweep(load_spec(spec_path), out, chunk_size=1, quiet=True)
    assert resumed.ran == 6 - written
    assert _measured(out) == _measured(folder)


@pytest.mark.slow
def test_a_two_worker_local_cluster_gives_the_same_rows(swept, tmp_path):
    spec_path, folder, _ = swept
    run_sweep(load_spec(spec_path), tmp_path / "dask", chunk_size=3, workers=2, quiet=True)
    assert _measured(tmp_path / "dask") == _measured(folder)


@pytest.mark.slow
def test_a_worker_killed_mid_task_loses_nothing(swept, tmp_path):
    from dask.distributed import Client, LocalCluster

    from gapjax.sweep.run import worker_environment

    spec_path, folder, _ = swept
    out = tmp_path / "killed_worker"
    with (
        LocalCluster(
            n_workers=1, threads_per_worker=1, dashboard_address=None, env=worker_environment()
        ) as cluster,
        Client(cluster) as client,
    ):
        (pid,) = client.run(os.getpid).values()
        runner = threading.Thread(
            target=run_sweep,
            args=(load_spec(spec_path), out),
            kwargs={"chunk_size": 2, "scheduler": cluster.scheduler_address, "quiet": True},
        )
        runner.start()
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and not list((out / "rows").glob("part-*.parquet")):
            time.sleep(0.05)
        os.kill(pid, signal.SIGKILL)  # while it runs the second chunk
        runner.join(600)
        assert not runner.is_alive()
        assert list(client.run(os.getpid).values()) != [pid]  # killed, and replaced
    assert _measured(out) == _measured(folder)


@pytest.mark.slow
def test_separate_scheduler_and_worker_processes_on_loopback(swept, tmp_path):
    """The multi-machine recipe of docs/sweeps.md, on one machine."""
    from gapjax.sweep.run import worker_environment

    spec_path, folder, _ = swept
    address_file = tmp_path / "scheduler.json"
    dask = pathlib.Path(sys.executable).parent / "dask"
    scheduler = subprocess.Popen(
        [
            dask,
            "scheduler",
            "--host",
            "127.0.0.1",
            "--no-dashboard",
            "--scheduler-file",
            address_file,
        ],
        stderr=subprocess.DEVNULL,
    )
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        worker = subprocess.Popen(
            [dask, "worker", address, "--nthreads", "1", "--no-dashboard"],
            env={**os.environ, **worker_environment()},
            stderr=subprocess.DEVNULL,
        )
        argv = ["sweep", str(spec_path), "--out", str(tmp_path / "remote"), "--chunk", "4"]
        assert main([*argv, "--scheduler", address, "--quiet"]) == 0
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(30)
    assert _measured(tmp_path / "remote") == _measured(folder)


def test_points_that_differ_in_the_global_half_are_planned_apart(swept):
    import dataclasses

    import numpy as np

    from gapjax.episode.config import step_budget
    from gapjax.episode.reference import NO_BUDGET
    from gapjax.sweep.execute import prepared_case
    from gapjax.sweep.spec import episode_config

    spec = load_spec(swept[0])
    base = episode_config(spec, {"samples": 26, "max_steps": 300})
    wide = dataclasses.replace(base, max_gap_fraction=0.5)
    assert wide == base  # one closed loop for both
    first, _ = prepared_case(spec, (0, 0, 0), "gap", base)
    other, _ = prepared_case(spec, (0, 0, 0), "gap", wide)
    again, seconds = prepared_case(spec, (0, 0, 0), "gap", base)
    assert other is not first and again is first and seconds == 0.0
    same = dataclasses.replace(base, auto_budget=True)
    assert same == base and prepared_case(spec, (0, 0, 0), "gap", same)[0] is not first
    auto = dataclasses.replace(base, auto_budget=True, max_steps=10_000)  # a cap, not a budget
    budgeted, _ = prepared_case(spec, (0, 0, 0), "gap", auto)
    length_m = float(np.asarray(first.reference.arc_m)[-1])
    assert int(first.reference.max_steps) == NO_BUDGET  # the config's 300 alone
    assert int(budgeted.reference.max_steps) == step_budget(length_m, base) < 10_000


def test_each_row_equals_its_episode_run_alone_with_its_weights(swept):
    """Weights go to their own episode: two rows of distinct gap weights, each run again
    alone through `run_in_batches` with that one weights set."""
    import jax.numpy as jnp
    import numpy as np

    from gapjax.episode import pipeline_weights, run_in_batches
    from gapjax.sweep.execute import prepared_case
    from gapjax.sweep.spec import episode_config

    spec_path, folder, _ = swept
    spec = load_spec(spec_path)
    config = episode_config(spec, {"samples": 26, "max_steps": 300})
    rows = [r for r in read_rows(folder).to_pylist() if r["case"] == 1]
    for row in (min(rows, key=lambda r: r["w_gap"]), max(rows, key=lambda r: r["w_gap"])):
        one, _ = prepared_case(spec, (row["source"], row["seed"], row["case"]), "gap", config)
        weights = pipeline_weights("gap", jnp.float64)._replace(gap=np.float64(row["w_gap"]))
        (alone,) = run_in_batches([one], weights, 1)
        assert int(alone.metrics.steps) == row["steps"]
        assert float(alone.metrics.motion_time_s) == row["motion_time_s"]
        assert float(alone.metrics.min_clearance_m) == row["min_clearance_m"]
    outcomes = {(r["steps"], r["path_length_m"], r["min_clearance_m"]) for r in rows}
    assert len(outcomes) > 1  # the weights change the episode


def test_a_weights_file_sets_the_base_weights_of_its_pipeline(swept, tmp_path):
    """A spec's ``weights_file`` (as `gapjax tune` writes it) is the base of its pipeline's
    weights, the spec's weight axes over it; the rows record them and the episodes change."""
    import jax.numpy as jnp

    from gapjax.episode import pipeline_weights
    from gapjax.episode.weights_file import write_weights

    tuned = pipeline_weights("gap", jnp.float64)._replace(
        velocity=jnp.float64(0.4), heading=jnp.float64(1.7)
    )
    write_weights(tmp_path / "w.json", "gap", tuned)
    body = {**SPEC, "weights_file": "w.json", "weights": {"gap": [0.3]}}
    result = run_sweep(load_spec(_write_spec(tmp_path, body)), tmp_path / "out", quiet=True)
    assert result.ran == 2
    rows = read_rows(tmp_path / "out").to_pylist()
    assert all(r["w_velocity"] == 0.4 and r["w_heading"] == 1.7 for r in rows)
    assert all(r["w_gap"] == 0.3 for r in rows)
    defaults = {r["case"]: r for r in read_rows(swept[1]).to_pylist() if r["w_gap"] == 0.3}
    assert any(r["motion_time_s"] != defaults[r["case"]]["motion_time_s"] for r in rows)
