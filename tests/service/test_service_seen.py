"""The keyless de-duplication table: each (source, seq) once, no source ever evicted."""

from teleweld.service._seen import SeenPresses


def test_three_copies_of_a_press_are_taken_once_and_other_sources_apart():
    seen = SeenPresses(4)
    assert [seen.first_time("pedal", 7) for _ in range(3)] == [True, False, False]
    assert seen.first_time("gui", 7) is True  # the same number from another source
    assert seen.first_time("pedal", 8) is True


def test_a_full_table_refuses_new_sources_but_takes_their_holds_and_keeps_its_own():
    seen = SeenPresses(2)
    assert seen.first_time("a", 1) and seen.first_time("b", 1)
    assert seen.first_time("c", 1) is None  # refused, not evicting a or b
    assert seen.first_time("c", 1, hold=True) is True
    assert seen.first_time("c", 1, hold=True) is True  # unrecorded: a repeated hold is harmless
    assert seen.first_time("a", 1) is False  # a's press is still known: no replay


def test_only_the_last_per_source_numbers_are_remembered():
    seen = SeenPresses(1, per_source=3)
    for seq in (1, 2, 3, 4):
        assert seen.first_time("pedal", seq) is True
    assert seen.first_time("pedal", 1) is True  # forgotten after three newer ones
    assert seen.first_time("pedal", 4) is False
