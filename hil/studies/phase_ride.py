"""Open-loop ``[[phase]]`` rides on the study plants (``single_wheel``, ``two_axle``).

``regen-hil sil`` sends a scenario whose vehicle has one of these layouts here: the EV, HEV and
AWD presets have no CAN firmware node (their controllers are the studies' laws, not the
scooter's frames), so the ride runs in one process on the same plant code the studies use, with
the firmware's laws where the study has one. Lever positions are fractions of full travel,
and the brake overrides the throttle, as in the scooter firmware (``firmware.controller``): in
any step with the brake above zero the throttle is not applied (signals.csv still records the
lever as set):

* ``single_wheel`` (``ev-speed-pi``, ``ev-iswara``, ``hev-brake``; ``plant.single_wheel.SingleWheelCar``):
  throttle = that fraction of the DC machine's current limit; brake = that fraction of the
  friction brake's full torque (1.5 Kc Kb) as a wheel braking-torque request, regenerated
  first within what the machine can generate (its current limit, the back-EMF: the battery
  never feeds a braking machine, and a full battery takes nothing), the rest by the friction
  brake; with ``study.brake_slip_control`` the request first passes the firmware's
  ``SlipController`` (target ``study.target_slip``), as in the HEV study.
* ``two_axle`` (``awd-regen``; ``plant.two_axle.TwoAxleCar``): see ``_TwoAxle``.

It writes ``signals.csv`` (at ``record_hz``), ``summary.json`` (energies by flow and
``energy_balance_error_pct``) and ``run.png``, like a scooter run minus the bus.
"""

from __future__ import annotations

import csv
import math
import time
from contextlib import nullcontext
from pathlib import Path
from typing import Any, Callable, Optional

from firmware.slip_control import SlipController
from hil.recorder import write_json
from hil.scenario import ride_record, scenario_ref
from plant.ledger import Ledger
from plant.rider import PhaseRider


LAYOUTS = ("single_wheel", "two_axle")

COLUMNS = ("t_s", "speed_mps", "distance_m", "throttle", "brake", "grade_pct",
           "drive_force_n", "friction_force_n", "battery_current_a", "battery_power_w", "soc_pct",
           "wheel_speed_radps", "slip", "machine_current_a")


class _Adapter:
    """Lever positions to a study car's actuators; the car's step, speed and ledger."""

    def __init__(self, car: Any):
        self.car = car
        self.step_s = car.step_s
        self.ledger = car.ledger

    @property
    def speed_mps(self) -> float:
        return float(self.car.v)


class _SingleWheel(_Adapter):
    """Phase commands to wheel-torque demands on ``SingleWheelCar``."""

    def __init__(self, tree: Any):
        from plant.single_wheel import SingleWheelCar

        super().__init__(SingleWheelCar(tree))
        st, tc = tree.plant.study, tree.plant.tyre
        self.radius_m = tree.plant.vehicle.wheel_radius_m
        self.slip: Optional[SlipController] = None
        if st.brake_slip_control:
            self.slip = SlipController(st.slip_kp_nm, st.slip_ki_nm_per_s, st.target_slip, 0.0,
                                       self.car.brake_full_nm, tc.slip_eps_mps)

    def step(self, throttle: float, brake: float, grade_pct: float) -> dict[str, float]:
        car = self.car
        if brake > 0.0:  # the brake overrides the throttle, as in the scooter firmware
            throttle = 0.0
        request_nm = brake * car.brake_full_nm
        if self.slip is not None and request_nm > 0.0:
            request_nm = self.slip.update(car.w * self.radius_m, car.v, request_nm, self.step_s)
        # The machine brakes first; like the friction brake (Tb min(1, w / theta)) its share
        # fades to zero with the wheel, so a held pedal stops the car and never reverses it.
        fade = max(0.0, min(1.0, car.w / car.brake.theta_radps))
        regen_nm = min(request_nm, car.motor_max_wheel_nm) * fade
        s = car.step(throttle * car.motor_max_wheel_nm - regen_nm, grade_pct,
                     friction_demand_nm=request_nm - regen_nm)
        return single_wheel_row(s, self.radius_m)


