# Hand-written twin of absolute_centre.nc.
name: absolute_centre
units: mm
feed_m_min: 0.5
rapid_m_min: 60
start: [20, 10, 0]
segments:
  - line: {to: [30, 10, 0]}
  - arc: {to: [40, 20, 0], center: [30, 20, 0], direction: ccw, plane: xy}
  - arc: {to: [50, 30, 0], center: [50, 20, 0], direction: cw, plane: xy}
