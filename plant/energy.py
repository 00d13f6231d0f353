"""The plant's energy ledger, in joules, and its balance check.

Flows accumulate over the ride; ``kinetic_j`` and the ``*_stored_j`` fields are current values
(their initial values are kept to form the changes). Sources are the battery's chemistry and the
drop in stored energy (bank capacitor, battery RC pair, motor inductance); sinks are the kinetic
energy gained, the potential energy gained and every loss (electrical heat, brake, rolling, air).
"""

from __future__ import annotations


class EnergyLedger:
    """Joule counters; one instance per ride."""

    __slots__ = (
        "battery_out_j", "battery_in_j", "battery_chemical_j", "battery_loss_j",
        "supercap_out_j", "supercap_in_j", "supercap_loss_j",
        "copper_loss_j", "inverter_loss_j", "dcdc_loss_j",
        "brake_j", "rolling_j", "aero_j", "potential_j", "kinetic_j",
        "motor_work_j", "motor_loss_j", "drivetrain_loss_j", "tyre_slip_j", "regen_bus_j",
        "supercap_stored_j", "battery_rc_stored_j", "inductor_stored_j",
        "initial_kinetic_j", "initial_supercap_stored_j", "initial_battery_rc_stored_j",
        "initial_inductor_stored_j",
    )

    def __init__(self, kinetic_j: float = 0.0, supercap_stored_j: float = 0.0,
                 battery_rc_stored_j: float = 0.0, inductor_stored_j: float = 0.0):
        self.battery_out_j = 0.0  # battery terminal energy delivered (discharge)
        self.battery_in_j = 0.0  # battery terminal energy received (charge, regen), positive
        self.battery_chemical_j = 0.0  # net OCV * charge taken from the chemistry
        self.battery_loss_j = 0.0  # R0 and R1 heat
        self.supercap_out_j = 0.0  # bank terminal energy delivered
        self.supercap_in_j = 0.0  # bank terminal energy received, positive
        self.supercap_loss_j = 0.0  # ESR and leakage heat
        self.copper_loss_j = 0.0  # motor winding heat
        self.inverter_loss_j = 0.0  # inverter conduction heat
        self.dcdc_loss_j = 0.0  # DC/DC converter heat
        self.brake_j = 0.0  # mechanical brake heat
        self.rolling_j = 0.0  # rolling resistance heat
        self.aero_j = 0.0  # air drag
        self.potential_j = 0.0  # net potential energy gained (negative downhill)
        self.kinetic_j = kinetic_j  # current kinetic energy (with the wheel's rotation)
        self.motor_work_j = 0.0  # motor force times distance (negative = regenerating)
        self.motor_loss_j = 0.0  # efficiency-model loss (drivetrain.motor_efficiency < 1)
        self.drivetrain_loss_j = 0.0  # motor-shaft viscous damping (drivetrain.damping)
        self.tyre_slip_j = 0.0  # front tyre contact-patch heat (plant.tyre_slip.enabled)
        # energy the motor drive puts onto the DC bus while it regenerates (a flow between
        # terms above, not a term of the balance): the ride's recovered energy
        self.regen_bus_j = 0.0
        self.supercap_stored_j = supercap_stored_j
        self.battery_rc_stored_j = battery_rc_stored_j
        self.inductor_stored_j = inductor_stored_j
        self.initial_kinetic_j = kinetic_j
        self.initial_supercap_stored_j = supercap_stored_j
        self.initial_battery_rc_stored_j = battery_rc_stored_j
        self.initial_inductor_stored_j = inductor_stored_j

    def losses_j(self) -> float:
        """Every heat term together."""
        return (self.battery_loss_j + self.supercap_loss_j + self.copper_loss_j
                + self.inverter_loss_j + self.dcdc_loss_j + self.brake_j + self.rolling_j
                + self.aero_j + self.motor_loss_j + self.drivetrain_loss_j + self.tyre_slip_j)

    def sources_j(self) -> float:
        """Battery chemistry plus the drop in stored electrical energy."""
        return (self.battery_chemical_j
                + self.initial_supercap_stored_j - self.supercap_stored_j
                + self.initial_battery_rc_stored_j - self.battery_rc_stored_j
                + self.initial_inductor_stored_j - self.inductor_stored_j)

    def sinks_j(self) -> float:
        """Kinetic and potential energy gained plus all losses."""
        return (self.kinetic_j - self.initial_kinetic_j) + self.potential_j + self.losses_j()

    def balance_error_pct(self) -> float:
        """|sources - sinks| as a percentage of the energy moved (the larger of the sum of the
        loss terms plus the magnitudes of the kinetic and potential changes, and |sources|)."""
        moved = (self.losses_j() + abs(self.kinetic_j - self.initial_kinetic_j)
                 + abs(self.potential_j))
        scale = max(moved, abs(self.sources_j()))
        if scale <= 0.0:
            return 0.0
        return 100.0 * abs(self.sources_j() - self.sinks_j()) / scale

    def flows_j(self) -> dict[str, float]:
        """The ride's energy flows by name (J): sources (battery chemistry, drop in stored
        energy), the kinetic and potential energy gained, and every loss."""
        return {
            "battery_chemical": self.battery_chemical_j,
            "bank_stored_drop": self.initial_supercap_stored_j - self.supercap_stored_j,
            "other_stored_drop": (self.initial_battery_rc_stored_j - self.battery_rc_stored_j
                                  + self.initial_inductor_stored_j - self.inductor_stored_j),
            "kinetic_gain": self.kinetic_j - self.initial_kinetic_j,
            "potential_gain": self.potential_j,
            "battery_loss": self.battery_loss_j,
            "bank_loss": self.supercap_loss_j,
            "motor_copper": self.copper_loss_j,
            "inverter": self.inverter_loss_j,
            "dcdc": self.dcdc_loss_j,
            "motor_efficiency_loss": self.motor_loss_j,
            "drivetrain_damping": self.drivetrain_loss_j,
            "friction_brake": self.brake_j,
            "rolling": self.rolling_j,
            "aero": self.aero_j,
            "tyre_slip": self.tyre_slip_j,
        }

    def as_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in self.__slots__}
