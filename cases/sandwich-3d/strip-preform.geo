// Base surface of the extruded reference strip's preform (issue 14 case (a)): the 2D
// reference's fabric base (0.2 m at y = 20 mm, 100 cells) extruded 5 cm along z, in the plane
// y = 0.02 facing +y (the preform grows up from the core), structured quads 100 x `nz`. Its
// nodes do not match the core's (strip-core.geo: quadratic faces, mid-side nodes between).
// Sides: left (x = 0, the inlet), right (x = 0.2, the outlet), front (z = 0), back (z = W).
// Mesh: gmsh -2 -format msh41 strip-preform.geo -o strip-preform.msh  (first-order quads)
SetFactory("Built-in");
L = 0.2; W = 0.05; y0 = 0.02;
DefineConstant[ nx = 100, nz = 2 ];
Point(1) = {0, y0, 0}; Point(2) = {0, y0, W}; Point(3) = {L, y0, W}; Point(4) = {L, y0, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
// the loop runs z first, then x: its normal (e_z x e_x) is +y
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = nz + 1;
Transfinite Curve{2, 4} = nx + 1;
Transfinite Surface{1};
Recombine Surface{1};
Physical Curve("left") = {1};
Physical Curve("back") = {2};
Physical Curve("right") = {3};
Physical Curve("front") = {4};
Physical Surface("preform") = {1};
