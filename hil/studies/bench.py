"""`m365-bench`: the ionistor-bank sizing and kinetic-energy tables, and the bench's published
ride results (REFERENCE section 1).

Closed forms: E = C (U1^2 - U2^2) / 2, so C = 2 E / (U1^2 - U2^2) with U1 = 150 V, U2 = 75 V;
E = m v^2 / 2 for the 3000 kg vehicle; the bench bank's 54 V x 1 F energies; the scooter's
kinetic energy at 25 km/h (from the m365-bench preset's masses).

The ride (``RIDE``, the shipped target-speed scenario, SIL through the firmware's frames): the
study reports a mean speed-tracking error of 0.03 m/s (to beat), total energy recovery of about
15 % and electric braking cut off below about 1 m/s, for a bench ride it does not describe.
Tracking is judged on the steady segments (target held for 3 s, above 1 m/s), where a speed
loop's error is its own and not the profile's accelerations; the whole-ride mean is reported
beside it. The cut-off is the firmware's ``regen_fade_end_speed_mps``, set to the study's 1 m/s,
so that row (the lowest speed with regenerative current before each stop) shows the closed loop
honours it, marked derived. Energy recovery depends on the ride: reported, not judged.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Optional

from hil.report import steady_tracking_errors

from .common import Row, add_published, add_trace, balance_row, check, ride_sil, tree_for

STUDY = "bench"
RIDE = "m365-target-speed"
SETTLE_S = 3.0
RECORD_HZ = 100.0
PRESET = "m365-bench"
SIZING = ((30, 73720.0, 8.7372), (60, 293920.0, 34.8350), (90, 596480.0, 70.6939),
          (120, 1018400.0, 120.6993))


def capacitance_f(energy_j: float, u1_v: float, u2_v: float) -> float:
    return 2.0 * energy_j / (u1_v * u1_v - u2_v * u2_v)


def run(tree: Any = None, progress: Optional[Callable[[str], None]] = None,
        traces: Optional[dict] = None) -> list[Row]:
    """The rows; with a ``traces`` dict, also the curves behind them (``common.add_trace``)."""
    tree = tree_for(PRESET, tree)
    rows = []
    for kmh, energy, published in SIZING:
        rows.append(Row(STUDY, f"bank sizing, braking from {kmh} km/h (150 V to 75 V)",
                        "capacitance", published, capacitance_f(energy, 150.0, 75.0), "F", 0.03))
    for kmh, published in ((30, 104200.0), (120, 1667000.0)):
        v = kmh / 3.6
        rows.append(Row(STUDY, f"3000 kg at {kmh} km/h", "kinetic energy", published,
                        0.5 * 3000.0 * v * v, "J", 0.03))
    b = tree.plant.bank
    c = b.cell_capacitance_f / b.series_cells
    u = b.cell_rated_voltage_v * b.series_cells
    rows.append(Row(STUDY, "ionistor bank 20 x 2.7 V 20 F", "stored at rated voltage", 1458.0,
                    0.5 * c * u * u, "J", 0.03))
    rows.append(Row(STUDY, "ionistor bank 20 x 2.7 V 20 F", "usable from rated to half", 1094.0,
                    0.5 * c * (u * u - (u / 2) ** 2), "J", 0.03))
    vc = tree.plant.vehicle
    m = vc.mass_kg + vc.rider_mass_kg
    rows.append(Row(STUDY, f"scooter and rider ({m:g} kg) at 25 km/h", "kinetic energy", 2170.0,
                    0.5 * m * (25 / 3.6) ** 2, "J", 0.03,
                    f"REFERENCE's 2170 J is for a 90 kg total; this preset's is {m:g} kg"))
    if progress is not None:
        progress(f"{RIDE} ride")
    rows += ride_rows(traces)
    if traces is not None:
        _record(traces, tree)
    return rows


@functools.lru_cache(maxsize=1)
def _ride() -> tuple[Any, dict[str, Any], Callable[[str], list[float]]]:
    """The bench ride in SIL: (scenario, summary, signals column getter). Deterministic, so one
    run serves every caller in a process (reproduce with and without traces, the tests)."""
    import tempfile
    from pathlib import Path

    from hil.report import read_columns
    from hil.scenario import load_scenario

    scenario = load_scenario(RIDE)
    with tempfile.TemporaryDirectory(prefix="regen-hil-bench-") as tmp:
        summary = ride_sil(scenario, Path(tmp), RECORD_HZ)
        col = read_columns(Path(tmp) / "signals.csv")
    assert col is not None
    return scenario, summary, col


def ride_rows(traces: Optional[dict] = None) -> list[Row]:
    """The bench ride's tracking error, regen cut-off speed and energy recovery (module notes)."""
    scenario, summary, col = _ride()
    t, speed, target = col("t_s"), col("speed_mps"), col("target_speed_mps")
    current = col("motor_current_a")
    steady = steady_tracking_errors(target, speed, int(SETTLE_S * RECORD_HZ))
    moving = [abs(s - g) for s, g in zip(speed, target) if g > 1.0]
    case = f"{RIDE} ride ({scenario.duration_s:g} s, SIL)"
    steady_mean = sum(steady) / len(steady)
    rows = [
        Row(STUDY, case, f"mean |speed - target| on steady segments ({len(steady)} samples)",
            None, steady_mean, "m/s", 0.0, "target held 3 s, above 1 m/s"),
        check(STUDY, case, "steady tracking error at most the published 0.03 m/s (to beat)",
              steady_mean <= 0.03),
        Row(STUDY, case, "mean |speed - target| over the whole ride while moving", None,
            sum(moving) / len(moving), "m/s", 0.0, "includes the profile's accelerations"),
    ]
    ends = [speed[k] for k in range(1, len(current))
            if current[k - 1] < -0.05 <= current[k] and speed[k] < 2.0]  # regen stops near a stop
    rows.append(Row(STUDY, case, f"speed where electric braking ends (mean of {len(ends)} stops)",
                    1.0, sum(ends) / len(ends), "m/s", 0.03,
                    "the firmware's regen_fade_end_speed_mps is the study's 1 m/s", derived=True))
    out_wh = summary["energy_battery_out_wh"]
    rows.append(Row(STUDY, case, "energy recovered / energy drawn from the battery", 15.0,
                    100.0 * summary["energy_recovered_wh"] / out_wh, "%", 0.0,
                    "REFERENCE: about 15 % on the study's bench ride, not described; not judged",
                    reference="approximate"))
    rows.append(balance_row(STUDY, case, summary["energy_balance_error_pct"], "the ride's summary"))
    if traces is not None:
        panel = f"{RIDE}: speed and the CAN speed target (firmware speed loop)"
        add_trace(traces, panel, "target (SPEED_TARGET)", t, target, "time (s)", "speed (m/s)",
                  kind="reference")
        add_trace(traces, panel, "simulated", t, speed)
        add_published(traces, panel, "published: electric braking ends (1 m/s)", 1.0)
    return rows


