"""The anti-replay window against a brute-force model: the set of every accepted number."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

from teleweld.security import SEQ_LIMIT, ReplayGuard, ReplayVerdict, ReplayWindow


def model_verdict(accepted: set[int], size: int, seq: int) -> ReplayVerdict:
    """RFC 4303 §3.4.3 read as sets: new iff never accepted and above highest - size."""
    if accepted and seq <= max(accepted) - size:
        return ReplayVerdict.TOO_OLD
    if seq in accepted:
        return ReplayVerdict.DUPLICATE
    return ReplayVerdict.NEW


class WindowAgainstSetModel(RuleBasedStateMachine):
    """Numbers near a moving base (reordering, duplicates, jumps, huge jumps, the limits)."""

    @initialize(size=st.sampled_from([1, 2, 5, 32, 64, 100]))
    def start(self, size):
        self.window = ReplayWindow(size)
        self.size = size
        self.accepted: set[int] = set()
        self.base = 0

    def _offer(self, seq):
        expected = model_verdict(self.accepted, self.size, seq)
        assert self.window.check(seq) == expected  # check changes nothing ...
        assert self.window.accept(seq) == expected
        if expected is ReplayVerdict.NEW:
            self.accepted.add(seq)
        assert self.window.accept(seq) != ReplayVerdict.NEW  # ... and a replay never passes

    @rule(delta=st.integers(-150, 150))
    def near(self, delta):
        self._offer(max(0, min(SEQ_LIMIT - 1, self.base + delta)))

    @rule(jump=st.integers(1, 1 << 70))
    def jump(self, jump):
        self.base = min(SEQ_LIMIT - 1, self.base + jump)
        self._offer(self.base)

    @rule(seq=st.sampled_from([0, 1, SEQ_LIMIT - 1, SEQ_LIMIT - 2]))
    def limits(self, seq):
        self._offer(seq)

    @invariant()
    def highest_is_the_models(self):
        if hasattr(self, "window"):
            assert self.window.highest == (max(self.accepted) if self.accepted else None)


TestWindowAgainstSetModel = WindowAgainstSetModel.TestCase
TestWindowAgainstSetModel.settings = settings(max_examples=200, stateful_step_count=60)


@pytest.mark.parametrize("seq", [-1, SEQ_LIMIT, 1.0, "3", None, True, float("nan")])
def test_numbers_that_are_not_64_bit_unsigned_are_refused(seq):
    window = ReplayWindow()
    assert window.accept(seq) is ReplayVerdict.BAD_SEQ
    assert window.highest is None


def test_update_refuses_a_number_that_is_not_new():
    window = ReplayWindow(8)
    window.update(5)
    with pytest.raises(ValueError, match="seq 5 is not new to this window"):
        window.update(5)


@given(seqs=st.lists(st.tuples(st.sampled_from("abc"), st.integers(0, 200)), max_size=200))
def test_guard_keeps_one_window_per_source(seqs):
    guard = ReplayGuard(max_sources=3, size=16)
    accepted: dict[str, set[int]] = {}
    for source, seq in seqs:
        expected = model_verdict(accepted.setdefault(source, set()), 16, seq)
        assert guard.accept(source, seq) == expected
        if expected is ReplayVerdict.NEW:
            accepted[source].add(seq)
    assert sum(guard.counts.values()) == len(seqs)


def test_guard_is_bounded_and_never_evicts_a_window():
    guard = ReplayGuard(max_sources=2, size=8)
    assert guard.accept("camera", 100) is ReplayVerdict.NEW
    assert guard.accept("gui", 1) is ReplayVerdict.NEW
    assert guard.accept("stranger", 1) is ReplayVerdict.TABLE_FULL
    assert guard.accept("camera", 100) is ReplayVerdict.DUPLICATE  # still remembered
    assert guard.counts["table-full"] == 1
    assert guard.check("stranger", -1) is ReplayVerdict.BAD_SEQ
    with pytest.raises(ValueError, match="no room for source 'stranger'"):
        guard.update("stranger", 2)