def single_wheel_row(s: Any, radius_m: float) -> dict[str, float]:
    """A ``SingleWheelCar`` step as signals.csv's columns (``COLUMNS``): forces at the tyre
    (held over the step), slip as the studies define it, (v - w r) / max(v, w r), positive
    while braking, of the speeds the step ends at (the row's)."""
    return {"speed_mps": s.speed_mps, "distance_m": s.distance_m,
            "drive_force_n": s.motor_wheel_torque_nm / radius_m,
            "friction_force_n": abs(s.friction_torque_nm) / radius_m,  # against the turning
            "battery_current_a": s.battery_current_a, "battery_power_w": s.battery_power_w,
            "soc_pct": s.soc_pct, "wheel_speed_radps": s.wheel_speed_radps,
            "slip": 0.0 - s.slip, "machine_current_a": s.motor_current_a}


def start_row(car: Any) -> dict[str, float]:
    """A study car's state before its first step (signals.csv's t = 0 row): its speed and
    starting SOC, no current or force yet; on ``SingleWheelCar`` the wheel rolling with the car
    (slip 0) and no armature current."""
    from plant.single_wheel import SingleWheelCar

    row = {"speed_mps": float(car.v), "drive_force_n": 0.0, "friction_force_n": 0.0,
           "battery_current_a": 0.0, "battery_power_w": 0.0}
    if isinstance(car, SingleWheelCar):
        return {**row, "soc_pct": car.battery.soc_frac * 100.0,
                "wheel_speed_radps": float(car.w), "slip": 0.0,
                "machine_current_a": car.machine.current_a}
    return {**row, "soc_pct": car.soc_frac * 100.0}


class _TwoAxle(_Adapter):
    """Phase commands to tyre forces on ``TwoAxleCar``: the throttle is that fraction of both
    motors' capacity at this speed, shared equally (not applied while the brake is above
    zero); with it released the coast mode's regeneration (``awd.coast_force_n``, front
    motor) applies. The brake adds that fraction of M g (full pedal: 1 g) to the braking
    demand, and a demand with the pedal pressed follows
    the published series strategy (``firmware.brake_distribution.distribute``): curve I over
    the axles, each motor regenerating its share up to its capacity at this speed, friction
    only beyond it (split by beta where both axles need it). At rest or rolling backwards
    there is nothing to regenerate: the pedal's demand is the friction brakes', which hold."""

    PEDAL_FULL_DECEL_G = 1.0

    def __init__(self, tree: Any):
        from plant.two_axle import TwoAxleCar

        super().__init__(TwoAxleCar(tree))
        self.tree = tree
        self.mode = tree.plant.study.coast_mode

    def step(self, throttle: float, brake: float, grade_pct: float) -> dict[str, float]:
        from firmware.brake_distribution import distribute

        from .awd import brake_split, coast_force_n

        car, tree = self.car, self.tree
        if brake > 0.0:  # the brake overrides the throttle, as in the scooter firmware
            throttle = 0.0
        p = tree.plant
        vc, ax = p.vehicle, p.axles
        v0 = car.v
        cap = car.motor_capacity_n()
        m, g = car.mass_kg, vc.gravity_mps2
        pedal = m * g * self.PEDAL_FULL_DECEL_G * brake
        regen = rear_regen = front_friction = rear_friction = 0.0
        if v0 > 0.0:
            coast = 0.0 if throttle > 0.0 else min(coast_force_n(tree, self.mode, v0), cap)
            if pedal > 0.0:  # series strategy: regeneration first, friction beyond capacity
                f = distribute(pedal + coast, m, ax.cg_to_front_m, ax.cg_to_rear_m,
                               ax.cg_height_m, cap, cap, p.study.hydraulic_front_ratio, g)
                regen, front_friction, rear_regen, rear_friction = f[:4]
            elif coast > 0.0:  # pedal released: the mode's regeneration, front motor
                regen, front_friction, rear_friction = brake_split(tree, self.mode, v0, coast,
                                                                   cap)
        elif pedal > 0.0:  # at rest or rolling backwards: the friction brakes hold
            f = distribute(pedal, m, ax.cg_to_front_m, ax.cg_to_rear_m, ax.cg_height_m, 0.0,
                           0.0, p.study.hydraulic_front_ratio, g)
            front_friction, rear_friction = f.front_friction_n, f.rear_friction_n
        return car.step(throttle * 2.0 * cap, regen, front_friction, rear_friction, grade_pct,
                        rear_regen_n=rear_regen)


