"""inputs_per_cycle: which recorded frames and presses each logged cycle took in."""

from __future__ import annotations

import numpy as np

from teleweld.sessionlog import SessionLogWriter, inputs_per_cycle, read_session


def test_every_frame_and_press_goes_to_the_cycle_that_took_it(written_log, synthetic):
    path, _ = written_log
    log = read_session(path)
    inputs = inputs_per_cycle(log)
    assert inputs.by == "cycle" and inputs.unused_frames == 0 and inputs.unused_presses == 0
    # frame j arrives 20 ms·j + 1.3 ms after the first cycle: the next cycle is 5j + 1
    taken = np.concatenate(
        [np.full(inputs.frames(i).stop - inputs.frames(i).start, i) for i in range(15000)]
    )
    np.testing.assert_array_equal(taken, 5 * np.arange(3000) + 1)
    assert [inputs.presses(i) for i in (6240, 9240)] == [slice(0, 1), slice(1, 2)]
    assert sum(inputs.presses(i).stop - inputs.presses(i).start for i in range(15000)) == 2


def test_without_cycle_numbers_inputs_go_by_arrival_time(tmp_path):
    path = tmp_path / "arrival.mcap"
    writer = SessionLogWriter.open(path)
    for k in range(100):
        t = 0.004 * (k + 1)
        if k % 5 == 0:
            writer.write_frame(t - 0.001, [float(k)] * 6, sender_time=t, seq=k // 5)
        writer.write_cycle(t, cycle=k, state="tracking", command=[0.0] * 6)
    writer.write_frame(0.5, [0.0] * 6, sender_time=0.5, seq=99)  # after the last cycle
    writer.write_press(0.0395, source="gui", seq=1)  # between cycles 8 and 9
    writer.close()
    inputs = inputs_per_cycle(read_session(path))
    assert inputs.by == "arrival"
    assert [inputs.frames(k) for k in (0, 1, 5)] == [slice(0, 1), slice(1, 1), slice(1, 2)]
    assert inputs.presses(9) == slice(0, 1) and inputs.presses(8) == slice(0, 0)
    assert inputs.unused_frames == 1 and inputs.unused_presses == 0
