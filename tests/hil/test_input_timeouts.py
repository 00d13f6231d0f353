"""Which input message timed out, how often, when first and its longest gap: summary.json's
``input_timeouts`` and the summary's ``timeout`` lines, from the firmware's own monitors."""

import json

from hil import codec as C
from hil.cli import main
from hil.nodes import PlantNode

RIDE = ["--duration", "2", "--no-progress"]


def _cut(monkeypatch, name, steps):
    """The plant sends no ``name`` frame in the periods ``steps``: its sender silent, so no
    frame is sent and lost, and the next one's alive counter follows the last one sent."""
    original = PlantNode.frames
    frame_id = C.Codec().ids[name]

    def frames(self):
        if self.step_index not in steps:
            return original(self)
        counter = self._tx_counter[name]
        out = original(self)
        self._tx_counter[name] = counter
        kept = [f for f in out if f[0] != frame_id]
        self.stats.sent -= len(out) - len(kept)
        return kept

    monkeypatch.setattr(PlantNode, "frames", frames)


def _ride(command, out, capsys, *args):
    assert main([command, "--out", str(out), *RIDE, *args]) == 0
    return json.loads((out / "summary.json").read_text()), capsys.readouterr().out


def test_a_cut_wheel_speed_is_named_with_its_count_first_time_and_longest_gap(
        monkeypatch, tmp_path, capsys):
    """WHEEL_SPEED missing in periods 300..304 and 600..602 (timeout: 2 periods at 2 ms): it
    timed out at step 301 (t_s 0.604) and at step 601; the gaps between fresh frames were 6
    and 4 periods. The summary said only "N fault steps (CAN_TIMEOUT)"; sil and a two-process
    run (its nodes on a virtual bus in this process) say the same."""
    _cut(monkeypatch, C.WHEEL_SPEED, set(range(300, 305)) | set(range(600, 603)))
    expected = {"WHEEL_SPEED": {"count": 2, "first_t_s": 0.604, "longest_gap_s": 0.012}}
    line = "  timeout   WHEEL_SPEED timed out 2 times, first at 0.604 s, longest gap 12 ms"
    for command, args in (("sil", ()), ("run", ("--interface", "virtual"))):
        summary, printed = _ride(command, tmp_path / command, capsys, *args)
        assert summary["status"] == "completed" and summary["faults"] > 0, command
        assert summary["input_timeouts"] == expected, command
        assert line in printed.splitlines(), printed


def test_a_clean_ride_has_no_input_timeouts(tmp_path, capsys):
    summary, printed = _ride("sil", tmp_path / "sil", capsys)
    assert summary["input_timeouts"] == {} and summary["faults"] == 0
    assert summary["inputs_never_heard"] == []
    assert "timed out" not in printed and "never heard" not in printed


def test_a_plant_that_never_sends_rider_input_is_named_as_never_heard(
        monkeypatch, tmp_path, capsys):
    """A bench whose throttle board is unplugged: no RIDER_INPUT all ride. The firmware never
    arms (its faults count once every input has arrived), and the summary said only "0 fault
    steps" with input_timeouts {}; it names the message now, in sil and in a two-process run
    (its nodes on a virtual bus in this process)."""
    _cut(monkeypatch, C.RIDER_INPUT, range(10**9))
    line = ("  inputs    RIDER_INPUT never heard: the firmware never armed (it arms once every "
            "input has arrived)")
    for command, args in (("sil", ()), ("run", ("--interface", "virtual"))):
        summary, printed = _ride(command, tmp_path / command, capsys, "--duration", "0.2",
                                 "--no-plot", *args)
        assert summary["status"] == "completed", command
        assert summary["faults"] == 0 and summary["input_timeouts"] == {}, command
        assert summary["inputs_never_heard"] == ["RIDER_INPUT"], command
        assert line in printed.splitlines(), printed


def test_a_target_speed_ride_needs_speed_target_and_another_ride_does_not():
    """The firmware arms without SPEED_TARGET, so a ride on a CAN target that never gets one
    stands still with no fault and nothing timed out: the report names it there, and not on
    a ride whose rider follows the profile."""
    from hil.nodes import FirmwareNode
    from hil.report import never_heard_lines
    from hil.scenario import load_scenario

    codec = C.Codec()
    nodes = {name: FirmwareNode(load_scenario(name), codec)
             for name in ("m365-target-speed", "m365-urban")}
    for c in range(50):
        for node in nodes.values():
            for frame in (codec.wheel_speed(65535, 0, c), codec.rider_input(662, 662, False, 0, c),
                          codec.sensor_adc((833, 1459, 1459, 833), c)):
                node.receive(*frame)
            node.step()
    target = nodes["m365-target-speed"]
    assert target.report()["inputs_never_heard"] == ["SPEED_TARGET"]
    assert target.report()["input_timeouts"] == {} and target.report()["fault_steps"] == 0
    assert never_heard_lines(["SPEED_TARGET"]) == [
        "  inputs    SPEED_TARGET never heard: the firmware's speed loop had no target to "
        "track (this scenario rides on a CAN target)"]
    assert nodes["m365-urban"].report()["inputs_never_heard"] == []
    target.receive(*codec.speed_target(3.0, True, 0))
    assert target.report()["inputs_never_heard"] == []


def test_the_timeouts_of_the_plant_having_finished_before_stop_are_not_the_rides(
        fed_firmware):
    """A 10-period blip at steps 20..29 (SENSOR_ADC and WHEEL_SPEED time out at step 21;
    RIDER_INPUT's timeout is longer), then silence until STOP (real time: the plant finished
    first): that run of timeouts is the shutdown's, as its fault steps are."""
    codec, node, step = fed_firmware()
    for feed in [True] * 20 + [False] * 10 + [True] * 20 + [False] * 50:
        step(feed)
    blip = {"count": 1, "first_t_s": 0.044, "longest_gap_s": 0.022}  # fresh at 19, then 30
    before = node.report()["input_timeouts"]
    assert before["SENSOR_ADC"] == before["WHEEL_SPEED"] == {**blip, "count": 2,
                                                             "longest_gap_s": 0.1}
    assert before["RIDER_INPUT"]["count"] == 1
    node.receive(*codec.hil_ctrl(C.CMD_STOP, 0))
    assert node.report()["input_timeouts"] == {"SENSOR_ADC": blip, "WHEEL_SPEED": blip}
