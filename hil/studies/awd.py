"""`awd-regen`: all-wheel-drive EV, curve-I series brake distribution, LOW/HIGH coast regen
(REFERENCE section 4).

Two axles with rigid wheels (no slip; the study's distribution is about forces), one equal
motor per axle, constant torque below the base speed (628.32 rad/s) and constant power above
it. Driving, both motors share the force equally. Motor losses: constant efficiency both ways.

What the published coast figures say about the vehicle
------------------------------------------------------
LOW: 0.5 m/s^2, 558.91 N on the front axle, 8 % of regen capacity; HIGH: 1.0 m/s^2, 1501.36 N,
21 %. The relations the study states are Newton's law with the pedal released (the front motor
and the road load R together decelerate M) and share = force / capacity.

* F = M a - R, R the same in both modes: M = (1501.36 - 558.91) / 0.5 = 1884.9 kg and
  R = 383.54 N. These two figures are therefore used up: the preset's mass is this derived M
  (the VF8's published curb mass is larger, ~2.5 t; the study evidently used 1885 kg), and the
  coast-force rows reproduce by construction (marked derived). R is a road load at a speed the
  study does not give; the cycles use the preset's own R(v).
* A curve-I front share applied to M a cannot give the ratio 1501.36 / 558.91 = 2.686: it needs
  (b + 0.1 h) / (b + 0.05 h) = 1.343, i.e. a static front share of 3 %. The study's coast
  force is the front motor's whole force, not a curve-I share.
* The shares are of the front motor's rated regen capacity, its constant-torque force
  C = T_max G / r (not the speed-dependent capacity at some quoting speed): 558.91 / 0.08 =
  6986 N and 1501.36 / 0.21 = 7149 N agree within the percentages' rounding, one C =
  (558.91 + 1501.36) / 0.29 = 7104 N. With T_max = 130 kW / 628.32 rad/s = 206.9 N m and the
  assumed r = 0.37 m this fixes the preset's gear 12.7, so the share rows are consistency checks
  of that derivation (marked derived), not independent.

Assumed (not in REFERENCE): r = 0.37 m, Crr, Cd, A, CG 1.45 m / 1.50 m / 0.6 m, motor
efficiency 0.9, no auxiliary load. Derived: M = 1884.9 kg, G = 12.7.

The driver: the mode bounds regeneration
----------------------------------------
The driver follows the cycle trace exactly. Wherever the trace needs a braking force, the front
motor regenerates first, up to the mode's budget ``coast_force_n`` = max(0, M a_mode - R(v)),
limited by the motor's capacity at that speed; a gentle deceleration below the budget is
regenerated entirely (the driver partly releases the accelerator). Beyond the budget the rest is
friction: ``firmware.brake_distribution.distribute`` with both motors' regen limits at 0 (the
pedal's share is hydraulic once the mode's regeneration is used), i.e. split by beta. The rear
motor does not regenerate in this reading.

This reading is chosen because it is the one in which the mode can change the energy at all:
with full motor capacity behind the brake pedal (regeneration first, as the series strategy
says), a driver following the trace regenerates the same in LOW and HIGH, and the published
+11.2 % range gain of HIGH over LOW would have no cause. It is a reading, not a stated model.
Nothing is tuned to the ranges, which also depend on the assumed efficiency and drag and on the
absent auxiliary load.

The ranges hinge on the mass
----------------------------
The coast figures fix M = 1885 kg; a VF8's own curb mass is nearer 2.4-2.5 t (not in REFERENCE).
Ridden with 2460 kg instead (``plant.vehicle.mass_kg``, all else unchanged) the same model gives
WLTP ranges of 466/518 km and a HIGH-over-LOW gain of +11.2 % (published 481/535 km, +11.2 %);
with 1885 kg, 544/598 km and +9.9 %. The published ranges look like those of a heavier car than
the one the coast figures describe. The preset keeps the derived mass: picking the mass that
lands on the ranges would be fitting it to them.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple, Optional, Sequence

from firmware.brake_distribution import distribute
from plant import longitudinal
from plant.ledger import Ledger
from plant.two_axle import motor_force_capacity_n, road_load_n

from .common import Row, add_panel, add_trace, balance_row, check, tree_for

STUDY = "awd"
PRESET = "awd-regen"


class BrakeSplit(NamedTuple):
    regen_n: float  # front motor, at the tyre
    front_friction_n: float
    rear_friction_n: float


def coast_force_n(tree: Any, mode: str, v: float) -> float:
    """The front motor's force with the pedal released in ``mode`` at speed ``v``: M a - R(v)."""
    p = tree.plant
    m = p.vehicle.mass_kg + p.vehicle.rider_mass_kg
    a = p.study.coast_low_decel_mps2 if mode == "LOW" else p.study.coast_high_decel_mps2
    return max(0.0, m * a - road_load_n(tree, v))


