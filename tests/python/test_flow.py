"""estimate_flow against `wallflow flow` on the same two frames (rendered grey by
`wallflow render` and by Renderer): flow.flo to the last bit."""

import numpy as np
import pytest

import wallflow
from formats import read_flo

POSE0 = "5,0.25,1,0"
POSE1 = "5.05,0.25,1,0.01"
CAMERA = "equirect:128x64"


@pytest.mark.parametrize("method", ["dis-fast", "farneback"])
def test_flow_equals_the_command_line(cli, tmp_path, method):
    for name, pose in (("a", POSE0), ("b", POSE1)):
        cli("render", "--world", "corridor", "--camera", CAMERA, "--pose", pose, "--grey",
            "--out", tmp_path / name)
    cli("flow", "--frames", tmp_path / "a" / "image.png", tmp_path / "b" / "image.png",
        "--method", method, "--out", tmp_path / "flow")
    expected = read_flo(tmp_path / "flow" / "flow.flo")

    r = wallflow.Renderer(wallflow.load_world("corridor"), camera=CAMERA)
    f0 = r.render(pose=POSE0, grey=True)["image"]
    f1 = r.render(pose=POSE1, grey=True)["image"]
    flow = wallflow.estimate_flow(f0, f1, method=method)
    assert flow.dtype == np.float32 and flow.shape == (64, 128, 2)
    assert np.abs(flow).max() > 0.1, "the camera moved"
    np.testing.assert_array_equal(flow, expected)


def test_camera_marks_unmeasured_pixels_nan(cli, tmp_path):
    r = wallflow.Renderer(wallflow.load_world("gaps"), camera=CAMERA)
    start = wallflow.load_world("gaps").start
    f0 = r.render(pose=start, grey=True)["image"]
    f1 = r.render(pose=(start[0] + 0.05, start[1], start[2], start[3]), grey=True)["image"]
    flow = wallflow.estimate_flow(f0, f1, camera=CAMERA)
    nan = np.isnan(flow[..., 0])
    assert np.array_equal(nan, np.isnan(flow[..., 1]))
    assert 0 < nan.sum() < nan.size, "the sky and the textureless gaps are not measured"


def test_bad_frames_raise_value_error():
    grey = np.zeros((64, 128), np.uint8)
    with pytest.raises(ValueError, match="frame0 is 128x64 but frame1 is 64x64"):
        wallflow.estimate_flow(grey, np.zeros((64, 64), np.uint8))
    with pytest.raises(ValueError, match="frame0: expected an 8-bit image"):
        wallflow.estimate_flow(grey.astype(np.float32), grey)
    with pytest.raises(ValueError, match="no_such_method"):
        wallflow.estimate_flow(grey, grey, method="no_such_method")
