image_width: 848
image_height: 480
camera_name: depth
camera_matrix:
  rows: 3
  cols: 3
  data: [430.0, 0.0, 423.5, 0.0, 430.0, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
