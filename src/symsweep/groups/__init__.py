"""From verdicts to groups: each transform as an element of O(2) about the rotation axis
(``algebra``), the group the symmetric ones generate, the exact group that no broken cell
contradicts (``exact``), the bounds that say how far a group holds (``bounds``), the summary
that names both groups with its checks (``summary``), and the escnn gspace (``gspaces``).
"""
