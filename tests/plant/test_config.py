import typing

import pytest

from plant import config
from plant.config import PlantConfig
from plant.scooter import Scooter

LEAF_TYPES = (int, float, bool, str)


def _leaves(record, prefix=""):
    hints = typing.get_type_hints(type(record))
    for name in record._fields:
        value = getattr(record, name)
        path = f"{prefix}{name}"
        if hasattr(value, "_fields"):
            yield from _leaves(value, path + ".")
        else:
            yield path, hints[name], value


def test_every_leaf_has_a_docs_entry():
    missing = [p for p, _, _ in _leaves(PlantConfig()) if p not in config.DOCS]
    assert missing == []


def test_every_docs_entry_is_a_leaf():
    leaves = {p for p, _, _ in _leaves(PlantConfig())}
    assert sorted(set(config.DOCS) - leaves) == []


def test_docs_entries_give_unit_and_meaning():
    for path, (unit, meaning) in config.DOCS.items():
        assert unit and meaning, path


def test_leaf_types_are_plain_scalars_or_float_tables():
    for path, hint, value in _leaves(PlantConfig()):
        if typing.get_origin(hint) is tuple:
            assert typing.get_args(hint) == (float, ...), path
            assert "table" in config.DOCS[path][1], path
            assert all(type(x) is float for x in value), path
        else:
            assert hint in LEAF_TYPES, path
            assert type(value) is hint, path


# The reference bench: a 54 V 1 F ionistor bank (20 x 2.7 V 20 F in series) in parallel with a
# 10S Li-ion battery (open-circuit 32 V empty .. 42 V full). The shipped preset is checked
# against it through what the plant built from it does, not by reading its numbers back.


def _bench_plant(**changes):
    """The ``m365-bench`` preset's plant tree, with ``section=dict(field=value)`` changes."""
    from hil.scenario import load_vehicle

    plant = load_vehicle("m365-bench")[1].plant
    return plant._replace(**{section: getattr(plant, section)._replace(**fields)
                             for section, fields in changes.items()})


def test_the_bench_bank_charges_as_one_farad_in_parallel_with_the_battery():
    """Regen from 6 m/s with the bank switch closed: the charge the bank takes (its measured
    current, integrated) raises its capacitor voltage by dV = Q / C with C = 1 F, and its
    terminals sit at the battery's (one bus)."""
    scooter = Scooter(_bench_plant(vehicle=dict(initial_speed_mps=6.0)), seed=1)
    h = scooter.step_s
    v0 = scooter.supercap_internal_voltage_v
    charge_c = 0.0
    for _ in range(round(1.0 / h)):
        scooter.step(-15.0, True, 0.0, 0.0, 0.0, 0.0)
        charge_c -= scooter.supercap_current_a * h  # the bank current is positive discharging
        assert scooter.supercap_voltage_v == pytest.approx(scooter.battery_voltage_v, abs=1e-9)
    rise_v = scooter.supercap_internal_voltage_v - v0
    assert charge_c > 0.5  # it did charge (0.92 C)
    assert charge_c / rise_v == pytest.approx(1.0, rel=1e-3)  # leakage: 0.01 %


def test_the_bench_bank_is_rated_54_volts():
    """The plant starts a bank charged to its rated voltage and refuses one charged above it;
    charged through a DC/DC (the converter stops at rated voltage), the bank stops at 54 V."""
    Scooter(_bench_plant(bank=dict(initial_voltage_v=54.0)), seed=1)
    with pytest.raises(ValueError, match="bank.initial_voltage_v"):
        Scooter(_bench_plant(bank=dict(initial_voltage_v=54.05)), seed=1)
    scooter = Scooter(_bench_plant(bank=dict(coupling="dcdc", initial_voltage_v=53.5)), seed=1)
    for _ in range(300):  # 10 A from the bus: about 7 mV a step, 54 V after some 70 steps
        scooter.step(0.0, True, -10.0, 0.0, 0.0, 0.0)
    assert scooter.supercap_current_a == 0.0
    assert scooter.supercap_internal_voltage_v == pytest.approx(54.0, abs=0.01)


@pytest.mark.parametrize(("soc_pct", "ocv_v"), [(0.0, 32.0), (100.0, 42.0)])
def test_the_bench_battery_rests_at_32_volts_empty_and_42_full(soc_pct, ocv_v):
    """At rest (no current) the battery's terminals, and the bank in parallel with it, are at
    the open-circuit voltage of its state of charge."""
    scooter = Scooter(_bench_plant(battery=dict(initial_soc_pct=soc_pct)), seed=1)
    for _ in range(100):
        scooter.step(0.0, True, 0.0, 0.0, 0.0, 0.0)
    assert scooter.battery_voltage_v == pytest.approx(ocv_v, abs=1e-3)
    assert scooter.supercap_voltage_v == pytest.approx(ocv_v, abs=1e-3)


def test_validate_rejects_an_unknown_coupling():
    bad = PlantConfig(bank=PlantConfig().bank._replace(coupling="series"))
    with pytest.raises(ValueError, match="bank.coupling"):
        config.validate(bad)


def test_a_rider_settling_later_than_noticing_is_refused():
    plant = PlantConfig()
    bad = plant._replace(rider=plant.rider._replace(settle_speed_error_mps=0.2))
    with pytest.raises(ValueError, match=r"plant\.rider\.settle_speed_error_mps must be at most "
                                         r"plant\.rider\.notice_speed_error_mps"):
        config.validate(bad)
    config.validate(plant._replace(rider=plant.rider._replace(notice_speed_error_mps=0.0,
                                                              settle_speed_error_mps=0.0)))


