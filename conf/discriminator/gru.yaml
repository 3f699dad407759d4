# The paper's discriminator: Linear(n->8) -> GRU(8->32, 1 layer) -> max-pool -> Linear(32->1).
embed_dim: 8
hidden_dim: 32
num_layers: 1
lr: 0.003
batch_size: 128
max_epochs: 60
patience: 12
weight_decay: 0.0
num_threads: 1            # torch threads per job; jobs x threads should not exceed the cores