def brake_split(tree: Any, mode: str, speed_mps: float, brake_n: float,
                capacity_n: float) -> BrakeSplit:
    """Split a braking demand ``brake_n`` (N, >= 0) at ``speed_mps``: the coast mode's
    regeneration first (its budget ``coast_force_n``, within one motor's ``capacity_n``),
    friction beyond it over the axles by curve I and beta (``firmware.brake_distribution``)."""
    p = tree.plant
    vc, ax = p.vehicle, p.axles
    budget = min(coast_force_n(tree, mode, speed_mps), capacity_n)
    regen = min(max(0.0, brake_n), budget)
    if brake_n <= regen:
        return BrakeSplit(regen, 0.0, 0.0)
    f = distribute(brake_n - regen, vc.mass_kg + vc.rider_mass_kg, ax.cg_to_front_m,
                   ax.cg_to_rear_m, ax.cg_height_m, 0.0, 0.0, p.study.hydraulic_front_ratio,
                   vc.gravity_mps2)
    return BrakeSplit(regen, f.front_friction_n, f.rear_friction_n)


def rated_capacity_n(tree: Any) -> float:
    """One motor's rated regen capacity (N at the tyre): the constant-torque force T_max G / r."""
    dt, vc = tree.plant.drivetrain, tree.plant.vehicle
    return dt.max_torque_nm * dt.gear_ratio / vc.wheel_radius_m


def route(t_s: Sequence[float], v_mps: Sequence[float]) -> tuple[list[float], list[float]]:
    """The cycle as positions and speeds, standstills dropped (zero-length segments)."""
    xs, vs = [0.0], [v_mps[0]]
    x = 0.0
    for i in range(len(t_s) - 1):
        dx = 0.5 * (v_mps[i] + v_mps[i + 1]) * (t_s[i + 1] - t_s[i])
        if dx <= 0.0:
            vs[-1] = v_mps[i + 1]
            continue
        x += dx
        xs.append(x)
        vs.append(v_mps[i + 1])
    return xs, vs


class TraceForce(NamedTuple):
    v1_mps: float  # the speed reached: the trace's, unless the motors cannot follow it
    need_n: float  # the force at the tyres that takes the car there (+ drive, - brake)
    aero_n: float  # drag at the mean speed, held over the stretch
    capacity_n: float  # one motor's force capacity (at the higher of the two speeds)
    clipped: bool  # the trace asked for more than both motors give


def trace_force(tree: Any, v_mps: float, v1_mps: float, dx_m: float, roll_n: float,
                climb_n: float = 0.0) -> TraceForce:
    """The driver following the trace: the force that takes the car from ``v_mps`` to
    ``v1_mps`` over ``dx_m`` (> 0) against rolling ``roll_n``, drag at the mean speed and the
    grade's ``climb_n`` (dKE = F dx exactly), clipped to both motors' capacity (the speed then
    reached instead). ``drive_cycle`` and the profile ride (``profile_ride``) both follow
    with it."""
    p = tree.plant
    vc, ax = p.vehicle, p.axles
    m = vc.mass_kg + vc.rider_mass_kg
    v, v1, dx = v_mps, v1_mps, dx_m
    aero = longitudinal.aero_n(0.5 * (v + v1), vc.air_density_kgpm3, ax.drag_coefficient,
                               ax.frontal_area_m2)
    need = 0.5 * m * (v1 * v1 - v * v) / dx + roll_n + aero + climb_n
    cap = motor_force_capacity_n(tree, max(v, v1))
    clipped = need > 2.0 * cap
    if clipped:  # the vehicle cannot follow: clip to its capacity
        need = 2.0 * cap
        v1 = math.sqrt(max(0.0, v * v + 2.0 * dx * (need - roll_n - aero - climb_n) / m))
        aero = longitudinal.aero_n(0.5 * (v + v1), vc.air_density_kgpm3,
                                   ax.drag_coefficient, ax.frontal_area_m2)
        need = 0.5 * m * (v1 * v1 - v * v) / dx + roll_n + aero + climb_n
    return TraceForce(v1, need, aero, cap, clipped)


