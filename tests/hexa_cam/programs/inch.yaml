# Hand-written twin of inch.nc, in inches (the task loader converts).
name: inch
units: inch
feed_m_min: 0.254        # 10 in/min
rapid_m_min: 60
start: [1, 1, 2]
segments:
  - line: {to: [1, 1, 0.5]}
  - line: {to: [2, 1, 0.5]}
  - arc: {to: [3, 2, 0.5], center: [2, 2, 0.5], direction: ccw, plane: xy}
  - line: {to: [3.1496062992125986, 2, 0.5]}   # X80 mm
    feed_m_min: 0.6
  - line: {to: [3.1496062992125986, 3, 0.5]}
    feed_m_min: 0.6
