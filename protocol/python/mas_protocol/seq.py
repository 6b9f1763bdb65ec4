"""Receiver side of the bus's sequence numbers (protocol/bus.md "Epochs and sequence numbers"):
the state of one sender, so that a restarted sender (a new epoch) is taken as new, duplicates
are dropped, lost messages are counted as gaps, and neither a forged far jump nor a forged epoch
can freeze the receiver. protocol/cpp/include/mas_protocol/seq.hpp is the same rule in C++
(without the late-message window, which only reliable data such as observations needs)."""
from __future__ import annotations

from dataclasses import dataclass

SEQ_MOD = 1 << 32
MAX_JUMP = 1000      # a forward step of more than this within one epoch is suspicious
RESYNC_AFTER = 3     # this many consecutive consistent suspicious messages re-anchor the sender
TAKEOVER_S = 1.0     # another epoch takes over after the current one was silent this long
RECENT = 8           # (window) payload digests kept of the newest accepted seqs


@dataclass(frozen=True)
class Verdict:
    accept: bool
    # when rejected: "duplicate" (at or behind the last), "seq_jump", "epoch_conflict" (another
    # epoch while the current one is live) or "stale_epoch" (the other epoch of the last takeover)
    reason: str = ""
    gap: int = 0            # messages missing just before this accepted one
    restart: bool = False   # a new epoch took over: the sender restarted (its state was reset)
    resync: bool = False    # accepted after RESYNC_AFTER consistent far-jumped messages
    late: bool = False      # (window) an unseen seq behind the newest: it fills a gap
    reverted: bool = False  # (window) it undid a forward jump the sender's run contradicts
    reclaim: bool = False   # the epoch a takeover had replaced came back: the takeover is undone


_EPOCH_FIELDS = ("last", "_holes", "_jumped", "_recent", "_resumed", "_cand", "_chain", "_chain_first", "_jump")


