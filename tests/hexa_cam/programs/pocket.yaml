# Hand-written twin of pocket.nc (centres of the R-form arcs worked out by hand).
name: pocket
units: mm
feed_m_min: 1.2
rapid_m_min: 60
start: [5, 0, 10]
segments:
  - line: {to: [5, 0, -2]}
    feed_m_min: 0.3
  - line: {to: [35, 0, -2]}
  - arc: {to: [40, 5, -2], center: [35, 5, -2], direction: ccw, plane: xy}
  - line: {to: [40, 15, -2]}
  - arc: {to: [35, 20, -2], center: [35, 15, -2], direction: ccw, plane: xy}
  - line: {to: [5, 20, -2]}
  - arc: {to: [0, 15, -2], center: [5, 15, -2], direction: ccw, plane: xy}
  - line: {to: [0, 5, -2]}
  - arc: {to: [5, 0, -2], center: [5, 5, -2], direction: ccw, plane: xy}
  - line: {to: [20, 0, -2]}
  # chord 10 on R 10: centre 5*sqrt(3) from the chord midpoint, on the left for cw with R < 0
  - arc: {to: [30, 0, -2], center: [25, 8.660254037844386, -2], direction: cw, plane: xy}
  - line: {to: [30, 0, 10]}
    rapid: true
