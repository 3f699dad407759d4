"""From verdicts to a group: each transform as an element of O(2) about the rotation axis, the
group the symmetric ones generate, its predictions and contradictions, and its escnn gspace.
"""