def _car(tree: Any) -> Any:
    return (_SingleWheel if tree.plant.layout == "single_wheel" else _TwoAxle)(tree)


def ride(scenario: Any, out_dir: Optional[Path], record_hz: float,
         progress: Optional[Callable[[int, int], None]] = None, plot: bool = True
         ) -> dict[str, Any]:
    """Ride ``scenario``'s phases on its study plant; write the run folder (none for
    ``out_dir`` None: a sweep's case; no run.png for ``plot`` False); return the summary."""
    car = _car(scenario.tree)
    rider = PhaseRider(scenario.phases)

    def step(t: float) -> dict[str, float]:
        cmd = rider.command(t, car.speed_mps, car.step_s, 0.0)  # phases go by time alone
        s = car.step(cmd.throttle, cmd.brake, cmd.grade_pct)
        return {"throttle": cmd.throttle, "brake": cmd.brake, "grade_pct": cmd.grade_pct, **s}

    start = rider.command(0.0, car.speed_mps, car.step_s, 0.0)  # the t = 0 row's grade
    return record_ride(scenario, out_dir, record_hz, car, step, progress,
                       first={"grade_pct": start.grade_pct}, plot=plot)


def record_ride(scenario: Any, out_dir: Optional[Path], record_hz: float, car: Any,
                step: Callable[[float], dict[str, float]],
                progress: Optional[Callable[[int, int], None]] = None,
                columns: tuple[str, ...] = COLUMNS, first: Optional[dict[str, float]] = None,
                extra: Optional[Callable[[], dict[str, Any]]] = None,
                plot: bool = True) -> dict[str, Any]:
    """The run folder of a study-plant ride: ``step(t)`` advances ``car`` (an adapter whose
    ``car`` is the study plant's car) one step from time ``t`` and returns that step's values
    (the levers, grade and the car's figures); every ``1 / record_hz`` a row of ``columns`` goes
    to signals.csv (the t = 0 row: the car's state before its first step, ``start_row``, levers
    at rest; ``first``: its values beyond those; the last row: the ride's end), then summary.json (``extra()`` adds to it)
    and run.png (``plot``); with ``out_dir`` None, no file (the summary only). Used by the phase ride and the profile ride
    (``profile_ride``)."""
    started = time.monotonic()
    h = car.step_s
    n = int(round(scenario.duration_s / h))
    every = max(1, int(round(1.0 / (record_hz * h))))
    distance = peak_speed = 0.0
    energy_out = energy_in = 0.0
    current_peak = current_sq = 0.0
    done = 0
    soc_low, soc_high = math.inf, -math.inf
    last: dict[str, float] = {}
    status = "interrupted"
    signals = None if out_dir is None else out_dir / "signals.csv"
    try:
        with (nullcontext() if signals is None else signals.open("w", newline="",
                                                                  encoding="utf-8")) as f:
            writer = None if f is None else csv.writer(f)
            if writer is not None:
                writer.writerow(columns)
                writer.writerow(_row(columns, {"t_s": 0.0, **start_row(car.car),
                                               "distance_m": 0.0, "throttle": 0.0, "brake": 0.0,
                                               "grade_pct": 0.0, **(first or {})}))
            try:
                for k in range(n):
                    s = step(k * h)
                    distance += s["distance_m"]
                    peak_speed = max(peak_speed, s["speed_mps"])
                    e = s["battery_power_w"] * h
                    energy_out += max(0.0, e)
                    energy_in += max(0.0, -e)
                    i = s["battery_current_a"]
                    soc_low, soc_high = min(soc_low, s["soc_pct"]), max(soc_high, s["soc_pct"])
                    current_peak = max(current_peak, abs(i))
                    current_sq += i * i
                    done += 1
                    last = s
                    if writer is not None and (k + 1) % every == 0:
                        writer.writerow(_row(columns, {**s, "t_s": (k + 1) * h,
                                                       "distance_m": distance}))
                    if progress is not None and (k % 1000 == 0 or k == n - 1):
                        progress(k + 1, n)
            finally:  # the last row is the ride's end, off the record rate or interrupted too
                if writer is not None and done % every:
                    writer.writerow(_row(columns, {**last, "t_s": done * h,
                                                   "distance_m": distance}))
        status = "completed"
    finally:
        summary = _summary(scenario, car.ledger, status, round(done * h, 6), distance,
                           peak_speed, energy_out, energy_in, last, time.monotonic() - started)
        summary["battery_peak_a"] = current_peak
        summary["battery_rms_a"] = (current_sq / done) ** 0.5 if done else 0.0
        if done:
            summary["min_soc_pct"], summary["max_soc_pct"] = soc_low, soc_high
        if extra is not None:
            summary.update(extra())
        summary["notes"] = study_notes(summary)
        if out_dir is not None:
            write_json(out_dir / "summary.json", summary)
    if plot and signals is not None and out_dir is not None:
        from hil.report import plot_after

        plot_after(summary, out_dir / "summary.json", out_dir / "run.png",
                   lambda: write_plot_study(signals, out_dir / "run.png",
                                            f"{scenario.name} on {scenario.vehicle}"),
                   study_notes)
    return summary


