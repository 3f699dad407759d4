spec: c6
