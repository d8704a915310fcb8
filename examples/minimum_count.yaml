# The study's minimum-count question (5.1: 97 of 127 dots for Algorithm 1; 5.2: 30 of 127 LIDARs
# work as well as 127): the fewest emitters (kept evenly spread: ring_head.keep) at which each
# detector still finds the study course's features as the full ring does.
#   .venv/bin/python -m pipescan.sweep examples/minimum_count.yaml --out out/minimum_count
base: minimum_count_base.yaml
mode: minimum-count
count: {key: ring_head.keep, min: 4, max: 127}
metric: events.recall        # the fraction of the course's features found as tracker events
tolerance: 0.0               # as many as the full ring
seeds: [1]
detectors: [ring, study-pattern, beam-residual, study-quadrant]
metrics: [accuracy, events.recall, diameter_error_mm.mean]
