spec: rotate_y
