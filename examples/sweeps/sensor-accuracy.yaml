# How the surface finish of the paper's arc follows the encoder accuracy (paper §4.9, sensor
# accuracy δl_i), with every other source off: 5 magnitudes x 4 seeds = 20 runs.
name: sensor-accuracy
task: paper-arc
errors: off
parameters:
  order: 3
  T_p_ms: 10
  feed_m_min: 30
  sensor_max_mm: {from: 0.0005, to: 0.0025, step: 0.0005}
seeds: {from: 0, to: 3}
