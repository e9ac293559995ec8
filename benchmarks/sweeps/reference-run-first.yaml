# docs/results.md, "The seed's three claims", claim (c): reference-run against the
# seed's first reference-run setting (benchmarks/variants/reference-run-first.yaml),
# three seeds at 2M decisions, evaluated over 16 x 10 s. The 3M table is the same
# file with steps: 3000000.
#   anima sweep benchmarks/sweeps/reference-run-first.yaml
specs: [../../presets/reference-run.yaml, ../variants/reference-run-first.yaml]
seeds: 3
steps: 2000000
