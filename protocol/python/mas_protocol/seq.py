"""Receiver side of the bus's sequence numbers (protocol/bus.md "Epochs and sequence numbers"):
the state of one sender, so that a restarted sender (a new epoch) is taken as new, duplicates
are dropped, lost messages are counted as gaps, and a forged far jump cannot freeze the
receiver. protocol/cpp/include/mas_protocol/seq.hpp is the same rule in C++ (without the
late-message window, which only reliable data such as observations needs)."""
from __future__ import annotations

from dataclasses import dataclass

SEQ_MOD = 1 << 32
MAX_JUMP = 1000      # a forward step of more than this within one epoch is suspicious
RESYNC_AFTER = 3     # this many consecutive consistent suspicious messages re-anchor the sender


@dataclass(frozen=True)
class Verdict:
    accept: bool
    reason: str = ""        # when rejected: "duplicate" (at or behind the last) or "seq_jump"
    gap: int = 0            # messages missing just before this accepted one
    restart: bool = False   # a new epoch: the sender restarted (its state was reset)
    resync: bool = False    # accepted after RESYNC_AFTER consistent far-jumped messages
    late: bool = False      # (window) an unseen seq behind the newest: it fills a gap


class SeqTracker:
    """Sequence state of one sender. check(epoch, seq) says whether to accept a message and
    keeps the counters. Not thread-safe (callers hold their own lock).

    Rule, in order: the first message, and the first of a new epoch, is accepted (the latter
    counts a restart). Within an epoch, a step of 1..max_jump is accepted and counts step - 1
    gaps; a step of 0 or backwards is a duplicate; a larger forward step is a seq_jump. Both are
    rejected, but `resync_after` consecutive rejected messages that follow one another by
    1..max_jump re-anchor the sender at the last of them (accepted, counted as a resync, no gap
    counted): a single forged sequence number is dropped without effect, and no run of them
    can stop a real sender for more than resync_after - 1 messages.

    With `window` (reliable data: nothing real may be dropped), a seq up to `window` behind the
    newest that was never seen is accepted late and fills its gap (gaps counts the holes that
    are still open), so a forged step ahead of a running sender costs none of its messages;
    and when the caller passes a digest of the payload, a seq first seen on a message that
    stepped ahead (over a gap) and now seen again with a different payload is accepted too
    (counted in `collisions`: a forged message took that seq). Any other repeat of a seq is a
    duplicate. After restore(), the first message of the same
    epoch is accepted at any forward step (the messages the receiver missed while it was down
    are gaps)."""

    def __init__(self, max_jump: int = MAX_JUMP, resync_after: int = RESYNC_AFTER,
                 window: int = 0):
        if not 1 <= max_jump < SEQ_MOD // 2 or resync_after < 1 or not 0 <= window < SEQ_MOD // 2:
            raise ValueError("SeqTracker: 1 <= max_jump < 2^31, resync_after >= 1, "
                             "0 <= window < 2^31")
        self.max_jump = max_jump
        self.resync_after = resync_after
        self.window = window
        self.epoch: int | None = None
        self.last = 0
        self._holes: set[int] = set()          # (window) seqs skipped by a step over a gap
        self._jumped: dict[int, object] = {}   # (window) seq -> digest of a payload that stepped over one
        self._resumed = False
        self._cand: int | None = None
        self._chain = 0
        self.accepted = self.gaps = self.duplicates = self.jumps = 0
        self.restarts = self.resyncs = self.collisions = 0

    def _step(self, a: int, b: int) -> int:
        return (b - a) % SEQ_MOD

    def _anchor(self, seq: int) -> None:
        self.last = seq
        self._holes.clear()
        self._jumped.clear()
        self._cand, self._chain, self._resumed = None, 0, False

    def _prune(self) -> None:
        """Holes and jumped seqs further back than the window are forgotten (the holes stay
        counted as gaps: those messages are lost). Both hold at most `window` live entries, and
        none while nothing is lost."""
        limit = self.window + self.window // 4 + 1
        if len(self._holes) > limit:
            self._holes = {s for s in self._holes if self._step(s, self.last) <= self.window}
        if len(self._jumped) > limit:
            self._jumped = {s: v for s, v in self._jumped.items()
                            if self._step(s, self.last) <= self.window}

    def check(self, epoch: int, seq: int, digest=None) -> Verdict:
        if self.epoch is None or epoch != self.epoch:
            restart = self.epoch is not None
            self.epoch = epoch
            self._anchor(seq)
            self.accepted += 1
            self.restarts += restart
            return Verdict(True, restart=restart)
        d = self._step(self.last, seq)
        if 1 <= d <= self.max_jump or (self._resumed and 1 <= d < SEQ_MOD // 2):
            if self.window and 1 < d <= self.max_jump:
                self._holes.update((self.last + k) % SEQ_MOD for k in range(1, d))
                if digest is not None:
                    self._jumped[seq] = digest
                self._prune()
            self.last, self._cand, self._chain, self._resumed = seq, None, 0, False
            self.accepted += 1
            self.gaps += d - 1
            return Verdict(True, gap=d - 1)
        behind = SEQ_MOD - d if d else 0
        if self.window and behind <= self.window:
            if seq in self._holes:
                self._holes.discard(seq)
                self.accepted += 1
                self.gaps -= 1
                return Verdict(True, late=True)
            if digest is not None and self._jumped.get(seq, digest) != digest:
                del self._jumped[seq]          # one collision per seq
                self.accepted += 1
                self.collisions += 1
                return Verdict(True, late=True)
        reason = "duplicate" if d == 0 or d > SEQ_MOD - SEQ_MOD // 2 else "seq_jump"
        if self._cand is not None and 1 <= self._step(self._cand, seq) <= self.max_jump:
            self._chain += 1
        else:
            self._chain = 1
        self._cand = seq
        if self._chain >= self.resync_after:
            self._anchor(seq)
            self.accepted += 1
            self.resyncs += 1
            return Verdict(True, resync=True)
        if reason == "duplicate":
            self.duplicates += 1
        else:
            self.jumps += 1
        return Verdict(False, reason)

    def state(self) -> list[int] | None:
        """[epoch, last seq] for a checkpoint, None before the first message."""
        return None if self.epoch is None else [self.epoch, self.last]

    def restore(self, state) -> None:
        """Resume from state(): the next message of that epoch counts its gap from there."""
        if state is not None:
            self.epoch = int(state[0])
            self._anchor(int(state[1]))
            self._resumed = True
