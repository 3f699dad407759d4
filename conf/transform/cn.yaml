# Any Cn: `transform=cn transform.n=5` (the named files cover the paper's n).
n: 5
spec: c${.n}
