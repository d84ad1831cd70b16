%YAML:1.0
---
# APPROXIMATE camera of the GoPro HERO5 Black in "Wide" at 854x480 (16:9), as a
# Kannala-Brandt (OpenCV fisheye) model for `--camera kb:FILE`. Not a calibration:
# GoPro ships none. The numbers are fitted to the field of view GoPro publishes
# for HERO5 Black Wide 16:9 (horizontal 118.2 deg, vertical 69.5 deg, diagonal
# 133.6 deg), assuming the principal point at the image centre, square pixels and
# k3 = k4 = 0: f, k1, k2 solve r = f theta (1 + k1 theta^2 + k2 theta^4) exactly for
# the three half-angles at r = 427, 240 and 489.8 px (half width, half height,
# half diagonal). docs/video.md checks the angular scale against the gyro.
image_width: 854
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 383.963, 0., 427.0, 0., 383.963, 240.0, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 0.0883320, -0.0139988, 0.0, 0.0 ]
