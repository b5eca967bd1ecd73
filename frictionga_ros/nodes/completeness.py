"""When the recorder's bag is complete, and what made the run deviate from the lock-step:
the messages a whole run holds (topics.expected_counts), less what a learner that resynced
never published, against the counts recorded; the nodes' final states and deviation counts
from their last diagnostics. A mixin of the recorder: the state it reads is the recorder's."""
from __future__ import annotations

import time

from rclpy.serialization import deserialize_message

from .. import topics
from . import messages as msg


class Completeness:
    """The recorder's completeness and deviations (a mixin of RecorderNode)."""

    def diagnostics_of(self, data: bytes) -> None:
        """A /diagnostics message: each graph node's latest values by key (its ``state``,
        its counts), the plant's sample (the recorder's lag is measured against it)."""
        try:
            for st in deserialize_message(data, msg.DiagnosticArray).status:
                if st.name not in self.graph:
                    continue
                values = {kv.key: kv.value for kv in st.values}
                if values.get("state") == "finished":
                    self.finished.add(st.name)
                self.node_status[st.name] = values
                self._expected_now = None
                if self.began and self.completed_at is None and \
                        self.complete():  # a learner's last count may complete the bag
                    self.completed_at = time.monotonic()
                if st.name == self.graph[0]:  # the plant
                    self.plant_sample = int(values["sample"])
        except Exception:  # noqa: BLE001 - someone else's diagnostics
            pass

    #: what, in a node's diagnostics, makes a run deviate from the lock-step (and so not
    #: comparable with an undisturbed run): samples commanded with the fallback u, samples a
    #: learner never answered (it resumed after the loop went on without it), a publisher
    #: that replaced a lost one. Pauses and rejected messages alone do not change the numbers
    #: (the lock-step waits; a repeated sample is answered again).
    DEVIATIONS = ("degraded_samples", "skipped_samples", "replaced_publishers")

    def deviations(self) -> dict:
        """{node: {key: count}} of what made the run deviate, from the nodes' last
        diagnostics; also the nodes whose final diagnostics never came."""
        out = {}
        for name, values in self.node_status.items():
            dev = {k: int(values[k]) for k in self.DEVIATIONS
                   if k in values and values[k].lstrip("-").isdigit() and int(values[k])}
            if dev:
                out[name.split(": ", 1)[-1]] = dev
        dropped = {self.names[k]: n for k, n in self.dropped.items() if n}
        for name, src in self.sources.items():  # a publisher gone before it was identified
            if src["total"] > len(src["gids"]):
                dropped.setdefault(self.names[name], 0)
        if dropped:
            out["not_recorded"] = dropped  # topic -> messages that were not the graph's
        if self.undecodable:
            out.setdefault("recorder", {})["undecodable_messages"] = self.undecodable
        if self.complete() and set(self.graph) - self.finished:
            missing = sorted(n.split(": ", 1)[-1] for n in set(self.graph) - self.finished)
            out["unconfirmed"] = {"final_diagnostics_missing": len(missing)}
        return out

    def expected_now(self) -> dict[str, int]:
        """The messages a complete bag holds: those of a whole run, less what a learner that
        resynced never published (learner.py: its diagnostics count its ``resyncs``, the
        samples the loop went on without it, ``skipped_samples``, and the windows it closed,
        ``windows``). A resync changes the windows even when it skipped no sample (it resumed
        at the sample it was on, the candidate in flight not judged: a fresh-clone CI run
        waited for a 30th window that a learner with 0 skipped samples never closed)."""
        if self._expected_now is not None:
            return self._expected_now
        out = dict(self.expected)
        for name, values in self.node_status.items():
            skipped, windows, resyncs = (_count(values.get(k)) for k in (
                "skipped_samples", "windows", "resyncs"))
            if not (skipped or resyncs):
                continue
            node = name.rsplit("/", 1)[-1]
            for row in topics.COUNTED:
                if row.publisher == node and row.name in out:
                    out[row.name] = (windows if row.count == "windows" else
                                     max(0, out[row.name] - skipped))
        self._expected_now = out  # until the next diagnostics
        return out

    def complete(self) -> bool:
        return all(self.counts[t] >= n for t, n in self.expected_now().items())

    def missing(self) -> str:
        return ", ".join(f"{t} {self.counts[t]}/{n}" for t, n in self.expected_now().items()
                         if self.counts[t] < n)


def _count(value) -> int:
    """A diagnostics value that is a whole count, else 0."""
    return int(value) if isinstance(value, str) and value.isdigit() else 0
