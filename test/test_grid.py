"""``frictionga sweep grid`` (issue 14): the grid, the Parquet store that a stopped sweep
resumes, a real local Dask cluster, and bad input."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from frictionga_ros.analysis import batch, grid, runner
from frictionga_ros.cli import main
from frictionga_ros.core import params

from frictionga_ros.analysis.cluster import DaskCluster
from conftest import case, wait_for

FRICTIONGA = [sys.executable, "-m", "frictionga_ros.cli"]
SMALL = ["--zip", "mu,sigma=0.2/0.4,0.5/1.0", "--set", "population=10,16",
         "--set", "generations=4", "--seeds", "1-3"]


def stored(out) -> list[str]:
    """The store's rows without wall times, by run id, each as JSON (NaN equal to NaN: the
    learners without a fitness store NaN): what two sweeps must agree on, bit for bit."""
    rows = grid.Store(out).read()
    for r in rows:
        r.pop("wall_s")
    return [json.dumps(r, sort_keys=True) for r in sorted(rows, key=lambda r: r["run_id"])]


@pytest.mark.graph
def test_a_grid_is_the_product_and_each_row_equals_its_own_run(tmp_path, capsys):
    out = tmp_path / "g"
    assert main(["sweep", "grid", "--out", str(out), *SMALL, "--set", "learner=ga,rls",
                 "--workers", "2", "--task-size", "2", "--no-progress"]) == 0
    rows = [json.loads(r) for r in stored(out)]
    assert len(rows) == 2 * 2 * 2 * 3 == len({r["run_id"] for r in rows})
    assert {(r["mu"], r["sigma"]) for r in rows} == {(0.2, 0.4), (0.5, 1.0)}
    assert {r["population"] for r in rows} == {10, 16}
    assert {r["learner"] for r in rows} == {"ga", "rls"}
    assert "24 runs: 24 run now" in capsys.readouterr().out
    # each row is the run `frictionga sim` would make with its parameters, bit for bit
    for r in rows[::5]:
        p = case(**{k: r[k] for k in ("mu", "sigma", "population", "generations", "seed",
                                      "learner")})
        s = runner.run(p).summary()
        assert r["run_id"] == grid.run_id(p.as_dict())
        assert [r["delta_mu"], r["delta_sigma"], r["position_error_max"],
                r["force_error_rms"]] == [s["delta_mu"], s["delta_sigma"],
                                          s["position_error_max"], s["force_error_rms"]]
        assert r["gen_mu"] == [g["mu"] for g in s["generations"]]
        assert r["gen_sigma"] == [g["sigma"] for g in s["generations"]]
    # the store is a Parquet dataset any reader takes
    table = pq.read_table(out / "runs")
    assert table.num_rows == 24 and "delta_sigma" in table.column_names
    # the same command again: nothing to do, nothing added
    assert main(["sweep", "grid", "--out", str(out), *SMALL, "--set", "learner=ga,rls",
                 "--no-progress"]) == 0
    assert "0 run now" in capsys.readouterr().out
    assert [json.loads(r) for r in stored(out)] == rows


def test_tasks_group_what_one_batch_can_take():
    runs = list(grid.Grid(["case1"], [grid.parse_set("population=10,16"), grid.parse_set("mu=0.1,0.2"),
                                   grid.parse_set("learner=ga,rls")], [1, 2]).runs())
    tasks = grid.plan(runs, task_size=3)
    assert sum(len(t) for t in tasks) == len(runs) == 16
    for t in tasks:
        assert len(t) <= 3
        ps = [params.validate(d) for d in t]
        assert len({batch.batch_key(p) for p in ps}) == 1 or not batch.batchable(ps[0])
        assert len({(p.learner, p.population) for p in ps}) == 1


@pytest.mark.graph
def test_a_stopped_run_is_stored_and_the_sweep_goes_on(tmp_path):
    """With max_normal_force 20 N, the run with mu = 0.1 crosses it (measured: at sample 15);
    it is stored as stopped with NaN metrics, and the runs of its batch (mu = 1, 2) are the
    same as each run alone."""
    out = tmp_path / "s"
    assert main(["sweep", "grid", "--out", str(out), "--zip",
                 "mu,sigma=0.1/0.2,1.0/2.0,2.0/4.0", "--set", "max_normal_force=20", "--set", "population=20",
                 "--set", "generations=5", "--no-progress"]) == 0
    rows = {r["mu"]: r for r in grid.Store(out).read()}
    assert rows[0.1]["stopped"] > 0 and "safety limit" in rows[0.1]["stop_reason"]
    assert rows[0.1]["delta_mu"] != rows[0.1]["delta_mu"]  # NaN
    for mu in (1.0, 2.0):
        (alone,) = batch.run_batch([case(mu=mu, sigma=2 * mu, max_normal_force=20.0, seed=1,
                                         population=20, generations=5)])
        assert rows[mu]["stopped"] == 0
        assert (rows[mu]["delta_mu"], rows[mu]["delta_sigma"]) == (alone["delta_mu"],
                                                                   alone["delta_sigma"])


#: the runs of the sweeps that are stopped part-way (two friction pairs x 40 seeds, a task
#: each): enough that five tasks are stored long before the last one
RUNS = 80


def _sweep_cmd(out, *extra):
    return FRICTIONGA + ["sweep", "grid", "--out", str(out), "--zip",
                         "mu,sigma=0.2/0.4,0.5/1.0", "--set", "population=50",
                         "--set", "generations=20", "--seeds", f"1-{RUNS // 2}",
                         "--task-size", "1", "--no-progress", *extra]


@pytest.mark.graph
def test_a_sweep_killed_mid_way_resumes_to_every_run_exactly_once(tmp_path):
    """SIGKILL to the sweep (driver and workers) once some tasks are stored, then the same
    command: the store holds each run once and equals an uninterrupted sweep's."""
    out, ref = tmp_path / "killed", tmp_path / "ref"
    proc = subprocess.Popen(_sweep_cmd(out, "--workers", "2"), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(list((out / "runs").glob("part-*"))) >= 5 or proc.poll() is not None,
                 120, "five tasks stored")
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the sweep ended before it could be killed"
    before = stored(out)
    assert 5 <= len(before) < RUNS
    again = subprocess.run(_sweep_cmd(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{RUNS - len(before)} run now" in again.stdout
    assert f"{len(before)} already in the store" in again.stdout
    full = subprocess.run(_sweep_cmd(ref), capture_output=True, text=True, timeout=300)
    assert full.returncode == 0, full.stderr
    assert stored(out) == stored(ref)
    assert len(stored(out)) == RUNS


@pytest.mark.graph
def test_ctrl_c_stops_a_sweep_with_a_message_and_the_same_command_resumes_it(tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(_sweep_cmd(out, "--workers", "2"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(list((out / "runs").glob("part-*"))) >= 5 or proc.poll() is not None,
                 120, "five tasks stored")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted; every finished task is in" in err and "Traceback" not in err
    n = len(stored(out))
    assert 5 <= n < RUNS
    again = subprocess.run(_sweep_cmd(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and f"{n} already in the store" in again.stdout
    assert len(stored(out)) == RUNS == len({json.loads(r)["run_id"] for r in stored(out)})


def test_a_half_written_part_is_never_read(tmp_path):
    """A kill during a write leaves a .tmp- file (never renamed): the next start removes it
    and counts nothing from it."""
    g = grid.Grid(["case1"], [grid.parse_set("mu=0.1")], [1])
    store = grid.Store(tmp_path / "s")
    store.open(g)
    (store.dir / ".tmp-part-1.parquet").write_bytes(b"PAR1 half a file")
    store.open(g)
    assert not list(store.dir.glob(".tmp-*")) and store.done_ids() == set()


@pytest.mark.parametrize("argv,names", [
    (["--set", "nope=1"], "unknown parameter 'nope'"),
    (["--range", "mu=0.5:0.1:3"], "reversed"),
    (["--range", "mu=0.1:0.5:0"], "empty range"),
    (["--range", "population=10:20:4"], "not whole"),
    (["--set", "mu=20"], "parameter 'mu' = '20'"),
    (["--set", "mu="], "an empty value"),
    (["--seeds", "5-1"], "--seeds 5-1: reversed"),
    (["--set", "mu=0.1", "--zip", "mu,sigma=0.1/0.2"], "'mu' is given twice"),
    (["--set", "population=100000", "--set", "generations=100000"], "more than a run may hold"),
    (["--set", "startup_timeout=3"], "a node's own setting"),
    (["--case", "nocase"], "unknown case 'nocase'"),
    (["--task-size", "0"], "--task-size 0"),
    (["--scheduler", "tcp://127.0.0.1:9"], "cannot reach a Dask scheduler there"),
])
def test_bad_input_is_one_error_naming_it_and_nothing_is_written(tmp_path, capsys, argv, names,
                                                                 monkeypatch):
    import functools
    # a scheduler that is not there is given up on after 1 s here, not the default 10
    monkeypatch.setattr(grid, "connect", functools.partial(grid.connect, timeout=1.0))
    out = tmp_path / "nope"
    assert main(["sweep", "grid", "--out", str(out), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("frictionga: error: ") and names in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.graph
def test_another_grid_in_the_same_folder_is_refused_and_nothing_changes(tmp_path, capsys):
    out = tmp_path / "g"
    assert main(["sweep", "grid", "--out", str(out), "--set", "population=10",
                 "--set", "generations=2", "--no-progress"]) == 0
    before = {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    assert main(["sweep", "grid", "--out", str(out), "--set", "population=12",
                 "--set", "generations=2", "--no-progress"]) == 2
    assert "holds another sweep" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()} == before


# ---------------------------------------------------------------------------------------------
# a real Dask cluster on 127.0.0.1: one scheduler, two workers

@pytest.fixture
def cluster(tmp_path):
    with DaskCluster(2, tmp_path) as c:
        yield c


@pytest.mark.graph
def test_a_sweep_on_a_dask_cluster_equals_the_local_one_even_when_a_worker_dies(
        tmp_path, cluster):
    address = cluster.address
    local, remote, killed = tmp_path / "local", tmp_path / "dask", tmp_path / "killed"
    ok = subprocess.run(_sweep_cmd(local), capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    on = subprocess.run(_sweep_cmd(remote, "--scheduler", address), capture_output=True,
                        text=True, timeout=300)
    assert on.returncode == 0, on.stderr
    assert stored(remote) == stored(local)
    # again, with worker w1 killed once some tasks are stored: w2 finishes the sweep
    proc = subprocess.Popen(_sweep_cmd(killed, "--scheduler", address),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(list((killed / "runs").glob("part-*"))) >= 5
                 or proc.poll() is not None, 120, "five tasks stored")
        assert proc.poll() is None, "the sweep ended before a worker could be killed"
        assert cluster.kill("w1") == -signal.SIGKILL
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert proc.returncode == 0, err
    assert stored(killed) == stored(local) and len(stored(killed)) == RUNS


@pytest.mark.graph
def test_the_plants_study_aggregates_each_plant_against_its_static_fit(tmp_path):
    """frictionga sweep plants' grid and tables on a few short runs (0.4 s each): the native
    plant's fit is its truth, LuGre's and MuJoCo's are fitted, and the markdown has a row per
    plant x learner."""
    from frictionga_ros.analysis import study
    g = study.plants_grid([1])
    g.dims[1] = grid.Dim(("learner",), [("rls",)])
    g.dims[2] = grid.Dim(g.dims[2].names, g.dims[2].values[4:5])  # mu = 0.5
    g.fixed = {"population": 20, "generations": 10}
    grid.run_grid(g, tmp_path / "p", progress=False)
    rows = grid.Store(tmp_path / "p").read()
    assert len(rows) == 2 * 3  # cases 1-2 x three plants
    agg = study.aggregate_plants(rows)
    native = agg["native/coulomb_viscous/rls"]
    assert native["fit_mu_rel"] == pytest.approx(1.0, abs=1e-9) and native["fit_rms"] < 1e-9
    for key in ("mujoco/coulomb_viscous/rls", "native/lugre/rls"):
        assert all(math.isfinite(agg[key][k]) for k in ("fit_mu_rel", "fit_sigma_rel", "dm_fit"))
    md = study.plants_markdown(agg, {"runs": 6, "wall_s": 1.0, "seeds": "1-1", "stopped": 0})
    assert md.count("| rls |") == 3 and "| MuJoCo | rls | 2 (0) |" in md


def test_a_ctrl_c_during_a_part_write_is_held_until_the_part_is_whole(tmp_path):
    """A SIGINT that lands inside pyarrow's writer was once lost (printed as "Exception
    ignored" in a finaliser; the sweep went on to exit 0): it is held until the part is
    written and renamed, then raised."""
    g = grid.Grid(["case1"], [grid.parse_set("mu=0.1")], [1])
    store = grid.Store(tmp_path / "s")
    store.open(g)
    rows = grid.run_task([next(g.runs())])
    # Python's own SIGINT handler for the test, whatever the suite was started with (a
    # background job ignores SIGINT), and the handler found before restored after it
    found = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with grid._sigint_deferred():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)  # the handler runs here, in the main thread
                store.append(rows)
        assert len(store.parts()) == 1 and not list(store.dir.glob(".tmp-*"))
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # as it found it
    finally:
        signal.signal(signal.SIGINT, found)
