"""`ev-speed-pi`: four-wheel EV with a PI speed controller (REFERENCE section 3).

The four wheels are lumped into one (``plant.wheel``: Fz = M g, inertia of all four) on a
Burckhardt dry road; rolling and aero drag Fd = Fr + rho A Cd V^2 / 2 oppose the motion. The
firmware's PI (``firmware.speed_loop.pi_step``) turns the speed error into a wheel-torque
demand; positive drives the DC motor (``plant.dc_machine``) through the ideal controller ratio K
(``plant.boost``: VH = K VL, IH = IL / K) from the 400 V battery; negative regenerates first, and
the friction brake (``plant.friction_brake``, pressure lag) takes what the motor cannot.

The constant-speed runs: what the three published figures say about the reference
-------------------------------------------------------------------------------
Published: "40 km/h reached 0.4 s after the reference", about 233 m in the 40 km/h run and about
349 m in 30 s of the 60 km/h run, braking at 15 s.

1. The reference is not a step. Reaching 40 km/h 0.4 s after a step would take 28 m/s^2, three
   times what a tyre (mu ~ 1.2) can transmit. "0.4 s after the reference" is the lag between the
   reference crossing 40 km/h and the car crossing it, so the reference itself rises.
2. The two distances scale with the set speed: 233 m / 11.11 m/s = 20.97 s and
   349 m / 16.67 m/s = 20.94 s. A car that tracks one reference shape scaled by the set speed
   covers V x (the same time integral) in both runs; the figures agree to 0.15 %, so both runs
   track the same time shape, in the linear (unsaturated) regime. A car that accelerates on a
   torque, current or power limit instead takes a time proportional to V (or V^2) and would
   make the two quotients differ by seconds: e.g. a step reference under the preset's former
   200 A limit gives 225 m and 316 m (-3.4 %, -9.6 %).
3. With the study's "braking at 15 s" read as the reference falling linearly from the set speed
   at 15 s to zero at 30 s (the end of the "30 s" run), ideal tracking of a ramp-up over T_r
   covers V (22.5 s - T_r / 2). The 40 km/h figure gives T_r = 3.06 s, the 60 km/h figure
   independently gives T_r = 3.12 s. This module uses T_r = 3 s (``plant.study.reference_ramp_s``):
   a trapezoid 0 -> V over 3 s, held to 15 s, down to 0 at 30 s. Only one of the two distances is
   therefore an independent check (the 60 km/h one, through the scaling with V); the 40 km/h
   distance fixes T_r and is reported with that note.
4. The stated motor cannot be limited to its rating in the study's model. A 5 kW ceiling on a
   1000 kg car gives at most (2/3) sqrt(2 P / m) t^1.5 = 346 m in 30 s at full power with no
   road load and no braking, less than 349 m; and following a 3 s ramp to 60 km/h needs about
   5.9 kN at the wheel (about 490 A with the preset's gear 15). The study's DC machine
   L di/dt + Kv w + R i = V is limited only by its 400 V supply (stall current V / R = 2000 A),
   so the preset's armature current limit is that, not an assumed 200 A.
5. The 0.4 s lag is set by the PI gains, which the study does not give. The presets carry the
   scooter firmware's speed-loop design over to the car (same closed-loop time constant
   M r / kp = 0.32 s and integral corner ki / kp = 3.3 /s, scaled by mass and wheel radius),
   not a value tuned to 0.4 s. A PI on this plant (an integrator) is a type-2 loop: it follows
   a ramp with no steady lag, so the car crosses 40 km/h with the reference (lag ~0 s) and the
   row stays out of tolerance; a 0.4 s lag needs a slower loop (time constant ~0.4 s with a
   weak integral), which nothing in the study fixes.

Cycles are clipped to what the vehicle can follow.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Optional, Sequence

from firmware.speed_loop import PiState, pi_step

from .common import (Row, add_panel, add_published, add_trace, balance_row, columns, thin,
                     tree_for)
from plant.single_wheel import SingleWheelCar

STUDY = "ev_speed_pi"
PRESET = "ev-speed-pi"


BRAKE_START_S = 15.0
BRAKE_END_S = 30.0


def constant_reference(speed_mps: float, ramp_s: float = 3.0) -> Callable[[float], float]:
    """The constant-speed runs' reference: 0 -> ``speed_mps`` linearly over ``ramp_s``, held,
    then linearly down from 15 s to zero at 30 s (see the module notes)."""
    def ref(t: float) -> float:
        if t < ramp_s:
            return speed_mps * t / ramp_s
        if t < BRAKE_START_S:
            return speed_mps
        return max(0.0, speed_mps * (BRAKE_END_S - t) / (BRAKE_END_S - BRAKE_START_S))
    return ref


def crossing_lag_s(trace: list[tuple[float, float]], ref: Callable[[float], float],
                   speed_mps: float, h: float) -> float:
    """Time between the reference and the car first reaching ``speed_mps``."""
    return time_to_reach(trace, speed_mps) - reference_reaches_s(ref, speed_mps, h)


def reference_reaches_s(ref: Callable[[float], float], speed_mps: float, h: float) -> float:
    """The first step time (step ``h``) at which the reference reaches ``speed_mps``, at the
    latest the start of braking."""
    t_ref = 0.0
    while ref(t_ref) < speed_mps and t_ref < BRAKE_START_S:
        t_ref += h
    return t_ref


def cycle_reference(t_s: Sequence[float], v_mps: Sequence[float]) -> Callable[[float], float]:
    def ref(t: float) -> float:
        i = min(int(t), len(t_s) - 2)
        if t >= t_s[-1]:
            return v_mps[-1]
        f = (t - t_s[i]) / (t_s[i + 1] - t_s[i])
        return v_mps[i] + (v_mps[i + 1] - v_mps[i]) * f
    return ref


def pi_demand_nm(car: SingleWheelCar, pi: PiState, target_mps: float) -> float:
    """One control step of the study's speed loop: the firmware's PI (``pi_step``) turns the
    speed error into a wheel-torque demand, within the machine's drive limit and its regen
    limit plus the friction brake's full torque; parked (target 0, car below 0.05 m/s) it
    only holds, never creeps."""
    st = car.tree.plant.study
    motor_max = car.motor_max_wheel_nm
    demand = pi_step(pi, target_mps - car.v, st.speed_kp_nm_per_mps, st.speed_ki_nm_per_m,
                     car.step_s, -(motor_max + car.brake_full_nm), motor_max)
    if target_mps <= 0.0 and car.v < 0.05:
        demand = min(demand, 0.0)  # parked: the controller holds, never creeps
    return demand


def simulate(tree: Any, ref: Callable[[float], float], duration_s: float) -> dict[str, Any]:
    """The PI (``pi_demand_nm``) following ``ref`` on the stepped car."""
    car = SingleWheelCar(tree)
    h = car.step_s
    pi = PiState()
    t = x = err_sum = recovered = 0.0
    times: list[tuple[float, float]] = []
    for k in range(int(round(duration_s / h))):
        target = ref(t)
        s = car.step(pi_demand_nm(car, pi, target))
        x += s.distance_m
        recovered += max(0.0, -s.battery_power_w) * h
        t = (k + 1) * h
        err_sum += abs(target - s.speed_mps) * h
        times.append((t, s.speed_mps))
    return {"distance_m": x, "trace": times, "ledger": car.ledger, "recovered_j": recovered,
            "mean_abs_error_mps": err_sum / max(t, h), "soc_pct": car.battery.soc_frac * 100.0}


def time_to_reach(trace: list[tuple[float, float]], speed_mps: float) -> float:
    for t, v in trace:
        if v >= speed_mps:
            return t
    return math.inf


def run(tree: Any = None, progress: Optional[Callable[[str], None]] = None,
        traces: Optional[dict] = None) -> list[Row]:
    """The rows; with a ``traces`` dict, also speed against the reference and distance against
    time for the runs (``common.add_trace``)."""
    from hil.scenario import load_profile, load_vehicle

    tree = tree_for(PRESET, tree)
    rows: list[Row] = []
    for panel in (_constant_panel(40.0), _constant_panel(60.0), DISTANCE_PANEL):
        add_panel(traces, panel)  # the figure's order
    ramp_s = tree.plant.study.reference_ramp_s
    notes = {40.0: f"fixes the reference's {ramp_s:g} s ramp-up (module notes, 3): not independent",
             60.0: "independent: checks that the distance scales with the set speed"}
    for kmh, quantity, published, duration in ((40.0, "distance in the run", 233.0, 30.0),
                                               (60.0, "distance in 30 s", 349.0, 30.0)):
        ref = constant_reference(kmh / 3.6, ramp_s)
        res = simulate(tree, ref, duration)
        case = f"constant {kmh:.0f} km/h, braking at 15 s"
        if kmh == 40.0:
            rows.append(Row(STUDY, case, "lag reaching 40 km/h behind the reference", 0.4,
                            crossing_lag_s(res["trace"], ref, kmh / 3.6, tree.plant.step_s), "s",
                            0.03, "set by the PI gains, which the study does not give "
                                  "(module notes, 5): not tuned"))
        _record_constant(traces, kmh, ref, res, published, tree.plant.step_s)
        rows.append(Row(STUDY, case, quantity, published, res["distance_m"], "m", 0.03,
                        notes[kmh], derived=kmh == 40.0))
        rows.append(Row(STUDY, case, "energy regenerated into the battery", None,
                        res["recovered_j"], "J", 0.0))
        rows.append(balance_row(STUDY, case, res["ledger"].balance_error_pct()))
        if progress:
            progress(case)
    udds = load_profile("udds")
    length_km = sum(0.5 * (a + b) * (tb - ta) for a, b, ta, tb in zip(
        udds.speed_mps, udds.speed_mps[1:], udds.t_s, udds.t_s[1:])) / 1000.0
    rows.append(Row(STUDY, "UDDS (fastsim 2.1.2 udds.csv)", "cycle length", 11.99, length_km, "km",
                    0.03, "REFERENCE section 3: 11.99 km"))
    rows.append(Row(STUDY, "UDDS (fastsim 2.1.2 udds.csv)", "cycle length vs fastsim's own figure",
                    12.0, length_km, "km", 0.03, "REFERENCE drive-cycle notes: fastsim copy 12.0 km"))
    rows.append(Row(STUDY, "UDDS (fastsim 2.1.2 udds.csv)", "top speed", 91.25,
                    max(udds.speed_mps) * 3.6, "km/h", 0.03))
    scale = tree.plant.study.cycle_speed_scale
    udds_ref = cycle_reference(udds.t_s, [s * scale for s in udds.speed_mps])
    res = simulate(tree, udds_ref, udds.duration_s)
    _record_udds(traces, udds_ref, res, scale)
    case = "UDDS driven with the PI" + (f" (speeds scaled x{scale})" if scale != 1.0 else "")
    rows.append(Row(STUDY, case, "distance driven", length_km * 1000.0 * scale, res["distance_m"],
                    "m", 0.03, "the cycle's own length (computed from its samples): the PI must "
                               "follow it", reference="computed"))
    rows.append(Row(STUDY, case, "mean speed tracking error", None, res["mean_abs_error_mps"],
                    "m/s", 0.0))
    rows.append(Row(STUDY, case, "energy regenerated into the battery", None,
                    res["recovered_j"], "J", 0.0))
    rows.append(balance_row(STUDY, case, res["ledger"].balance_error_pct()))
    if progress:
        progress(case)
    _, iswara = load_vehicle("ev-iswara")
    res = simulate(iswara, constant_reference(40.0 / 3.6, iswara.plant.study.reference_ramp_s),
                   30.0)
    case = "validation car (920 kg), constant 40 km/h"
    t, v = columns(thin(res["trace"], TRACE_S), 1.0, 3.6)
    add_trace(traces, _constant_panel(40.0), "validation car (ev-iswara, 920 kg)", t, v,
              kind="alt")
    rows.append(Row(STUDY, case, "distance in the run", None, res["distance_m"], "m", 0.0))
    rows.append(balance_row(STUDY, case, res["ledger"].balance_error_pct()))
    return rows


TRACE_S = 0.05  # the figure's sampling of the constant-speed runs
UDDS_TRACE_S = 1.0
UDDS_ZOOM_S = 300.0  # the first part of the cycle, sampled every TRACE_S
DISTANCE_PANEL = "constant-speed runs: distance (published distances as markers)"


def _constant_panel(kmh: float) -> str:
    return f"constant {kmh:.0f} km/h, braking at 15 s: speed and reference"


def _distance(trace: list[tuple[float, float]], h: float) -> list[tuple[float, float]]:
    """(t, x) along a (t, v) trace taken every step h, x the trapezoid sum of v (for the figure;
    the rows use the car's own distance)."""
    out, x, v_prev = [(0.0, 0.0)], 0.0, 0.0
    for t, v in trace:
        x += 0.5 * (v_prev + v) * h
        out.append((t, x))
        v_prev = v
    return out


def _record_constant(traces: Optional[dict], kmh: float, ref: Callable[[float], float],
                     res: dict[str, Any], published_m: float, h: float) -> None:
    if traces is None:
        return
    panel = _constant_panel(kmh)
    pts = thin(res["trace"], TRACE_S)
    t, v = columns(pts, 1.0, 3.6)
    add_trace(traces, panel, "reference", t, [ref(x) * 3.6 for x in t], "time (s)",
              "speed (km/h)", kind="reference")
    add_trace(traces, panel, "simulated (PI)", t, v, group="car")
    if kmh == 40.0:
        t_ref = reference_reaches_s(ref, kmh / 3.6, h)
        add_published(traces, panel, "published: 40 km/h 0.4 s after the reference",
                      [kmh], [t_ref + 0.4], group="car")
    t, x = columns(thin(_distance(res["trace"], h), TRACE_S))
    group = f"{kmh:.0f} km/h"
    add_trace(traces, DISTANCE_PANEL, f"{kmh:.0f} km/h run", t, x, "time (s)", "distance (m)",
              group=group)
    add_published(traces, DISTANCE_PANEL, f"published {published_m:g} m", [published_m],
                  [BRAKE_END_S], group=group)


def _record_udds(traces: Optional[dict], ref: Callable[[float], float], res: dict[str, Any],
                 scale: float) -> None:
    if traces is None:
        return
    name = "UDDS" + (f" x{scale}" if scale != 1.0 else "")
    t, v = columns(thin([p for p in res["trace"] if p[0] <= UDDS_ZOOM_S], TRACE_S), 1.0, 3.6)
    panel = f"{name} driven with the PI, first {UDDS_ZOOM_S:g} s: speed and reference"
    add_trace(traces, panel, "reference (the cycle)", t, [ref(x) * 3.6 for x in t], "time (s)",
              "speed (km/h)", kind="reference")
    add_trace(traces, panel, "simulated (PI)", t, v, group="car")
    t, v = columns(thin(res["trace"], UDDS_TRACE_S), 1.0, 3.6)
    r = [ref(x) * 3.6 for x in t]
    panel = f"{name} driven with the PI, whole cycle (sampled every {UDDS_TRACE_S:g} s)"
    add_trace(traces, panel, "reference (the cycle)", t, r, "time (s)", "speed (km/h)",
              kind="reference")
    add_trace(traces, panel, "simulated (PI)", t, v, group="car")
    panel = f"{name}: tracking error, simulated - reference (sampled every {UDDS_TRACE_S:g} s)"
    add_trace(traces, panel, "speed error", t, [a - b for a, b in zip(v, r)], "time (s)",
              "error (km/h)", group="car")
