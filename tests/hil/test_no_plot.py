"""`--no-plot` and the plugin's ``plot``: a ride without its plot writes everything else as
the ride with it does."""

import json

from hil.cli import main

WALL = ("wall_s", "realtime_factor", "bus_log_start_s", "processes")


def _summary(out):
    s = json.loads((out / "summary.json").read_text())
    return {k: v for k, v in s.items() if k not in WALL}


def test_a_ride_with_no_plot_writes_no_run_png_and_the_same_figures(tmp_path, capsys):
    drawn, plain = tmp_path / "drawn", tmp_path / "plain"
    assert main(["sil", "--duration", "3", "--no-progress", "--out", str(drawn)]) == 0
    assert main(["sil", "--duration", "3", "--no-progress", "--no-plot", "--out", str(plain)]) == 0
    wrote = capsys.readouterr().out.splitlines()[-1]
    assert (drawn / "run.png").stat().st_size > 0
    assert not (plain / "run.png").exists()
    assert "run.png" not in wrote and "signals.csv" in wrote
    assert (plain / "signals.csv").read_bytes() == (drawn / "signals.csv").read_bytes()
    assert _summary(plain) == _summary(drawn)


def test_a_replay_with_no_plot_writes_no_replay_png(tmp_path):
    run, drawn, plain = tmp_path / "run", tmp_path / "drawn", tmp_path / "plain"
    assert main(["sil", "--duration", "2", "--no-progress", "--no-plot", "--bus-log",
                 "--out", str(run)]) == 0
    for out, extra in ((drawn, []), (plain, ["--no-plot"])):
        assert main(["replay", str(run / "bus.log"), "--check", "--no-progress",
                     "--out", str(out), *extra]) == 0
    assert (drawn / "replay.png").stat().st_size > 0
    assert not (plain / "replay.png").exists()
    assert (plain / "replay.csv").read_bytes() == (drawn / "replay.csv").read_bytes()


def test_the_plugins_rides_draw_run_png_only_when_asked(sil):
    assert not (sil(duration_s=1.0).out_dir / "run.png").exists()
    assert (sil(duration_s=1.0, plot=True).out_dir / "run.png").stat().st_size > 0


def test_a_sweep_with_no_plot_writes_no_sweep_png_and_the_same_rows(tmp_path, capsys):
    drawn, plain = tmp_path / "drawn", tmp_path / "plain"
    args = ["sweep", "--scenario", "m365-coast", "--vary", "firmware.kers_level=weak,strong",
            "--duration", "1", "--jobs", "1", "--no-progress"]
    assert main([*args, "--out", str(drawn)]) == 0
    assert main([*args, "--no-plot", "--out", str(plain)]) == 0
    wrote = capsys.readouterr().out.splitlines()[-1]
    assert (drawn / "sweep.png").stat().st_size > 0
    assert sorted(p.name for p in plain.iterdir()) == ["summary.json", "sweep.csv"]
    assert "sweep.png" not in wrote and "sweep.csv" in wrote
    assert (plain / "sweep.csv").read_bytes() == (drawn / "sweep.csv").read_bytes()
    wall = {"check_s"}
    assert ({k: v for k, v in _summary(plain).items() if k not in wall}
            == {k: v for k, v in _summary(drawn).items() if k not in wall})
