spec: rotate_x
