# Hand-written twin of planes.nc.
name: planes
units: mm
feed_m_min: 1
rapid_m_min: 60
start: [0, 0, 0]
segments:
  - arc: {to: [10, 0, 10], center: [10, 0, 0], direction: ccw, plane: zx}
  - arc: {to: [10, 10, 20], center: [10, 10, 10], direction: cw, plane: yz}
  - arc: {to: [20, 10, 20], center: [10, 10, 15], direction: ccw, plane: yz}
  # (z, x) from (20, 20) to (20, 30): chord 10, centre 5*sqrt(3) from the midpoint (20, 25),
  # on the -z side (left of the chord in (z, x) for cw with R < 0): z = 20 - 8.660254037844386
  - arc: {to: [30, 10, 20], center: [25, 10, 11.339745962155614], direction: cw, plane: zx}
  - line: {to: [40, 10, 20]}
