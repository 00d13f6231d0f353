"""The ``single_wheel`` plant layout, stepped: the EV and HEV presets' car (REFERENCE 2 and 3).

All wheels lumped into one (Fz = M g, their inertia), on the preset's tyre curve; rolling, aero
and grade forces oppose the motion. A DC machine (``plant.dc_machine``) drives the wheel through
the gear, fed by the ideal ratio-K controller (``plant.boost``: VH = K VL, IH = IL / K, no loss)
from a constant-voltage battery (``plant.battery`` with ``model = "constant_voltage"``; any
other battery model is read as a stiff supply at ``dc_machine.supply_v``); VL is the battery's
terminal voltage, which sags with the current drawn, so |K| <= ``boost_max_ratio`` bounds the
machine's voltage by K_max (V_oc - R_int I) and the battery's current by K_max times the
machine's (``_within_ratio_v``). A wheel-torque
demand drives when positive; negative regenerates first, within what the machine can generate
(its current limit, its back-EMF and the battery's charge headroom: the battery never feeds a
braking machine, and it never takes a charge that would lift its SOC above 100 %, counting what
bringing the winding's current back to zero will still deliver, so a full battery gets no
braking current), and the friction brake (``plant.friction_brake``, pressure lag) takes what the
machine cannot. Where the battery could only be kept within 100 % by no current at all, as
above the speed where the back-EMF exceeds the controller's top voltage, the controller
disconnects the machine (its winding's stored energy booked as its loss). Nor does the machine
draw more than the battery still holds: at empty its drive falls to what is left, and at
0 % it gets nothing, so the SOC never goes below 0 % (regeneration still charges it). Rolling
resistance is Coulomb friction and drag is k v |v|, both against the motion; at rest the
vehicle is held, and rolls backwards only with ``plant.vehicle.allow_rollback`` (as on the
scooter, ``plant.vehicle``).

One ``step`` books every joule in a ``Ledger``: the balance closes to rounding.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Optional

from . import boost, longitudinal, tyre
from .battery import ConstantVoltageBattery
from .dc_machine import DcMachine
from .friction_brake import FrictionBrake
from .ledger import Ledger
from .wheel import Wheel, slip_ratio


# Speed (m/s) below which a decaying vehicle or wheel has come to rest: a numerical floor far
# below any physical speed (a held brake's w / theta law and a tyre's eps-regularised slip
# only approach zero exponentially, down to denormals); the energy it drops is < 1e-12 J.
STANDSTILL_MPS = 1e-9


class CarStep(NamedTuple):
    speed_mps: float  # end of step
    wheel_speed_radps: float
    distance_m: float  # over the step
    slip: float  # end of step: of speed_mps and wheel_speed_radps (``wheel.slip_ratio``)
    motor_current_a: float  # step mean, positive driving
    motor_wheel_torque_nm: float  # the machine's torque at the wheel, positive driving
    friction_torque_nm: float  # held friction brake torque at the wheel, against its turning
    battery_current_a: float  # positive discharging
    battery_power_w: float  # at the terminals, positive discharging
    soc_pct: float


class SingleWheelCar:
    def __init__(self, tree: Any):
        p = tree.plant
        vc, tc, dc, bc, fb = p.vehicle, p.tyre, p.dc_machine, p.battery, p.friction_brake
        h = self.step_s = p.step_s
        self.tree = tree
        self.mass_kg = vc.mass_kg + vc.rider_mass_kg
        self.gear = p.drivetrain.gear_ratio
        self.boost_max_ratio = p.drivetrain.boost_max_ratio
        self.k_nm_per_a = dc.k_nm_per_a
        self.current_limit_a = dc.current_limit_a
        mu = tyre.curve_of(tc).mu
        self.wheel = Wheel(mu, vc.wheel_radius_m, vc.wheel_inertia_kgm2, self.mass_kg,
                           tc.slip_eps_mps, fb.theta_radps)
        self.brake = FrictionBrake(fb.kc_pa, fb.tau_s, fb.kb_nm_per_pa, fb.theta_radps, h)
        self.brake_full_nm = 1.5 * fb.kc_pa * fb.kb_nm_per_pa
        self.machine = DcMachine(dc.resistance_ohm, dc.inductance_h, dc.kv_vs_per_rad,
                                 dc.k_nm_per_a, h)
        if bc.model == "constant_voltage":
            self.battery = ConstantVoltageBattery(bc.constant_ocv_v, bc.internal_resistance_ohm,
                                                  bc.energy_capacity_wh, bc.initial_soc_pct, h,
                                                  bc.soc_by)
        else:
            self.battery = ConstantVoltageBattery(dc.supply_v, 0.0, bc.energy_capacity_wh,
                                                  bc.initial_soc_pct, h, "energy")
        self.motor_max_wheel_nm = dc.current_limit_a * dc.k_nm_per_a * self.gear
        self.v = vc.initial_speed_mps
        self.w = self.v / vc.wheel_radius_m
        self.w_prev = self.w
        self.ledger = Ledger()
        self.ledger.start(self.kinetic_j())

    def kinetic_j(self) -> float:
        return 0.5 * self.mass_kg * self.v ** 2 + 0.5 * self.wheel.inertia_kgm2 * self.w ** 2

    def step(self, wheel_demand_nm: float, grade_pct: float = 0.0,
             friction_demand_nm: float = -1.0) -> CarStep:
        """Hold a wheel-torque demand for one step: positive drives, negative brakes (the
        machine first, within its limit; the friction brake gets the rest unless
        ``friction_demand_nm`` >= 0 says what it gets).

        Braking, the machine only generates (REFERENCE 3: it regenerates in quadrants 2 and
        4): the controller's ratio K stays between 0 and the voltage that drives the asked
        current, so the battery never feeds a braking machine (no plugging), and a braking
        current the back-EMF cannot drive is not made up from the battery; near a full battery
        it delivers at most what the battery can still take, this step and while its current
        is brought back to zero (``_generating_voltage_v``), and a full battery takes nothing:
        where no voltage the controller can hold avoids charging it, the machine is
        disconnected. Whatever braking torque the machine does not give this step goes to the
        friction brake on top of its demand."""
        p = self.tree.plant
        vc = p.vehicle
        h, m, gear, led = self.step_s, self.mass_kg, self.gear, self.ledger
        motor_wheel_nm = max(-self.motor_max_wheel_nm, min(self.motor_max_wheel_nm, wheel_demand_nm))
        if friction_demand_nm < 0.0:
            friction_demand_nm = max(0.0, -wheel_demand_nm - self.motor_max_wheel_nm)
        machine, battery = self.machine, self.battery
        want_a = motor_wheel_nm / (gear * self.k_nm_per_a)
        braking = want_a < 0.0
        g = vc.gravity_mps2
        climb_n = longitudinal.grade_n(m, g, grade_pct)
        roll_n = longitudinal.rolling_n(m, vc.rolling_resistance, g, grade_pct)
        # The back-EMF at the step's mean machine speed: predicted from the last step's
        # acceleration, then the step is ridden again at the mean speed that prediction gave
        # (predictor-corrector), so the electrical and mechanical sides exchange the same energy
        # even where the torque reverses from one step to the next.
        w_m = gear * (self.w + 0.5 * (self.w - self.w_prev))
        start_a, start_pa = machine.current_a, self.brake.pressure_pa
        for _ in range(2):  # the prediction, then the correction
            machine.current_a, self.brake.pressure_pa = start_a, start_pa
            # nothing turns the machine forwards: it cannot generate
            want = 0.0 if braking and w_m <= 0.0 else want_a
            volts = self._within_ratio_v(machine.voltage_for_current(want, w_m), w_m)
            held_v = (self._generating_voltage_v(volts, w_m) if braking
                      else self._within_headroom_v(volts, w_m))
            if held_v is not None:
                held_v = self._within_charge_left_v(held_v, w_m)
            e0 = machine.magnetic_energy_j()
            mot = machine.open_step() if held_v is None else machine.step(held_v, w_m)
            motor_nm = mot.torque_nm * gear
            brake_nm = friction_demand_nm
            if braking:  # the friction brake takes what the machine did not brake
                brake_nm += max(0.0, motor_nm - motor_wheel_nm)
            capacity = self.brake.step(brake_nm / self.brake_full_nm)
            st = self._mechanics(motor_nm, capacity, climb_n, roll_n, vc.allow_rollback, h)
            w_m = gear * st.angle_rad / h
        self.w_prev = self.w
        self.w, self.v = st.wheel_speed_radps, st.speed_mps
        if self.v == 0.0 and abs(self.w) * self.wheel.radius_m < STANDSTILL_MPS and \
                abs(self.w) <= abs(self.w_prev):
            # At rest, the wheel's last creep (a vanishing exponential under the brake's
            # w / theta law) ends at exact zero; its few nanojoules go to the brake.
            led.add("friction_brake", 0.5 * self.wheel.inertia_kgm2 * self.w * self.w)
            self.w = 0.0
        power_w = mot.terminal_j / h  # the ideal controller passes it to the battery unchanged
        bat = battery.step(battery.current_for_power_a(power_w))
        led.add("battery", bat.chemical_j)
        led.add("battery_loss", bat.loss_j)
        led.add("stored", machine.magnetic_energy_j() - e0)
        led.add("motor_copper", mot.copper_loss_j)
        led.add("gap_electromechanical", mot.emf_j - motor_nm * st.angle_rad)
        led.add("gap_battery_terminal", bat.terminal_j - mot.terminal_j)
        led.add("friction_brake", st.brake_j)
        led.add("tyre_slip", st.slip_loss_j)
        led.add("potential", climb_n * st.distance_m)
        led.add("rolling_and_aero", st.resist_j - climb_n * st.distance_m)
        led.kinetic_j = self.kinetic_j()
        # the slip of the speeds the step ends at (the wheel's is that at its start, which
        # lags them by a step: 0 beside a wheel a full throttle from rest has spun up)
        slip = slip_ratio(self.w, self.v, self.wheel.radius_m, self.wheel.eps_mps)
        return CarStep(self.v, self.w, st.distance_m, slip, mot.mean_current_a,
                       motor_nm, st.brake_torque_nm, bat.current_a, bat.terminal_j / h,
                       battery.soc_frac * 100.0)

    def _within_ratio_v(self, volts: float, w_m: float) -> float:
        """``volts`` within what the controller's ratio |K| <= K_max makes of the battery's
        terminal voltage (``boost.top_voltage_v``: it sags with the current the machine
        draws through the ratio, V = V_oc - R_int K I), so the battery's current K I is never
        more than K_max times the machine's; 0 from an empty source (V_oc <= 0). Charging,
        the terminal voltage rises above V_oc; there the controller still holds at most
        K_max V_oc, the top voltage its braking and headroom limits plan with
        (``_generating_voltage_v``, ``_within_headroom_v``)."""
        battery = self.battery
        v_oc = battery.ocv_v
        if v_oc <= 0.0:
            return 0.0
        slope, zero_v = self.machine.mean_current_line(w_m)
        k_max, r = self.boost_max_ratio, battery.r_int_ohm
        top = min(k_max * v_oc, boost.top_voltage_v(k_max, v_oc, r, slope, zero_v))
        bottom = max(-k_max * v_oc, boost.top_voltage_v(-k_max, v_oc, r, slope, zero_v))
        return max(bottom, min(top, volts))

    def _charge_roots_v(self, w_m: float, headroom_j: float) -> tuple[float, float]:
        """(low, high): this step's charge into the battery at a held voltage V is
        h slope V (zero_v - V) (``DcMachine.mean_current_line``), at most ``headroom_j``
        outside (low, high); low = high = zero_v / 2 where it never exceeds it."""
        slope, zero_v = self.machine.mean_current_line(w_m)
        if headroom_j <= 0.0:
            return min(0.0, zero_v), max(0.0, zero_v)  # exactly: no charge at all
        disc = 0.25 * zero_v * zero_v - headroom_j / (self.step_s * slope) if slope > 0.0 else -1.0
        half = 0.5 * zero_v
        if disc <= 0.0:
            return half, half
        root = disc ** 0.5
        return half - root, half + root

    def _within_headroom_v(self, volts: float, w_m: float) -> Optional[float]:
        """Not braking: ``volts`` if its charge fits in the battery's headroom. A voltage that
        would charge it beyond (a generating current left from braking, or a back-EMF above the
        controller's top voltage) moves towards the voltage of zero mean current until it takes
        just the headroom; where that is beyond the controller's range, or the battery is full,
        the machine is disconnected (None)."""
        headroom_j = self.battery.charge_headroom_j()
        low, high = self._charge_roots_v(w_m, headroom_j)
        if not low < volts < high:
            return volts
        # towards the voltage of zero mean current (the far root: the near one shorts the
        # machine, which would brake it)
        far = high if abs(high) >= abs(low) else low
        fits = abs(far) <= self.boost_max_ratio * self.battery.ocv_v and headroom_j > 0.0
        return far if fits else None

    def _within_charge_left_v(self, volts: float, w_m: float) -> Optional[float]:
        """``volts`` if this step draws no more from the battery than it still holds
        (``ConstantVoltageBattery.discharge_headroom_j``), as a step that only charges it
        always does. Otherwise the voltage moves towards the one of zero mean current until
        the step draws just what is left (less drive; braking, the friction brake takes what
        the machine then does not give); an empty battery gives nothing: the machine is
        disconnected (None), so that, as at a full one, not even the rounding of a zero mean
        current is drawn."""
        slope, zero_v = self.machine.mean_current_line(w_m)
        battery = self.battery
        draw_w = volts * slope * (volts - zero_v)  # this step's mean power from the battery
        left_j = battery.discharge_headroom_j()
        limit_w = battery.power_for_chemical_w(left_j)
        if draw_w <= limit_w:
            return volts
        if left_j <= 0.0:
            return None
        # the root of slope V (V - zero_v) = limit_w on volts' side (draw_w > 0: slope > 0)
        half = 0.5 * zero_v
        root = (half * half + limit_w / slope) ** 0.5
        return half + root if volts > half else half - root

    def _generating_voltage_v(self, volts: float, w_m: float) -> Optional[float]:
        """The held voltage for a braking current on a machine turning forwards (w_m >= 0),
        ``volts`` the asked one within the controller's range 0..V_max (V_max = K_max V_oc), or
        None: the machine disconnected this step (``DcMachine.open_step``).

        At least 0 (K >= 0: the battery never feeds the braking machine; at 0 the machine is
        shorted and its own resistance takes the energy), and within what the battery can still
        take: not only this step's charge but also that of bringing the current the step leaves
        in the winding back to zero afterwards, which charges the battery too. That ramp-down
        delivers at most ``DcMachine.ramp_down_charge_terms`` (at the faster of the wheel and
        the rolling car, so that a wheel recovering from slip does not outrun it; below the
        speed where the back-EMF reaches V_max) and at most the winding's 0.5 L i^2 plus the
        car's kinetic energy. If the asked voltage does not fit, it rises towards the one that
        ends the step at zero current (less braking: the friction brake takes the rest) until
        it does, so a battery regenerates up to full and a full one gets no braking current at
        all. Where not even that fits (a wheel that sped up, or above that speed, where no
        current can be brought down), only this step's charge is kept within the headroom: the
        voltage nearest zero current that fits, else the machine is disconnected (a current
        shorted instead would brake the car far beyond its demand)."""
        machine, battery, h = self.machine, self.battery, self.step_s
        v_max = self.boost_max_ratio * battery.ocv_v
        volts = max(0.0, volts)
        headroom_j = battery.charge_headroom_j()
        slope, zero_v = machine.mean_current_line(w_m)
        lines = (h * slope, zero_v) + machine.end_current_line(w_m)
        # The ramp-down's charge is at most q u^2 + l u + k (u > 0 the current left).
        bounds = [(0.5 * machine.inductance_h, 0.0, self.kinetic_j())]
        q, l = machine.ramp_down_charge_terms(max(w_m, self.gear * self.v / self.wheel.radius_m),
                                              v_max)
        if not math.isinf(q):
            bounds.append((q, l, 0.0))
        if any(_needed_j(volts, lines, b) <= headroom_j for b in bounds):
            return volts
        top_v = min(v_max, lines[3])  # no braking current left beyond it (or the limit)
        fits = [_most_braking_v(volts, top_v, lines, b, headroom_j) for b in bounds
                if volts < top_v and _needed_j(top_v, lines, b) <= headroom_j]
        if fits:
            return min(fits)
        # nothing to plan with: this step's own charge within the headroom, or disconnected
        # (into a full battery, not even the rounding of a zero mean current)
        low, high = self._charge_roots_v(w_m, headroom_j)
        if not low < top_v < high:
            return top_v  # the fastest way back to zero current fits
        return high if high <= v_max and headroom_j > 0.0 else None

    def _mechanics(self, motor_nm: float, brake_nm: float, climb_n: float, roll_n: float,
                   allow_rollback: bool, h: float) -> Any:
        """The wheel and the vehicle over one step (``plant.wheel``) with rolling resistance as
        Coulomb friction, as on the scooter (``plant.vehicle.advance``): it and drag
        (k v |v|) oppose the motion in either direction; at rest the vehicle is held while the
        tyre force on it, less the grade, stays within the rolling resistance (and always when
        it would roll backwards without ``allow_rollback``); a vehicle that would cross zero
        stops there at the exact crossing (its held forces' work over the stopping distance is
        its kinetic energy, so the ledger closes)."""
        wheel, w0, v0 = self.wheel, self.w, self.v
        ax, vc = self.tree.plant.axles, self.tree.plant.vehicle
        fz = self.mass_kg * vc.gravity_mps2
        if v0 > 0.0:
            direction = 1.0
        elif v0 < 0.0:
            direction = -1.0
        else:
            held = wheel.step(w0, 0.0, motor_nm, brake_nm, fz, 0.0, h, held=True)
            active = held.tyre_force_n - climb_n
            if active > roll_n:
                direction = 1.0
            elif active < -roll_n and allow_rollback:
                direction = -1.0
            else:
                return held
        aero = longitudinal.aero_n(v0, vc.air_density_kgpm3, ax.drag_coefficient,
                                   ax.frontal_area_m2)
        resist = climb_n + aero + direction * roll_n
        st = wheel.step(w0, v0, motor_nm, brake_nm, fz, resist, h)
        v1 = st.speed_mps
        if v1 * direction < 0.0 or (v1 * direction < STANDSTILL_MPS and abs(v1) < abs(v0)):
            # Stops within the step: the held net force fx - resist = M (v1 - v0) / h acts
            # until the speed is zero, over 0.5 v0^2 h / (v0 - v1); at rest for the remainder.
            # (A decay that would only reach zero as a denormal stops here too.)
            dx = 0.5 * v0 * v0 * h / (v0 - v1) if v1 != v0 else 0.0
            st = st._replace(speed_mps=0.0, distance_m=dx,
                             slip_loss_j=st.tyre_force_n * (wheel.radius_m * st.angle_rad - dx),
                             resist_j=resist * dx)
        return st


# A braking step's voltage (``SingleWheelCar._generating_voltage_v``): ``lines`` is
# (h slope, zero_v, end_slope, end_zero_v), the step's charge into the battery at a held V being
# h slope V (zero_v - V) and the current it leaves end_slope (V - end_zero_v); ``bound`` is
# (q, l, k), a ramp-down charge of at most q u^2 + l u + k for a generating current u > 0 left.

def _needed_j(volts: float, lines: tuple[float, float, float, float],
              bound: tuple[float, float, float]) -> float:
    """This step's charge plus the bound on bringing the current it leaves back to zero."""
    hs, zero_v, end_slope, end_zero_v = lines
    q, l, k = bound
    u = end_slope * (end_zero_v - volts)
    return hs * volts * (zero_v - volts) + ((q * u + l) * u + k if u > 0.0 else 0.0)


def _most_braking_v(volts: float, top_v: float, lines: tuple[float, float, float, float],
                    bound: tuple[float, float, float], headroom_j: float) -> float:
    """The lowest voltage in (volts, top_v] whose ``_needed_j`` fits in the headroom, given
    that ``top_v``'s does and ``volts``' does not: in x = end_zero_v - V (u = end_slope x) it
    is the one root of a x^2 + b x + c = 0 there; ``top_v`` where rounding finds none."""
    hs, zero_v, end_slope, e = lines
    q, l, k = bound
    a = q * end_slope * end_slope - hs
    b = hs * (2.0 * e - zero_v) + l * end_slope
    c = hs * e * (zero_v - e) + k - headroom_j
    roots = []
    if a == 0.0:
        if b != 0.0:
            roots.append(-c / b)
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            root = disc ** 0.5
            half = -0.5 * (b + (root if b >= 0.0 else -root))
            roots.append(half / a)
            if half != 0.0:
                roots.append(c / half)
    inside = [x for x in roots if max(0.0, e - top_v) < x <= e - volts]
    v = e - max(inside) if inside else top_v
    # rounding: whatever the bound, the step's own charge stays within the headroom
    return v if hs * v * (zero_v - v) <= headroom_j else top_v
