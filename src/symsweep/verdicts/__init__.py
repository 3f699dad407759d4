"""The method: two discriminators (the paper's GRU and gradient-boosted trees on trajectory
summaries), what each is fed, the statistics of their held-out scores, and the decision rule that
turns them into a verdict (docs/verdicts.md).
"""
