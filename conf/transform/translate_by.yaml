# A shift by exactly `offset` along `axis`, wrapped into the frame's bounds as translate_ is.
# Scan it: `transform=translate_by 'transform.offset=range(0,2.01,0.25)' -m`
offset: 0.5
axis: x
spec: shift${.offset}_${.axis}
