%YAML:1.0
---
# GoPro MAX in HERO mode, Wide, HyperSmooth on (the stabilised output): OpenCV fisheye (Kannala-Brandt) calibration for `--camera kb:FILE`,
# from gyroflow/lens_profiles (CC0 1.0) commit 886fc616c9c2c788856f54c21d451b9cb7fc4f44,
# GoPro/GoPro_Max_Wide_HS_EIS_1080p_16by9_1920x1080-50.00fps.json (via /work/shared/data/lens_profiles), calibrated at
# 1920x1080 (RMS 0.59 px, official: false); fx, fy, cx, cy scaled
# by the width ratio 848/1920, the distortion coefficients as published.
image_width: 848
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 368.665438, 0., 424.480034, 0., 368.457189, 237.555374, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 0.0646075465208, 0.0391396475566, -0.0413736718562, 0.0148987895171 ]
