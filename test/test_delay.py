"""The loop delay (core/delay.py): the model on hand-made inputs, the Smith predictor, the
delay-aware GA, the batch engine with delay, bad values; through the graph, a delayed
lock-step run equal to the library and a free-running run equal to its replay."""
import json

import numpy as np
import pytest

from frictionga_ros.analysis import batch, replay, runner
from frictionga_ros.core import delay, params
from frictionga_ros.core.controller import Controller, predict
from frictionga_ros.core.model import task_state
from frictionga_ros.core.plant import Plant, integrate_sample, plant_record

from conftest import case, differing, node_logs, run_case

DT = 0.002
STEP = 2_000_000  # ns


def torques(j):
    """A distinct torque for each sample (N m), small enough to keep the arm on the surface."""
    return 1.0 + 0.01 * j, -2.0 - 0.02 * j


def test_a_command_acts_exactly_d_samples_later():
    plant = Plant(case(loop_delay=3 * DT))
    for j in range(10):
        plant.step(*torques(j))
        assert plant.tau == ((0.0, 0.0) if j < 3 else torques(j - 3)), j
    assert [r[2] for r in plant.take_record()] == list(range(3, 10))  # command k acts at k+3
    assert plant.in_flight() == [(7, 3 * STEP), (8, 3 * STEP), (9, 3 * STEP)]


def test_the_mujoco_plant_holds_each_command_from_its_arrival():
    """MuJoCo's step is fixed: a command takes effect at the MuJoCo step nearest its arrival
    (with 4 a sample, a delay of 1.5 samples splits each sample in halves)."""
    from frictionga_ros.core.mujoco_plant import MujocoPlant
    whole = MujocoPlant(case(engine="mujoco", loop_delay=2 * DT))
    half = MujocoPlant(case(engine="mujoco", loop_delay=1.5 * DT, mujoco_substeps=4,
                            mujoco_timeconst=0.02))
    for j in range(8):
        whole.step(*torques(j))
        half.step(*torques(j))
        assert whole.tau == ((0.0, 0.0) if j < 2 else torques(j - 2)), j
        if j >= 2:  # half a sample of command j - 2, then half of j - 1
            mean = tuple(0.5 * (a + b) for a, b in zip(torques(j - 2), torques(j - 1)))
            assert half.tau == pytest.approx(mean, abs=1e-12), j


def test_a_fractional_delay_splits_the_sample_into_two_half_steps():
    p = case(loop_delay=0.5 * DT, substeps=4)
    plant = Plant(p)
    arm = plant_record(p)
    x1, v = plant.x1, plant.v
    a, b = torques(0), torques(1)
    plant.step(*a)  # sample 0: (0, 0) for its first half, command 0 for its second
    x1, v = integrate_sample(x1, v, 0.0, 0.0, DT / 2, 2, arm)[:2]
    x1, v = integrate_sample(x1, v, *a, DT / 2, 2, arm)[:2]
    assert (plant.x1, plant.v) == (x1, v)
    plant.step(*b)  # sample 1: command 0, then command 1 from its arrival at t_1 + dt/2
    x1, v = integrate_sample(x1, v, *a, DT / 2, 2, arm)[:2]
    x1, v = integrate_sample(x1, v, *b, DT / 2, 2, arm)[:2]
    assert (plant.x1, plant.v) == (x1, v)
    assert plant.tau == pytest.approx(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2), abs=1e-12)


def test_zero_delay_through_the_schedule_is_the_papers_loop_bit_for_bit():
    p = case(duration=1.0)
    n = p.samples
    every = runner.Answered(np.ones(n, bool), np.ones(n, bool), np.zeros(n, np.int64))
    a, b = runner.run(p), runner.run(p, answered=every)
    for name in ("x1", "v", "f_n", "f_t", "tau1", "tau2", "u"):
        assert np.array_equal(a.trace[name], b.trace[name], equal_nan=True), name
    assert a.summary()["loop_delay"] == {"commands": n, "p50": 0.0, "p99": 0.0, "max": 0.0,
                                         "mean": 0.0, "held_samples": 0, "dropped": 0}


def test_jitter_is_seeded_and_bounded():
    def delays(seed):
        return delay.LoopDelay(case(loop_delay=0.003, loop_delay_jitter=0.004,
                                    seed=seed)).all(2000)
    d = delays(1)
    assert np.array_equal(d, delays(1)) and not np.array_equal(d, delays(2))
    assert d.min() >= 3_000_000 and d.max() <= 7_000_000 and np.ptp(d) > 3_900_000


