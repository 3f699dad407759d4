# The paper's test: original trajectories against transformed ones ("is the data symmetric?").
# A transform that moves the starts can only be answered "confounded" (matching may help).
mode: observational
