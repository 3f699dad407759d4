"""The field schema: what each field of a trajectory is (a position, a velocity, an angle, a
scalar) and so how a group element acts on it; parsing it from config with errors that name the
field; and ``python -m symsweep.schema``, which prints a skeleton for a gymnasium env
or a Minari dataset.
"""
