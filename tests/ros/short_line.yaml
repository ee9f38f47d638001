# A 20 mm piece of the paper's line: enough ticks to exercise the graph, short enough for tests.
name: short-line
units: mm
feed_m_min: 30
accel_m_s2: 10
orientation: {type: constant, axis: [0, 0, 1]}
start: [500, 20, 1200]
segments:
  - line: {to: [520, 20, 1200]}