def test_a_scooter_motor_whose_torque_and_back_emf_constants_differ_is_refused():
    """Kt != Ke makes the motor create energy (its force Kt i / r against the bus's Ke w i):
    Kt 0.8, Ke 0.5 on m365-coast rode to "completed" with a 29.6 % balance error."""
    plant = PlantConfig()
    bad = plant._replace(motor=plant.motor._replace(torque_constant_nmpa=0.8))
    with pytest.raises(ValueError, match=r"plant\.motor\.torque_constant_nmpa \(0\.8 N m/A\) must "
                                         r"equal plant\.motor\.back_emf_constant_vspr"):
        config.validate(bad)
    both = plant._replace(motor=plant.motor._replace(torque_constant_nmpa=0.8,
                                                     back_emf_constant_vspr=0.8))
    config.validate(both)


def test_a_single_wheel_car_without_wheel_inertia_is_refused():
    """Its wheel's speed is a state of its own: with J = 0, ev-throttle-brake's first full
    tyre force divided by zero in plant.wheel mid-ride (a ZeroDivisionError from sil)."""
    from hil.scenario import load_vehicle

    plant = load_vehicle("ev-speed-pi")[1].plant
    bad = plant._replace(vehicle=plant.vehicle._replace(wheel_inertia_kgm2=0.0))
    with pytest.raises(ValueError, match=r"plant\.vehicle\.wheel_inertia_kgm2 must be > 0 on the "
                                         r"single_wheel layout"):
        config.validate(bad)
    config.validate(plant)
    gokart = load_vehicle("gokart-regen")[1].plant  # the scooter layout lumps it: 0 rides
    assert gokart.vehicle.wheel_inertia_kgm2 == 0.0
    config.validate(gokart)


def test_a_single_wheel_step_too_long_for_the_wheels_back_emf_time_constant_is_refused():
    """The DC machine's torque is held over a step at an extrapolated wheel speed, so its
    back-EMF braking of the wheel alone, tau = J R / (k G)^2, must be resolved by the step:
    ev-throttle-brake with gear 44.2 and k = kv = 0.449 (tau 2.0 ms, 2.5 steps of 5 ms per
    tau) rode to "completed" with the wheel oscillating and a 26 % balance error. The presets'
    steps are 0.08 (EV) and 0.02 (HEV) of their tau; a shorter step makes that car ride."""
    from hil.scenario import load_vehicle

    plant = load_vehicle("ev-speed-pi")[1].plant
    dc = plant.dc_machine._replace(k_nm_per_a=0.449, kv_vs_per_rad=0.449)
    bad = plant._replace(dc_machine=dc, drivetrain=plant.drivetrain._replace(gear_ratio=44.2))
    tau = 4.0 * 0.2 / (0.449 * 44.2) ** 2
    with pytest.raises(ValueError, match=rf"plant\.step_s 0\.005 s is too long .* = "
                                         rf"{tau:.3g} s, .* at most {0.2 * tau:.3g} s"):
        config.validate(bad)
    config.validate(bad._replace(step_s=0.0004))
    for preset in ("ev-speed-pi", "ev-iswara", "hev-brake"):
        config.validate(load_vehicle(preset)[1].plant)


def _suggested_step_s(message):
    import re

    return float(re.search(r"use plant\.step_s at most (\S+) s", message).group(1))


@pytest.mark.parametrize("preset, step_s", [("ev-speed-pi", 0.0125), ("ev-speed-pi", 0.02),
                                            ("awd-regen", 5.0), ("awd-regen", 0.49)])
def test_a_refused_plant_step_suggests_one_that_is_accepted(preset, step_s):
    """The limit rounded down to 3 significant figures, not to nearest: ev-speed-pi's is
    0.01248 s, and 0.0125 s, which it refused, was suggested."""
    from hil.scenario import load_vehicle

    plant = load_vehicle(preset)[1].plant._replace(step_s=step_s)
    with pytest.raises(ValueError, match=r"plant\.step_s .* too long") as err:
        config.validate(plant)
    suggested = _suggested_step_s(str(err.value))
    assert suggested < step_s
    config.validate(plant._replace(step_s=suggested))


def test_a_two_axle_step_too_long_for_its_constant_power_drive_is_refused():
    """Above the base speed the motors' constant-power force 2 P / v is held over a step at its
    start speed: the speed settles with tau = M v_b^2 / (2 P) (awd-regen: 2.43 s), and a 5 s step
    rode awd-throttle-coast 648 m for the 610 m of the preset's 10 ms step. A car without a
    power limit (max_power_w 0) has no constant-power region to resolve."""
    from hil.scenario import load_vehicle

    plant = load_vehicle("awd-regen")[1].plant
    dt, vc = plant.drivetrain, plant.vehicle
    base_mps = dt.max_power_w / dt.max_torque_nm * vc.wheel_radius_m / dt.gear_ratio
    tau = (vc.mass_kg + vc.rider_mass_kg) * base_mps ** 2 / (2.0 * dt.max_power_w)
    with pytest.raises(ValueError, match=rf"plant\.step_s 5 s is too long for this two_axle car"
                                         rf".* = {tau:.3g} s; use plant\.step_s at most"):
        config.validate(plant._replace(step_s=5.0))
    config.validate(plant)
    config.validate(plant._replace(step_s=5.0, drivetrain=dt._replace(max_power_w=0.0)))
