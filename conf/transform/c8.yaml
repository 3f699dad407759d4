spec: c8
