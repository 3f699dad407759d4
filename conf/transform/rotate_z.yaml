spec: rotate_z
