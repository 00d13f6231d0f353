"""The study runners and `regen-hil reproduce`: the published figures that must come out."""

import json
import math

import pytest

from hil.reproduce import reproduce
from hil.scenario import load_scenario, load_vehicle
from hil.studies import bench, gokart, hev


@pytest.fixture(scope="module")
def gokart_tree():
    return load_vehicle("gokart-regen")[1]


@pytest.fixture(scope="module")
def gokart_full_throttle(gokart_tree):
    """100 s at full throttle from rest on the study's equations (two tests read it)."""
    return gokart.simulate(gokart_tree, [gokart.Phase(100.0, 1.0)])


@pytest.fixture(scope="module")
def gokart_coast_regen():
    """The built-in gokart-coast-regen scenario on the study's equations (two tests read it)."""
    return gokart.run_scenario(load_scenario("gokart-coast-regen"))


def test_gokart_full_throttle_settles_at_the_published_13_7_mps(gokart_full_throttle):
    res = gokart_full_throttle
    assert res.speed_mps == pytest.approx(13.7, rel=0.03)
    assert res.ledger.balance_error_pct() <= 0.1


def test_a_gokart_ride_that_stops_at_rest_ends_its_tail_after_the_stop_and_loses_nothing(
        gokart_tree):
    phases = [gokart.Phase(5.0, 1.0), gokart.Phase(20.0, 0.0, 1.0)]  # at rest well before 25 s
    whole = gokart.simulate(gokart_tree, phases)
    short = gokart.simulate(gokart_tree, phases, stop_at_rest=True)
    assert whole.stop_time_s is not None and whole.stop_time_s < 20.0
    assert short.stop_time_s == whole.stop_time_s
    assert short.t_s == pytest.approx(whole.stop_time_s + gokart.REST_TAIL_S, abs=0.01)
    assert whole.t_s == pytest.approx(25.0)
    assert (short.distance_m, short.soc_pct, short.speed_mps) == (
        whole.distance_m, whole.soc_pct, whole.speed_mps)
    assert short.ledger.as_dict() == whole.ledger.as_dict()
    assert short.trace == [p for p in whole.trace if p[0] <= short.t_s + 1e-9]


def test_gokart_coasting_with_regen_stops_sooner_and_keeps_more_soc(gokart_coast_regen):
    on = gokart_coast_regen
    off = gokart.run_scenario(load_scenario("gokart-coast-noregen"))
    assert on.stop_time_s is not None and off.stop_time_s is not None
    assert on.stop_time_s < off.stop_time_s
    assert on.soc_pct > off.soc_pct



def test_gokart_coast_then_brake_stops_shorter_with_a_shorter_coast_and_a_firmer_pedal(
        gokart_tree, gokart_full_throttle, gokart_coast_regen):
    tree = gokart_tree
    released_at_m = gokart_full_throttle.distance_m
    rows = {(r.case, r.quantity): r.simulated
            for r in gokart.coast_then_brake_rows(tree, released_at_m)}

    def got(coast_s, pedal, quantity):
        case = f"100 s full throttle, coast {coast_s:g} s, then brake pedal {pedal:.0%}"
        return rows[(case, quantity)]

    for pedal in (0.5, 1.0):
        assert got(3, pedal, "stopping distance after release") < got(
            10, pedal, "stopping distance after release")
    for coast_s in (3, 10):
        assert got(coast_s, 1.0, "time to rest after release") < got(
            coast_s, 0.5, "time to rest after release")
    assert all(v <= 0.1 for (_, q), v in rows.items() if q == "energy_balance_error_pct")
    # The built-in scenario is the first profile, pedal 50 %: braking ends the coast sooner.
    braked = gokart.run_scenario(load_scenario("gokart-coast-brake"))
    coasted = gokart_coast_regen
    assert braked.stop_time_s is not None and coasted.stop_time_s is not None
    assert braked.stop_time_s - 1.0 - 100.0 == pytest.approx(
        got(3, 0.5, "time to rest after release"), abs=0.01)
    assert braked.stop_time_s < coasted.stop_time_s


def test_hev_braking_impulse_is_m_v0():
    """The impulse is summed from the tyre curve's force, not from the speed change: M v0 comes
    out only if the wheel integrator's force is the curve's."""
    _, tree = load_vehicle("hev-brake")
    res = hev.simulate(tree, 16.66, 0.1, "dry")
    assert res["impulse_ns"] == pytest.approx(450.0 * (16.66 - 0.01), rel=1e-3)
    assert res["impulse_ns"] == pytest.approx(7450.0, rel=0.03)
    assert res["ledger"].balance_error_pct() <= 0.1


@pytest.mark.parametrize("surface,a,b,c", [("dry", 0.6, 18.0, 0.52), ("wet", 0.15, 40.0, 0.52)])
@pytest.mark.parametrize("target", [0.05, 0.1])
def test_hev_slip_control_holds_its_target_and_stops_as_mu_of_that_slip_says(surface, a, b, c,
                                                                            target):
    """Closed form: with the slip held at the target, M dv/dt = -mu(target) M g, so the car
    stops v0 / (mu g) after the 0.2 s reaction (REFERENCE's printed Burckhardt sets); the PI's
    settling and the last metres at low speed add a little."""
    _, tree = load_vehicle("hev-brake")
    res = hev.simulate(tree, 16.66, target, surface)
    braking = [p for p in res["trace"] if p[0] > 1.0 and p[1] > 2.0]
    mean_slip = sum(p[2] for p in braking) / len(braking)
    assert mean_slip == pytest.approx(target, rel=0.03)
    mu = a * (1.0 - math.exp(-b * target) - c * target)
    assert res["t_s"] == pytest.approx(0.2 + 16.66 / (mu * 9.81), rel=0.05)


