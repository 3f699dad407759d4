"""Find the symmetry without a list: search the frame's isometries, then certify what is found.

The sweep answers for the transforms a user names. The search finds them: it minimises a cheap
two-sample distance between the search's trajectories and their images (:mod:`.objective`) over
families of isometries of the frame (:mod:`.families`) from several starts (:mod:`.optimise`),
reads off the sets the minima form, and then tests each proposed element as an ordinary cell,
by the full verdict rule, on trajectories the search never saw, with Holm over all of them
(:mod:`.certify`). ``python -m symsweep.search +experiment=<name>`` runs it (docs/search.md).
"""
