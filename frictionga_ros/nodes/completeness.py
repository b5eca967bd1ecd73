"""When the recorder's bag is complete, and what made the run deviate from the lock-step.

Each lock-step node states, at the end of its run, how many messages it published on each of
its streams and its deviation counts (status.Counts, latched on /frictionga/counts). The bag
is complete when every counted topic holds what a whole run carries (topics.expected_counts),
where a node that ran its whole run states its own count instead (a learner that resynced
published fewer); its deviations are the run's. A mixin of the recorder: the state it reads
is the recorder's.
"""
from __future__ import annotations

import json
import time

from rclpy.serialization import deserialize_message

from .. import cdr, topics
from ..core import params
from . import messages as msg
from .guard import ADVICE
from .status import DEVIATIONS


class Completeness:
    """The recorder's completeness and deviations (a mixin of RecorderNode). Besides rclpy's
    Node and GraphNode's own (base.py), it uses only what is declared here."""

    # the recorder's (RecorderNode.__init__, on_message)
    began: bool  # sample 0 was recorded
    counts: dict[str, int]  # row -> messages recorded
    expected: dict[str, int]  # row -> what a whole run carries (topics.expected_counts)
    lock_step: dict[str, str]  # fully qualified name -> plant, controller or learner
    graph: list[str]  # the lock-step nodes' diagnostics names
    names: dict[str, str]  # row -> its name as resolved
    node_params: dict[str, dict]  # fully qualified node name -> its parameters
    undecodable: int  # messages that did not decode
    # Vetting's
    sources: dict[str, dict]
    dropped: dict[str, int]

    def init_completeness(self) -> None:
        self.stated: dict[str, dict] = {}  # node -> its final counts
        self._expected_now: dict[str, int] | None = None  # expected_now(), until a statement
        self.inconsistent = 0  # end-of-run statements that could not be true

    def counts_of(self, data: bytes) -> bool:
        """A /frictionga/counts message (JSON) of one of the graph's lock-step nodes: kept
        (the node's last); whether it was one (else it is not recorded)."""
        try:
            stated = json.loads(cdr.string_data(data))
            node, published = stated["node"], stated["published"]
            deviations, complete = stated.get("deviations", {}), stated["complete"]
            if node not in self.lock_step or not isinstance(complete, bool) or not all(
                    isinstance(d, dict) and all(isinstance(k, str) and type(n) is int and n >= 0
                                                for k, n in d.items())
                    for d in (published, deviations)):
                raise ValueError(f"not the final counts of a node of the graph: {stated!r}")
        except (ValueError, KeyError, TypeError) as exc:
            self.reject(topics.COUNTS, f"not recorded: {exc}")
            return False
        why = self.impossible(node, stated)
        if why:
            self.inconsistent += 1
            self.reject(topics.COUNTS, f"not taken: the end-of-run statement of {node} cannot "
                                       f"be true of this run ({why})")
            return False
        earlier = self.stated.get(node)
        if earlier is not None and earlier != stated:
            raise self.fatal(4, f"two different end-of-run statements for {node} on "
                                f"{self.names[topics.COUNTS.name]}: {json.dumps(earlier)} and "
                                f"{json.dumps(stated)}; a second node of that name is "
                                f"there, {ADVICE}; the bag is not complete")
        self.stated[node] = stated
        self._expected_now = None
        if self.began and self.completed_at is None and self.complete():
            self.completed_at = time.monotonic()
        return True

    def impossible(self, node: str, stated: dict) -> str:
        """Why ``node``'s statement cannot be true of this run ("" if it can): its counts
        against the run's length, which the nodes' vetted parameter sets give
        (topics.expected_counts). A node states only its own streams, never more messages
        than a whole run carries; the plant, which publishes every sample, all of its
        per-sample streams whole (its command arrivals excepted: some may never arrive); a
        lock-step controller or learner that ran its whole run but published fewer says why
        in its deviations (a free-running one skips samples by design)."""
        role = self.lock_step[node]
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
            return (f"a whole run of the plant publishes {', '.join(f'{own[r]} on {r}' for r in short)}"
                    f"; it states {', '.join(str(stated['published'].get(r, 0)) for r in short)}")
        if short and not self.parameters.free_running and \
                not any(stated.get("deviations", {}).values()):
            return (f"fewer messages than a whole run on {', '.join(short)} and no deviation "
                    f"that says why")
        return ""

    def diagnostics_of(self, data: bytes) -> None:
        """A /diagnostics message: the plant's sample (the recorder's lag is measured
        against it)."""
        try:
            for st in deserialize_message(data, msg.DiagnosticArray).status:
                if st.name == self.graph[0]:  # the plant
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
        dropped = {self.names[k]: n for k, n in self.dropped.items() if n}
        for name, src in self.sources.items():  # a publisher gone before it was identified
            if src["total"] > len(src["gids"]):
                dropped.setdefault(self.names[name], 0)
        if dropped:
            out["not_recorded"] = dropped  # topic -> messages that were not the graph's
        if self.undecodable:
            out.setdefault("recorder", {})["undecodable_messages"] = self.undecodable
        if self.inconsistent:  # statements no node of this run could make: someone else's
            out.setdefault("recorder", {})["impossible_statements"] = self.inconsistent
        missing = set(self.lock_step) - set(self.stated)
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
            own = {row for row in out if topics.BY_NAME[row].publisher == self.lock_step[node]}
            if stated["complete"]:
                out.update({row: n for row, n in stated["published"].items() if row in own})
        self._expected_now = out  # until the next statement
        return out

    def complete(self) -> bool:
        return all(self.counts[t] >= n for t, n in self.expected_now().items())

    def missing(self) -> str:
        return ", ".join(f"{t} {self.counts[t]}/{n}" for t, n in self.expected_now().items()
                         if self.counts[t] < n)

    def run_parameters(self) -> dict:
        """The run's parameters: each row as the node that takes it declared it (the plant's
        mu is the truth, not the recorder's), the recorder's own where no node sent it."""
        return params.run_from_nodes(self.node_params, self.parameters.as_dict(),
                                     self.get_namespace())

    def closing_record(self) -> dict[str, str]:
        """The bag's custom data at its close: the run's parameters and the nodes they came
        from, whether it is complete, why it stopped (a failure or a signal), its deviations,
        who sent what was not recorded."""
        try:
            run = self.run_parameters()
        except params.ParameterError as exc:  # a node sent values the table refuses
            self.get_logger().error(f"the nodes' parameters do not make a run: {exc}")
            run = params.validate(self.parameters.as_dict()).as_dict()
        record = {"frictionga.params": json.dumps(run),
                  "frictionga.parameters_from": ",".join(sorted(self.node_params)),
                  "frictionga.complete": str(self.complete() and not self.status).lower()}
        if self.status != 0 and self.reason:  # a failure, or a signal (status None)
            record["frictionga.stopped"] = self.reason
        record["frictionga.deviations"] = json.dumps(self.deviations(), sort_keys=True)
        foreign = {self.names[k]: sorted(v["foreign"]) for k, v in self.sources.items()
                   if v["foreign"]}
        if foreign:
            record["frictionga.foreign_publishers"] = json.dumps(foreign, sort_keys=True)
        return record
