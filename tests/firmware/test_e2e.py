"""E2E protection: CRC8 SAE J1850, AUTOSAR profile 1 CRC and the alive-counter monitor."""

import pytest

from firmware import e2e


def test_crc8_j1850_check_value() -> None:
    # The catalogued check value of CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF).
    assert e2e.crc8_j1850(b"123456789") == 0x4B


def test_crc8_j1850_of_nothing_is_init_xor_out() -> None:
    assert e2e.crc8_j1850(b"") == 0x00


def test_crc8_j1850_matches_a_bitwise_reference() -> None:
    def reference(data: bytes) -> int:
        reg = 0xFF
        for byte in data:
            reg ^= byte
            for _ in range(8):
                reg = ((reg << 1) ^ 0x1D) & 0xFF if reg & 0x80 else (reg << 1) & 0xFF
        return reg ^ 0xFF

    for data in (b"\x00", b"\xff", b"\x12\x34\x56", bytes(range(64))):
        assert e2e.crc8_j1850(data) == reference(data)


@pytest.mark.parametrize(("counter", "crc"), [(0, 0xCC), (1, 0x91)])
def test_profile1_published_vector(counter: int, crc: int) -> None:
    payload = bytearray(8)
    e2e.protect(0x123, payload, counter)
    assert payload[0] == crc
    assert payload[1] == counter
    assert payload[2:] == bytes(6)


def test_profile1_crc_over_payload_without_crc_byte() -> None:
    assert e2e.profile1_crc(0x123, bytes(7)) == 0xCC


def test_protect_keeps_the_high_nibble_of_byte_1() -> None:
    payload = bytearray(b"\x00\xa0\x11\x22\x33\x44\x55\x66")
    e2e.protect(0x123, payload, 7)
    assert payload[1] == 0xA7
    assert e2e.counter_of(payload) == 7


def test_check_accepts_a_protected_frame() -> None:
    payload = bytearray(b"\x00\x00\x11\x22\x33\x44\x55\x66")
    e2e.protect(0x2A0, payload, 3)
    assert e2e.check(0x2A0, bytes(payload))


@pytest.mark.parametrize("byte_index", range(8))
def test_check_rejects_any_flipped_bit(byte_index: int) -> None:
    payload = bytearray(b"\x00\x00\x11\x22\x33\x44\x55\x66")
    e2e.protect(0x2A0, payload, 3)
    payload[byte_index] ^= 0x04
    assert not e2e.check(0x2A0, payload)


def test_check_rejects_the_wrong_data_id() -> None:
    payload = bytearray(8)
    e2e.protect(0x123, payload, 0)
    assert not e2e.check(0x124, payload)
    assert not e2e.check(0x0123 | 0x100 << 1, payload)  # high byte counts too


def test_counter_sequence_wraps_at_15() -> None:
    assert [e2e.next_counter(c) for c in (0, 13, 14)] == [1, 14, 0]


def monitor_verdicts(counters: list[int], max_delta: int = 1) -> list[int]:
    monitor = e2e.CounterMonitor(max_delta)
    return [monitor.check(c) for c in counters]


OK, INITIAL, REPEATED, WRONG, INVALID = (e2e.STATUS_OK, e2e.STATUS_INITIAL, e2e.STATUS_REPEATED,
                                         e2e.STATUS_WRONG_SEQUENCE, e2e.STATUS_INVALID)


@pytest.mark.parametrize(
    ("counters", "verdicts"),
    [
        ([5, 6, 7], [INITIAL, OK, OK]),
        ([13, 14, 0, 1], [INITIAL, OK, OK, OK]),  # wraps 14 -> 0
        ([3, 3], [INITIAL, REPEATED]),  # stale frame
        ([3, 3, 4], [INITIAL, REPEATED, OK]),  # recovers when the sender advances
        ([3, 5], [INITIAL, WRONG]),  # one frame lost
        ([3, 5, 6], [INITIAL, WRONG, OK]),  # resynchronised after the jump
        ([14, 1], [INITIAL, WRONG]),  # jump across the wrap
        ([3, 15], [INITIAL, INVALID]),  # 15 is reserved
        ([3, 2], [INITIAL, WRONG]),  # going backwards is a jump of 14
    ],
)
def test_counter_monitor(counters: list[int], verdicts: list[int]) -> None:
    assert monitor_verdicts(counters) == verdicts


def test_counter_monitor_with_a_larger_accepted_delta() -> None:
    assert monitor_verdicts([3, 5, 8], max_delta=2) == [INITIAL, OK, WRONG]


@pytest.mark.parametrize(
    ("last", "counter", "max_delta", "verdict"),
    [
        # Backwards by k is a forward jump of 15 - k: never OK for max_delta 1 or 2.  (C's %
        # truncates: a literal port of (counter - last) % 15 gets -1, -6, 14 for the first
        # three and would accept two of them.)
        (3, 2, 1, WRONG), (3, 2, 2, WRONG),
        (10, 4, 1, WRONG), (10, 4, 2, WRONG),
        (0, 14, 1, WRONG), (0, 14, 2, WRONG),
        (1, 0, 2, WRONG), (0, 13, 2, WRONG),
        # Forward across the wrap: 14 -> 0 is one step, 14 -> 1 and 13 -> 0 are two.
        (14, 0, 1, OK), (14, 0, 2, OK),
        (14, 1, 1, WRONG), (14, 1, 2, OK),
        (13, 0, 1, WRONG), (13, 0, 2, OK),
    ],
)
def test_counter_distance_is_forward_modulo_15(last: int, counter: int, max_delta: int,
                                               verdict: int) -> None:
    assert monitor_verdicts([last, counter], max_delta) == [INITIAL, verdict]


def test_only_ok_and_initial_are_accepted() -> None:
    assert [e2e.status_accepted(s) for s in (OK, INITIAL, REPEATED, WRONG, INVALID)] == [
        True, True, False, False, False]
