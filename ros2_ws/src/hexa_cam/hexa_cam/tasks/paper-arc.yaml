# Paper §6.2, second nominal path: an arc of radius 500 mm about [100, 100, 700]
# from [100, 600, 700] to [-400, 100, 700], counter-clockwise (a quarter turn),
# at 30 m/min (also 45 and 60 in the paper); tool axis +z (R = I).
name: paper-arc
units: mm
feed_m_min: 30
accel_m_s2: 10
# The tool runs up to speed on a tangent lead-in and stops on a lead-out, as a CAM program
# would approach the cut: the path itself is cut at the feedrate from end to end (paper §3.2).
lead: tangent
orientation: {type: constant, axis: [0, 0, 1]}
start: [100, 600, 700]
segments:
  - arc: {to: [-400, 100, 700], center: [100, 100, 700], direction: ccw, plane: xy}
