# Hand-written twin of incremental.nc.
name: incremental
units: mm
feed_m_min: 1.0
rapid_m_min: 60
start: [100, 50, 20]
segments:
  - line: {to: [100, 50, 15]}
  - line: {to: [110, 55, 15]}
  - arc: {to: [120, 55, 15], center: [115, 55, 15], direction: cw, plane: xy}
  - line: {to: [100, 50, 15]}
  - line: {to: [100, 50, 20]}
    rapid: true
  - line: {to: [95, 50, 20]}
    rapid: true
