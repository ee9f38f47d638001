# Helical ramp-in to a bore: two turns of a helix of radius 30 mm descending 10 mm
# (paper §3.3.6), then one finishing circle at the bottom at a lower feed, and a rapid
# retract along the axis of the bore. Around the paper machine's home [0, 0, 1000].
name: helix
units: mm
feed_m_min: 8
accel_m_s2: 5
start: [30, 0, 1010]
segments:
  - helix: {center: [0, 0, 1010], sweep_deg: 720, rise: -10, axis: [0, 0, 1]}
  - circle: {center: [0, 0, 1000], turns: 1, direction: ccw, plane: xy}
    feed_m_min: 5
  - line: {to: [0, 0, 1000]}
    feed_m_min: 5
  - line: {to: [0, 0, 1020]}
    rapid: true
