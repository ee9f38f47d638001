# A pocket finishing contour: plunge, a 200 x 120 mm rectangle with 20 mm corner radii
# (lines and arcs tangent to each other, so the contour runs without stopping), and a
# rapid retract. The plunge/contour and contour/retract junctions are corners: the tool
# stops there (transition: stop). Placed around the paper machine's home [0, 0, 1000].
name: pocket
units: mm
feed_m_min: 10
accel_m_s2: 5
transition: stop
start: [-80, -60, 1010]
segments:
  - line: {to: [-80, -60, 1000]}          # plunge at a slower feed
    feed_m_min: 2
  - line: {to: [80, -60, 1000]}
  - arc: {to: [100, -40, 1000], center: [80, -40, 1000], direction: ccw}
  - line: {to: [100, 40, 1000]}
  - arc: {to: [80, 60, 1000], center: [80, 40, 1000], direction: ccw}
  - line: {to: [-80, 60, 1000]}
  - arc: {to: [-100, 40, 1000], center: [-80, 40, 1000], direction: ccw}
  - line: {to: [-100, -40, 1000]}
  - arc: {to: [-80, -60, 1000], center: [-80, -40, 1000], direction: ccw}
  - line: {to: [-80, -60, 1010]}          # retract
    rapid: true