def _record(traces: dict, tree: Any) -> None:
    """The closed forms of the rows as curves, with the published figures as markers."""
    kmh = [k for k, _, _ in SIZING]
    panel = "bank sizing: capacitance for braking from a speed (150 V to 75 V)"
    add_trace(traces, panel, "simulated C = 2 E / (U1^2 - U2^2)", kmh,
              [capacitance_f(e, 150.0, 75.0) for _, e, _ in SIZING], "braking from (km/h)",
              "capacitance (F)", group="sim")
    add_published(traces, panel, "published", [p for _, _, p in SIZING], kmh, group="sim")
    panel = "3000 kg vehicle: kinetic energy and the sizing table's energy"
    speeds = [2.0 * i for i in range(66)]
    add_trace(traces, panel, "kinetic energy m v^2 / 2", speeds,
              [0.5 * 3000.0 * (k / 3.6) ** 2 / 1000.0 for k in speeds], "speed (km/h)",
              "energy (kJ)", group="ke")
    add_published(traces, panel, "published kinetic energy", [104.2, 1667.0], [30, 120], group="ke")
    add_trace(traces, panel, "energy to store (sizing table, given)", kmh,
              [e / 1000.0 for _, e, _ in SIZING], group="table")
    b = tree.plant.bank
    c = b.cell_capacitance_f / b.series_cells
    u_rated = b.cell_rated_voltage_v * b.series_cells
    volts = [u_rated * i / 60 for i in range(61)]
    panel = (f"ionistor bank {b.series_cells} x {b.cell_rated_voltage_v:g} V "
             f"{b.cell_capacitance_f:g} F: stored and usable energy")
    add_trace(traces, panel, "stored C U^2 / 2", volts, [0.5 * c * u * u for u in volts],
              "bank voltage U (V)", "energy (J)", group="stored")
    add_published(traces, panel, "published: stored at rated voltage", [1458.0], [u_rated],
                  group="stored")
    add_trace(traces, panel, "usable from rated down to U", volts,
              [0.5 * c * (u_rated ** 2 - u * u) for u in volts], group="usable")
    add_published(traces, panel, "published: usable from rated to half", [1094.0],
                  [u_rated / 2], group="usable")
    vc = tree.plant.vehicle
    m = vc.mass_kg + vc.rider_mass_kg
    speeds = [0.5 * i for i in range(71)]
    panel = f"scooter and rider ({m:g} kg): kinetic energy"
    add_trace(traces, panel, "simulated m v^2 / 2", speeds,
              [0.5 * m * (k / 3.6) ** 2 for k in speeds], "speed (km/h)", "energy (J)", group="ke")
    add_published(traces, panel, "published (90 kg total) at 25 km/h", [2170.0], [25.0],
                  group="ke")
