"""`gokart-regen`: electric go-kart, regeneration on pedal release (REFERENCE section 5).

    T_max(w) = min(T_max, P_max / w),  T_m = throttle T_max(w)
    T_rbs = -fraction T_max(w) with the throttle at zero above regen_min_speed (the study's law)
    F_t = G/r (T_m + T_rbs - b w),  w = v G / r,  F_b = k_b x_b
    m dv/dt = F_t - F_b - F_aero - F_roll - F_grade (no rolling resistance, no reversing at rest)
    battery: P_in = I V_oc - I^2 R_int, SOC integrates I V_oc over the energy capacity.

Motor electrical power: T w / eta driving (P_loss = T w / eta - T w, the study's), and eta T w
back when regenerating (the study gives no generating efficiency; the same eta is used).
Integration: ``plant.vehicle.advance`` with the forces held over ``plant.step_s``; every joule
goes into the ledger, so the balance closes to rounding.

The steady-speed cases are also ridden on the CAN path (:func:`can_path_ride`): plant/scooter.py
with the same drivetrain and battery, and the firmware core with its own gear and the study's
``torque_envelope`` drive law and ``constant_fraction`` regeneration law, exchanging encoded
frames through ``hil.harness.run_sil``. Their rows are the cases marked "(CAN path)".
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional, Sequence

from plant import longitudinal
from plant import vehicle as vehicle_model
from plant.battery import ConstantVoltageBattery
from plant.ledger import Ledger
from plant.rider import Phase

from .common import (Row, add_published, add_trace, balance_row, check,
                     columns, ride_sil, tree_for)

STUDY = "gokart"
PRESET = "gokart-regen"


class Result(NamedTuple):
    t_s: float
    speed_mps: float
    distance_m: float
    soc_pct: float
    stop_time_s: Optional[float]  # first time the kart stood still after moving
    ledger: Ledger
    trace: list[tuple[float, float, float]]  # (t, v, soc) every trace_s (default once a second)


def regen_torque_nm(throttle: float, speed_mps: float, t_max_nm: float, fraction: float,
                    min_speed_mps: float) -> float:
    """The study's regeneration law: -fraction T_max(w) with the throttle released above the
    minimum speed, else 0."""
    if throttle <= 0.0 and speed_mps > min_speed_mps:
        return -fraction * t_max_nm
    return 0.0


#: With ``stop_at_rest``, a run ends this long after the kart comes to rest (the figures show
#: that much after the stop; nothing moves or flows at rest with the throttle released).
REST_TAIL_S = 3.0


def simulate(tree: Any, phases: Sequence[Phase], stop_at_rest: bool = False,
             trace_s: float = 1.0) -> Result:
    """Ride ``phases`` open loop on the study's kart at its fixed step; with ``stop_at_rest``
    the ride ends ``REST_TAIL_S`` after the kart, having moved, comes to rest. ``trace_s``:
    the sample interval of the (time, speed, SOC) trace."""
    p = tree.plant
    vc, dt, bc = p.vehicle, p.drivetrain, p.battery
    # The study's laws are the ones the kart's firmware runs on the CAN path, read from the same
    # parameters (one setting switches both): -coast_fraction T_max(w) above
    # coast_fraction_min_speed_mps, and the friction brake F_b = k_b x_b with k_b the plant's
    # brake force at full pedal; drag_area_m2 is Cd A.
    fw = tree.firmware
    h = p.step_s
    m = vc.mass_kg + vc.rider_mass_kg
    g = vc.gravity_mps2
    gr_over_r = dt.gear_ratio / vc.wheel_radius_m
    eta = dt.motor_efficiency
    battery = ConstantVoltageBattery(bc.constant_ocv_v, bc.internal_resistance_ohm,
                                     bc.energy_capacity_wh, bc.initial_soc_pct, h, bc.soc_by)
    ledger = Ledger()
    v = vc.initial_speed_mps
    ledger.start(0.5 * m * v * v)
    t = x = 0.0
    moved = False
    stop_time = None
    trace = [(0.0, v, battery.soc_frac * 100.0)]
    next_trace = trace_s
    for phase in phases:
        n = int(round(phase.duration_s / h))
        grade_n = longitudinal.grade_n(m, g, phase.grade_pct)
        roll = longitudinal.rolling_n(m, vc.rolling_resistance, g, phase.grade_pct)
        brake_n = p.brake.max_force_n * phase.brake
        for _ in range(n):
            w = v * gr_over_r
            t_max = dt.max_torque_nm
            if dt.max_power_w > 0.0 and w * t_max > dt.max_power_w:
                t_max = dt.max_power_w / w
            t_net = phase.throttle * t_max + regen_torque_nm(
                phase.throttle, v, t_max, fw.coast_fraction, fw.coast_fraction_min_speed_mps)
            t_loss = dt.damping_nm_per_radps * w
            drive_n = gr_over_r * (t_net - t_loss)
            aero = longitudinal.aero_n(v, vc.air_density_kgpm3, vc.drag_area_m2, 1.0)
            rolling = roll if v > 0.0 else 0.0  # the study: no rolling resistance at rest
            vs = vehicle_model.advance(v, drive_n, grade_n, rolling + brake_n, aero, m, h, False)
            dx = vs.distance_m
            shaft_j = gr_over_r * t_net * dx  # motor shaft work (negative regenerating)
            elec_j = shaft_j / eta if shaft_j >= 0.0 else shaft_j * eta
            bat = battery.step(battery.current_for_power_a(elec_j / h))
            ledger.add("battery", bat.chemical_j)
            ledger.add("battery_loss", bat.loss_j)
            ledger.add("motor_loss", elec_j - shaft_j)
            ledger.add("drivetrain_damping", gr_over_r * t_loss * dx)
            ledger.add("rolling", rolling * dx)
            ledger.add("friction_brake", brake_n * dx)
            ledger.add("aero", aero * dx)
            ledger.add("potential", grade_n * dx)
            # Battery terminal energy is P_in h up to the quadratic's rounding; book the gap.
            ledger.add("gap_battery_terminal", bat.terminal_j - elec_j)
            v = vs.speed_mps
            x += dx
            t += h
            moved = moved or v > 0.5
            if moved and v <= 0.0 and stop_time is None:
                stop_time = t
            if t >= next_trace - 0.5 * h:
                trace.append((t, v, battery.soc_frac * 100.0))
                next_trace += trace_s
            if stop_at_rest and stop_time is not None and t >= stop_time + REST_TAIL_S - 0.5 * h:
                break
        if stop_at_rest and stop_time is not None:
            break
    ledger.kinetic_j = 0.5 * m * v * v
    return Result(t, v, x, battery.soc_frac * 100.0, stop_time, ledger, trace)


STEADY = ((0.3, 7.2), (0.6, 10.5), (1.0, 13.7))


#: The CAN path starts with this long at zero throttle: the firmware's safe-start interlock arms
#: only on a released throttle (0.5 s plus two rider frames), so the kart stands still meanwhile.
CAN_ARM_S = 1.0


class CanResult(NamedTuple):
    speed_mps: float  # after duration_s of throttle (CAN_ARM_S + duration_s into the ride)
    soc_pct: float  # the plant's SOC at the same instant
    summary: dict[str, Any]  # the run's summary (faults, energy balance, frames, ...)


def can_path_ride(tree: Any, throttle: float, duration_s: float = 100.0,
                  trace: Optional[list] = None) -> CanResult:
    """Open-loop throttle from standstill on the CAN path: ``hil.harness.run_sil`` (plant and
    firmware over encoded frames) on the go-kart tree, CAN_ARM_S at zero throttle, then
    ``throttle`` for ``duration_s``. A ``trace`` list receives the recorded (t, v, soc) once a
    second, t from the start of the ride."""
    from hil.report import read_columns
    from hil.scenario import Scenario

    period_s = tree.firmware.control_period_s
    end_s = CAN_ARM_S + duration_s
    phases = (Phase(CAN_ARM_S, 0.0), Phase(duration_s, throttle))
    # One control period more, so that the recorder writes the row at the end of the throttle
    # phase (it records each instant before stepping from it).
    scenario = Scenario(f"gokart-throttle-{throttle * 100:.0f}", "built-in:hil.studies.gokart",
                        PRESET, 1, tree, None, phases, end_s + period_s, ())
    with tempfile.TemporaryDirectory(prefix="gokart-can-") as tmp:
        summary = ride_sil(scenario, Path(tmp), 1.0)
        col = read_columns(Path(tmp) / "signals.csv")
    t_s, speed, soc = (col("t_s"), col("speed_mps"), col("soc_pct")) if col else ([], [], [])
    at_end = [k for k, t in enumerate(t_s) if abs(t - end_s) < 0.5 * period_s]
    if trace is not None:
        trace.extend(p for p in zip(t_s, speed, soc) if not (math.isnan(p[1]) or math.isnan(p[2])))
    if not at_end:
        raise RuntimeError(f"the CAN-path ride recorded no row at t = {end_s} s")
    return CanResult(speed[at_end[0]], soc[at_end[0]], summary)


CAN_NOTE = ("plant/scooter.py and the firmware over encoded CAN frames (hil.harness.run_sil); "
            "the firmware's gear, torque_envelope drive law and its 1 % throttle deadband; "
            f"{CAN_ARM_S:g} s at zero throttle first arms the safe start")


def can_rows(tree: Any, progress: Optional[Callable[[str], None]] = None,
             traces: Optional[dict] = None) -> list[Row]:
    """The steady-speed cases on the CAN path, 100 s each as published."""
    rows: list[Row] = []
    for throttle, published in STEADY:
        case = f"throttle {throttle:.0%} for 100 s from rest (CAN path)"
        trace: Optional[list] = [] if traces is not None else None
        res = can_path_ride(tree, throttle, trace=trace)
        if trace:
            t, v, _ = columns([(t - CAN_ARM_S, v, soc) for t, v, soc in trace if t >= CAN_ARM_S])
            add_trace(traces, STEADY_PANEL, f"{throttle:.0%} CAN path", t, v,
                      group=f"{throttle:.0%}", kind="alt")
        s = res.summary
        rows.append(Row(STUDY, case, "speed at 100 s", published, res.speed_mps, "m/s", 0.03,
                        CAN_NOTE))
        rows.append(Row(STUDY, case, "SOC at 100 s", None, res.soc_pct, "%", 0.0))
        rows.append(balance_row(STUDY, case, s["energy_balance_error_pct"], "the run's summary"))
        rows.append(check(STUDY, case, "ride completed without faults or lost frames",
                          s["status"] == "completed" and s["faults"] == 0
                          and s["frames_lost"] == 0))
        if progress:
            progress(case)
    return rows


STEADY_PANEL = "throttle held 100 s from rest: speed (published steady speeds dashed)"
#: The figure's sampling of the runs (``simulate``'s trace_s) when a run records its traces.
TRACE_S = 0.1


def run(tree: Any = None, progress: Optional[Callable[[str], None]] = None,
        traces: Optional[dict] = None) -> list[Row]:
    """The rows; with a ``traces`` dict, also the speed and SOC curves behind them
    (``common.add_trace``)."""
    tree = tree_for(PRESET, tree)
    trace_s = TRACE_S if traces is not None else 1.0
    rows: list[Row] = []
    for throttle, published in STEADY:
        case = f"throttle {throttle:.0%} for 100 s from rest"
        res = simulate(tree, [Phase(100.0, throttle)], trace_s=trace_s)
        t, v, _ = columns(res.trace)
        add_trace(traces, STEADY_PANEL, f"{throttle:.0%} throttle", t, v, "time (s)",
                  "speed (m/s)", group=f"{throttle:.0%}")
        add_published(traces, STEADY_PANEL, f"published {published:g} m/s", published,
                      group=f"{throttle:.0%}")
        rows.append(Row(STUDY, case, "speed at 100 s", published, res.speed_mps, "m/s", 0.03))
        rows.append(Row(STUDY, case, "SOC at 100 s", None, res.soc_pct, "%", 0.0,
                        "the study tabulates SOC depletion; its figures are not in REFERENCE"))
        rows.append(balance_row(STUDY, case, res.ledger.balance_error_pct()))
        if progress:
            progress(case)
    rows.extend(can_rows(tree, progress, traces))
    # Coasting from full speed, with the regeneration law and with it switched off.
    coast = [Phase(100.0, 1.0), Phase(300.0, 0.0)]
    on = simulate(tree, coast, stop_at_rest=True, trace_s=trace_s)
    off_tree = tree._replace(firmware=tree.firmware._replace(coast_fraction=0.0))
    off = simulate(off_tree, coast, stop_at_rest=True, trace_s=trace_s)
    _record_coast(traces, on, off)
    case = "100 s full throttle, then coast to rest"
    for label, res in (("regen", on), ("no regen", off)):
        rows.append(Row(STUDY, f"{case} ({label})", "time to rest after release",
                        None, (res.stop_time_s or res.t_s) - 100.0, "s", 0.0))
        rows.append(Row(STUDY, f"{case} ({label})", "SOC at rest", None, res.soc_pct, "%", 0.0))
        rows.append(balance_row(STUDY, f"{case} ({label})", res.ledger.balance_error_pct()))
    rows.append(check(STUDY, case, "regen stops sooner",
                      (on.stop_time_s or 1e9) < (off.stop_time_s or 1e9)))
    rows.append(check(STUDY, case, "regen ends with more SOC", on.soc_pct > off.soc_pct))
    # Braking at several pedal strengths from the 100 % steady speed (figures kept for checking).
    released_at_m = simulate(tree, [Phase(100.0, 1.0)]).distance_m
    for pedal in (0.25, 0.5, 1.0):
        res = simulate(tree, [Phase(100.0, 1.0), Phase(200.0, 0.0, pedal)], stop_at_rest=True,
                       trace_s=trace_s)
        case = f"100 s full throttle, then brake pedal {pedal:.0%}"
        _record_after_release(traces, BRAKE_PANEL, f"brake pedal {pedal:.0%}", res, "speed (m/s)")
        rows.append(Row(STUDY, case, "stopping distance", None,
                        res.distance_m - released_at_m, "m", 0.0))
        rows.append(balance_row(STUDY, case, res.ledger.balance_error_pct()))
    rows.extend(coast_then_brake_rows(tree, released_at_m, traces, trace_s))
    if progress:
        progress("coast and brake")
    return rows


#: Coast-then-brake profiles after 100 s at full throttle: (coast s, brake pedal). The study's
#: own four profiles are not in REFERENCE; these four span the same kind of case (a short and a
#: long coast, each with a moderate and a full pedal), with the regeneration law on throughout.
COAST_THEN_BRAKE = ((3.0, 0.5), (3.0, 1.0), (10.0, 0.5), (10.0, 1.0))


def coast_then_brake_rows(tree: Any, released_at_m: float, traces: Optional[dict] = None,
                          trace_s: float = 1.0) -> list[Row]:
    """Release the throttle after 100 s, coast (regenerating), then hold the brake pedal to rest:
    stopping distance and time from the release, SOC at rest."""
    rows: list[Row] = []
    for coast_s, pedal in COAST_THEN_BRAKE:
        res = simulate(tree, [Phase(RELEASE_S, 1.0), Phase(coast_s, 0.0),
                              Phase(300.0, 0.0, pedal)], stop_at_rest=True, trace_s=trace_s)
        case = f"100 s full throttle, coast {coast_s:g} s, then brake pedal {pedal:.0%}"
        _record_after_release(traces, COAST_BRAKE_PANEL,
                              f"coast {coast_s:g} s, pedal {pedal:.0%}", res, "speed (m/s)")
        rows.append(Row(STUDY, case, "stopping distance after release", None,
                        res.distance_m - released_at_m, "m", 0.0))
        rows.append(Row(STUDY, case, "time to rest after release", None,
                        (res.stop_time_s or res.t_s) - RELEASE_S, "s", 0.0))
        rows.append(Row(STUDY, case, "SOC at rest", None, res.soc_pct, "%", 0.0))
        rows.append(balance_row(STUDY, case, res.ledger.balance_error_pct()))
    return rows


COAST_PANEL = "after 100 s full throttle, throttle released: coasting speed"
SOC_PANEL = "after 100 s full throttle, throttle released: battery SOC while coasting"
BRAKE_PANEL = "after 100 s full throttle: braking at three pedal strengths (with regen)"
COAST_BRAKE_PANEL = "after 100 s full throttle: coast, then brake (with regen)"
RELEASE_S = 100.0


def _record_after_release(traces: Optional[dict], panel: str, label: str, res: Result,
                          ylabel: str, column: int = 1, before_s: float = 5.0) -> None:
    """The run from ``before_s`` before the release at RELEASE_S to 3 s after the stop."""
    if traces is None:
        return
    end = (res.stop_time_s or res.t_s) + REST_TAIL_S
    pts = [p for p in res.trace if RELEASE_S - before_s <= p[0] <= end]
    add_trace(traces, panel, label, [p[0] for p in pts], [p[column] for p in pts], "time (s)",
              ylabel)


def _record_coast(traces: Optional[dict], on: Result, off: Result) -> None:
    for label, res in (("regen", on), ("no regen", off)):
        _record_after_release(traces, COAST_PANEL, label, res, "speed (m/s)")
        _record_after_release(traces, SOC_PANEL, label, res, "SOC (%)", column=2, before_s=1.0)


def run_scenario(scenario: Any) -> Result:
    """Ride a ``[[phase]]`` scenario on the go-kart model (its tree, with [set] and --set applied)."""
    phases = list(scenario.phases)
    return simulate(scenario.tree, phases)
