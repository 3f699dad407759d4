# @package hydra.sweeper
# Hydra's basic sweeper, plus the closure round: with report.closure=true, the elements the
# found groups predict but no cell ran are launched as one more batch (symsweep.stages.closure).
_target_: hydra_plugins.symsweep_closure_sweeper.closure_sweeper.ClosureSweeper
max_batch_size: null
params: null
