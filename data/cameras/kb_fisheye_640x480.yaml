%YAML:1.0
---
# A synthetic Kannala-Brandt (OpenCV fisheye) calibration, in the layout that
# OpenCV's calibration tools write. About 190 degrees across the image circle.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 150.0, 0., 321.5, 0., 149.0, 238.25, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ -0.013, 0.0021, -0.0004, 0.00002 ]
