"""Battery / ionistor-bank current split strategies, selected by ``split_mode``.

Each strategy has the same call shape (:data:`STRATEGIES`) and returns a :class:`SplitCommand`.
Currents are bus-side in A; bank current positive = bank discharging into the bus (the
``Outputs.supercap_current_cmd_a`` convention), bus current positive = the controller drawing
from the bus.  With the switch open and the DC/DC carrying ``bank_a``, the battery supplies
``bus_a - bank_a``.

- ``passive``: the bench as built: the bank sits in parallel with the battery through its closed
  switch and shares current by itself; nothing to command.
- ``switched``: the bank's switch is closed only while regenerating or accelerating (bus drive
  current above the assist threshold) and while the bank is inside its window (below rated
  voltage to take charge, above half rated to give it); otherwise it is isolated and keeps its
  charge for the next stop or start.
- ``dcdc``: the switch is open and the bank's DC/DC takes the regen current the battery may not
  (charge-current limit and voltage fold-back), and gives it back on the next acceleration by
  covering drive current above a threshold while the bank is above half its rated voltage.
- ``lowpass`` (semi-active, DC/DC): the battery supplies a first-order low-pass of the bus
  current drawn (time constant ``lowpass_tau_s``), the bank the fast rest of the demand; regen
  the battery may not take goes to the bank whatever the filter says. The filter follows the
  measured bus current, not the demand: the demand's estimate from the motor command
  overstates the bus current where the inverter holds the motor below its command (the
  stock controller's input-current limit), and a filter wound up on it charged the bank from
  the battery on top of that limit as the demand fell.
- ``soe_target`` (semi-active, DC/DC): the bank is steered toward a state-of-energy target that
  falls with speed, so there is room for the kinetic energy of the next stop and the bank is
  full again at standstill for the next start: V_target^2 = V_rated^2 - 2 eta E_kin / C,
  at least (rated/2)^2.  Regen the battery may not take goes to the bank first; the bank may
  take all the regen, but what it draws beyond that from the battery (refilling) is at most
  ``soe_recharge_a``, and nothing while the battery drives above the assist threshold.

The three DC/DC strategies need the plant's bank behind a converter
(``--set plant.bank.coupling=dcdc``).
"""

import math
from typing import Callable, NamedTuple, Optional


class SplitCommand(NamedTuple):
    """What the split strategy asks of the bank hardware for one step."""

    switch_closed: bool
    bank_current_a: float  # bus side, positive = bank discharging


def bank_soe_pct(bank_voltage_v: float, rated_voltage_v: float) -> float:
    """Bank state of energy (%), 0 at half rated voltage and 100 at rated voltage.

    Energy goes with V^2, so SOE = (V^2 - Vmin^2) / (Vmax^2 - Vmin^2) with Vmin = rated / 2,
    clamped to 0..100.
    """
    v_min_v = 0.5 * rated_voltage_v
    soe = (bank_voltage_v * bank_voltage_v - v_min_v * v_min_v) / (
        rated_voltage_v * rated_voltage_v - v_min_v * v_min_v)
    return 100.0 * max(0.0, min(1.0, soe))


def charge_headroom(bank_voltage_v: float, rated_voltage_v: float, taper_v: float) -> float:
    """0..1: how freely the bank may still be charged (tapers to 0 over the last taper_v)."""
    return max(0.0, min(1.0, (rated_voltage_v - bank_voltage_v) / taper_v))


def discharge_headroom(bank_voltage_v: float, rated_voltage_v: float, taper_v: float) -> float:
    """0..1: how freely the bank may still be discharged (0 at half rated voltage)."""
    return max(0.0, min(1.0, (bank_voltage_v - 0.5 * rated_voltage_v) / taper_v))


class SplitInputs(NamedTuple):
    """What a split strategy sees (bus-side currents in A, voltages in V)."""

    bus_current_a: float  # the controller's bus current (measured or estimated), + = drawn
    battery_charge_allow_a: float  # charge current the battery may take now (after fold-back)
    bank_voltage_v: float
    rated_voltage_v: float
    dcdc_limit_a: float
    charge_taper_v: float
    discharge_taper_v: float
    assist_threshold_a: float
    speed_mps: float = 0.0
    mass_kg: float = 89.0
    capacitance_f: float = 1.0
    lowpass_alpha: float = 0.0  # per-step factor of the low-pass (period / (tau + period))
    soe_gain_a_per_v: float = 2.0
    soe_efficiency: float = 0.7  # share of the kinetic energy expected to reach the bank
    soe_recharge_a: float = 1.0  # largest bank charge current drawn from the battery
    measured_bus_current_a: Optional[float] = None  # what the low-pass follows (None: bus)


