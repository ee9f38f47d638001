(inch program: lengths and F in inches; a switch to mm and back)
G20 G90 G17
G0 X1 Y1 Z2
G1 Z0.5 F10          (10 in/min)
X2
G3 X3 Y2 I0 J1
G21 G1 X80 F600      (mm from here: 0.6 m/min)
G20 G1 Y3            (inch again: the feed stays 0.6 m/min)
M2
