"""The sensor model (core/sensors.py) on hand-made inputs: encoder counts, the differenced
and filtered velocity, the force sensor's bias and drift; off, the paper's measurement;
through the graph (the sensors case, with the instruments and the intervals) the in-process
run."""
import json
import math

import numpy as np
import pytest
from conftest import case, differing, node_logs, run_case

from frictionga_ros.analysis import runner
from frictionga_ros.core.plant import Plant
from frictionga_ros.core.sensors import Sensors


def test_an_encoder_reads_the_nearest_count_and_its_velocity_is_their_difference():
    s = Sensors(case(encoder_counts=1000))  # 2 pi / 1000 = 6.28 mrad a count
    step = 2 * math.pi / 1000
    assert s.count(0.0) == 0.0 and s.count(0.4 * step) == 0.0 and s.count(0.6 * step) == step
    assert s.count(-2.6 * step) == -3 * step
    assert s.joints(0.1 * step, 0.0) == (0.0, 0.0, 0.0, 0.0)  # no count before: velocity 0
    q1, q2, qd1, qd2 = s.joints(1.2 * step, -1.9 * step)
    assert (q1, q2) == (step, -2 * step)
    assert qd1 == pytest.approx(step / 0.002) and qd2 == pytest.approx(-2 * step / 0.002)


def test_the_encoder_velocity_is_low_pass_filtered_at_its_cutoff():
    s = Sensors(case(encoder_counts=1000, encoder_velocity_cutoff=50.0))
    alpha = 1.0 - math.exp(-2 * math.pi * 50.0 * 0.002)
    step = 2 * math.pi / 1000
    s.joints(0.0, 0.0)
    raw = step / 0.002
    v = 0.0
    for k in range(1, 6):  # one count a sample: a constant raw velocity
        v += alpha * (raw - v)
        assert s.joints(k * step, 0.0)[2] == pytest.approx(v)


def test_the_force_sensor_adds_its_bias_and_drift():
    s = Sensors(case(f_n_bias=0.1, f_n_drift=0.002))
    assert s.force(-10.0, 0.0) == pytest.approx(-9.9)
    assert s.force(-10.0, 5.0) == pytest.approx(-9.89)
    assert Sensors(case(f_n_bias=0.1)).active and not Sensors(case()).active


def test_the_plant_measures_through_its_encoders():
    plant = Plant(case(encoder_counts=4096))
    step = 2 * math.pi / 4096
    for _ in range(50):
        m = plant.measure()
        for q in (m.q1, m.q2):
            assert abs(q / step - round(q / step)) < 1e-9
        plant.step(0.5, -0.3)


def test_without_the_sensor_model_the_measurement_is_the_papers_bit_for_bit():
    a = runner.run(case(duration=1.0)).trace
    b = runner.run(case(duration=1.0, encoder_counts=0, f_n_bias=0.0, f_n_drift=0.0)).trace
    assert all(np.array_equal(a[k], b[k], equal_nan=True)
               for k in ("x1", "v", "f_n", "f_n_measured", "tau1"))


@pytest.mark.parametrize("name,value", [("encoder_counts", -1), ("encoder_counts", 2.5),
                                        ("encoder_velocity_cutoff", 300.0),
                                        ("f_n_bias", float("inf")), ("f_n_drift", 11.0)])
def test_bad_sensor_values_are_refused_by_name(name, value):
    from frictionga_ros.core import params
    with pytest.raises(params.ParameterError, match=f"'{name}'"):
        params.validate({name: value})


@pytest.mark.graph
def test_the_sensors_case_through_the_graph_equals_the_in_process_run(tmp_path):
    """Encoders, the force sensor's bias and drift, rls_dob with instruments and its stated
    intervals: summary.json from the bag is the in-process run's, bit for bit."""
    out = tmp_path / "sensors"
    proc = run_case(["sensors", out, "0", "--", "-p", "duration:=3.0"])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(case("sensors", seed=0, duration=3.0)).summary()
    assert differing(s, lib) == []
    assert len(s["generations"]) == 15 and s["params"]["encoder_counts"] == 262144
    assert math.isfinite(s["estimate"]["se_sigma"]) and "sigma_interval" in s["estimate"]
