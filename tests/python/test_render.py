"""Renderer.render against `wallflow render` on the same world, camera and poses:
depth (depth.exr) and the true flow (flow.flo, valid where known) to the last bit."""

import math
import pathlib

import numpy as np
import pytest

import wallflow
from formats import read_exr_float, read_flo

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Poses given to the command line as 17-digit decimals, so both sides get the same doubles.
POSE = (6.0, 1.0, 1.0, math.pi)
POSE_3D = (5.0, 0.25, 1.0, 0.3, 0.1, -0.05)


def text(values):
    return ",".join(repr(float(v)) for v in values)


@pytest.mark.parametrize("world, camera, pose, velocity, angular", [
    ("corner_room", "equirect:128x64", POSE, (0.5,), None),
    ("corridor", "cylinder:180x40:60", POSE_3D, (1.0, 0.1, 0.0), (0.0, 0.0, 0.4)),
    ("gen:rooms:7", "equirect:128x64", None, (0.5,), None),  # None: the world's start
    (str(ROOT / "data" / "worlds" / "example_room.yaml"), "equirect:128x64", None, (0.5,), None),
])
def test_depth_and_true_flow_equal_the_command_line(cli, tmp_path, world, camera, pose, velocity, angular):
    out = tmp_path / "render"
    w = wallflow.load_world(world)
    pose = pose or w.start
    args = ["render", "--world", world, "--camera", camera, "--pose", text(pose),
            "--velocity", text(velocity), "--dt", "0.05", "--out", out]
    if angular:
        args += ["--angular-velocity", text(angular)]
    cli(*args)

    r = wallflow.Renderer(w, camera=camera)
    frame = r.render(pose=pose, velocity=velocity, angular_velocity=angular, dt=0.05)

    depth = read_exr_float(out / "depth.exr")
    assert frame["depth"].dtype == np.float32 and frame["depth"].shape == depth.shape
    assert np.isfinite(depth).sum() > depth.size // 4, "the view must hit surfaces"
    np.testing.assert_array_equal(frame["depth"], depth)

    flo = read_flo(out / "flow.flo")
    known = np.all(np.abs(flo) < 1e9, axis=2)
    np.testing.assert_array_equal(frame["valid"], known)
    assert known.sum() > 100
    flow = frame["flow"]
    assert flow.dtype == np.float32 and flow.shape == flo.shape
    np.testing.assert_array_equal(flow[known], flo[known])
    assert np.abs(flow[known]).max() > 0.05, "a moving camera sees flow"


def test_image_shapes_and_grey():
    r = wallflow.Renderer(wallflow.load_world("corridor"), camera="equirect:64x32")
    colour = r.render(pose=(5, 0.25, 1, 0))
    grey = r.render(pose="5,0.25,1,0deg", grey=True)
    assert colour["image"].shape == (32, 64, 3) and colour["image"].dtype == np.uint8
    assert grey["image"].shape == (32, 64) and grey["image"].dtype == np.uint8
    assert "flow" not in colour
    # The grey image is 0.114 B + 0.587 G + 0.299 R of the unrounded colour: within
    # one level of the rounded RGB's weighted sum.
    rgb = colour["image"].astype(np.float64)
    weighted = 0.299 * rgb[..., 0] + 0.587 * rgb[..., 1] + 0.114 * rgb[..., 2]
    assert np.abs(weighted - grey["image"]).max() <= 1.0


def test_bad_input_raises_value_error_with_the_command_lines_message(cli):
    expected = cli_error_of(cli("render", "--world", "no_such_world", "--pose", "0,0,1,0", check=False))
    with pytest.raises(ValueError) as e:
        wallflow.load_world("no_such_world")
    assert str(e.value) == expected
    with pytest.raises(ValueError, match="camera"):
        wallflow.Renderer(wallflow.load_world("corridor"), camera="equirect:0x0")
    with pytest.raises(ValueError, match="pose"):
        wallflow.Renderer(wallflow.load_world("corridor"), camera="equirect:64x32").render(pose=(1, 2))


def cli_error_of(result):
    from conftest import cli_error
    return cli_error(result)
