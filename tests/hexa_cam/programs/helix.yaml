# Hand-written twin of helix.nc.
name: helix
units: mm
feed_m_min: 0.5
rapid_m_min: 60
start: [10, 0, 5]
segments:
  - line: {to: [10, 0, 0]}
  - arc: {to: [10, 0, -6], center: [0, 0, 0], direction: cw, plane: xy, turns: 2}   # P3 = 3 turns
    feed_m_min: 0.8
  - arc: {to: [0, 10, -5], center: [0, 0, -6], direction: ccw, plane: xy}
    feed_m_min: 0.8
  - line: {to: [0, 0, -5]}
    feed_m_min: 0.8
  - line: {to: [0, 0, 5]}
    rapid: true
