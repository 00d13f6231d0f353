"""The codec's integer packing (hil/packing.py) against cantools, the model it stands in for:
the same payload bytes for any physical values, in range, out of it and NaN, and the same
decoded values, types included, for any payload; cantools itself for what it does not lay out.

Every message of the project's DBC, and of ``LAYOUTS`` below: big endian (Motorola) fields
across bytes, signed fields with a scale and an offset, an integer scale that rounds halves,
a value table on a scaled field, 64-bit fields. ``FALLBACK``'s multiplexed and float messages
are cantools'."""

from __future__ import annotations

import math
from typing import Any

import cantools
import pytest
from hypothesis import given, strategies as st

from firmware import e2e
from hil import codec as C
from hil import packing

LAYOUTS = """VERSION ""
NS_ :
BS_:
BU_: A B

BO_ 100 MOTOROLA: 8 A
 SG_ BeU12 : 7|12@0+ (1,0) [0|4095] "" B
 SG_ BeS10 : 11|10@0- (0.5,-3) [-259|252.5] "" B
 SG_ BeOdd : 17|7@0+ (2,-10) [-10|244] "" B
 SG_ BeS1 : 26|1@0- (1,0) [-1|0] "" B
 SG_ LeS2 : 24|2@1- (1,0) [-2|1] "" B
 SG_ LeTable : 32|4@1+ (0.25,1) [1|4.75] "" B
 SG_ LeU11 : 36|11@1+ (1,0) [0|2047] "" B
 SG_ LeBit : 47|1@1+ (1,0) [0|1] "" B
 SG_ BeTail : 55|16@0+ (0.001,0) [0|65.535] "m" B

BO_ 101 WIDE_LE: 8 A
 SG_ WideLe : 0|64@1- (1,0) [0|0] "" B

BO_ 102 WIDE_BE: 8 A
 SG_ WideBe : 7|64@0+ (3,7) [0|0] "" B

BO_ 103 SHORT_BE: 3 A
 SG_ ShortBe : 5|19@0- (0.1,-0.05) [-20000|20000] "" B
 SG_ ShortLe : 16|2@1+ (1,0) [0|3] "" B

VAL_ 100 LeTable 0 "Low" 15 "High" ;
"""

FALLBACK = """VERSION ""
NS_ :
BS_:
BU_: A B

BO_ 200 MUXED: 8 A
 SG_ Mux M : 16|8@1+ (1,0) [0|1] "" B
 SG_ Speed m0 : 24|16@1+ (0.1,0) [0|6553.5] "" B
 SG_ Torque m1 : 24|16@1- (1,0) [-100|100] "" B

BO_ 201 FLOATY: 8 A
 SG_ Ratio : 16|32@1- (1,0) [-1000|1000] "" B

SIG_VALTYPE_ 201 Ratio : 1;
"""

DBCS = {"project": C.DBC_PATH.read_text(encoding="utf-8"), "layouts": LAYOUTS,
        "fallback": FALLBACK}
DATABASES = {label: cantools.database.load_string(text, strict=True)
             for label, text in DBCS.items()}
CASES = [(label, m.name) for label, db in DATABASES.items() for m in db.messages]


@pytest.fixture(scope="module")
def codecs(tmp_path_factory) -> dict[str, C.Codec]:
    folder = tmp_path_factory.mktemp("dbc")
    out = {"project": C.Codec()}
    for label in ("layouts", "fallback"):
        (folder / f"{label}.dbc").write_text(DBCS[label], encoding="utf-8")
        out[label] = C.Codec(folder / f"{label}.dbc")
    return out


