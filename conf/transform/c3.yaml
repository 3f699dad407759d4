spec: c3
