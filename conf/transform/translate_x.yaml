spec: translate_x