def raw_bounds(signal: Any) -> tuple[int, int]:
    if signal.is_signed:
        return -(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1
    return 0, (1 << signal.length) - 1


def physical(signal: Any) -> st.SearchStrategy[Any]:
    """Values of a signal: anywhere about its range and past it, its ends, raw steps and
    half steps (where rounding ties), ints, NaN."""
    low_raw, high_raw = raw_bounds(signal)
    ends = [low_raw * signal.scale + signal.offset, high_raw * signal.scale + signal.offset]
    low = signal.minimum if signal.minimum is not None else min(ends)
    high = signal.maximum if signal.maximum is not None else max(ends)
    span = max(1.0, float(high - low))
    steps = st.integers(low_raw - 2, high_raw + 2)
    return st.one_of(
        st.floats(low - span, high + span, allow_nan=False),
        st.sampled_from([low, high]),
        steps.map(lambda k: k * signal.scale + signal.offset),
        steps.map(lambda k: (k + 0.5) * signal.scale + signal.offset),
        st.integers(math.floor(low - span), math.ceil(high + span)),
        st.just(math.nan))


#: Each message's values, every signal's drawn as ``physical`` draws it.
VALUES = {(label, m.name): st.fixed_dictionaries({s.name: physical(s) for s in m.signals})
          for label, db in DATABASES.items() for m in db.messages}


def cantools_encode(message: Any, values: dict[str, Any]) -> Any:
    """cantools' payload, or the type of what it raises."""
    try:
        return bytes(message.encode(values, scaling=True, strict=False))
    except Exception as error:  # noqa: BLE001 - which error is what is compared
        return type(error)


def clamped(message: Any, values: dict[str, Any]) -> dict[str, Any]:
    """What the codec hands cantools: NaN as 0, all clamped to range (a NaN went as the value
    of raw 0, the offset: -100 for a signal offset by -100, where the C encoders send 0)."""
    out = {}
    for signal in message.signals:
        value = values[signal.name]
        if value != value:
            value = 0.0
        if signal.minimum is not None and value < signal.minimum:
            value = signal.minimum
        elif signal.maximum is not None and value > signal.maximum:
            value = signal.maximum
        out[signal.name] = value
    return out


@pytest.mark.parametrize("label,name", CASES)
@given(data=st.data())
def test_the_codec_encodes_what_cantools_encodes_after_clamping(codecs, label, name, data):
    """The codec's frame is cantools' payload of the clamped values, E2E protected; and the
    layout alone, unclamped, packs cantools' bytes or refuses (NaN, a raw value outside its
    field) where cantools raises, for the codec to give cantools' error."""
    codec = codecs[label]
    message = codec.messages[name]
    values = data.draw(VALUES[label, name])
    layout = packing.layout_of(message)
    if layout is not None:
        expected = cantools_encode(message, values)
        ours = layout.encode(values)
        assert (bytes(ours) if ours is not None else "refused") == (
            expected if isinstance(expected, bytes) else "refused"), (values, expected)

    crc, counter_key = f"{name}_CRC", f"{name}_Counter"
    values = {k: v for k, v in values.items() if k not in (crc, counter_key)}
    counter = data.draw(st.integers(0, 40))
    reference = clamped(message, {crc: 0, counter_key: counter % e2e.COUNTER_MODULO, **values})
    expected = cantools_encode(message, reference)
    try:
        frame_id, payload = codec.encode(name, values, counter)
    except Exception as error:  # noqa: BLE001
        assert type(error) is expected, (values, error)
        return
    assert isinstance(expected, bytes), (values, expected)
    protected = bytearray(expected)
    e2e.protect(message.frame_id, protected, counter % e2e.COUNTER_MODULO)
    assert (frame_id, payload) == (message.frame_id, bytes(protected)), values


@pytest.mark.parametrize("label,name", CASES)
@given(data=st.data())
def test_the_codec_decodes_any_payload_as_cantools_does(codecs, label, name, data):
    codec = codecs[label]
    message = codec.messages[name]
    payload = data.draw(st.binary(min_size=message.length, max_size=message.length))
    try:
        expected = dict(message.decode(payload, decode_choices=False, scaling=True))
    except cantools.database.DecodeError:  # a multiplexer value the DBC does not name
        with pytest.raises(cantools.database.DecodeError):
            codec.decode_signals(message.frame_id, payload)
        return
    got_name, ours, crc_ok = codec.decode_signals(message.frame_id, payload)
    assert got_name == name and crc_ok == e2e.check(message.frame_id, payload)
    # the same order, values and types; repr holds a float to its bits and a NaN (a float
    # signal's) equal to itself
    assert [(k, repr(v)) for k, v in ours.items()] == [(k, repr(v)) for k, v in expected.items()]
    assert [type(v) for v in ours.values()] == [type(v) for v in expected.values()]


def test_a_multiplexed_or_float_message_is_left_to_cantools(codecs, monkeypatch):
    """The codec packs these with cantools' Message.encode / decode, and the project's
    messages without them."""
    calls = []

    def spy(message: Any, method: str) -> None:
        original = getattr(message, method)

        def counted(*args: Any, **kwargs: Any) -> Any:
            calls.append((message.name, method))
            return original(*args, **kwargs)
        monkeypatch.setattr(message, method, counted)

    for label in ("fallback", "project"):
        for message in codecs[label].messages.values():
            spy(message, "encode")
            spy(message, "decode")
    codec = codecs["fallback"]
    assert all(packing.layout_of(m) is None for m in codec.messages.values())
    _, payload = codec.encode("MUXED", {"Mux": 1, "Torque": -5}, 3)
    assert codec.decode_signals(200, payload)[1] == {"Mux": 1, "Torque": -5}
    _, payload = codec.encode("FLOATY", {"Ratio": 0.1}, 3)
    assert codec.decode_signals(201, payload)[1]["Ratio"] == pytest.approx(0.1)
    assert calls == [("MUXED", "encode"), ("MUXED", "decode"), ("FLOATY", "encode"),
                     ("FLOATY", "decode")]
    project = codecs["project"]
    project.decode(*project.wheel_speed(1200, 7, 3))
    assert calls[4:] == []


def test_the_project_dbc_is_all_laid_out():
    """Every frame of a ride takes the integer path (a change to the DBC that lost it would
    slow every step without a word)."""
    codec = C.Codec()
    assert all(packing.layout_of(m) is not None for m in codec.messages.values())


def test_bench_codecs_baseline_encodes_and_decodes_every_frame_with_cantools(monkeypatch):
    """tests/benchmarks/bench_codec.py's "cantools" column and ride: no frame may take the
    packing there, or its ratios compare the packing with itself."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / "bench_codec.py"
    spec = importlib.util.spec_from_file_location("bench_codec", path)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    codec = bench.cantools_only()
    calls = []
    for message in codec.messages.values():
        for method in ("encode", "decode"):
            original = getattr(message, method)
            monkeypatch.setattr(message, method,
                                lambda *a, _o=original, _m=method, **k: (calls.append(_m),
                                                                          _o(*a, **k))[1])
    frame_id, data = codec.wheel_speed(1200, 7, 3)
    assert codec.decode(frame_id, data) is not None
    codec.decode_signals(frame_id, data)
    assert calls == ["encode", "decode", "decode"]