#: The columns that grow with the ride, written to the microsecond (micrometre) as the scooter
#: layout's are: to 6 significant digits a 1.1 km ride's distance kept centimetres, and past
#: 1000 s two rows 5 ms apart had one time. The others keep 6 significant digits.
GROWING = ("t_s", "distance_m")


def _cell(column: str, value: float) -> str:
    if column in GROWING:
        text = f"{value:.6f}".rstrip("0").rstrip(".")
        return "0" if text in ("-0", "") else text
    return format(value, ".6g")


def _row(columns: tuple[str, ...], values: dict[str, float]) -> list[str]:
    return [_cell(c, values[c]) if c in values else "" for c in columns]


#: How a study ride counts ``energy_recovered_wh`` (its summary's ``energy_recovered_basis``).
RECOVERED_BASIS = "battery input while regenerating (the study plants have no bank)"


def _summary(scenario: Any, ledger: Ledger, status: str, duration_s: float, distance_m: float,
             peak_speed_mps: float, out_j: float, in_j: float, last: dict[str, float],
             wall_s: float) -> dict[str, Any]:
    return {
        "status": status,
        "scenario": scenario.name,
        "scenario_ref": scenario_ref(scenario),
        "vehicle": scenario.vehicle,
        "vehicle_ref": scenario.vehicle_ref,
        "layout": scenario.tree.plant.layout,
        "mode": "sil (study plant, no bus)",
        "seed": scenario.seed,
        **ride_record(scenario),
        "duration_s": duration_s,
        "duration_requested_s": scenario.duration_s,
        # A ride past its phases' end says so, as a scooter ride's summary does (a profile
        # ride's fit, ``profile_ride``, is the same field).
        "profile_fit": scenario.profile_fit or None,
        "distance_m": distance_m,
        "max_speed_mps": peak_speed_mps,
        "final_speed_mps": last.get("speed_mps", 0.0),
        "final_soc_pct": last.get("soc_pct"),
        "energy_battery_out_wh": out_j / 3600.0,
        "energy_battery_in_wh": in_j / 3600.0,
        "energy_recovered_wh": in_j / 3600.0,
        "energy_recovered_basis": RECOVERED_BASIS,
        "energy_flows_wh": {k: v / 3600.0 for k, v in ledger.as_dict().items()
                            if k != "energy_balance_error_pct" and not k.startswith("gap_")},
        "energy_balance_error_pct": ledger.balance_error_pct(),
        "wall_s": round(wall_s, 3),
    }


