"""The plant: an M365-class e-scooter with a supercapacitor bank, its rider and its sensors,
and the published studies' cars.

One module per part, composed by ``scooter.Scooter``:

- ``config``: the parameter tree (nested NamedTuples, `m365-bench` defaults) and ``DOCS``
- ``first_order``: exact zero-order-hold step of a first-order lag (shared by motor, RC, bank)
- ``motor``: DC-equivalent R-L-EMF hub motor, exact step, mean current, copper loss
- ``inverter``: deadbeat current control within phase, bus-current and bus-voltage limits
- ``battery``: OCV(SOC) table, R0 + one RC pair, coulomb counting
- ``supercap``: the bank (C, ESR, leakage) and the ideal DC/DC coupling
- ``dc_bus``: the algebraic DC bus solution for the step
- ``vehicle``: longitudinal dynamics with Coulomb rolling resistance and brake
- ``sensors``: ACS712, dividers, ADS1015 round robin, Hall timer, handlebar ESP32 ADC
- ``energy``: the energy ledger and its balance check
- ``profile``, ``rider``: speed profiles and the riders that follow them or play phases

The studies' cars (REFERENCE sections 2 to 4) are composed from the same kind of parts:

- ``single_wheel``: lumped wheel on a tyre curve, DC machine, ideal boost, friction brake
- ``two_axle``: point mass on two axles, two motors, tyre forces in (the AWD study)
- ``tyre``, ``wheel``, ``longitudinal``, ``dc_machine``, ``boost``, ``friction_brake``: their parts
- ``ledger``: joules per named flow, the studies' energy ledger
"""
