"""The lock-step of the learner and the controller: inputs kept by sample until everything
for the current sample is in, and an answer per sample (a sample the plant sends again is
answered again, never computed twice). Free running (``free_running``), they answer the
newest sample instead: every message waiting is taken first (:meth:`LockStepNode.drain`),
then the newest sample for which everything is in is answered, the older ones skipped."""
from __future__ import annotations

from .. import topics
from . import messages as msg
from . import status
from .base import GraphNode


class Inbox:
    """The inputs of a lock-step node, by sample: what arrives for sample next_k and later
    waits here until everything for next_k is in. ``next_k = None`` starts at the latest
    sample for which all inputs are in (a node restarted mid-run)."""

    def __init__(self, names: tuple[str, ...], next_k: int | None = 0, free: bool = False):
        self.items: dict[str, dict[int, object]] = {n: {} for n in names}
        self.next_k = next_k
        self.free = free  # the newest sample is answered (jump); no bound ahead

    def put(self, name: str, k: int, value) -> str | None:
        """Keep ``value`` for sample k; the reason if it is refused."""
        if self.next_k is None or (self.free and k >= self.next_k):
            # not started, or free running: keep the latest DEPTH samples of each input
            box = self.items[name]
            box[k] = value
            while len(box) > msg.DEPTH:
                box.pop(min(box))
            return None
        if k < self.next_k:
            return f"sample {k} is behind the current sample {self.next_k}"
        if k > self.next_k + msg.DEPTH:
            return f"sample {k} is more than {msg.DEPTH} samples ahead of {self.next_k}"
        self.items[name][k] = value
        return None

    def has(self, *names: str) -> bool:
        if self.next_k is None:
            # start at the latest sample for which every input is in: a node restarted
            # mid-run answers the current sample instead of a backlog its queues may drop
            common = set.intersection(*(set(self.items[n]) for n in self.items))
            if not common:
                return False
            self.next_k = max(common)
            for box in self.items.values():
                for k in [k for k in box if k < self.next_k]:
                    del box[k]
        return all(self.next_k in self.items[n] for n in names)

    def jump(self, *names: str) -> None:
        """Free running: go to the newest sample for which every input of ``names`` is in
        (if any is newer than next_k), dropping what is older."""
        common = set.intersection(*(set(self.items[n]) for n in names))
        newest = max(common, default=None)
        if newest is None or (self.next_k is not None and newest <= self.next_k):
            return
        self.next_k = newest
        for box in self.items.values():
            for k in [k for k in box if k < newest]:
                del box[k]

    def take(self, name: str):
        return self.items[name].pop(self.next_k)

    def advance(self) -> None:
        """Done with next_k: drop whatever else is left for it, move on."""
        for box in self.items.values():
            box.pop(self.next_k, None)
        self.next_k += 1


class LockStepNode(GraphNode):
    """A node that answers every sample once all its inputs for it are in (learner,
    controller). Subclasses set ``inbox``, ``answer_pub`` and implement ``advance()``; the
    last answer is kept in ``answer`` so that a sample the plant sends again is answered
    again, never computed twice."""

    inbox: Inbox
    answer = None
    answer_pub = None
    #: free running: the subscriptions whose waiting messages are taken before an answer
    inputs: list = []
    _draining = False

    def current_sample(self) -> int:
        return self.inbox.next_k or 0

    def peer_limit(self) -> float:
        """How long the node waits for its peers' next message: ``startup_timeout`` before its
        first answer (the plant may still be waiting for other nodes), then
        ``command_timeout``."""
        p = self.parameters
        return p.startup_timeout if self.answer is None else p.command_timeout

    def on_peers(self) -> None:
        """Say so to the plant, handle what already came."""
        self.handshake.ready()
        self.advance()

    def on_ahead(self, k: int) -> None:
        """An input of sample k arrived while sample next_k < k is not done; by default the
        node waits for next_k's other inputs (the lock-step)."""

    def advance(self) -> None:
        raise NotImplementedError

    def drain(self) -> bool:
        """Free running: take every message waiting on the inputs (each through its
        subscription's callback); False while already doing so (the caller answers then)."""
        if self._draining:
            return False
        self._draining = True
        try:
            for sub in self.inputs:
                while self.status is None:
                    with sub.handle:
                        got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    sub.callback(got[0])
        finally:
            self._draining = False
        return True

    def on_joint_state(self, m) -> None:
        try:
            k, *state = msg.read_joint_state(m, self.dt)
        except msg.MessageError as exc:
            return status.reject(self, topics.JOINT_STATES, str(exc))
        next_k = self.inbox.next_k
        if next_k is not None and k == next_k - 1 and self.answer is not None:
            self.answer_pub.repeat(self.answer)  # the plant sent k again: answer it again
            return
        if next_k is not None and k > next_k and not self.inbox.free:
            self.on_ahead(k)
        why = self.inbox.put("joint_state", k, tuple(state))
        if why:
            return status.reject(self, topics.JOINT_STATES, why)
        if not self.inbox.free or self.drain():
            self.advance()