class SeqTracker:
    """Sequence state of one sender. check(epoch, seq) says whether to accept a message and
    keeps the counters. Not thread-safe (callers hold their own lock).

    Rule, in order: the first message is accepted. A message of another epoch takes over (a
    restart: the sequence state is reset) unless the current epoch is live, i.e. had a message
    accepted less than `takeover_s` ago on the caller's clock (`now`, passed on every call):
    then it is rejected as "epoch_conflict", or "stale_epoch" for the other epoch of the last
    takeover. Without `now` another epoch takes over at once. The epoch a takeover replaced
    comes back with its sequence state (a reclaim) while the new one has had fewer than
    `resync_after` messages accepted, so a forged epoch sent while the real sender was quiet
    costs it nothing. Within an epoch, a step of 1..max_jump is accepted and counts step - 1
    gaps; a step of 0 or backwards is a duplicate; a larger forward step is a seq_jump. Both are
    rejected, but `resync_after` consecutive rejected messages that follow one another by
    1..max_jump re-anchor the sender at the last of them (accepted, counted as a resync, no gap
    counted): a single forged sequence number is dropped without effect, and no run of them
    can stop a real sender for more than resync_after - 1 messages.

    With `window` (reliable data: nothing real may be dropped), a seq up to `window` behind the
    newest that was never seen is accepted late and fills its gap (gaps counts the holes that
    are still open), so a forged step ahead of a running sender costs none of its messages; and
    when `resync_after` such late messages continue one another from where the sender was
    before a forward jump, the jump is taken as forged and undone (counted in `reverts`): the
    sender is re-anchored at the newest of them and the holes ahead of it are no gaps (nor are
    they when another epoch takes over before anything confirmed the jump). When the
    caller passes a digest of the payload, a seq that stepped ahead over a gap, or one of the
    `RECENT` newest, seen again with a different payload is accepted once too (counted in
    `collisions`: a forged message took that seq first). Any other repeat is a duplicate.
    state() keeps all of this for a checkpoint (digests must then be JSON numbers or strings);
    after restore(), a message of the same epoch up to max_jump ahead is accepted as usual (the
    messages the receiver missed while it was down are gaps); one further ahead is a seq_jump
    like any other: a forged far jump sent while the receiver was down would otherwise be taken
    first and make the real sender's next messages duplicates (the soak lost two that way). A
    sender that really moved further on is re-anchored after resync_after of its messages, and
    with `window` the run's earlier ones are holes then, so its resends fill them."""

    def __init__(self, max_jump: int = MAX_JUMP, resync_after: int = RESYNC_AFTER,
                 window: int = 0, takeover_s: float = TAKEOVER_S, from_zero: bool = False):
        if not 1 <= max_jump < SEQ_MOD // 2 or resync_after < 1 or not 0 <= window < SEQ_MOD // 2 \
                or not takeover_s >= 0:
            raise ValueError("SeqTracker: 1 <= max_jump < 2^31, resync_after >= 1, "
                             "0 <= window < 2^31, takeover_s >= 0")
        self.max_jump = max_jump
        self.resync_after = resync_after
        self.window = window
        self.takeover_s = takeover_s
        # (window) the sender's seqs start at 0 under each epoch: those before the first one
        # seen of an epoch are holes (gaps) too, that late ones fill (protocol/bus.md "ack/obs")
        self.from_zero = from_zero
        self.epoch: int | None = None
        self.last = 0
        self._holes: set[int] = set()          # (window) seqs skipped by a step over a gap
        self._jumped: dict[int, object] = {}   # (window) seq -> digest of a payload that stepped over one
        self._recent: dict[int, object] = {}   # (window) the RECENT newest accepted seq -> digest
        self._jump: list[int] | None = None    # (window) [seq before the jump, run's newest, run length]
        self._resumed = False
        self._cand: int | None = None
        self._chain = 0
        self._chain_first: int | None = None   # the first seq of the rejected run (resync)
        self._live_at: float | None = None     # caller's time of the epoch's last accepted message
        self._established = 0                  # messages accepted in the epoch since it took over
        self._prev: dict | None = None         # the epoch the last takeover replaced, its state
        self.accepted = self.gaps = self.duplicates = self.jumps = 0
        self.restarts = self.resyncs = self.collisions = self.reverts = 0
        self.conflicts = self.stale = self.reclaims = 0

    def _step(self, a: int, b: int) -> int:
        return (b - a) % SEQ_MOD

    def _anchor(self, seq: int) -> None:
        self.last = seq
        self._holes, self._jumped, self._recent = set(), {}, {}
        self._jump, self._cand, self._chain, self._resumed = None, None, 0, False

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

    def _remember(self, seq: int, digest) -> None:
        if self.window and digest is not None:
            self._recent[seq] = digest
            if len(self._recent) > RECENT:
                del self._recent[next(iter(self._recent))]

    # --- epochs ---------------------------------------------------------------------------
    def check(self, epoch: int, seq: int, digest=None, now: float | None = None) -> Verdict:
        """now: the receiver's clock (mission s), the same clock on every call; None turns the
        liveness rule off (another epoch takes over at once)."""
        if self.epoch is None:
            return self._take_over(epoch, seq, digest, now, restart=False)
        if epoch != self.epoch:
            back = self._prev is not None and self._prev["epoch"] == epoch
            if back and self._established < self.resync_after:
                # The takeover was not confirmed by the new epoch: the old one resumes where it was.
                cur = self._save()
                self.gaps -= len(self._holes)    # the replaced epoch's holes were never sent
                self._load(self._prev)
                self._prev = cur
                self.gaps += len(self._unconfirmed_holes())
                self.reclaims += 1
                self._established = self.resync_after
                v = self._in_epoch(seq, digest, now)
                return Verdict(v.accept, v.reason, v.gap, False, v.resync, v.late, v.reverted, True)
            if now is not None and self._live_at is not None and now - self._live_at < self.takeover_s:
                if back:
                    self.stale += 1
                else:
                    self.conflicts += 1
                return Verdict(False, "stale_epoch" if back else "epoch_conflict")
            self._prev = self._save()
            # Holes of a forward jump nothing confirmed were never sent (a forged jump the
            # sender restarted before undoing): not gaps of the epoch that ends here.
            self.gaps -= len(self._unconfirmed_holes())
            return self._take_over(epoch, seq, digest, now, restart=True)
        return self._in_epoch(seq, digest, now)

    def _take_over(self, epoch: int, seq: int, digest, now, restart: bool) -> Verdict:
        self.epoch = epoch
        self._anchor(seq)
        self._remember(seq, digest)
        self._live_at, self._established = now, 1
        self.accepted += 1
        self.restarts += restart
        missed = seq if self.window and self.from_zero and seq <= self.window else 0
        self._holes.update(range(missed))
        self.gaps += missed
        return Verdict(True, gap=missed, restart=restart)

    def _save(self) -> dict:
        return {"epoch": self.epoch, **{k: getattr(self, k) for k in _EPOCH_FIELDS}}

    def _load(self, st: dict) -> None:
        self.epoch = st["epoch"]
        for k in _EPOCH_FIELDS:
            setattr(self, k, st[k])

    # --- within an epoch -------------------------------------------------------------------
    def _in_epoch(self, seq: int, digest, now) -> Verdict:
        v = self._seq(seq, digest)
        if v.accept:
            if now is not None:
                self._live_at = now
            self._established += 1
        return v

    def _seq(self, seq: int, digest) -> Verdict:
        d = self._step(self.last, seq)
        if 1 <= d <= self.max_jump:
            if self.window:
                if 1 < d <= self.max_jump:
                    self._holes.update((self.last + k) % SEQ_MOD for k in range(1, d))
                    if digest is not None:
                        self._jumped[seq] = digest
                    if self._jump is None:
                        self._jump = [self.last, self.last, 0]
                    self._prune()
                elif d == 1:
                    self._jump = None     # the sender continues from the jump: it was real
            self.last, self._cand, self._chain, self._resumed = seq, None, 0, False
            self._remember(seq, digest)
            self.accepted += 1
            self.gaps += d - 1
            return Verdict(True, gap=d - 1)
        behind = SEQ_MOD - d if d else 0
        if self.window and behind <= self.window:
            if seq in self._holes:
                self._holes.discard(seq)
                self.accepted += 1
                self.gaps -= 1
                self._remember(seq, digest)
                return Verdict(True, late=True, reverted=self._contradicts_jump(seq))
            seen = self._jumped.get(seq, self._recent.get(seq))
            if digest is not None and seen is not None and seen != digest:
                self._jumped.pop(seq, None)        # one collision per seq
                self._recent.pop(seq, None)
                self.accepted += 1
                self.collisions += 1
                return Verdict(True, late=True)
        reason = "duplicate" if d == 0 or d > SEQ_MOD - SEQ_MOD // 2 else "seq_jump"
        if self._cand is not None and 1 <= self._step(self._cand, seq) <= self.max_jump:
            self._chain += 1
        else:
            self._chain, self._chain_first = 1, seq
        self._cand = seq
        if self._chain >= self.resync_after:
            first = self._chain_first
            self._anchor(seq)
            if self.window and first is not None:
                # The run's earlier messages were rejected: they are holes now, so the sender's
                # resends of them (it resends what no acknowledgement covered) are taken late.
                run = {(first + k) % SEQ_MOD for k in range(min(self._step(first, seq), self.window))}
                self._holes |= run
                self.gaps += len(run)
            self.accepted += 1
            self.resyncs += 1
            return Verdict(True, resync=True)
        if reason == "duplicate":
            self.duplicates += 1
        else:
            self.jumps += 1
        return Verdict(False, reason)

    def unconfirmed_gaps(self) -> int:
        """(window) Holes ahead of a forward jump that no later message has confirmed: counted
        in `gaps`, but a forged seq ahead of a sender that then stopped (the mission ended, its
        host restarted in a new epoch) would leave up to max_jump of them. A receiver that
        reports lost messages reports gaps - unconfirmed_gaps(); a real sender's next message
        confirms its jump."""
        return len(self._unconfirmed_holes())

    def _unconfirmed_holes(self) -> set[int]:
        j = self._jump
        if j is None:
            return set()
        return {s for s in self._holes if 1 <= self._step(j[1], s) < SEQ_MOD // 2}

    def _contradicts_jump(self, seq: int) -> bool:
        """A late `seq` continues the run from the seq before the unconfirmed jump: after
        resync_after of them the jump is undone (the sender is where the run is)."""
        j = self._jump
        if j is None or not 1 <= self._step(j[1], seq) <= self.max_jump \
                or self._step(j[0], seq) > self._step(j[0], self.last):
            return False
        j[1], j[2] = seq, j[2] + 1
        if j[2] < self.resync_after:
            return False
        ahead = lambda s: 1 <= self._step(seq, s) < SEQ_MOD // 2
        dropped = {s for s in self._holes if ahead(s)}
        self._holes -= dropped
        self.gaps -= len(dropped)
        self._jumped = {s: v for s, v in self._jumped.items() if not ahead(s)}
        self._recent = {s: v for s, v in self._recent.items() if not ahead(s)}
        self.last, self._jump, self._cand, self._chain = seq, None, None, 0
        self.reverts += 1
        return True

    # --- acknowledgements (the state server's ack/obs) -------------------------------------
    def applied(self, epoch: int, seq: int, digest=None) -> bool:
        """(window) Whether (epoch, seq) was accepted already: the current epoch, at most
        `window` behind the newest, no open hole, and not remembered with other bytes. A
        receiver drops such a repeat (its sender published again what no acknowledgement had
        covered yet) without check(), so a run of them neither counts as duplicates nor
        re-anchors the sender (which would reopen the seqs after them)."""
        if not self.window or self.epoch is None or epoch != self.epoch:
            return False
        if self._step(seq, self.last) > self.window or seq in self._holes:
            return False
        seen = self._jumped.get(seq, self._recent.get(seq))
        return digest is None or seen is None or seen == digest

    def open_holes(self) -> set[int]:
        """(window) The seqs behind the newest, at most `window` back, still missing."""
        return {s for s in self._holes if self._step(s, self.last) <= self.window}

    # --- checkpoints -----------------------------------------------------------------------
    def replay(self, epoch: int, seq: int, digest=None) -> None:
        """Apply a message known to have been accepted (a journal's log): the state change
        check() made, without a rejection (a resync whose rejected run was not logged)."""
        v = self.check(epoch, seq, digest)
        if not v.accept:
            if v.reason == "duplicate":
                self.duplicates -= 1
            else:
                self.jumps -= 1
            self._anchor(seq)
            self._remember(seq, digest)
            self.accepted += 1
            self.resyncs += 1

    def mark_resumed(self) -> None:
        """The receiver was down (call after restore() and replay()). Kept for the checkpoint
        format; a step after an outage follows the usual rule (see the class)."""
        self._resumed = self.epoch is not None

    def state(self) -> dict | None:
        """The sequence state for a checkpoint (JSON), None before the first message."""
        if self.epoch is None:
            return None
        st = {"epoch": self.epoch, "last": self.last}
        if self._holes:
            st["holes"] = _ranges(sorted(self._holes, key=lambda s: -self._step(s, self.last)))
        if self._jumped:
            st["jumped"] = [[s, v] for s, v in self._jumped.items()]
        if self._recent:
            st["recent"] = [[s, v] for s, v in self._recent.items()]
        if self._jump is not None:
            st["jump"] = list(self._jump)
        return st

    def restore(self, state) -> None:
        """Resume from state() (or an older checkpoint's [epoch, last]): the next message of
        that epoch counts its gap from there, and late messages still fill the holes."""
        if state is None:
            return
        if isinstance(state, dict):
            epoch, last = state["epoch"], state["last"]
        else:
            epoch, last, state = state[0], state[1], {}
        self.epoch = int(epoch)
        self._anchor(int(last))
        self.mark_resumed()
        self._holes = {(int(a) + k) % SEQ_MOD for a, n in state.get("holes", []) for k in range(int(n))}
        self._jumped = {int(s): v for s, v in state.get("jumped", [])}
        self._recent = {int(s): v for s, v in state.get("recent", [])}
        j = state.get("jump")
        self._jump = [int(x) for x in j] if j is not None else None


def _ranges(seqs: list[int]) -> list[list[int]]:
    """[[first, count], ...] of runs of consecutive seqs (modulo 2^32), in the given order."""
    out: list[list[int]] = []
    for s in seqs:
        if out and (out[-1][0] + out[-1][1]) % SEQ_MOD == s:
            out[-1][1] += 1
        else:
            out.append([s, 1])
    return out