def drive_cycle(tree: Any, t_s: Any, v_mps: Any, mode: str) -> dict[str, Any]:
    """Energies over one cycle, the driver following the trace (module notes).

    ``segments`` lists, per route segment, (v_mean, brake_n, regen_n, friction_n, budget_n):
    the braking force the trace needs (0 when driving), what the front motor regenerates, the
    friction brakes' part and the mode's regeneration budget there.
    """
    p = tree.plant
    vc, dt = p.vehicle, p.drivetrain
    m = vc.mass_kg + vc.rider_mass_kg
    g = vc.gravity_mps2
    eta = dt.motor_efficiency
    xs, target = route(t_s, v_mps)
    ledger = Ledger()
    ledger.start(0.5 * m * target[0] ** 2)
    traction = regen = regen_wheel = braking = 0.0
    clipped = 0
    segments: list[tuple[float, float, float, float, float]] = []
    v = target[0]
    roll_n = longitudinal.rolling_n(m, vc.rolling_resistance, g, 0.0)
    for i in range(len(xs) - 1):
        dx = xs[i + 1] - xs[i]
        f = trace_force(tree, v, target[i + 1], dx, roll_n)
        v1, need, aero, cap = f.v1_mps, f.need_n, f.aero_n, f.capacity_n
        clipped += f.clipped
        v_mean = 0.5 * (v + v1)
        budget = min(coast_force_n(tree, mode, v_mean), cap)
        if need >= 0.0:
            wheel_j = need * dx
            traction += wheel_j / eta
            ledger.add("battery", wheel_j / eta)
            ledger.add("motor_loss", wheel_j / eta - wheel_j)
            segments.append((v_mean, 0.0, 0.0, 0.0, budget))
        else:
            brake_n = -need
            split = brake_split(tree, mode, v_mean, brake_n, cap)  # the mode's regen first
            regen_n = split.regen_n
            friction_n = split.front_friction_n + split.rear_friction_n
            braking += brake_n * dx
            wheel_j = regen_n * dx
            regen_wheel += wheel_j
            regen += wheel_j * eta
            ledger.add("battery", -wheel_j * eta)
            ledger.add("motor_loss", wheel_j * (1.0 - eta))
            ledger.add("friction_brake", friction_n * dx)
            segments.append((v_mean, brake_n, regen_n, friction_n, budget))
        ledger.add("rolling", roll_n * dx)
        ledger.add("aero", aero * dx)
        v = v1
    ledger.kinetic_j = 0.5 * m * v * v
    dist_km = xs[-1] / 1000.0
    net_j = traction - regen
    return {"ledger": ledger, "traction_j": traction, "regen_j": regen, "net_j": net_j,
            "braking_j": braking, "regen_wheel_j": regen_wheel, "distance_km": dist_km,
            "clipped_steps": clipped, "segments": segments,
            "range_km": dt_range_km(tree, net_j, dist_km)}


def dt_range_km(tree: Any, net_j: float, dist_km: float) -> float:
    capacity_j = tree.plant.battery.energy_capacity_wh * 3600.0
    return capacity_j / (net_j / dist_km) if net_j > 0.0 else float("inf")


# The driver follows the trace exactly: each segment's force is worked out from its speed
# change (dKE = F dx), so this balance checks the ledger's sums, not an integration.
BOOKKEEPING_NOTE = ("<= 0.1, bookkeeping only: the forces are worked out from the cycle's "
                    "speed changes, so this checks the ledger's sums, not an integration")

COAST_FIGURES = (("LOW", 0.5, 558.91, 0.08), ("HIGH", 1.0, 1501.36, 0.21))


def implied_vehicle() -> tuple[float, float, float]:
    """(M, R, C) from the published coast figures: F = M a - R in both modes, and the front
    capacity C = sum F / sum share (see the module notes)."""
    (_, a_lo, f_lo, s_lo), (_, a_hi, f_hi, s_hi) = COAST_FIGURES
    m = (f_hi - f_lo) / (a_hi - a_lo)
    return m, m * a_lo - f_lo, (f_lo + f_hi) / (s_lo + s_hi)


