spec: c4
