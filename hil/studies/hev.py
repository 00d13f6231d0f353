"""`hev-brake`: single-wheel braking with PI slip control and a DC generator (REFERENCE section 2).

    M dv/dt = -Fx_brake,  Fz = M g,  Fx = mu(lambda) Fz,  lambda = (v - r w) / v
    Jt dw/dt = Fx r - Tf   (plant.wheel, traction sign convention)
    L di/dt + Kv w + R i = Vin, T = k i  (plant.dc_machine on the wheel, generating into Vin)

The brake is applied ``study.brake_delay_s`` after the start; the wanted braking torque
(``study.brake_torque_max_nm``, enough to lock the wheel) is limited by the firmware's
``SlipController`` to the target slip. The DC machine brakes first (its current commanded to the
torque, within its current limit and the voltage range 0..Vin); the friction brake takes the rest.
Wheel radius and inertia are not given by the study: the preset's values are used.
"""

from __future__ import annotations

from typing import Any, Callable, Optional

from firmware.slip_control import SlipController
from plant import tyre
from plant.dc_machine import DcMachine
from plant.ledger import Ledger
from plant.wheel import Wheel, slip_ratio

from .common import (Row, add_panel, add_published, add_trace, balance_row, columns,
                     tree_for)

STUDY = "hev"
PRESET = "hev-brake"


TRACE_S = 0.005  # the figure's sampling of the run (``simulate``'s "trace")


def simulate(tree: Any, v0_mps: float, target_slip: float, surface: str,
             max_time_s: float = 40.0) -> dict[str, Any]:
    """One braking run. ``trace`` lists (t, v, slip, generated current, impulse so far) every
    TRACE_S and at the end; slip is the study's (v - r w) / v, positive braking."""
    p = tree.plant
    vc, tc, dc, st = p.vehicle, p.tyre, p.dc_machine, p.study
    h = p.step_s
    m = vc.mass_kg + vc.rider_mass_kg
    r = vc.wheel_radius_m
    jw = vc.wheel_inertia_kgm2
    fz = m * vc.gravity_mps2
    mu = tyre.curve(tc.model, surface, (tc.pacejka_b, tc.pacejka_c, tc.pacejka_d, tc.pacejka_e)).mu
    wheel = Wheel(mu, r, jw, m, tc.slip_eps_mps, p.friction_brake.theta_radps)
    machine = DcMachine(dc.resistance_ohm, dc.inductance_h, dc.kv_vs_per_rad, dc.k_nm_per_a, h)
    slip = SlipController(st.slip_kp_nm, st.slip_ki_nm_per_s, target_slip, 0.0,
                          st.brake_torque_max_nm, tc.slip_eps_mps)
    ledger = Ledger()
    v, w = v0_mps, v0_mps / r
    ledger.start(0.5 * m * v * v + 0.5 * jw * w * w)
    t = impulse = charge = peak_current = 0.0
    w_prev = w
    trace = [(0.0, v, 0.0, 0.0, 0.0)]
    n = 0
    every = max(1, int(round(TRACE_S / h)))
    while t < max_time_s and v > 0.01:
        request = st.brake_torque_max_nm if t >= st.brake_delay_s - 1e-12 else 0.0
        torque = slip.update(w * r, v, request, h) if request > 0.0 else 0.0
        # Generator first: the current giving the braking torque, within its limits.
        w_mid = w + 0.5 * (w - w_prev)
        want_a = -min(torque / dc.k_nm_per_a, dc.current_limit_a)
        volts = machine.voltage_for_current(want_a, w_mid)
        volts = min(max(volts, 0.0), dc.supply_v)
        e0 = machine.magnetic_energy_j()
        gen = machine.step(volts, w_mid)
        gen_nm = -gen.torque_nm  # braking torque from the machine (>= 0 generating)
        friction_nm = max(0.0, torque - gen_nm)
        step = wheel.step(w, v, -gen_nm, friction_nm, fz, 0.0, h)
        w_prev = w
        w, v = step.wheel_speed_radps, step.speed_mps
        # The impulse from the tyre curve at the step's end (the implicit step's force), not
        # from the speed change: it equals M (v0 - v) only where the wheel integrator lands on
        # the curve, so the published "impulse = M v0" checks the integration too.
        impulse += -wheel.force_n(w, v, fz) * h
        charge += -gen.mean_current_a * h
        peak_current = max(peak_current, -gen.mean_current_a)
        ledger.add("battery", gen.terminal_j)  # Vin delivers V i h (negative: charged)
        ledger.add("stored", machine.magnetic_energy_j() - e0)
        ledger.add("motor_copper", gen.copper_loss_j)
        # EMF power vs shaft work: the held-speed EMF differs from w dtheta by O(h^2).
        ledger.add("gap_electromechanical", gen.emf_j - (-gen_nm) * step.angle_rad)
        ledger.add("friction_brake", step.brake_j - 0.0)
        ledger.add("tyre_slip", step.slip_loss_j)
        t += h
        n += 1
        if n % every == 0:
            trace.append((t, v, -slip_ratio(w, v, r, tc.slip_eps_mps), -gen.mean_current_a,
                          impulse))
    if trace[-1][0] < t:
        trace.append((t, v, -slip_ratio(w, v, r, tc.slip_eps_mps), -gen.mean_current_a, impulse))
    ledger.kinetic_j = 0.5 * m * v * v + 0.5 * jw * w * w
    return {"t_s": t, "impulse_ns": impulse, "charge_c": charge, "peak_current_a": peak_current,
            "recovered_j": -ledger.terms.get("battery", 0.0), "ledger": ledger, "mass_kg": m,
            "trace": trace}


