spec: c2
