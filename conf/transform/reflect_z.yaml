spec: reflect_z