def run(tree: Any = None, progress: Optional[Callable[[str], None]] = None,
        traces: Optional[dict] = None) -> list[Row]:
    """The rows; with a ``traces`` dict, also speed, slip, generated current and impulse against
    time for every case (``common.add_trace``)."""
    tree = tree_for(PRESET, tree)
    rows: list[Row] = []
    for v0, published in ((16.66, 7450.0), (25.0, 11200.0)):
        for target in (0.05, 0.1):
            for surface in ("dry", "wet"):
                res = simulate(tree, v0, target, surface)
                case = f"v0 {v0} m/s, slip {target}, {surface}"
                rows.append(Row(STUDY, case, "braking impulse", published, res["impulse_ns"],
                                "N s", 0.03))
                rows.append(Row(STUDY, case, "stopping time", None, res["t_s"], "s", 0.0))
                rows.append(Row(STUDY, case, "peak generated current", None,
                                res["peak_current_a"], "A", 0.0))
                rows.append(Row(STUDY, case, "energy into Vin", None, res["recovered_j"], "J", 0.0))
                rows.append(balance_row(STUDY, case, res["ledger"].balance_error_pct()))
                _record(traces, tree, v0, published, target, surface, res["trace"])
                if progress:
                    progress(case)
    return rows


def _record(traces: Optional[dict], tree: Any, v0: float, published_ns: float, target: float,
            surface: str, trace: list[tuple[float, float, float, float, float]]) -> None:
    if traces is None:
        return
    t, v, slip, current, impulse = columns(trace)
    label = f"slip {target}, {surface}"
    where = f"v0 {v0} m/s"
    add_trace(traces, f"{where}: vehicle speed", label, t, v, "time (s)", "speed (m/s)")
    panel = f"{where}: slip (v - r w) / v, target dashed"
    add_trace(traces, panel, label, t, slip, "time (s)", "slip (1)")
    add_panel(traces, panel, ylim=(-0.01, 0.2),
                  note="off the scale: the wheel's lock-up at brake onset (slip up to 1)")
    if surface == "dry":
        add_trace(traces, panel, f"target {target}", None, target, kind="reference")
    panel = f"{where}: generated current (the study's figure of interest)"
    add_trace(traces, panel, label, t, current, "time (s)", "current into Vin (A)")
    if target == 0.05 and surface == "dry":
        limit = tree.plant.dc_machine.current_limit_a
        add_trace(traces, panel, f"current limit {limit:g} A", None, limit, kind="reference")
    panel = f"{where}: braking impulse, integral of Fx dt"
    add_trace(traces, panel, label, t, [i / 1000.0 for i in impulse], "time (s)",
              "impulse (kN s)")
    if target == 0.05 and surface == "dry":
        add_published(traces, panel, f"published {published_ns:g} N s", published_ns / 1000.0)
