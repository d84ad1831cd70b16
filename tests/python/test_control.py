"""qcurve against `wallflow qcurve` (qcurve.csv, 17 digits); WallController2D against
the command `wallflow sense` computes from its own circle flow, and its believed wall
dead-reckoned through a blind step against the closed form."""

import json
import math

import numpy as np
import pytest

import wallflow
from conftest import cli_error
from formats import read_csv_columns


@pytest.mark.parametrize("theta_r, mask, form", [
    ("3pi/2", None, "paper"),
    ("0", "0:40deg,100:130deg", "paper"),
    ("1.2", "10deg:200deg", "regularized"),
])
def test_qcurve_equals_the_command_line(cli, tmp_path, theta_r, mask, form):
    args = ["qcurve", "--theta-r", theta_r, "--form", form, "--out", tmp_path / "q"]
    if mask:
        args += ["--mask", mask]
    cli(*args)
    csv = read_csv_columns(tmp_path / "q" / "qcurve.csv")
    theta, q = wallflow.qcurve(theta_r, bearings=80, mask=mask, form=form)
    assert theta.dtype == np.float64 and theta.shape == (720,)
    np.testing.assert_array_equal(theta, np.array(csv["theta_rad"], dtype=float))
    np.testing.assert_array_equal(q, np.array(csv["q"], dtype=float))
    assert np.abs(q).max() > 0.1


def test_qcurve_mask_as_radian_pairs_is_the_text_mask():
    _, q_text = wallflow.qcurve(0.0, mask="0:40deg,100:130deg")
    _, q_pairs = wallflow.qcurve(0.0, mask=[(0.0, math.radians(40)), (math.radians(100), math.radians(130))])
    np.testing.assert_allclose(q_pairs, q_text, rtol=0, atol=1e-12)


def test_qcurve_bad_bearings_raise_value_error():
    with pytest.raises(ValueError, match="multiple of 4"):
        wallflow.qcurve(0.0, bearings=81)


@pytest.mark.parametrize("pose, side", [("5,0.25,1,0", "auto"), ("5,-0.3,1,0.2", "right")])
def test_wall_follower_steers_as_sense_does(cli, tmp_path, pose, side):
    out = tmp_path / "sense"
    cli("sense", "--world", "corridor", "--pose", pose, "--velocity", "1", "--sensor", "ideal",
        "--side", side, "--distance", "0.5", "--out", out)
    circle = read_csv_columns(out / "circle.csv")
    summary = json.loads((out / "summary.json").read_text())
    flow = np.array(circle["flow"], dtype=float)
    valid = np.array(circle["valid"], dtype=int) != 0
    np.testing.assert_array_equal(np.array(circle["alpha_rad"], dtype=float), wallflow.bearings(flow.size))

    # sense on the ideal sensor steps the paper preset once, at rest (yaw rate 0), 1 m/s, dt 0.05 s.
    controller = wallflow.WallController2D(preset="paper", side=side, mu_ref=1.0 / 0.5)
    command = controller.step(flow, valid, yaw_rate=0.0, speed=1.0, dt=0.05)
    for key, expected in (("q", "q"), ("mu", "mu"), ("theta_r", "theta_r"), ("cost", "E"),
                          ("yaw_rate", "yaw_rate_rad_per_s"), ("side", "side"),
                          ("usable_fraction", "usable_fraction")):
        assert command[key] == summary[expected], key
    assert abs(command["q"]) > 1e-3, "a wall in view steers"


def test_robust_belief_is_dead_reckoned_through_a_blind_step(cli, tmp_path):
    # One wall on the left, the heading 0.2 rad into it: the first step's fit is the belief;
    # a step without flow moves it along the straight arc: theta stays, d' = d - v sin(theta) dt.
    out = tmp_path / "sense"
    cli("sense", "--world", "long_wall", "--pose", "-50,-1,1,0.2", "--velocity", "1", "--sensor", "ideal",
        "--out", out)
    circle = read_csv_columns(out / "circle.csv")
    flow = np.array(circle["flow"], dtype=float)
    valid = np.array(circle["valid"], dtype=int) != 0
    controller = wallflow.WallController2D(preset="robust")
    step = controller.step(flow, valid, yaw_rate=0.0, speed=1.0, dt=0.05)
    assert not step["belief"]["valid"], "the first command is computed before any belief"
    first = controller.belief  # the estimator has taken the step's fit
    assert first["valid"]
    v, dt = 1.0, 0.1  # the speed sense flew at, so the belief's d = v / mu is the true one
    blind = controller.step(np.zeros(flow.size), np.zeros(flow.size, dtype=bool), yaw_rate=0.0,
                            speed=v, dt=dt)
    assert blind["usable_fraction"] == 0
    after = controller.belief
    assert blind["belief"] == after, "the blind command steers on the dead-reckoned belief"
    d_expected = v / first["mu"] - v * math.sin(first["theta"]) * dt
    assert after["theta"] == pytest.approx(first["theta"], abs=1e-12)
    assert v / after["mu"] == pytest.approx(d_expected, rel=1e-9)
    assert after["mu"] > first["mu"], "heading into the wall, the believed distance shrinks"


def test_controller_bad_flow_raises_value_error():
    with pytest.raises(ValueError, match="multiple of 4"):
        wallflow.WallController2D().step(np.zeros(81))
    with pytest.raises(ValueError, match="side"):
        wallflow.WallController2D(side="up")
    with pytest.raises(ValueError, match="preset"):
        wallflow.WallController2D(preset="fast")
