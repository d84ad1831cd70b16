%YAML:1.0
---
# GoPro HERO5 Black, Wide, 16:9, no EIS: OpenCV fisheye (Kannala-Brandt) calibration for `--camera kb:FILE`,
# from gyroflow/lens_profiles (CC0 1.0) commit 886fc616c9c2c788856f54c21d451b9cb7fc4f44,
# GoPro/GoPro_HERO5_Black_Wide_NO-EIS_16by9.json (via /work/shared/data/lens_profiles), calibrated at
# 3840x2160 (RMS 0.51 px, official: true); fx, fy, cx, cy scaled
# by the width ratio 854/3840, the distortion coefficients as published.
image_width: 854
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 390.338621, 0., 428.436339, 0., 390.337741, 242.823422, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 0.042618654309, 0.0361701932098, -0.0337991244494, 0.0124774334018 ]
# Sensor readout time of a frame (top row to bottom row), s.
frame_readout_s: 0.01668333
