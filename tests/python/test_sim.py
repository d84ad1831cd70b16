"""sim(**options) against `wallflow sim` with the same options: summary.json (but
its wall-clock fields) and every trajectory.csv column, to the printed digit."""

import json

import numpy as np
import pytest

import wallflow
from conftest import cli_error
from formats import read_csv_columns

WALL_CLOCK = {"wall_time_s", "steps_per_s", "rays_per_s", "stage_times"}


@pytest.mark.parametrize("options", [
    {"world": "gaps", "sensor": "ideal", "duration": "20s", "seed": 3, "flow_noise_rel": 0.1},
    {"world": "corridor", "sensor": "rendered", "duration": "2s", "camera": "cylinder:180x32:60"},
])
def test_sim_equals_the_command_line(cli, tmp_path, options):
    args = ["sim", "--out", tmp_path / "cli", "--no-map", "--no-progress"]
    for key, value in options.items():
        args += ["--" + key.replace("_", "-"), value]
    cli(*args)
    expected = json.loads((tmp_path / "cli" / "summary.json").read_text())
    columns = read_csv_columns(tmp_path / "cli" / "trajectory.csv")

    result = wallflow.sim(**options)
    summary, trajectory = result["summary"], result["trajectory"]
    assert set(summary) == set(expected)
    for key in set(expected) - WALL_CLOCK:
        assert summary[key] == expected[key], key
    assert list(trajectory) == list(columns)
    for name, values in columns.items():
        if name == "side":
            np.testing.assert_array_equal(trajectory[name], np.array(values))
        else:
            assert trajectory[name].dtype == np.float64, name
            np.testing.assert_array_equal(trajectory[name], np.array(values, dtype=float), err_msg=name)
    assert trajectory["t"].size == summary["steps"]  # one row per step (log_every 1)


def test_sim_keeps_its_outputs_with_out(tmp_path):
    out = tmp_path / "kept"
    wallflow.sim(world="corridor", sensor="ideal", duration="5s", out=str(out))
    assert (out / "trajectory.csv").is_file() and (out / "map.png").is_file()


def test_sim_bad_options_raise_value_error_with_the_command_lines_message(cli, tmp_path):
    for kwargs, args in (({"world": "no_such_world"}, ["--world", "no_such_world"]),
                         ({"speed": -1, "sensor": "ideal"}, ["--speed", "-1", "--sensor", "ideal"]),
                         ({"no_such_option": 1}, ["no_such_option=1"])):
        expected = cli_error(cli("sim", *args, "--out", tmp_path / "bad", check=False))
        with pytest.raises(ValueError) as e:
            wallflow.sim(**kwargs)
        assert str(e.value) == expected, kwargs
