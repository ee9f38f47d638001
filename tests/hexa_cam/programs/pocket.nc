%
(rectangular pocket contour 40 x 20 mm, 5 mm corner radii: arcs in I/J and in R form)
G21 G90 G17 G94
G0 X5 Y0 Z10
S12000 M3
G1 Z-2 F300          (plunge at 0.3 m/min)
G1 X35 F1200         (1.2 m/min from here)
G3 X40 Y5 I0 J5      (corner 1, centre 35 5)
G1 Y15
G3 X35 Y20 R5        (corner 2, R form, centre 35 15)
G1 X5
G3 X0 Y15 I0 J-5     (corner 3, centre 5 15)
G1 Y5
G3 X5 Y0 R5          (corner 4, R form, centre 5 5)
G1 X20
G2 X30 Y0 R-10       (negative R: the 300 degree clockwise arc, centre 25 8.660254)
G0 Z10
M5
M2
%
