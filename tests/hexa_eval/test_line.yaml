# A 200 mm line that starts and ends at rest (no lead-in): its start pose does not depend on
# the feedrate, so one exact FKP per error model and seed serves every run of a process.
name: test-line
units: mm
feed_m_min: 30
accel_m_s2: 20
orientation: {type: constant, axis: [0, 0, 1]}
start: [500, 20, 1200]
segments:
  - line: {to: [700, 20, 1200]}
