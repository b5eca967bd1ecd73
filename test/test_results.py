"""docs/results.md is generated from run outputs by `frictionga results`."""
import json

from frictionga_ros.cli import main


def test_results_page_from_a_run_and_a_sweep(tmp_path, case1_run):
    rundir = tmp_path / "runs"
    rundir.mkdir()
    (rundir / "case1").symlink_to(case1_run)
    assert main(["sweep", "table-iv", "--out", str(rundir / "table_iv" / "paper_noelite"),
                 "--runs", "1", "--mu", "0.5", "--workers", "1"]) == 0
    out = tmp_path / "docs" / "results.md"
    assert main(["results", str(rundir), "--out", str(out)]) == 0
    text = out.read_text()
    s = json.loads((case1_run / "summary.json").read_text())
    assert "## The five cases" in text and "## Table IV" in text
    assert f"| case1 | {s['generations'][-1]['mu']:.4f} /" in text
    assert "| ours: indexing paper, elitism off | " in text
    for fig in ("case1_tracking.png", "case1_learning.png", "fitness_landscape.png",
                "fitness_vs_error.png"):
        assert (tmp_path / "docs" / "figures" / fig).is_file()
        assert f"figures/{fig}" in text
    assert (tmp_path / "docs" / "table_iv.md").is_file()