class SplitState:
    """What a strategy remembers between steps (the low-pass filter's output)."""

    __slots__ = ("battery_share_a",)

    def __init__(self) -> None:
        self.battery_share_a = 0.0

    def reset(self) -> None:
        self.battery_share_a = 0.0


DCDC_MODES = ("dcdc", "lowpass", "soe_target")

#: The firmware parameters (``FirmwareConfig`` fields) that only some strategies read, by
#: strategy: the controller passes a strategy only its own (:func:`own_inputs`), so one no
#: chosen strategy lists is no setting of the ride (the harness refuses it as unread).
#: ``bank_undervoltage_v`` is the bank's fault threshold, which the passive bench (nothing
#: commanded, nothing to stop) does not check.
_DCDC_LIMITS = ("dcdc_current_limit_a", "dcdc_charge_taper_v", "dcdc_discharge_taper_v")
_SOE = ("soe_gain_a_per_v", "soe_regen_efficiency", "soe_recharge_a", "bank_capacitance_f")
READS: dict[str, tuple[str, ...]] = {
    "passive": (),
    "switched": ("dcdc_assist_threshold_a", "bank_undervoltage_v"),
    "dcdc": _DCDC_LIMITS + ("dcdc_assist_threshold_a", "bank_undervoltage_v"),
    "lowpass": _DCDC_LIMITS + ("lowpass_tau_s", "bank_undervoltage_v"),
    "soe_target": _DCDC_LIMITS + ("dcdc_assist_threshold_a",) + _SOE + ("bank_undervoltage_v",),
}

#: The :class:`SplitInputs` field each strategy parameter gives (``lowpass_tau_s`` the
#: low-pass's per-step factor, with the control period).
_INPUT_OF = {"dcdc_current_limit_a": "dcdc_limit_a", "dcdc_charge_taper_v": "charge_taper_v",
             "dcdc_discharge_taper_v": "discharge_taper_v",
             "dcdc_assist_threshold_a": "assist_threshold_a", "lowpass_tau_s": "lowpass_alpha",
             "soe_gain_a_per_v": "soe_gain_a_per_v", "soe_regen_efficiency": "soe_efficiency",
             "soe_recharge_a": "soe_recharge_a", "bank_capacitance_f": "capacitance_f"}


def own_inputs(split_mode: str, config: object, period_s: float) -> dict[str, float]:
    """The :class:`SplitInputs` fields of the strategy parameters, from the firmware
    ``config`` for ``split_mode``'s own (:data:`READS`) and 0 for the others' (which it never
    reads: its command is the same whatever they are set to)."""
    inputs = dict.fromkeys(_INPUT_OF.values(), 0.0)
    for name in READS[split_mode]:
        if name in _INPUT_OF:
            value = getattr(config, name)
            inputs[_INPUT_OF[name]] = (period_s / (value + period_s)
                                       if name == "lowpass_tau_s" else value)
    return inputs


def bank_regen_allowance_a(dcdc: bool, bank_voltage_v: float, rated_voltage_v: float,
                           dcdc_limit_a: float, charge_taper_v: float) -> float:
    """Extra bus-side regen charge current (A) the bank can take; ``dcdc`` says that the split
    mode commands the bank's DC/DC (one of ``DCDC_MODES``, decided once at configuration).

    Without a DC/DC (passive, switched): 0 (the bank's share is not commanded; the
    measured-current limiter sees it).
    """
    if not dcdc:
        return 0.0
    return dcdc_limit_a * charge_headroom(bank_voltage_v, rated_voltage_v, charge_taper_v)


def passive_split(inputs: SplitInputs, state: Optional[SplitState] = None) -> SplitCommand:
    """Bank in parallel with the battery: switch closed, no DC/DC current."""
    return SplitCommand(True, 0.0)


def switched_split(inputs: SplitInputs, state: Optional[SplitState] = None) -> SplitCommand:
    """Bank switched in only while it can help: regenerating below rated voltage, or
    accelerating hard above half rated voltage."""
    i = inputs
    if i.bus_current_a < 0.0:
        return SplitCommand(i.bank_voltage_v < i.rated_voltage_v, 0.0)
    if i.bus_current_a > i.assist_threshold_a:
        return SplitCommand(i.bank_voltage_v > 0.5 * i.rated_voltage_v, 0.0)
    return SplitCommand(False, 0.0)


def _bank_limits_a(i: SplitInputs) -> tuple[float, float]:
    """(largest charge, largest discharge) bank current (A, >= 0) the DC/DC may carry now."""
    charge_a = i.dcdc_limit_a * charge_headroom(i.bank_voltage_v, i.rated_voltage_v,
                                                i.charge_taper_v)
    discharge_a = i.dcdc_limit_a * discharge_headroom(i.bank_voltage_v, i.rated_voltage_v,
                                                      i.discharge_taper_v)
    return charge_a, discharge_a


