# Parameters of the DVC pipeline (dvc.yaml). The sweep itself is configured with Hydra under
# conf/; these only pick the experiment, pass extra Hydra overrides to every stage, and list
# the training recipes (conf/train/) whose policies the experiment's sweep uses.
experiment: quick
overrides: ""
policies: []
