# One rotation by a fixed angle, in degrees, about `axis` (a 2d frame turns about its normal, z).
# Scan it with Hydra's range: `transform=rotate_by 'transform.angle=range(0,181,5)' -m`
angle: 45
axis: z
spec: rot${.angle}_${.axis}
