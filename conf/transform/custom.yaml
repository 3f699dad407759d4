# Any spec: `transform=custom transform.spec=c4+reflect_x` (tokens apply left to right).
spec: ???