@pytest.fixture(scope="module")
def reproduced_bench(tmp_path_factory):
    """`reproduce bench` once, with what it printed: (folder, rows, output). Two tests read the
    same folder; each ran it (and drew bench.png) before."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("reproduce-bench")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        rows = reproduce("bench", out, progress=False, echo=True)
    return out, rows, printed.getvalue()


def test_reproduce_bench_writes_json_and_csv_and_passes(reproduced_bench):
    out, rows, _ = reproduced_bench
    assert rows and all(r.ok for r in rows)
    data = json.loads((out / "reproduce.json").read_text())
    assert data["complete"] and data["studies"] == data["studies_done"] == ["bench"]
    assert {"case", "quantity", "published", "simulated", "relative_error", "tolerance", "ok"} <= set(data["rows"][0])
    assert (out / "reproduce.csv").read_text().startswith("study,")


def test_unknown_study_is_a_user_error(tmp_path):
    from hil.errors import UserError

    with pytest.raises(UserError):
        reproduce("nope", tmp_path, progress=False, echo=False)


def test_reproduce_draws_one_figure_per_study_beside_the_tables(reproduced_bench):
    out, _, printed = reproduced_bench
    png = out / "bench.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000  # four panels of curves, not an empty canvas
    assert printed.rstrip().endswith("reproduce.json, reproduce.csv, bench.png")


def test_figure_writer_in_a_worker_process_writes_the_same_figure(tmp_path):
    from hil.reproduce import FigureWriter

    traces = {}
    bench.run(traces=traces)
    with FigureWriter(tmp_path, background=True) as figures:
        figures.submit("bench", traces)
        figures.submit("empty", {})  # a study that recorded nothing: no figure
        written = figures.finish()
    assert written == [tmp_path / "bench.png"]
    assert (tmp_path / "bench.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("study", [bench, hev])
def test_recording_traces_fills_panels_and_leaves_the_rows_as_they_were(study):
    plain = study.run()
    traces = {}
    recorded = study.run(traces=traces)
    assert recorded == plain  # same values, same order
    panels = [p for p in traces.values() if p["lines"]]
    assert panels and all(p["xlabel"] and p["ylabel"] for p in panels)
    for p in panels:
        for line in p["lines"]:
            if line["x"] is not None:
                assert len(line["x"]) == len(line["y"]) > 0
    assert any(line["kind"] in ("published", "published_bar") for p in panels
               for line in p["lines"])


def test_bench_ride_beats_the_published_tracking_error_and_ends_regen_near_1_mps():
    rows = {r.quantity: r for r in bench.ride_rows()}
    steady = next(r for q, r in rows.items() if q.startswith("mean |speed - target| on steady"))
    assert steady.simulated <= 0.03
    assert rows["steady tracking error at most the published 0.03 m/s (to beat)"].ok
    ends = next(r for q, r in rows.items() if q.startswith("speed where electric braking ends"))
    assert ends.ok and ends.derived
    assert rows["energy_balance_error_pct"].ok
    assert 0.0 < rows["energy recovered / energy drawn from the battery"].simulated < 100.0


def test_a_study_answers_to_its_name_with_a_hyphen_and_to_its_preset():
    from hil.errors import UserError
    from hil.reproduce import study_name

    assert study_name("ev-speed-pi") == study_name("ev_speed_pi") == "ev_speed_pi"
    assert study_name("awd-regen") == "awd" and study_name("m365-bench") == "bench"
    with pytest.raises(UserError, match="unknown study 'm365'"):
        study_name("m365")


def test_an_interrupted_reproduce_keeps_the_studies_done(tmp_path, monkeypatch, capsys):
    """Ctrl-C in the second study: the first one's rows are in reproduce.json and .csv."""
    from hil.studies.common import Row

    first = [Row("bench", "case", "q", 1.0, 1.0, "-", 0.03),
             Row("bench", "case", "r", 2.0, 3.0, "-", 0.03)]

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "run", lambda *a, **k: list(first))
    monkeypatch.setattr(gokart, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        reproduce("all", tmp_path, progress=False, echo=True)
    data = json.loads((tmp_path / "reproduce.json").read_text())
    assert not data["complete"] and data["studies_done"] == ["bench"]  # (was a bare list)
    assert [(r["quantity"], r["ok"]) for r in data["rows"]] == [("q", True), ("r", False)]
    assert len((tmp_path / "reproduce.csv").read_text().splitlines()) == 3
    assert not list(tmp_path.glob(".*.tmp"))
    out = capsys.readouterr().out
    assert "== bench (m365-bench) ==" in out  # its table was printed as it finished
    assert "interrupted after 1 of 5 studies; 2 rows, 1 out of tolerance" in out


def test_a_reproduce_interrupted_before_its_first_study_says_so_once_and_leaves_no_folder(
        tmp_path, monkeypatch, capsys):
    """Interrupted with no study done, reproduce printed its `interrupted after 0 of 5
    studies` line and then `regen-hil: interrupted` as well, and exited 1 as a failure."""
    from hil.cli import main

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bench, "run", interrupted)
    out = tmp_path / "out"
    assert main(["reproduce", "all", "--out", str(out), "--no-progress"]) == 130
    printed = capsys.readouterr()
    assert printed.out.strip() == "interrupted after 0 of 5 studies" and printed.err == ""
    assert not out.exists()
