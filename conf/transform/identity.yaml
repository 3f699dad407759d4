spec: identity
