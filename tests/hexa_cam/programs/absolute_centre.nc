(absolute arc centres with G90.1, back to incremental with G91.1)
G21 G90 G17
G0 X20 Y10 Z0
G90.1
G1 X30 F500
G3 X40 Y20 I30 J20   (centre at the absolute point 30 20)
G91.1
G2 X50 Y30 I10 J0    (centre 10 mm from the start: 50 20)
M2
