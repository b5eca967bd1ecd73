"""When the recorder's bag is complete, and what made the run deviate from the lock-step.

Each lock-step node states, at the end of its run, how many messages it published on each of
its streams and its deviation counts (status.Counts, latched on /frictionga/counts). The bag
is complete when every counted topic holds what a whole run carries (topics.expected_counts),
where a node that ran its whole run states its own count instead (a learner that resynced
published fewer); its deviations are the run's. An object of the recorder
(``recorder.completeness``).
"""
from __future__ import annotations

import json
import time

from rclpy.serialization import deserialize_message

from .. import cdr, topics
from ..core import params
from ..liveness import NodeExit
from . import messages as msg
from . import status
from .guard import ADVICE
from .status import DEVIATIONS, diagnostics_name


class Completeness:
    """The recorder's counts, completeness and deviations: an object of the recorder
    (``recorder.completeness``), with its own state (what was recorded of each row, the
    nodes' statements, the run's progress) and, of the recorder, only NODE_USES; the
    vetting object (``vetting``: what was not the graph's, the nodes' parameter sets) is
    given to it."""

    #: what it uses of the recorder: the lock-step nodes (fully qualified name -> role), the
    #: rows' resolved names, its parameters, its logger, namespace, status and reason (and,
    #: through status.reject, its count of rejected messages)
    NODE_USES = ("lock_step", "names", "parameters", "get_logger", "get_namespace", "status",
                 "reason")

    def __init__(self, node, vetting) -> None:
        self.node, self.vetting = node, vetting
        self.expected = topics.expected_counts(node.parameters)  # what a whole run carries
        self.counts = {t.name: 0 for t in topics.RECORDED + topics.WRITTEN}  # recorded
        self.stated: dict[str, dict] = {}  # node -> its final counts
        self._expected_now: dict[str, int] | None = None  # expected_now(), until a statement
        self._short: set[str] = set()  # the rows of expected_now() that are not whole yet
        self.inconsistent = 0  # end-of-run statements that could not be true
        self.undecodable = 0  # messages that did not decode (not recorded)
        self.began = False  # sample 0 was recorded
        self.completed_at: float | None = None  # monotonic time the bag became complete
        self.plant_sample: int | None = None  # the plant's sample in its latest diagnostics
        self.plant_status = next(diagnostics_name(fqn) for fqn, role in node.lock_step.items()
                                 if role == "plant")  # its name in /diagnostics

    def count(self, row: topics.Topic) -> None:
        """One more message of ``row`` written to the bag."""
        n = self.counts[row.name] = self.counts[row.name] + 1
        if row.per_sample:
            self.began = True
            if row.name in self._short and n >= self.expected_now()[row.name]:
                self._short.discard(row.name)
            self._check_complete()

    def _check_complete(self) -> None:
        if self.began and self.completed_at is None and self.complete():
            self.completed_at = time.monotonic()  # now the nodes' last words (the recorder)

    def counts_of(self, data: bytes) -> bool:
        """A /frictionga/counts message (JSON) of one of the graph's lock-step nodes: kept
        (the node's last); whether it was one (else it is not recorded)."""
        try:
            stated = json.loads(cdr.string_data(data))
            node, published = stated["node"], stated["published"]
            deviations, complete = stated.get("deviations", {}), stated["complete"]
            if node not in self.node.lock_step or not isinstance(complete, bool) or not all(
                    isinstance(d, dict) and all(isinstance(k, str) and type(n) is int and n >= 0
                                                for k, n in d.items())
                    for d in (published, deviations)):
                raise ValueError(f"not the final counts of a node of the graph: {stated!r}")
        except (ValueError, KeyError, TypeError) as exc:
            status.reject(self.node, topics.COUNTS, f"not recorded: {exc}")
            return False
        why = self.impossible(node, stated)
        if why:
            self.inconsistent += 1
            status.reject(self.node, topics.COUNTS, f"not taken: the end-of-run statement of "
                                                    f"{node} cannot be true of this run ({why})")
            return False
        earlier = self.stated.get(node)
        if earlier is not None and earlier != stated:
            raise NodeExit.logged_by(
                self.node.get_logger(), 4, f"two different end-of-run statements for {node} on "
                f"{self.node.names[topics.COUNTS.name]}: {json.dumps(earlier)} and "
                f"{json.dumps(stated)}; a second node of that name is there, {ADVICE}; the bag "
                f"is not complete")
        self.stated[node] = stated
        self._expected_now = None
        self._check_complete()
        return True

    def impossible(self, node: str, stated: dict) -> str:
        """Why ``node``'s statement cannot be true of this run ("" if it can): its counts
        against the run's length, which the nodes' vetted parameter sets give
        (topics.expected_counts). A node states only its own streams, never more messages
        than a whole run carries; the plant, which publishes every sample, all of its
        per-sample streams whole (its command arrivals excepted: some may never arrive); a
        lock-step controller or learner that ran its whole run but published fewer says why
        in its deviations (a free-running one skips samples by design)."""
        role = self.node.lock_step[node]
        own = {row: n for row, n in self.expected.items()
               if topics.BY_NAME[row].publisher == role}
        for row, n in stated["published"].items():
            if row not in own:
                return f"it counts {row}, which the {role} does not publish"
            if n > own[row]:
                return f"{n} messages on {row}, more than the run's {own[row]}"
        if not stated["complete"]:
            return ""
        short = sorted(row for row, n in own.items() if stated["published"].get(row, 0) < n
                       and topics.BY_NAME[row].count not in ("windows", "S delayed"))
        if short and role == "plant":
            whole = ', '.join(f'{own[r]} on {r}' for r in short)
            return (f"a whole run of the plant publishes {whole}"
                    f"; it states {', '.join(str(stated['published'].get(r, 0)) for r in short)}")
        if short and not self.node.parameters.free_running and \
                not any(stated.get("deviations", {}).values()):
            return (f"fewer messages than a whole run on {', '.join(short)} and no deviation "
                    f"that says why")
        return ""

    def diagnostics_of(self, data: bytes) -> None:
        """A /diagnostics message: the plant's sample (the recorder's lag is measured
        against it)."""
        try:
            for st in deserialize_message(data, msg.DiagnosticArray).status:
                if st.name == self.plant_status:
                    self.plant_sample = int({kv.key: kv.value for kv in st.values}["sample"])
        except Exception:  # noqa: BLE001 - someone else's diagnostics
            pass

    def deviations(self) -> dict:
        """{node: {key: count}} of what made the run deviate, from the nodes' final counts;
        also the nodes whose final counts never came."""
        out = {}
        for name, stated in self.stated.items():
            dev = {k: n for k, n in stated.get("deviations", {}).items()
                   if k in DEVIATIONS and n}
            if dev:
                out[name] = dev
        dropped = {self.node.names[k]: n for k, n in self.vetting.dropped.items() if n}
        for name, src in self.vetting.sources.items():  # a publisher gone before it was identified
            if src["total"] > len(src["gids"]):
                dropped.setdefault(self.node.names[name], 0)
        if dropped:
            out["not_recorded"] = dropped  # topic -> messages that were not the graph's
        if self.undecodable:
            out.setdefault("recorder", {})["undecodable_messages"] = self.undecodable
        if self.inconsistent:  # statements no node of this run could make: someone else's
            out.setdefault("recorder", {})["impossible_statements"] = self.inconsistent
        missing = set(self.node.lock_step) - set(self.stated)
        if self.complete() and missing:
            out["unconfirmed"] = {"final_counts_missing": len(missing)}
        return out

    def expected_now(self) -> dict[str, int]:
        """The messages a complete bag holds: those of a whole run, and for each stream of a
        node that stated it ran its whole run, the count it states it published."""
        if self._expected_now is not None:
            return self._expected_now
        out = dict(self.expected)
        for node, stated in self.stated.items():
            own = {row for row in out if topics.BY_NAME[row].publisher == self.node.lock_step[node]}
            if stated["complete"]:
                out.update({row: n for row, n in stated["published"].items() if row in own})
        self._expected_now = out  # until the next statement
        self._short = {t for t, n in out.items() if self.counts[t] < n}
        return out

    def complete(self) -> bool:
        self.expected_now()
        return not self._short

    def missing(self) -> str:
        return ", ".join(f"{t} {self.counts[t]}/{n}" for t, n in self.expected_now().items()
                         if self.counts[t] < n)

    def run_parameters(self) -> dict:
        """The run's parameters: each row as the node that takes it declared it (the plant's
        mu is the truth, not the recorder's), the recorder's own where no node sent it."""
        return params.run_from_nodes(self.vetting.node_params, self.node.parameters.as_dict(),
                                     self.node.get_namespace())

    def closing_record(self) -> dict[str, str]:
        """The bag's custom data at its close: the run's parameters and the nodes they came
        from, whether it is complete, why it stopped (a failure or a signal), its deviations,
        who sent what was not recorded."""
        try:
            run = self.run_parameters()
        except params.ParameterError as exc:  # a node sent values the table refuses
            self.node.get_logger().error(f"the nodes' parameters do not make a run: {exc}")
            run = params.validate(self.node.parameters.as_dict()).as_dict()
        record = {"frictionga.params": json.dumps(run),
                  "frictionga.parameters_from": ",".join(sorted(self.vetting.node_params)),
                  "frictionga.complete": str(self.complete() and not self.node.status).lower()}
        if self.node.status != 0 and self.node.reason:  # a failure, or a signal (status None)
            record["frictionga.stopped"] = self.node.reason
        record["frictionga.deviations"] = json.dumps(self.deviations(), sort_keys=True)
        foreign = {self.node.names[k]: sorted(v["foreign"]) for k, v in self.vetting.sources.items()
                   if v["foreign"]}
        if foreign:
            record["frictionga.foreign_publishers"] = json.dumps(foreign, sort_keys=True)
        return record
