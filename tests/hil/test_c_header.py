"""`regen-hil dbc c-header`: cantools' C pack/unpack code for the DBC compiles and round-trips."""

import shutil
import subprocess
import sys

import cantools
import pytest

from hil import codec as C
from hil.c_header import write_c_source
from hil.cli import main
from hil.dbc_check import check

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed")

# Packs an ESC_CMD from physical values, prints the payload, unpacks it and checks every field.
MAIN_C = r"""
#include <stdio.h>
#include <string.h>
#include "scooter.h"

int main(void)
{
    struct scooter_esc_cmd_t cmd;
    struct scooter_esc_cmd_t back;
    uint8_t data[SCOOTER_ESC_CMD_LENGTH];
    int size;
    int i;

    scooter_esc_cmd_init(&cmd);
    cmd.esc_cmd_counter = 7u;
    cmd.supercap_switch = 1u;
    cmd.brake_light = 1u;
    cmd.motor_current_cmd = scooter_esc_cmd_motor_current_cmd_encode(-12.34);
    cmd.supercap_current_cmd = scooter_esc_cmd_supercap_current_cmd_encode(5.5);
    size = scooter_esc_cmd_pack(&data[0], &cmd, sizeof(data));
    if (size != SCOOTER_ESC_CMD_LENGTH) {
        return 1;
    }
    for (i = 0; i < size; i++) {
        printf("%02x", data[i]);
    }
    printf("\n");
    memset(&back, 0xa5, sizeof(back));
    if (scooter_esc_cmd_unpack(&back, &data[0], (size_t)size) != 0) {
        return 2;
    }
    if (back.esc_cmd_counter != 7u || back.supercap_switch != 1u || back.brake_light != 1u
        || back.motor_current_cmd != cmd.motor_current_cmd
        || back.supercap_current_cmd != cmd.supercap_current_cmd) {
        return 3;
    }
    printf("%.2f %.2f\n", scooter_esc_cmd_motor_current_cmd_decode(back.motor_current_cmd),
           scooter_esc_cmd_supercap_current_cmd_decode(back.supercap_current_cmd));
    return 0;
}
"""


# Encodes physical values with the generated per-signal encoders, one raw value per line.
ENCODE_C = r"""
#include <stdio.h>
#include "scooter.h"

static const double motor[] = {MOTOR};
static const double target[] = {TARGET};
static const double soc[] = {SOC};

int main(void)
{
    unsigned i;
    for (i = 0; i < sizeof(motor) / sizeof(motor[0]); i++) {
        printf("%d\n", (int)scooter_esc_cmd_motor_current_cmd_encode(motor[i]));
    }
    for (i = 0; i < sizeof(target) / sizeof(target[0]); i++) {
        printf("%u\n", (unsigned)scooter_speed_target_target_speed_encode(target[i]));
    }
    for (i = 0; i < sizeof(soc) / sizeof(soc[0]); i++) {
        printf("%u\n", (unsigned)scooter_fw_status_soc_estimate_encode(soc[i]));
    }
    return 0;
}
"""


