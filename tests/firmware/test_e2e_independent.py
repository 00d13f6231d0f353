"""The firmware's E2E profile 1 against an independent implementation (PyPI autosar-e2e)."""

from hypothesis import given, strategies as st

import e2e.p01 as reference

from firmware import e2e


@given(payload=st.binary(min_size=2, max_size=8), data_id=st.integers(0, 0xFFFF),
       counter=st.integers(0, 14))
def test_protect_matches_autosar_e2e_profile_1(payload, data_id, counter):
    ours = bytearray(payload)
    e2e.protect(data_id, ours, counter)
    theirs = bytearray(payload)
    theirs[1] = (theirs[1] & 0xF0) | counter
    reference.e2e_p01_protect(theirs, data_id, increment_counter=False)
    assert ours == theirs
    assert e2e.check(data_id, bytes(ours))


def readme_crc(frame_id: int, payload: bytes) -> int:
    """The CRC exactly as README's "The CAN frames" tells another tool to compute it, bit by
    bit: polynomial 0x1D, start 0x00, no reflection, no final XOR, over the id's low byte,
    its high byte, then payload bytes 1..n-1."""
    reg = 0x00
    for byte in bytes([frame_id & 0xFF, frame_id >> 8]) + payload[1:]:
        reg ^= byte
        for _ in range(8):
            reg = ((reg << 1) ^ 0x1D) & 0xFF if reg & 0x80 else (reg << 1) & 0xFF
    return reg


@given(payload=st.binary(min_size=2, max_size=8), counter=st.integers(0, 14),
       frame_id=st.sampled_from([0x100, 0x110, 0x120, 0x130, 0x140, 0x200, 0x7F0]))
def test_the_crc_as_the_readme_describes_it_is_the_one_on_the_bus(payload, counter, frame_id):
    """A user test computed 'SAE J1850' from the README's old words (start 0xFF, final XOR
    0xFF, and a guess at the id's byte order) and matched no frame."""
    frame = bytearray(payload)
    e2e.protect(frame_id, frame, counter)
    assert frame[0] == readme_crc(frame_id, bytes(frame))
