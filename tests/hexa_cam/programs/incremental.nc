(incremental moves)
G21 G90 G17
G0 X100 Y50 Z20
G91
G1 Z-5 F1000
X10 Y5
G2 X10 Y0 I5 J0      (half circle, centre 115 55)
G1 X-20 Y-5
G90 G0 Z20
G91 G0 X-5
M2
