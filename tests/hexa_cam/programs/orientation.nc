(5-axis: rotary A about X and B about Y, in degrees, linear over each move)
G21 G90 G17
G0 X0 Y0 Z100 A5
G1 X50 A10 F2000
G1 Y50 B-5
G91 G1 X-50 A-10 B5        (incremental: A back to 0, B back to 0)
G90 G1 Y0                  (tool axis +z: no orientation needed)
G0 Z150 A15                (a tilting rapid)
M2
