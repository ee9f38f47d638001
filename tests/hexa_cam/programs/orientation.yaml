# Hand-written twin of orientation.nc.
name: orientation
units: mm
feed_m_min: 2
rapid_m_min: 60
start: [0, 0, 100]
segments:
  - line: {to: [50, 0, 100]}
    orientation: {type: rotary, a_deg: [5, 10], b_deg: [0, 0]}
  - line: {to: [50, 50, 100]}
    orientation: {type: rotary, a_deg: [10, 10], b_deg: [0, -5]}
  - line: {to: [0, 50, 100]}
    orientation: {type: rotary, a_deg: [10, 0], b_deg: [-5, 0]}
  - line: {to: [0, 0, 100]}
  - line: {to: [0, 0, 150]}
    rapid: true
    orientation: {type: rotary, a_deg: [0, 15], b_deg: [0, 0]}