def gcc(*args, cwd):
    result = subprocess.run([GCC, "-std=c99", "-Wall", "-Werror", *args, "-lm"], cwd=cwd,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return result


def test_writes_a_header_and_a_source_named_after_the_database(tmp_path):
    written = write_c_source(tmp_path / "c")
    assert (written.header.name, written.source.name) == ("scooter.h", "scooter.c")
    header = written.header.read_text()
    for message in cantools.database.load_file(str(C.DBC_PATH), strict=True).messages:
        name = message.name.lower()
        assert f"int scooter_{name}_pack(" in header
        assert f"int scooter_{name}_unpack(" in header
    assert '#include "scooter.h"' in written.source.read_text()


def test_cli_prints_the_files_it_wrote(tmp_path, capsys):
    assert main(["dbc", "c-header", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [str(tmp_path / "out" / n)
                     for n in ("scooter.h", "scooter.c", "e2e_p01.h", "e2e_p01.c")]


def test_an_outdir_that_is_a_file_is_a_one_line_error_exit_2(tmp_path, capsys):
    target = tmp_path / "afile"
    target.write_text("")
    assert main(["dbc", "c-header", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(target) in err[0] and "not a folder" in err[0]


@needs_gcc
def test_generated_code_compiles_with_wall_werror(tmp_path):
    write_c_source(tmp_path)
    gcc("-c", "scooter.c", "-o", "scooter.o", cwd=tmp_path)


@needs_gcc
def test_esc_cmd_packed_in_c_round_trips_and_matches_cantools_in_python(tmp_path):
    write_c_source(tmp_path)
    (tmp_path / "main.c").write_text(MAIN_C)
    gcc("main.c", "scooter.c", "-o", "roundtrip", cwd=tmp_path)
    run = subprocess.run([str(tmp_path / "roundtrip")], capture_output=True, text=True,
                         timeout=10)
    assert run.returncode == 0, f"round trip failed with status {run.returncode}"
    payload_hex, physical = run.stdout.splitlines()
    assert physical == "-12.34 5.50"
    db = cantools.database.load_file(str(C.DBC_PATH), strict=True)
    expected = db.encode_message("ESC_CMD", {
        "ESC_CMD_CRC": 0, "ESC_CMD_Counter": 7, "SupercapSwitch": 1, "BrakeLight": 1,
        "MotorCurrentCmd": -12.34, "SupercapCurrentCmd": 5.5})
    assert bytes.fromhex(payload_hex) == expected


# Prints each struct's fields after its _init: the DBC's GenSigStartValue, raw.
INIT_C = r"""
#include <stdio.h>
#include "scooter.h"

int main(void)
{
    struct scooter_sensor_adc_t adc;
    struct scooter_wheel_speed_t wheel;
    struct scooter_rider_input_t rider;
    struct scooter_fw_status_t status;

    scooter_sensor_adc_init(&adc);
    scooter_wheel_speed_init(&wheel);
    scooter_rider_input_init(&rider);
    scooter_fw_status_init(&status);
    printf("%u %u %u %u\n", adc.bus_current_raw, adc.battery_voltage_raw,
           adc.supercap_voltage_raw, adc.supercap_current_raw);
    printf("%u %u %u\n", wheel.hall_period, wheel.hall_edges, wheel.hall_reverse);
    printf("%u %u %u %u\n", rider.throttle_raw, rider.brake_raw, rider.cruise_button,
           rider.kers_level);
    printf("%u %u %u\n", status.state, status.fault_bits, status.soc_estimate);
    return 0;
}
"""


@needs_gcc
def test_the_c_init_functions_set_the_dbcs_start_values(tmp_path):
    write_c_source(tmp_path)
    (tmp_path / "init.c").write_text(INIT_C)
    gcc("init.c", "scooter.c", "-o", "init", cwd=tmp_path)
    run = subprocess.run([str(tmp_path / "init")], capture_output=True, text=True, timeout=10)
    assert run.returncode == 0
    db = cantools.database.load_file(str(C.DBC_PATH), strict=True)

    def starts(name, *signals):
        message = db.get_message_by_name(name)
        return " ".join(str(message.get_signal_by_name(s).raw_initial) for s in signals)

    assert run.stdout.splitlines() == [
        starts("SENSOR_ADC", "BusCurrentRaw", "BatteryVoltageRaw", "SupercapVoltageRaw",
               "SupercapCurrentRaw"),
        starts("WHEEL_SPEED", "HallPeriod", "HallEdges", "HallReverse"),
        starts("RIDER_INPUT", "ThrottleRaw", "BrakeRaw", "CruiseButton", "KersLevel"),
        starts("FW_STATUS", "State", "FaultBits", "SocEstimate")]
    assert run.stdout.splitlines()[:3] == ["833 0 0 833", "65535 0 0", "662 662 0 0"]


@needs_gcc
def test_c_encoders_round_as_cantools_does(tmp_path):
    """Scaled values that do not fall on a raw step (4.18 A is 417.99999 counts of 0.01 A in
    binary floating point) encode to the same raw value in C as in cantools, the Python side's
    encoder: a C node must put the same bytes on the bus for the same command. So do exact
    halves (0.005 A is 0.5 counts, 77.25 % is 154.5 steps of 0.5 %): to even, as Python rounds;
    C's round() took them away from zero (1 and 155 where cantools sends 0 and 154)."""
    motor = [4.18, -0.29, -12.34, 0.07, 1.13, 99.99, -100.0, 0.0, 0.005, -0.045, 0.025, 0.015]
    target = [65.535, 8.333, 0.1, 12.345, 0.0005, 0.0025, 12.3455]
    soc = [77.4, 77.6, 99.9, 0.2, 77.25, 0.25, 50.75]
    c_list = lambda values: ", ".join(repr(v) for v in values)  # noqa: E731
    write_c_source(tmp_path)
    (tmp_path / "encode.c").write_text(ENCODE_C.replace("{MOTOR}", "{" + c_list(motor) + "}")
                                       .replace("{TARGET}", "{" + c_list(target) + "}")
                                       .replace("{SOC}", "{" + c_list(soc) + "}"))
    gcc("encode.c", "scooter.c", "-o", "encode", cwd=tmp_path)
    run = subprocess.run([str(tmp_path / "encode")], capture_output=True, text=True, timeout=10)
    assert run.returncode == 0
    db = cantools.database.load_file(str(C.DBC_PATH), strict=True)

    def raw(message, signal, value):
        msg = db.get_message_by_name(message)
        values = {s.name: 0 for s in msg.signals}
        values[signal] = value
        return msg.decode(msg.encode(values), scaling=False)[signal]

    expected = ([raw("ESC_CMD", "MotorCurrentCmd", v) for v in motor]
                + [raw("SPEED_TARGET", "TargetSpeed", v) for v in target]
                + [raw("FW_STATUS", "SocEstimate", v) for v in soc])
    assert [int(line) for line in run.stdout.split()] == expected


@needs_gcc
def test_c_encoders_clamp_to_the_dbc_range_as_the_codec_does(tmp_path):
    """A value beyond the DBC's range encodes as the end of the range, as hil.codec does, and
    NaN as 0: cantools' encoder converted it as is, so 451 A went out as -204.36 A (a drive
    command as full regen), 128 % as 0 % (256 in 8 bits), and a value beyond int16_t or NaN was
    undefined behaviour (x86 gives 0 or a wrapped value, an ARM core saturates). The codec
    sends NaN as 0 too (it raised cantools' "cannot convert float NaN to integer")."""
    import math

    motor = [451.0, -1300.0, 300.01, 1e6, -1e6, math.inf, -math.inf, math.nan, 300.0]
    target = [70.0, -1.0, 1e12, math.nan]
    soc = [128.0, 101.0, -1.0, -0.3, math.inf, math.nan]
    c_value = {math.inf: "INFINITY", -math.inf: "-INFINITY"}
    c_list = lambda values: ", ".join(  # noqa: E731
        "NAN" if math.isnan(v) else c_value.get(v, repr(v)) for v in values)
    write_c_source(tmp_path)
    (tmp_path / "clamp.c").write_text(
        ENCODE_C.replace("#include <stdio.h>", "#include <math.h>\n#include <stdio.h>")
        .replace("{MOTOR}", "{" + c_list(motor) + "}")
        .replace("{TARGET}", "{" + c_list(target) + "}")
        .replace("{SOC}", "{" + c_list(soc) + "}"))
    gcc("clamp.c", "scooter.c", "-o", "clamp", cwd=tmp_path)
    run = subprocess.run([str(tmp_path / "clamp")], capture_output=True, text=True, timeout=10)
    assert run.returncode == 0
    codec = C.Codec()

    def raw(message, signal, value):
        values = {s.name: 0 for s in codec.messages[message].signals[2:]}  # not CRC, counter
        values[signal] = value
        _, data = codec.encode(message, values, 0)  # clamps to the DBC range
        return codec.messages[message].decode(data, scaling=False)[signal]

    expected = ([raw("ESC_CMD", "MotorCurrentCmd", v) for v in motor]
                + [raw("SPEED_TARGET", "TargetSpeed", v) for v in target]
                + [raw("FW_STATUS", "SocEstimate", v) for v in soc])
    assert expected[:3] == [30000, -30000, 30000] and expected[-6:-2] == [200, 200, 0, 0]
    assert [int(line) for line in run.stdout.split()] == expected


# Reads "<frame id hex> <payload hex> <counter>" lines; prints the CRC of the payload as it is,
# whether it checks, and the payload protected with the counter.
E2E_C = r"""
#include <stdio.h>
#include <string.h>
#include "e2e_p01.h"

int main(void)
{
    unsigned id, counter;
    char hex[64];
    uint8_t data[8];
    while (scanf("%x %63s %u", &id, hex, &counter) == 3) {
        size_t n = strlen(hex) / 2u, i;
        for (i = 0; i < n; i++) {
            unsigned byte;
            sscanf(hex + 2u * i, "%2x", &byte);
            data[i] = (uint8_t)byte;
        }
        printf("%02x %d ", e2e_p01_crc((uint16_t)id, data, n),
               e2e_p01_check((uint16_t)id, data, n));
        e2e_p01_protect((uint16_t)id, data, n, (uint8_t)counter);
        for (i = 0; i < n; i++) {
            printf("%02x", data[i]);
        }
        printf(" %u\n", e2e_p01_next_counter((uint8_t)counter));
    }
    return 0;
}
"""


@needs_gcc
def test_the_c_e2e_helpers_protect_and_check_as_the_firmware_does(tmp_path):
    """Every frame a ride sends, and altered ones, through the C helpers and firmware/e2e.py;
    plus profile 1's published vector (data id 0x123, 8 zero bytes: 0xCC, counter 1: 0x91)."""
    import random

    from firmware import e2e

    write_c_source(tmp_path)
    (tmp_path / "e2e_main.c").write_text(E2E_C)
    gcc("-Wextra", "e2e_main.c", "e2e_p01.c", "-o", "e2e_main", cwd=tmp_path)
    codec = C.Codec()
    rng = random.Random(7)
    cases = [(0x123, bytes(8), 0), (0x123, bytes(8), 1)]
    db = cantools.database.load_file(str(C.DBC_PATH), strict=True)
    for message in db.messages:
        for counter in range(15):
            payload = bytearray(rng.randrange(256) for _ in range(message.length))
            e2e.protect(message.frame_id, payload, counter)
            cases.append((message.frame_id, bytes(payload), (counter + 5) % 15))
            broken = bytearray(payload)
            broken[rng.randrange(1, message.length)] ^= 1 << rng.randrange(8)
            cases.append((message.frame_id, bytes(broken), counter))
    cases.append((codec.ids[C.ESC_CMD], b"\x00", 3))  # too short to check
    lines = "".join(f"{i:x} {d.hex()} {c}\n" for i, d, c in cases)
    run = subprocess.run([str(tmp_path / "e2e_main")], input=lines, capture_output=True,
                         text=True, timeout=10)
    assert run.returncode == 0
    out = run.stdout.splitlines()
    assert len(out) == len(cases)
    for (frame_id, data, counter), line in zip(cases, out):
        crc, ok, protected, following = line.split()
        if len(data) >= 2:
            assert int(crc, 16) == e2e.profile1_crc(frame_id, data[1:])
        assert bool(int(ok)) == e2e.check(frame_id, data)
        expected = bytearray(data)
        if len(data) >= 2:
            e2e.protect(frame_id, expected, counter)
            assert bytes.fromhex(protected) == bytes(expected)
        assert int(following) == e2e.next_counter(counter)
    assert out[0].split()[2][:2] == "cc" and out[1].split()[2][:2] == "91"
    assert sum(line.split()[1] == "1" for line in out) == 7 * 15  # every good frame, no other


GXX = shutil.which("g++")

# A C++ node (an Arduino sketch, an ESP-IDF or STM32Cube C++ file) using the C files compiled as C.
CPP_MAIN = r"""
#include "scooter.h"
#include "e2e_p01.h"

int main()
{
    scooter_esc_cmd_t cmd;
    uint8_t data[SCOOTER_ESC_CMD_LENGTH];
    scooter_esc_cmd_init(&cmd);
    cmd.motor_current_cmd = scooter_esc_cmd_motor_current_cmd_encode(-12.34);
    int size = scooter_esc_cmd_pack(data, &cmd, sizeof(data));
    e2e_p01_protect(SCOOTER_ESC_CMD_FRAME_ID, data, static_cast<size_t>(size), 7u);
    return e2e_p01_check(SCOOTER_ESC_CMD_FRAME_ID, data, sizeof(data)) == 1
        && e2e_p01_counter(data) == 7u ? 0 : 1;
}
"""


@needs_gcc
@pytest.mark.skipif(GXX is None, reason="g++ is not installed")
def test_a_cpp_node_links_against_the_c_files(tmp_path):
    """Both headers declare their functions extern "C" for C++: e2e_p01.h did not, so a C++
    file calling e2e_p01_protect looked for a C++-mangled symbol and failed to link."""
    write_c_source(tmp_path)
    gcc("-c", "scooter.c", "-o", "scooter.o", cwd=tmp_path)
    gcc("-c", "e2e_p01.c", "-o", "e2e_p01.o", cwd=tmp_path)
    (tmp_path / "node.cpp").write_text(CPP_MAIN)
    result = subprocess.run([GXX, "-std=c++17", "-Wall", "-Wextra", "-Werror", "node.cpp",
                             "scooter.o", "e2e_p01.o", "-o", "node", "-lm"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert subprocess.run([str(tmp_path / "node")], timeout=10).returncode == 0


def test_help_says_what_it_writes():
    result = subprocess.run([sys.executable, "-m", "hil", "dbc", "c-header", "--help"],
                            capture_output=True, text=True, timeout=60)
    text = " ".join(result.stdout.split())  # as read, whatever argparse's line breaks
    assert result.returncode == 0 and "usage: regen-hil dbc c-header" in text
    assert "scooter.h" in text and "scooter.c" in text
    assert "--force" in text and "strict load" in text and "-lm" in text


def _bad_dbc(tmp_path, kind):
    text = C.DBC_PATH.read_text()
    if kind == "dlc 99":
        text = text.replace("BO_ 256 ESC_CMD: 6 FW", "BO_ 256 ESC_CMD: 99 FW")
    elif kind == "scale 0":  # cantools' encoder divides by the scale
        text = text.replace("MotorCurrentCmd : 16|16@1- (0.01,0)",
                            "MotorCurrentCmd : 16|16@1- (0,0)")
    elif kind == "no messages":
        text = text[:text.index("BO_ ")]
    else:  # duplicate frame id
        text = text.replace("BO_ 272 SENSOR_ADC", "BO_ 256 SENSOR_ADC")
    path = tmp_path / "bad.dbc"
    path.write_text(text)
    return path


@pytest.mark.parametrize("kind", ["dlc 99", "no messages", "duplicate id", "scale 0"])
def test_a_dbc_that_fails_the_check_writes_nothing_one_line_exit_2(tmp_path, capsys, kind):
    bad = _bad_dbc(tmp_path, kind)
    assert main(["dbc", "check", str(bad)]) == 1
    first_problem = check(bad).problems[0]
    assert first_problem in capsys.readouterr().out.splitlines()
    out = tmp_path / "out"
    assert main(["dbc", "c-header", str(out), "--dbc", str(bad)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and first_problem in err[0] and "no C files written" in err[0], err
    assert captured.out == "" and not out.exists()


def test_an_existing_header_is_refused_without_force_and_replaced_with_it(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["dbc", "c-header", str(out)]) == 0
    (out / "scooter.h").write_text("/* hand-edited */\n")
    capsys.readouterr()
    assert main(["dbc", "c-header", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out / "scooter.h") in err[0] and "--force" in err[0], err
    assert (out / "scooter.h").read_text() == "/* hand-edited */\n"
    assert main(["dbc", "c-header", str(out), "--force"]) == 0
    assert "int scooter_esc_cmd_pack(" in (out / "scooter.h").read_text()
    assert sorted(p.name for p in out.iterdir()) == [  # no temp files
        "e2e_p01.c", "e2e_p01.h", "scooter.c", "scooter.h"]


def test_every_existing_file_is_named_in_the_one_refusal(tmp_path, capsys):
    """A folder with the header and a helper already: both named, not only the first, so one
    look says what --force would replace."""
    (tmp_path / "scooter.h").write_text("/* keep */\n")
    (tmp_path / "e2e_p01.c").write_text("/* keep */\n")
    assert main(["dbc", "c-header", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0], err
    assert str(tmp_path / "scooter.h") in err[0] and str(tmp_path / "e2e_p01.c") in err[0], err
    assert str(tmp_path / "scooter.c") not in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e2e_p01.c", "scooter.h"]


def test_an_existing_source_alone_is_refused_too(tmp_path, capsys):
    (tmp_path / "scooter.c").write_text("int keep;\n")
    assert main(["dbc", "c-header", str(tmp_path)]) == 2
    assert "scooter.c: already exists" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scooter.c"]


def test_another_projects_dbc_without_this_ones_conventions_gets_its_c_files(tmp_path):
    """No cycle times, no E2E signals, no units: `dbc check` lists those as this project's
    conventions, but they do not stop the C generator; a name written twice would."""
    plain = tmp_path / "engine.dbc"
    plain.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\n'
                     'BO_ 256 ENGINE: 2 ECU\n'
                     ' SG_ Rpm : 0|12@1+ (1,0) [0|4000] "" Vector__XXX\n'
                     ' SG_ Hot : 12|1@1+ (1,0) [0|1] "" Vector__XXX\n')
    assert check(plain).problems  # the project's lint has things to say
    written = write_c_source(tmp_path / "out", plain)
    assert written.header.name == "engine.h" and "engine_engine_pack" in written.source.read_text()


def test_a_dbc_whose_name_makes_no_c_identifier_is_refused_in_one_line(tmp_path, capsys):
    """The C prefix is the DBC's file name: `48v.dbc` gave `#ifndef 48V_H` and functions named
    `48v_...`, files gcc cannot compile, written with exit status 0."""
    dbc = tmp_path / "48v.dbc"
    dbc.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\n'
                   'BO_ 256 ENGINE: 2 ECU\n'
                   ' SG_ Rpm : 0|12@1+ (1,0) [0|4000] "" Vector__XXX\n')
    out = tmp_path / "out"
    assert main(["dbc", "c-header", str(out), "--dbc", str(dbc)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"regen-hil: error: {dbc}: ") and err.count("\n") == 1
    assert "48v" in err and "rename it" in err
    assert not out.exists() or not any(out.iterdir())


# Encodes values far past each field of wide.dbc; prints the raw values the encoders give.
WIDE_C = r"""
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include "wide.h"

int main(void)
{
    printf("%" PRIu64 "\n", wide_wide_serial_encode(1e20));
    printf("%" PRId64 "\n", wide_wide_offset_offset_encode(1e19));
    printf("%" PRId64 "\n", wide_wide_offset_offset_encode(-1e19));
    printf("%" PRIu64 "\n", wide_wide_odd_odd_encode(1e300));
    printf("%d\n", (int)wide_wide_odd_huge_encode(INFINITY));
    return 0;
}
"""


@needs_gcc
def test_c_encoders_keep_a_value_inside_a_field_of_more_than_53_bits(tmp_path):
    """A 64-bit field's top is no double (2**64 - 1 rounds to 2**64): its encoder was not
    clamped at all, so 1e20 was undefined behaviour (0 on x86) and 1e19 in a signed field
    came out as its most negative value; a 52-bit field of 0.7 steps came back one raw step
    past its top (2**52, packed as 0); and a scale of 1e308 put `inf`, no C, in the clamp."""
    dbc = tmp_path / "wide.dbc"
    dbc.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\n'
                   'BO_ 256 WIDE: 8 ECU\n'
                   ' SG_ Serial : 0|64@1+ (1,0) [0|0] "" Vector__XXX\n\n'
                   'BO_ 257 WIDE_OFFSET: 8 ECU\n'
                   ' SG_ Offset : 7|64@0- (1,0) [0|0] "" Vector__XXX\n\n'
                   'BO_ 258 WIDE_ODD: 8 ECU\n'
                   ' SG_ Odd : 0|52@1+ (0.7,0) [0|0] "" Vector__XXX\n'
                   ' SG_ Huge : 52|12@1- (1e308,0) [0|0] "" Vector__XXX\n')
    write_c_source(tmp_path, dbc)
    (tmp_path / "wide_main.c").write_text(WIDE_C)
    gcc("wide_main.c", "wide.c", "-o", "wide", cwd=tmp_path)
    run = subprocess.run([str(tmp_path / "wide")], capture_output=True, text=True, timeout=10)
    assert run.returncode == 0
    serial, top, bottom, odd, huge = map(int, run.stdout.split())
    assert (serial, top, bottom) == (2**64 - 2**11, 2**63 - 2**10, -(2**63))  # the last doubles
    assert 2**52 - 3 <= odd <= 2**52 - 1
    assert 0 < huge <= 2
