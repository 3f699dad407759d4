spec: reflect_y
