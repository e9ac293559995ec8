# docs/results.md, "biped": biped with its knees free (benchmarks/variants), three seeds
# at 4M decisions, evaluated over 16 x 10 s, against biped's own seeds (biped.yaml).
#   anima sweep benchmarks/sweeps/biped-free-knees.yaml
specs: [../variants/biped-free-knees.yaml]
seeds: 3
steps: 4000000
