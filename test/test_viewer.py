"""The live view (nodes/viewer.py) as a Foxglove client sees it: ``frictionga run --live``
(scripts/run_case.sh --live) with one client that reads and one that never does, then the
bag played into the view (``frictionga play``), then a port in use.

One live run (case 1, seed 0: 10 s, about 8 MB sent to each client subscribed to everything,
beyond what the kernel's socket buffers hold for a client that never reads) serves the tests
of this module."""
import json
import socket
import subprocess
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from frictionga_ros import topics
from frictionga_ros.analysis import runner
from frictionga_ros.bagfile import custom_data
from frictionga_ros.core import params
from benchmarks.foxglove_client import Client
from frictionga_ros.launch.procs import executable

from conftest import RUN_LIMIT, differing, run_case_env, truth_differs, wait_for

ROOT = Path(__file__).resolve().parent.parent
SHOWN = ("/joint_states", "/learner/best", "/tf", "/tf_static", "/robot_description")
pytestmark = pytest.mark.graph


def start(argv: list[str]) -> tuple[subprocess.Popen, list[str], str]:
    """A launcher command with a live view on a free port: the process, its output lines (read
    on), the view's ws:// address once it printed it (at most 60 s)."""
    env = dict(run_case_env(), FRICTIONGA_RUN_TIMEOUT=str(RUN_LIMIT))
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")),
                     daemon=True).start()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        found = [ln.split("live view at ")[1].split()[0] for ln in lines if "live view at " in ln]
        if found:
            return proc, lines, found[0]
        time.sleep(0.05)
    proc.kill()
    proc.wait(30)
    raise AssertionError("no live view address printed:\n" + "".join(lines))


def stalled_client(url: str) -> Client:
    """A client with a 4 kB socket receive buffer and a one-frame queue that subscribes to
    every channel and does not read: the server's sends to it stall at once."""
    host, port = url.removeprefix("ws://").split(":")
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.settimeout(10)
    sock.connect((host, int(port)))
    c = Client(url, channels_expected=len(topics.TABLE), max_queue=1, sock=sock)
    c.subscribe(*c.channels)
    return c


def collect(client: Client) -> tuple[threading.Thread, list]:
    """The client's messages, read on in a thread until the server closes (at most 300 s)."""
    got: list = []
    t = threading.Thread(target=lambda: got.extend(client.messages(timeout=300)), daemon=True)
    t.start()
    return t, got


LATCHED = ("/robot_description", "/tf_static", "/frictionga/parameters")


def late_joiner(url: str, got: list) -> dict[str, list]:
    """A client that connects once the reading client has 2,000 messages (the run going) and
    subscribes to the latched rows: what it gets within 10 s, by topic."""
    wait_for(lambda: len(got) >= 2000, 120, "2,000 messages to the reading client")
    late: dict[str, list] = {}
    with Client(url, channels_expected=len(topics.TABLE)) as c:
        c.subscribe(*LATCHED)
        for topic, t, data in c.messages(timeout=10):
            late.setdefault(topic, []).append((t, data))
            if len(late) == len(LATCHED) and len(late["/frictionga/parameters"]) >= 4:
                break
    return late


def bag_messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    from rosbags.highlevel import AnyReader
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, bytes(raw)))
    return out


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    out = tmp_path_factory.mktemp("live") / "case1"
    proc, lines, url = start([str(ROOT / "scripts" / "run_case.sh"), "--live", "--live-port", "0",
                              "--live-wait", "60", "case1", str(out), "0"])
    try:
        reader = Client(url, channels_expected=len(topics.TABLE))
        reader.subscribe(*SHOWN)
        thread, got = collect(reader)  # the graph starts once it subscribed (--live-wait)
        stalled = stalled_client(url)
        late = late_joiner(url, got)
        proc.wait(timeout=RUN_LIMIT + 60)
        thread.join(timeout=60)
        stalled_got = list(stalled.messages(timeout=5))  # what reached it before the end
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    return SimpleNamespace(out=out, rc=proc.returncode, output="".join(lines), reader=reader,
                           got=got, stalled=stalled, stalled_got=stalled_got, late=late,
                           bag=bag_messages(out / "bag"))


def test_the_view_has_a_channel_for_every_topic_with_its_ros2msg_schema(live):
    """One channel per row of the topic table (its name, CDR, its type's ros2msg schema as the
    bag's MCAP has it), the server's time capability."""
    from mcap.reader import make_reader
    assert live.rc == 0, live.output
    channels = live.reader.channels
    assert set(channels) == {t.default for t in topics.TABLE}
    (mcap_file,) = (live.out / "bag").glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    bag_schemas = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    for row in topics.TABLE:
        ch = channels[row.default]
        assert (ch["encoding"], ch["schemaEncoding"], ch["schemaName"]) == \
            ("cdr", "ros2msg", row.type), ch
        if row.default in bag_schemas:
            assert ch["schema"] == bag_schemas[row.default].data.decode(), row.name
    assert "time" in live.reader.server_info["capabilities"]


