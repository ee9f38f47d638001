; a header comment before the program delimiter
%
N0010 (MSG, comments and line numbers) G21 G90
N0020 g0 x0 y0 z10 ; lower case, and a comment to the end of the line
N0030 G1 Z 0 F 2 000 (spaces inside words do not matter: Z0 F2000)
N0040 G01 X1 0.5 (X10.5)
N0050 (a line with only a comment)

N0060 X20 Y-3.25(a comment glued to words)S5000 M3
/N0070 G1 Y0 (block delete: the switch is off, so this line runs)
N0080 G64 P0.01 ; G61 here would clash with G64 (same modal group), but it is in a comment
N0090 G4 P0.5 M8
N0100 T2 M6
N0110 M9 M5 G0 Z10
N0120 M30
%
lines after the end are not read: G1 X( garbage
