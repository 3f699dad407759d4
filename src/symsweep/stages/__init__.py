"""The pipeline's stages: plain functions from typed specs (``symsweep.stages.spec``) to outputs.

    train_policy  (+ pretrain)         TrainSpec            -> data/policies/<name>.zip
    rollout       (+ import_dataset,   RolloutSpec | DatasetSpec | MinariSpec
                     import_minari)                         -> data/rollouts/.../*.parquet
    transform                          LabelSpec + rollout  -> data/labelled/.../*.parquet
    discriminate  (+ matching)         TestSpec + labelled  -> CellResult (recorded by symsweep.tracking.runs)
    report                             MLflow runs          -> outputs/<experiment>/table.*

The rollout stage's work is split by job: ``simulate`` (the batch loop), ``workers`` (the
process pool), ``shared_memory`` (how workers hand rows back). Every file-writing stage names
its output by a content hash of what made it and writes it through ``symsweep.data.cache``, so an
existing output is reused and a half-written one never exists. No stage reads a config: the
edges (``symsweep.sweep.systems``, ``symsweep.train``, ``pipeline/``) resolve it first.
"""
