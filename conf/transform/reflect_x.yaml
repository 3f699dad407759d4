spec: reflect_x