def test_an_older_command_arriving_after_a_newer_one_is_dropped():
    delays = np.array([5 * STEP, 0, 0, -1, 0, 0, STEP // 2, 0], dtype=np.int64)
    assert delay.fates(delays, 8, DT).tolist() == [-2, 1, 2, -1, 4, 5, 6, 7]
    m = delay.measures(delays, 8, DT)
    assert (m["commands"], m["dropped"], m["held_samples"], m["max"]) == (7, 1, 2, 0.01)


def test_a_trace_file_gives_each_command_its_delay(tmp_path):
    f = tmp_path / "delays.txt"
    delay.write_trace(f, [0, 1_500_000, -1, 4_000_000])
    assert delay.read_trace(f).tolist() == [0, 1_500_000, -1, 4_000_000]
    plant = Plant(case(loop_delay_trace=str(f), duration=4 * DT))
    for j in range(4):
        plant.step(*torques(j))
    assert [(k, d) for k, d, _ in plant.take_record()] == [(0, 0), (1, 1_500_000)]
    assert plant.in_flight() == [(3, 4_000_000)]


def test_the_predictor_foresees_the_frictionless_arm_under_the_commands_in_flight():
    p = case(friction_model="none", compensation="none", loop_delay=5 * DT,
             predictor="smith")
    plant, ctl = Plant(p), Controller(p)
    for k in range(60):
        m = plant.measure()
        if k == 50:
            x1, _, v, _ = task_state(m.q1, m.q2, m.qd1, m.qd2, ctl.robot)
            pred = ctl.predictor
            seen = predict(x1, v, k, pred.step, pred.delay, pred.ks, pred.flight, ctl.ctrl)
        cmd = ctl.command(k, m.t, m.q1, m.q2, m.qd1, m.qd2, 0.0)
        plant.step(cmd.tau1, cmd.tau2)
        if k == 54:  # the state at t_50 + 5 dt, after the five commands in flight acted
            assert seen == pytest.approx((plant.x1, plant.v), abs=1e-8)
    # with no delay to predict over the predictor is off: the paper's law as it is
    assert Controller(case(predictor="smith")).predictor is None


def test_the_delay_aware_ga_without_delay_is_the_papers_ga_bit_for_bit():
    a = runner.run(case(seed=3)).summary()
    b = runner.run(case(seed=3, learner="ga_delayed")).summary()
    assert differing(a, b, ["generations", "delta_mu", "delta_sigma", "position_error_rms"]) == []


@pytest.mark.parametrize("over", [{"loop_delay": 0.003, "seed": 1},
                                  {"loop_delay": 0.001, "loop_delay_jitter": 0.004, "seed": 2}])
def test_the_batch_engine_with_a_delay_equals_the_object_loop_bit_for_bit(over):
    p = case(**over)
    (fast,) = batch.run_batch([p], stops="record")
    assert differing(fast, runner.run(p).summary()) == []


@pytest.mark.parametrize("values,words", [
    ({"loop_delay": -0.001}, "'loop_delay'"), ({"loop_delay": 1.5}, "'loop_delay'"),
    ({"loop_delay_jitter": float("nan")}, "'loop_delay_jitter'"),
    ({"loop_delay": 0.6, "loop_delay_jitter": 0.6}, "beyond 1 s"),
    ({"assumed_delay": -0.5}, "'assumed_delay'"), ({"predictor": "oracle"}, "'predictor'"),
    ({"learner_torque": "guessed"}, "'learner_torque'"),
    ({"fitness_indexing": "residual"}, "only for learner ga_delayed"),
])
def test_bad_delay_values_are_refused_by_name(values, words):
    with pytest.raises(params.ParameterError, match=words):
        params.validate(values)


def test_free_running_takes_no_simulated_delay():
    with pytest.raises(params.ParameterError, match="'free_running'"):
        params.validate({"free_running": True, "loop_delay": 0.002}, "plant")


@pytest.mark.parametrize("text,words", [("0.001\nsoon\n", "line 2"), ("2.5\n", "beyond 1 s"),
                                        ("0.001\n", "holds 1 delays, fewer than")])
def test_a_bad_trace_file_is_refused_by_name(tmp_path, text, words):
    f = tmp_path / "t.txt"
    f.write_text(text)
    with pytest.raises(params.ParameterError, match="'loop_delay_trace'.*" + words):
        Plant(case(loop_delay_trace=str(f), duration=0.01))
    with pytest.raises(params.ParameterError, match="cannot be read"):
        Plant(case(loop_delay_trace=str(tmp_path / "none.txt")))


@pytest.mark.graph
def test_a_delayed_lock_step_graph_with_jitter_equals_the_library(tmp_path):
    over = {"loop_delay": 0.003, "loop_delay_jitter": 0.003, "duration": 3.0}
    out = tmp_path / "run"
    sets = [a for k, v in over.items() for a in ("-p", f"{k}:={v}")]
    proc = run_case(["recommended", out, "0", "--", *sets])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(params.load_case("recommended", {"seed": 0, **over})).summary()
    assert differing(s, lib) == []
    assert s["loop_delay"]["commands"] == 1500 and s["loop_delay"]["max"] > 0.005


@pytest.mark.graph
def test_a_free_running_graph_replays_in_process_as_recorded(tmp_path):
    out = tmp_path / "run"
    # (a learner starved for compensation_timeout would make the controller run degraded,
    # which no bag records the u of: the replay would then say so instead)
    proc = run_case(["recommended", out, "0", "--", "-p", "free_running:=true", "-p",
                     "assumed_delay:=0.002", "-p", "duration:=2.0", "-p",
                     "compensation_timeout:=30.0"])
    # Free running, what happens is the machine's: a plant process stalled for long enough
    # (0.8 s: 400 samples under one held torque) can drive the arm over a safety limit. The run then records why it stopped, and its bag must replay all
    # the same, as far as it went.
    stopped = proc.returncode != 0
    if stopped:
        assert "safety stop" in proc.stdout + proc.stderr, proc.stdout + proc.stderr + \
            node_logs(out)
    else:
        s = json.loads((out / "summary.json").read_text())
        assert s["loop_delay"]["commands"] > 0
    got = replay.replay(out / "bag")
    assert got["equal"], got
    assert got["degraded"] == 0 and got["loop_delay"]["commands"] > 0
    assert got["complete"] is not stopped and (0 < got["samples"] < 1000 if stopped
                                              else got["samples"] == 1000), got
