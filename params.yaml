# Parameters of the DVC pipeline (dvc.yaml). The sweep itself is configured with Hydra under
# conf/; these only pick the experiment and pass extra Hydra overrides to every stage.
experiment: quick
overrides: ""
