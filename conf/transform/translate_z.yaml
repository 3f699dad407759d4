spec: translate_z
