spec: translate_y
