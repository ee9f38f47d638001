# Hand-written twin of comments.nc.
name: comments
units: mm
feed_m_min: 2
rapid_m_min: 60
start: [0, 0, 10]
segments:
  - line: {to: [0, 0, 0]}
  - line: {to: [10.5, 0, 0]}
  - line: {to: [20, -3.25, 0]}
  - line: {to: [20, 0, 0]}
  - line: {to: [20, 0, 10]}
    rapid: true
