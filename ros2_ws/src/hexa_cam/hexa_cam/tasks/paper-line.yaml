# Paper §6.2, first nominal path: a straight line on a plane parallel to XY,
# run at 30 m/min (the paper also uses 45 and 60: load_task('paper-line', feed_m_min=45)).
# The tool starts and ends at rest (ramps at accel_m_s2 along the line); tool axis +z (R = I).
name: paper-line
units: mm
feed_m_min: 30
accel_m_s2: 10
# The tool runs up to speed on a tangent lead-in and stops on a lead-out, as a CAM program
# would approach the cut: the line itself is cut at the feedrate from end to end (paper §3.2).
lead: tangent
orientation: {type: constant, axis: [0, 0, 1]}
start: [500, 20, 1200]
segments:
  - line: {to: [1500, 20, 1200]}
