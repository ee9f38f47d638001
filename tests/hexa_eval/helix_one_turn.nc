(a helical ramp-in cut short for the streaming tests: one clockwise turn down 2 mm, then a quarter helix up 1 mm)
G21 G90 G17
G0 X10 Y0 Z5
G1 Z0 F2000
G2 X10 Y0 Z-2 I-10 J0 P1 F2000
G3 X0 Y10 Z-1 I-10
G1 X0 Y0
G0 Z5
M30