def study_notes(summary: dict[str, Any]) -> list[str]:
    """The notes a study ride's printed summary shows, in its order (summary.json's ``notes``):
    where a signal stopped the ride, how far it got (``interrupted at ...``), a profile fitted
    to the vehicle (``profile_fit``, a profile ride's), an AWD profile ride's braking reading
    (``braking_note``), a SOC past full or below empty, a ``run.png`` not written; the scooter
    ride's (``report.summary_notes``) in the same
    order, minus those of the bus and the firmware node the study plants have not."""
    from hil.report import interrupted_note, plot_note, soc_note

    return [note for note in [interrupted_note(summary), summary.get("profile_fit"),
                              summary.get("braking_note"),
                              soc_note(summary, study=True), plot_note(summary)] if note]


def format_study_summary(summary: dict[str, Any], out_dir: Path) -> str:
    from hil.report import flows_lines, written

    return "\n".join([
        f"{summary['scenario']} on {summary['vehicle']} ({summary['layout']}): "
        f"{summary['status']}, {summary['mode']}",
        *(f"  note      {note}" for note in study_notes(summary)),
        f"  ride      {summary['duration_s']:.1f} s, {summary['distance_m']:.0f} m, "
        f"top {summary['max_speed_mps'] * 3.6:.1f} km/h ({summary['max_speed_mps']:.2f} m/s), "
        f"end {summary['final_speed_mps'] * 3.6:.1f} km/h ({summary['final_speed_mps']:.2f} m/s)",
        f"  battery   out {summary['energy_battery_out_wh']:.3f} Wh, "
        f"in (recovered) {summary['energy_battery_in_wh']:.3f} Wh, SOC at end "
        + ("-" if summary["final_soc_pct"] is None else f"{summary['final_soc_pct']:.2f} %"),
        f"  current   battery peak {summary['battery_peak_a']:.1f} A, "
        f"RMS {summary['battery_rms_a']:.1f} A",
        *([f"  profile   {summary['profile']} ({summary['controller']}): speed error mean "
           f"{summary['speed_mean_abs_err_mps']:.3f} m/s, rms {summary['speed_rmse_mps']:.3f} m/s"]
          if "profile" in summary else []),
        *flows_lines(summary),
        f"  energy balance error {summary['energy_balance_error_pct']:.6f} %",
        f"  wall      {summary['wall_s']} s",
        f"  wrote     {out_dir}/ ({', '.join(written(summary, Path(out_dir))) or 'nothing'})",
    ])


def columns_of(signals_csv: Path) -> list[str]:
    with signals_csv.open(encoding="utf-8") as f:
        return next(csv.reader(f), [])


def write_plot_study(signals_csv: Path, png: Path, title: str) -> None:
    """Speed, levers, forces at the tyre and SOC against time; the road's grade too where the
    ride has one."""
    from hil.report import TimePlot, has_grade, legend_beside, plot_grade

    plot = TimePlot.open(signals_csv, 4, 9, has_grade)
    if plot is None:
        return
    t, col, axes = plot.t, plot.col, plot.axes
    axes[0].plot(t, [v * 3.6 for v in col("speed_mps")], lw=1.3, label="speed")
    if "target_speed_mps" in columns_of(signals_csv):  # a profile ride: its target too
        axes[0].plot(t, [v * 3.6 for v in col("target_speed_mps")], "--", color="grey", lw=1,
                     label="profile (target)")
        legend_beside(axes[0])
    axes[0].set_ylabel("speed (km/h)")
    axes[1].plot(t, col("throttle"), lw=1, label="throttle")
    axes[1].plot(t, col("brake"), lw=1, label="brake")
    axes[1].set_ylabel("lever (0..1)")
    legend_beside(axes[1])
    axes[2].plot(t, col("drive_force_n"), lw=1, label="motor\n(+ drive, - regen)")
    axes[2].plot(t, [-x for x in col("friction_force_n")], lw=1, label="friction brake")
    axes[2].axhline(0, color="black", lw=0.5)
    axes[2].set_ylabel("force at the tyre (N)")
    legend_beside(axes[2])
    axes[3].plot(t, col("soc_pct"), lw=1.2)
    axes[3].set_ylabel("battery SOC (%)")
    if len(axes) > 4:
        plot_grade(axes[4], t, col)
    plot.save(png, title)
