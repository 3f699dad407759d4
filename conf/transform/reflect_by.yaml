# The mirror across the line at `angle` degrees from the first axis (in 3d: across the plane
# that holds `axis` and makes that angle): angle 0 is reflect_y, 90 is reflect_x, 45 swaps x, y.
#   transform=reflect_by transform.angle=45
angle: 45
axis: z
spec: mirror${.angle}_${.axis}
