# The paper's test: original trajectories against transformed ones ("is the data symmetric?").
# A transform that moves the starts can only be answered "confounded": the sweep then re-runs
# the cell interventionally where the env restarts from states (control.intervene), else matched.
mode: observational