def run(tree: Any = None, progress: Optional[Callable[[str], None]] = None,
        traces: Optional[dict] = None) -> list[Row]:
    """The rows; with a ``traces`` dict, also the WLTC energies against distance and the
    per-cycle figures as bars (``common.add_trace``)."""
    from hil.scenario import load_profile

    tree = tree_for(PRESET, tree)
    rows: list[Row] = []
    m_implied, r_implied, c_implied = implied_vehicle()
    p = tree.plant
    m = p.vehicle.mass_kg + p.vehicle.rider_mass_kg
    c_rated = rated_capacity_n(tree)
    rows.append(Row(STUDY, "coast figures", "mass implied by F = M a - R (both modes)", None,
                    m_implied, "kg", 0.0, f"preset uses {m:g} kg"))
    rows.append(Row(STUDY, "coast figures", "road load implied (speed not given)", None,
                    r_implied, "N", 0.0))
    rows.append(Row(STUDY, "coast figures", "front regen capacity implied by the shares", None,
                    c_implied, "N", 0.0, f"LOW 6986 N, HIGH 7149 N: consistent within rounding; "
                                         f"preset's T_max G / r = {c_rated:.0f} N"))
    for mode, a, published, share in COAST_FIGURES:
        force = m * a - r_implied
        rows.append(Row(STUDY, f"coast regen {mode}", "front-axle coast force", published, force,
                        "N", 0.03, "the two forces fix M and R: preset mass x a - R",
                        derived=True))
        rows.append(Row(STUDY, f"coast regen {mode}", "share of the front motor's rated capacity",
                        share, force / c_rated, "1", 0.03,
                        f"rated capacity T_max G / r = {c_rated:.0f} N; the shares fix G",
                        derived=True))
    per_cycle: dict[str, dict[str, Any]] = {}
    for cycle in ("wltc-class3", "udds", "hwfet", "us06"):
        prof = load_profile(cycle)
        for mode in ("LOW", "HIGH"):
            res = drive_cycle(tree, prof.t_s, prof.speed_mps, mode)
            per_cycle[f"{cycle}/{mode}"] = res
            if cycle == "wltc-class3":
                _record_wltc(traces, tree, prof, mode, res)
            case = f"{cycle}, coast {mode}"
            rows.append(Row(STUDY, case, "energy regenerated per 100 km", None,
                            res["regen_j"] / 3.6e6 / res["distance_km"] * 100.0, "kWh", 0.0,
                            f"{res['clipped_steps']} segments clipped to the motors' capacity"
                            if res["clipped_steps"] else ""))
            rows.append(Row(STUDY, case, "share of the braking at the wheels regenerated", None,
                            res["regen_wheel_j"] / res["braking_j"] if res["braking_j"] > 0.0
                            else 0.0, "1", 0.0,
                            "the rest is friction (the mode's budget is used)"))
            rows.append(balance_row(STUDY, case, res["ledger"].balance_error_pct(),
                                    BOOKKEEPING_NOTE))
        if progress:
            progress(cycle)
    low, high = per_cycle["wltc-class3/LOW"], per_cycle["wltc-class3/HIGH"]
    for mode, published, res in (("LOW", 481.0, low), ("HIGH", 535.0, high)):
        off = res["range_km"] / published - 1.0
        rows.append(Row(STUDY, f"WLTP (WLTC class 3), {mode}", "range", published,
                        res["range_km"], "km", 0.03,
                        f"{100 * abs(off):.0f} % {'high' if off > 0 else 'low'}: consistent with "
                        "a consumption term the study does not give (auxiliary load, drivetrain "
                        "efficiency); assumed motor efficiency and drag, not tuned"))
    gain = high["range_km"] / low["range_km"] - 1.0
    rows.append(Row(STUDY, "WLTP (WLTC class 3)", "range gain HIGH over LOW", 0.112, gain, "1",
                    0.03, f"{'the published' if gain > 0 else 'the opposite'} sign, "
                          f"{100 * abs(gain / 0.112 - 1):.0f} % from the published gain: the "
                          "mode bounds regeneration (module notes)"))
    for cycle in ("wltc-class3", "udds", "hwfet", "us06"):
        rows.append(check(STUDY, cycle, "HIGH recovers more than LOW",
                          per_cycle[f"{cycle}/HIGH"]["regen_j"] > per_cycle[f"{cycle}/LOW"]["regen_j"]))
    per100 = {c: per_cycle[f"{c}/HIGH"]["regen_j"] / per_cycle[f"{c}/HIGH"]["distance_km"]
              for c in ("udds", "hwfet", "wltc-class3", "us06")}
    rows.append(check(STUDY, "all cycles, HIGH", "city (UDDS) recovers the most per 100 km",
                      max(per100, key=per100.__getitem__) == "udds"))
    rows.append(check(STUDY, "all cycles, HIGH", "highway (HWFET) recovers the least per 100 km",
                      min(per100, key=per100.__getitem__) == "hwfet"))
    _record_cycles(traces, per_cycle)
    return rows


