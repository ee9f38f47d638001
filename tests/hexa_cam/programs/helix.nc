(helical ramp-in: three full clockwise turns down 6 mm, then a quarter helix up 1 mm)
G21 G90 G17
G0 X10 Y0 Z5
G1 Z0 F500
G2 X10 Y0 Z-6 I-10 J0 P3 F800
G3 X0 Y10 Z-5 I-10
G1 X0 Y0
G0 Z5
M30
