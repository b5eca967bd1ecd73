"""An output that cannot be written (a folder under a file, a full disk) is one line and exit
status 2 for every command that writes, and what is left is never a finished report."""
import resource
import subprocess
import sys

import pytest

from frictionga_ros.cli import main


@pytest.mark.parametrize("argv", [
    ["sim", "--case", "case1", "--set", "duration=0.1", "--out", "OUT"],
    ["sweep", "table-iv", "--out", "OUT", "--no-progress", "--mu", "0.5"],
    ["compare", "--out", "OUT", "--group", "cases"],
    ["results", "RUNDIR", "--out", "OUT/results.md"],
])
def test_an_output_under_a_file_is_one_line_and_exit_2(tmp_path, capsys, argv):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = blocker / "out"
    argv = [str(out) if a == "OUT" else str(out) + "/results.md" if a == "OUT/results.md"
            else str(tmp_path) if a == "RUNDIR" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("frictionga: error: cannot write"), err
    assert "a_file" in err


@pytest.mark.graph
def test_a_report_on_a_full_disk_is_one_line_and_leaves_no_summary(tmp_path, case1_run):
    """ulimit -f: the figures cannot be written; no summary.json (what marks a report whole)
    is left, so the same command with room afterwards writes the report."""
    out = tmp_path / "report"

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    proc = subprocess.run([sys.executable, "-m", "frictionga_ros.cli", "report",
                           str(case1_run / "bag"), "--out", str(out)], capture_output=True,
                          text=True, timeout=120, preexec_fn=small_files)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "File too large" in err, err
    assert not (out / "summary.json").exists()
    again = subprocess.run([sys.executable, "-m", "frictionga_ros.cli", "report",
                            str(case1_run / "bag"), "--out", str(out)], capture_output=True,
                           text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert (out / "summary.json").is_file()


@pytest.mark.parametrize("sets,words", [
    (["-p", "compensation_cap:=nan"], "parameter 'compensation_cap' = 'nan' is not accepted"),
    (["-p", "loop_delay:=2.0"], "parameter 'loop_delay' = 2.0 is not accepted"),
    (["-p", "qos_overrides./joint_states.publisher.reliability:=best_effort"],
     "the graph's QoS is its topic table's"),
])
def test_run_case_checks_every_p_value_before_any_node_starts(tmp_path, capsys, sets, words):
    """frictionga run (run_case.sh) refuses a bad -p value as a parameter file's: one line,
    exit 2, and no node started (no logs)."""
    from frictionga_ros.launch import launcher
    out = tmp_path / "run"
    assert launcher.main(["case1", str(out), "--", *sets]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not (out / "logs").exists()


@pytest.mark.graph
def test_a_message_no_stream_of_the_graph_can_carry_makes_the_report_warn(tmp_path, case1_run,
                                                                         capsys):
    """A bag with a 1 MiB message added on /joint_command (the recorder writes only messages
    that decode, so it is not the run's): the report still reports, and says the run is not
    comparable, naming the topic."""
    import shutil

    from mcap.reader import make_reader
    from mcap.writer import Writer

    bag = tmp_path / "bag"
    shutil.copytree(case1_run / "bag", bag)
    (src,) = bag.glob("*.mcap")
    copy = tmp_path / "copy.mcap"
    with open(src, "rb") as f, open(copy, "wb") as g:
        reader, writer = make_reader(f), Writer(g)
        writer.start()
        ids, schemas = {}, {}
        for schema, channel, message in reader.iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            if channel.id not in ids:
                ids[channel.id] = writer.register_channel(channel.topic,
                                                          channel.message_encoding,
                                                          schemas[schema.id], channel.metadata)
            writer.add_message(ids[channel.id], message.log_time, message.data,
                               message.publish_time)
            if channel.topic == "/joint_command" and message.log_time == 2_000_000:
                writer.add_message(ids[channel.id], message.log_time, b"\0" * (1 << 20),
                                   message.publish_time)
        writer.finish()
    shutil.move(copy, src)
    assert main(["report", str(bag), "--out", str(tmp_path / "report")]) == 0
    out = capsys.readouterr().out
    assert "NOT COMPARABLE" in out and "undecodable_in_bag" in out, out