def _bounded(i: SplitInputs, bank_a: float) -> SplitCommand:
    """A bank current request within the DC/DC's limits, and never leaving the battery more
    regen charge than it may take."""
    charge_a, discharge_a = _bank_limits_a(i)
    excess_a = -i.bus_current_a - i.battery_charge_allow_a  # > 0: the battery cannot take it
    if excess_a > 0.0:
        bank_a = min(bank_a, -excess_a)
    return SplitCommand(False, max(-charge_a, min(discharge_a, bank_a)))


def lowpass_split(inputs: SplitInputs, state: Optional[SplitState] = None) -> SplitCommand:
    """Battery takes the low-pass of the bus current drawn, the bank the fast rest of the
    demand."""
    i = inputs
    slow_a = i.bus_current_a
    if state is not None:
        drawn_a = i.bus_current_a if i.measured_bus_current_a is None else \
            i.measured_bus_current_a
        state.battery_share_a += (drawn_a - state.battery_share_a) * i.lowpass_alpha
        slow_a = state.battery_share_a
    return _bounded(i, i.bus_current_a - slow_a)


def soe_target_voltage_v(speed_mps: float, mass_kg: float, capacitance_f: float,
                         rated_voltage_v: float, efficiency: float) -> float:
    """Bank voltage (V) leaving room for this speed's kinetic energy (rated at standstill)."""
    kinetic_j = 0.5 * mass_kg * speed_mps * speed_mps
    v_min_v = 0.5 * rated_voltage_v
    v_sq = rated_voltage_v * rated_voltage_v - 2.0 * efficiency * kinetic_j / capacitance_f
    return max(v_min_v, math.sqrt(max(0.0, v_sq)))


def soe_target_split(inputs: SplitInputs, state: Optional[SplitState] = None) -> SplitCommand:
    """Steer the bank toward the speed-dependent state-of-energy target."""
    i = inputs
    target_v = soe_target_voltage_v(i.speed_mps, i.mass_kg, i.capacitance_f, i.rated_voltage_v,
                                    i.soe_efficiency)
    # Above target: discharge into the bus (cover drive, or charge the battery a little while
    # idle, within what it may take); below target: charge from the bus.
    bank_a = i.soe_gain_a_per_v * (i.bank_voltage_v - target_v)
    if bank_a > 0.0:
        bank_a = min(bank_a, max(0.0, i.bus_current_a) + i.battery_charge_allow_a)
    elif i.bus_current_a > i.assist_threshold_a:
        bank_a = 0.0  # no refill while the battery is loaded
    else:
        # The bank may take what the motor regenerates; what it takes beyond that comes from
        # the battery, and that refill is gentle (at most soe_recharge_a) whether the bus is
        # regenerating, idle or lightly loaded: the point is to cut the battery's peaks, not to
        # add to them.  Continuous across bus current 0.
        regen_a = max(0.0, -i.bus_current_a)
        bank_a = max(bank_a, -(regen_a + i.soe_recharge_a))
    assist_a = i.bus_current_a - i.assist_threshold_a
    if assist_a > 0.0:  # heavy drive: help the battery as the dcdc strategy does
        bank_a = max(bank_a, assist_a)
    return _bounded(i, bank_a)


def dcdc_split(inputs: SplitInputs, state: Optional[SplitState] = None) -> SplitCommand:
    """Bank behind its DC/DC: absorb the regen the battery may not, assist heavy drive."""
    i = inputs
    if i.bus_current_a < 0.0:
        excess_a = -i.bus_current_a - i.battery_charge_allow_a
        capacity_a = i.dcdc_limit_a * charge_headroom(i.bank_voltage_v, i.rated_voltage_v,
                                                      i.charge_taper_v)
        return SplitCommand(False, -max(0.0, min(capacity_a, excess_a)))
    assist_a = i.bus_current_a - i.assist_threshold_a
    capacity_a = i.dcdc_limit_a * discharge_headroom(i.bank_voltage_v, i.rated_voltage_v,
                                                     i.discharge_taper_v)
    return SplitCommand(False, max(0.0, min(capacity_a, assist_a)))


Strategy = Callable[[SplitInputs, Optional[SplitState]], SplitCommand]

STRATEGIES: dict[str, Strategy] = {
    "passive": passive_split,
    "switched": switched_split,
    "dcdc": dcdc_split,
    "lowpass": lowpass_split,
    "soe_target": soe_target_split,
}