WLTC_PANEL = "WLTC class 3: energy into the battery from regeneration, cumulative"
WLTC_BRAKE_PANEL = "WLTC class 3: braking energy at the wheels, regenerated vs friction"
CYCLES = ("udds", "wltc-class3", "hwfet", "us06")


def _record_wltc(traces: Optional[dict], tree: Any, prof: Any, mode: str,
                 res: dict[str, Any]) -> None:
    """Cumulative regenerated energy against distance, from ``drive_cycle``'s segments."""
    if traces is None:
        return
    add_panel(traces, WLTC_PANEL)
    add_panel(traces, WLTC_BRAKE_PANEL)
    xs, _ = route(prof.t_s, prof.speed_mps)
    eta = tree.plant.drivetrain.motor_efficiency
    km, regen, wheel, braking, friction = [0.0], [0.0], [0.0], [0.0], [0.0]
    for i, seg in enumerate(res["segments"]):
        dx = xs[i + 1] - xs[i]
        km.append(xs[i + 1] / 1000.0)
        regen.append(regen[-1] + seg[2] * dx * eta / 3.6e6)
        wheel.append(wheel[-1] + seg[2] * dx / 3.6e6)
        braking.append(braking[-1] + seg[1] * dx / 3.6e6)
        friction.append(friction[-1] + seg[3] * dx / 3.6e6)
    add_trace(traces, WLTC_PANEL, f"coast {mode}", km, regen, "distance (km)",
              "energy (kWh)", group=mode)
    if mode == "LOW":  # the same trace in both modes: the braking it needs is the same
        add_trace(traces, WLTC_BRAKE_PANEL, "braking the trace needs (both modes)", km, braking,
                  "distance (km)", "energy at the wheels (kWh)", kind="reference")
    add_trace(traces, WLTC_BRAKE_PANEL, f"regenerated, coast {mode}", km, wheel, group=mode)
    add_trace(traces, WLTC_BRAKE_PANEL, f"friction, coast {mode}", km, friction, group=mode,
              kind="alt")


def _record_cycles(traces: Optional[dict], per_cycle: dict[str, dict[str, Any]]) -> None:
    if traces is None:
        return
    panel = "energy regenerated into the battery per 100 km, by cycle and coast mode"
    for mode in ("LOW", "HIGH"):
        add_trace(traces, panel, f"coast {mode}", CYCLES,
                  [per_cycle[f"{c}/{mode}"]["regen_j"] / 3.6e6
                   / per_cycle[f"{c}/{mode}"]["distance_km"] * 100.0 for c in CYCLES],
                  "", "kWh per 100 km", kind="bar", group=mode)
    panel = "WLTP (WLTC class 3) range: simulated and published"
    add_trace(traces, panel, "simulated", ["LOW", "HIGH"],
              [per_cycle[f"wltc-class3/{m}"]["range_km"] for m in ("LOW", "HIGH")], "coast mode",
              "range (km)", kind="bar", group="sim")
    add_trace(traces, panel, "published", ["LOW", "HIGH"], [481.0, 535.0], kind="published_bar")
    low, high = (per_cycle[f"wltc-class3/{m}"]["range_km"] for m in ("LOW", "HIGH"))
    add_panel(traces, panel, note=f"gain HIGH over LOW: simulated {100 * (high / low - 1):+.1f} %, "
                                  "published +11.2 %")
