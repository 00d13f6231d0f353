"""Per-message supervision: fresh frames, E2E rejects and the missed-frame timeout."""

from firmware.message_monitor import NO_STEP, MessageMonitor, TimeoutRecord


def test_nothing_received_times_out_after_the_timeout() -> None:
    monitor = MessageMonitor(timeout_steps=2, max_counter_delta=1)
    monitor.update(False, False, 0)
    assert not monitor.timed_out
    monitor.update(False, False, 0)
    assert monitor.timed_out


def test_after_reset_a_step_without_a_frame_is_not_fresh() -> None:
    """reset is power-up: no flag left from before (a rejected frame, a timeout), no data,
    and a step in which nothing arrives delivers nothing."""
    monitor = MessageMonitor(timeout_steps=2, max_counter_delta=1)
    power_up = TimeoutRecord(0, NO_STEP, NO_STEP, 0, 0, 0)
    assert monitor.record() == power_up
    assert monitor.update(True, True, 0)
    monitor.update(True, False, 1)
    monitor.update(False, False, 0)
    assert monitor.timed_out and monitor.e2e_error is False
    monitor.update(True, False, 1)
    assert monitor.e2e_error
    monitor.reset()
    assert not monitor.timed_out and not monitor.e2e_error
    assert monitor.record() == power_up
    assert not monitor.update(False, False, 0) and not monitor.has_data


def test_after_reset_a_clean_frame_is_no_e2e_error() -> None:
    """reset leaves no rejected frame pending: the first step after it, a clean frame, is
    fresh with no E2E error and no reject count."""
    monitor = MessageMonitor(timeout_steps=2, max_counter_delta=1)
    monitor.update(True, False, 0)
    monitor.reset()
    assert monitor.update(True, True, 0)
    assert not monitor.e2e_error and monitor.reject_steps == 0


def test_a_fresh_frame_clears_the_timeout() -> None:
    monitor = MessageMonitor(2, 1)
    for _ in range(5):
        monitor.update(False, False, 0)
    assert monitor.update(True, True, 4)
    assert not monitor.timed_out
    assert monitor.data_valid()


def test_a_crc_failure_is_an_e2e_error_and_the_held_data_stays_valid() -> None:
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    assert not monitor.update(True, False, 1)
    assert monitor.e2e_error and monitor.data_valid()  # discarded as a missing frame is
    assert monitor.update(True, True, 1)  # the counter of the rejected frame was not consumed
    assert not monitor.e2e_error


def test_rejected_frames_time_out_as_missing_ones_and_say_so() -> None:
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    monitor.update(True, False, 1)
    assert not monitor.timed_out
    monitor.update(True, False, 1)
    assert monitor.timed_out and monitor.timed_out_on_rejects() and not monitor.data_valid()


def test_a_timeout_is_silent_once_the_last_rejected_frame_is_older_than_it() -> None:
    """Had the rejected frame been good, the message would have timed out only now."""
    monitor = MessageMonitor(3, 1)
    monitor.update(True, True, 0)
    monitor.update(True, False, 1)
    monitor.update(False, False, 0)
    monitor.update(False, False, 0)
    assert monitor.timed_out and monitor.timed_out_on_rejects()
    monitor.update(False, False, 0)
    assert monitor.timed_out and not monitor.timed_out_on_rejects()


def test_a_rejected_frame_before_the_last_fresh_one_does_not_count() -> None:
    monitor = MessageMonitor(3, 1)
    monitor.update(True, True, 0)
    monitor.update(True, False, 1)
    monitor.update(True, True, 1)
    for _ in range(3):
        monitor.update(False, False, 0)
    assert monitor.timed_out and not monitor.timed_out_on_rejects()


def test_a_repeated_counter_is_rejected_and_counts_as_missing() -> None:
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    assert not monitor.update(True, True, 0)
    assert monitor.e2e_error
    monitor.update(True, True, 0)
    assert monitor.timed_out  # a frozen sender also times out


def test_one_missed_step_keeps_the_held_data_valid() -> None:
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    monitor.update(False, False, 0)
    assert monitor.data_valid()


def test_frames_queued_in_one_step_are_checked_one_by_one_in_arrival_order() -> None:
    """A late step finds two frames with consecutive counters: each gets its own check, so
    neither is a jump (checking only the newest saw 0 -> 2 and rejected it)."""
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    assert monitor.check_frame(True, 1) and monitor.check_frame(True, 2)
    assert monitor.end_step() and not monitor.e2e_error
    assert monitor.update(True, True, 3) and not monitor.e2e_error  # the sequence goes on


def test_a_jump_or_a_bad_crc_among_queued_frames_is_the_steps_e2e_error() -> None:
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    assert monitor.check_frame(True, 1) and not monitor.check_frame(True, 3)  # 1 -> 3: a jump
    assert monitor.end_step() and monitor.e2e_error  # the accepted one is fresh data
    assert not monitor.check_frame(False, 4) and monitor.check_frame(True, 4)
    assert monitor.end_step() and monitor.e2e_error
    assert monitor.update(True, True, 5) and not monitor.e2e_error


def test_the_timeout_record_counts_each_timeout_its_first_step_and_the_longest_gap() -> None:
    """Power-up silence is no timeout; each run of missed (or rejected) frames reaching the
    timeout counts once, from its first timed-out step; the gap is between fresh frames."""
    monitor = MessageMonitor(timeout_steps=2, max_counter_delta=1)
    for _ in range(5):  # steps 0..4: nothing yet (the peer not started)
        monitor.update(False, False, 0)
    assert monitor.timed_out and monitor.record().timeouts == 0
    counter = 0
    script = ([True] * 3  # steps 5..7: fresh
              + [False] * 3  # steps 8..10: timed out at step 9
              + [True] * 2  # steps 11, 12: the gap from step 7 to 11 was 4 periods
              + [False]  # step 13: one missed frame, no timeout
              + [True]  # step 14
              + [False] * 2)  # steps 15, 16: timed out at step 16, still open (2 periods)
    for present in script:
        counter = (counter + present) % 15
        monitor.update(present, True, counter)
    record = monitor.record()
    assert (record.timeouts, record.first_step, record.latest_step) == (2, 9, 16)
    assert (record.longest_gap_steps, record.gap_steps, record.closed_gap_steps) == (4, 2, 4)
    for _ in range(5):  # the open gap grows past the longest closed one
        monitor.update(False, False, 0)
    assert monitor.record().longest_gap_steps == 7 and monitor.record().timeouts == 2
    monitor.update(True, False, counter + 1)  # a rejected frame keeps it timed out: no new one
    assert monitor.record().timeouts == 2
    monitor.reset()
    assert monitor.record() == (0, -1, -1, 0, 0, 0)


def test_a_timeout_on_rejected_frames_counts_as_a_timeout() -> None:
    monitor = MessageMonitor(2, 1)
    monitor.update(True, True, 0)
    monitor.update(True, False, 1)
    monitor.update(True, False, 1)  # step 2: timed out on rejects
    assert monitor.timed_out_on_rejects()
    assert monitor.record()[:3] == (1, 2, 2)