def test_the_view_shows_the_run_as_its_bag_has_it(live):
    """/joint_states, /tf (derived by the viewer as the recorder derives it), /tf_static and
    /robot_description: every message the client received equals the bag's at the same log
    time (the sample's stamp), from sample 0; /learner/best's in the bag's order."""
    assert live.rc == 0, live.output
    got: dict[str, list] = {}
    for topic, t, data in live.got:
        got.setdefault(topic, []).append((t, data))
    print({k: len(v) for k, v in got.items()}, "received of",
          {k: len(live.bag[k]) for k in got})
    for topic in ("/joint_states", "/tf", "/tf_static", "/robot_description"):
        bag = dict(live.bag[topic])
        assert got.get(topic), topic
        assert all(bag.get(t) == data for t, data in got[topic]), topic
    stamps = [t for t, _ in got["/joint_states"]]
    assert stamps[0] == 0 and stamps == sorted(stamps)
    # decoded as a Foxglove client decodes them: by the channel's schema name
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    name = live.reader.channels["/joint_states"]["schemaName"]
    first = store.deserialize_cdr(got["/joint_states"][0][1], name)
    assert list(first.name) == ["joint1", "joint2"] and first.header.stamp.sec == 0
    best = store.deserialize_cdr(got["/learner/best"][-1][1],
                                 live.reader.channels["/learner/best"]["schemaName"])
    assert len(best.data) == 4 and 0 <= best.data[0] <= 50 and 0.0 <= best.data[1] <= 3.0
    # the viewer subscribes best effort (nobody waits for it): a starved viewer loses some,
    # never most (the loss without wait_for_viewer was the run's first 40-80 %)
    assert len(stamps) >= 0.5 * len(live.bag["/joint_states"])
    best = [data for _, data in got["/learner/best"]]
    bag_best = [data for _, data in live.bag["/learner/best"]]
    assert best and best == [d for d in bag_best if d in best]


def test_a_client_that_joins_a_run_going_gets_its_urdf_frames_and_parameters(live):
    """The protocol has no latching: the viewer sends the latched rows (and /tf_static) again
    to a client that subscribes later: the URDF and the frames the bag's, one parameter set
    for each node of the run (the lock-step nodes' the bag's; the recorder's in the bag is
    the one it writes itself)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    assert live.rc == 0, live.output
    for topic in LATCHED:
        assert live.late.get(topic), (topic, sorted(live.late))
    for topic in ("/robot_description", "/tf_static"):
        assert {d for _, d in live.late[topic]} == {d for _, d in live.bag[topic]}, topic
    sets = {json.loads(store.deserialize_cdr(d, "std_msgs/msg/String").data)["node"]: d
            for _, d in live.late["/frictionga/parameters"]}
    assert sorted(sets) == ["/controller", "/learner", "/plant", "/recorder"]
    bag = {d for _, d in live.bag["/frictionga/parameters"]}
    assert all(sets[n] in bag for n in ("/controller", "/learner", "/plant"))


def test_a_client_that_never_reads_changes_nothing_in_the_run(live):
    """With a stalled client subscribed to every channel through the whole run, the run is
    the in-process run bit for bit and its bag is complete; the stalled client lost what its
    backlog could not hold (the view drops for it, the run never waits)."""
    assert live.rc == 0, live.output
    s = json.loads((live.out / "summary.json").read_text())
    lib = runner.run(params.load_case("case1", {"seed": 0}))
    assert differing(s, lib.summary()) == []
    assert truth_differs(live.out / "bag", lib.trace) == []
    assert custom_data(live.out / "bag")["frictionga.complete"] == "true"
    assert len(live.bag["/joint_states"]) == 5001
    viewer_log = (live.out / "logs" / "viewer.log").read_text()
    assert "client 2 connected" in viewer_log, viewer_log
    sent = sum(len(live.bag.get(t.default, [])) for t in topics.TABLE)
    print(f"stalled client: {len(live.stalled_got)} messages of {sent} in the bag")
    assert len(live.stalled_got) < sent


def test_a_bag_played_into_the_view(live):
    """``frictionga play BAG`` at rate 1 from 8 s on: the client receives the bag's last 2 s
    of /joint_states and /tf (the viewer derives /tf from the played joint states), each
    equal to the bag's."""
    proc, lines, url = start([executable("frictionga"), "play", "--live-port", "0",
                              "--live-wait", "60", "--start-offset", "8", str(live.out / "bag")])
    try:
        c = Client(url, channels_expected=len(topics.TABLE))
        c.subscribe("/joint_states", "/tf")
        got = list(c.messages(timeout=120))
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    assert proc.returncode == 0, "".join(lines)
    import re
    (logs,) = re.findall(r"\(logs in (\S+) until it has played\)", "".join(lines))
    assert not Path(logs).exists(), logs  # a play that succeeded leaves no logs behind
    for topic in ("/joint_states", "/tf"):
        bag = {t: d for t, d in live.bag[topic] if t >= 8_000_000_000}
        mine = [(t, d) for tp, t, d in got if tp == topic]
        print(f"{topic}: {len(mine)} of {len(bag)} received")
        assert len(mine) >= 0.5 * len(bag), topic
        assert all(bag.get(t) == d for t, d in mine), topic


def test_a_port_in_use_is_one_clear_error_and_nothing_starts(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        done = subprocess.run([str(ROOT / "scripts" / "run_case.sh"), "--live", "--live-port",
                               str(port), "case1", str(tmp_path / "r")], capture_output=True,
                              text=True, timeout=120, env=run_case_env())
    assert done.returncode == 2, done.stderr
    assert f"parameter 'port' = {port}: cannot serve on 127.0.0.1:{port}" in done.stderr
    assert "in use" in done.stderr and "Traceback" not in done.stderr
    assert sorted(p.name for p in (tmp_path / "r" / "logs").iterdir()) == ["pids", "viewer.log"]
    assert not (tmp_path / "r" / "bag").exists()
