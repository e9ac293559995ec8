# docs/results.md, "biped": five seeds of biped at 4M decisions, each evaluated over
# 16 x 10 s (the L/R foot-contact correlation, the gait's bar).
#   anima sweep benchmarks/sweeps/biped.yaml
specs: [../../presets/biped.yaml]
seeds: 5
steps: 4000000
