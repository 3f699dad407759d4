spec: rotate
