(arcs in the ZX plane, G18, and the YZ plane, G19: G2 is clockwise seen from +Y, resp. +X)
G21 G90
G0 X0 Y0 Z0
G18 G3 X10 Z10 I10 K0 F1000     (quarter arc about +Y, centre x10 z0)
G19 G2 Y10 Z20 J10 K0           (quarter arc, centre y10 z10, seen from +X clockwise)
G3 X20 Y10 Z20 J0 K-5           (full circle in YZ advancing 10 along X: a helix about +X)
G18 G2 X30 Z20 R-10             (R < 0 in ZX: the 300 degree arc)
G17 G1 X40
M2
