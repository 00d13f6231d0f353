"""End-to-end protection: CRC8 SAE J1850 and AUTOSAR E2E profile 1 style helpers.

Frame layout (profile 1, "both bytes" data-id mode): byte 0 holds the CRC, the low nibble of
byte 1 holds the 4-bit alive counter (0..14; 15 is reserved), the rest is signal data.  The CRC
runs over the data id's low byte, its high byte, then payload bytes 1..n-1.

Profile 1 chains AUTOSAR ``Crc_CalculateCRC8(..., start=0xFF, first=FALSE)`` calls, which
amounts to the J1850 polynomial with a start register of 0x00 and no final XOR; that is what
reproduces the published vector (8 zero bytes, counter 0, data id 0x123 -> 0xCC; counter 1 ->
0x91).  The plain SAE J1850 CRC (start 0xFF, final XOR 0xFF) gives 0x4B for b"123456789".
The CAN codec calls :func:`protect` on send and :func:`check` on receive; the controller only
sees each frame's ``counter`` and ``crc_ok``, and runs a :class:`CounterMonitor` per message.
"""

J1850_POLY = 0x1D
COUNTER_MODULO = 15  # counters run 0..14; 15 is reserved as invalid

# Counter monitor verdicts.
STATUS_OK = 0  # counter advanced by 1..max_delta
STATUS_INITIAL = 1  # first frame since reset: nothing to compare with, accepted
STATUS_REPEATED = 2  # same counter again: a stale (re-sent or frozen) frame
STATUS_WRONG_SEQUENCE = 3  # counter jumped by more than max_delta: frames were lost
STATUS_INVALID = 4  # counter outside 0..14


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        reg = byte
        for _ in range(8):
            reg = ((reg << 1) ^ J1850_POLY) & 0xFF if reg & 0x80 else (reg << 1) & 0xFF
        table.append(reg)
    return tuple(table)


_TABLE = _make_table()  # built once at import: a const table in flash on a real target


def _update(reg: int, data: bytes | bytearray, start: int) -> int:
    for i in range(start, len(data)):
        reg = _TABLE[reg ^ data[i]]
    return reg


def crc8_j1850(data: bytes | bytearray, crc: int = 0xFF) -> int:
    """CRC8 SAE J1850 (poly 0x1D) of ``data`` starting from register ``crc``, final XOR 0xFF."""
    return _update(crc & 0xFF, data, 0) ^ 0xFF


def _profile1_register(data_id: int, payload: bytes | bytearray, start: int) -> int:
    table = _TABLE
    reg = table[0x00 ^ (data_id & 0xFF)]
    reg = table[reg ^ ((data_id >> 8) & 0xFF)]
    # _update's loop, run on every frame sent and read: over the bytes themselves (a slice of
    # at most 7), which Python runs in about half the time of indexing i in range(start, n).
    for byte in payload[start:]:
        reg = table[reg ^ byte]
    return reg


def profile1_crc(data_id: int, payload_wo_crc: bytes | bytearray) -> int:
    """Profile 1 CRC over data id (low byte, high byte) then ``payload_wo_crc`` (no CRC byte)."""
    return _profile1_register(data_id, payload_wo_crc, 0)


def protect(data_id: int, payload: bytearray, counter: int) -> None:
    """Write ``counter`` into the low nibble of byte 1 and the profile 1 CRC into byte 0."""
    payload[1] = (payload[1] & 0xF0) | (counter & 0x0F)
    payload[0] = _profile1_register(data_id, payload, 1)


def check(data_id: int, payload: bytes | bytearray) -> bool:
    """True when byte 0 of ``payload`` is the profile 1 CRC of the rest."""
    if len(payload) < 2:
        return False
    return payload[0] == _profile1_register(data_id, payload, 1)


def counter_of(payload: bytes | bytearray) -> int:
    """The alive counter carried in the low nibble of byte 1."""
    return payload[1] & 0x0F


def next_counter(counter: int) -> int:
    """The counter a sender uses after ``counter``."""
    return (counter + 1) % COUNTER_MODULO


def status_accepted(status: int) -> bool:
    """True for verdicts whose frame may be used."""
    return status == STATUS_OK or status == STATUS_INITIAL


class CounterMonitor:
    """Checks that one message's alive counter advances (receiver side of profile 1)."""

    __slots__ = ("max_delta", "last_counter")

    def __init__(self, max_delta: int = 1) -> None:
        self.max_delta = max_delta
        self.last_counter = -1  # -1: no frame seen since reset

    def reset(self) -> None:
        """Forget the last counter, so the next frame is accepted as initial."""
        self.last_counter = -1

    def check(self, counter: int) -> int:
        """Verdict on a frame carrying ``counter`` (call only for frames whose CRC is good)."""
        if counter < 0 or counter >= COUNTER_MODULO:
            return STATUS_INVALID
        if self.last_counter < 0:
            self.last_counter = counter
            return STATUS_INITIAL
        # Forward distance from the last counter, 0..14.  Adding COUNTER_MODULO first keeps the
        # dividend positive (both counters are 0..14, so it is 1..29): Python's % floors, but C's
        # truncates toward zero, and a literal port of (counter - last) % 15 would give a negative
        # delta for a backwards counter (3 -> 2: -1) and accept it as OK instead of a jump of 14.
        delta = (counter - self.last_counter + COUNTER_MODULO) % COUNTER_MODULO
        if delta == 0:
            return STATUS_REPEATED
        # Resynchronise on a jump so that one lost burst costs one rejected frame, not all later.
        self.last_counter = counter
        if delta > self.max_delta:
            return STATUS_WRONG_SEQUENCE
        return STATUS_OK
