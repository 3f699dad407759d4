"""The four stages, each a plain function of (config, inputs) -> outputs.

rollout -> transform -> discriminate -> report. Each names its output by a hash of what made
it, writes atomically, and returns early when that output already exists.
"""
