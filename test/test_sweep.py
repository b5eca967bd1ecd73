"""The batch engine and the Table IV sweep: each entry equals a separate `frictionga sim`."""
import json

import numpy as np
import pytest

from frictionga_ros.analysis import batch, runner
from frictionga_ros.core import params
from frictionga_ros.cli import main

from conftest import differing


def test_plant_noise_stream_drawn_at_once_equals_per_sample_draws():
    a = np.random.default_rng([4, 1])
    b = np.random.default_rng([4, 1]).uniform(-1.0, 1.0, (100, 3))
    assert np.array_equal(np.array([a.uniform(-1.0, 1.0, 3) for _ in range(100)]), b)


@pytest.mark.parametrize("name,over", [("case1", {"seed": 1, "mu": 0.3, "sigma": 0.6}),
                                       ("case2", {"seed": 2}), ("case3", {"seed": 3}),
                                       ("case4", {"seed": 4}), ("case5", {"seed": 5}),
                                       ("case1", {"seed": 6, "fitness_indexing": "held",
                                                  "elitism": True})])
def test_batch_engine_equals_the_object_loop_bit_for_bit(name, over):
    p = params.load_case(name, over)
    traces = []
    (fast,) = batch.run_batch([p], traces=traces)
    run = runner.run(p)
    assert differing(fast, run.summary()) == []
    for name in ("t", "x1", "v", "x1d", "f_n", "f_t"):
        assert np.array_equal(traces[0][name], run.trace[name]), name


@pytest.mark.graph
def test_reduced_sweep_structure_and_entries_equal_separate_sim_runs(tmp_path, capsys):
    argv = ["sweep", "table-iv", "--out", str(tmp_path), "--runs", "1", "--mu", "0.2", "--mu",
            "0.7", "--workers", "2"]
    assert main(argv) == 0
    table = json.loads((tmp_path / "table_iv.json").read_text())
    assert [r["mu"] for r in table["rows"]] == [0.2, 0.7]
    assert [r["sigma"] for r in table["rows"]] == [0.4, 1.4]
    md = (tmp_path / "table_iv.md").read_text()
    assert "## Δμ" in md and "## Δσ" in md and "| μ = 0.7, σ = 1.4 |" in md
    for row in table["rows"]:
        (entry,) = row["runs"]
        assert entry["seed"] == 1
        out = tmp_path / f"sim_{row['mu']}"
        assert main(["sim", "--case", "case1", "--seed", "1", "--set", f"mu={row['mu']}",
                     "--set", f"sigma={row['sigma']}", "--out", str(out)]) == 0
        sim = json.loads((out / "summary.json").read_text())
        assert (entry["delta_mu"], entry["delta_sigma"]) == (sim["delta_mu"], sim["delta_sigma"])
        assert entry["summary"]["generations"] == sim["generations"]
    def results():
        rows = json.loads((tmp_path / "table_iv.json").read_text())["rows"]
        for row in rows:
            for entry in row["runs"]:
                entry["summary"].pop("wall_s")
        return rows, (tmp_path / "table_iv.md").read_text()
    first = results()
    assert main(argv) == 0  # the same command gives the same table (all but wall times)
    assert results() == first


def test_sweep_rejects_bad_settings_before_writing(tmp_path):
    out = tmp_path / "nope"
    assert main(["sweep", "table-iv", "--out", str(out), "--set", "population=1"]) == 2
    assert not out.exists()
