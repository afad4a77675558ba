// The reference strip's base (0.2 m x 0.05 m) in the plane y = 0.02, facing +y, as
// structured quads graded along x (cells from 7 mm at the inlet to 3 mm at the outlet): a mesh
// the box cannot make. Sides left (x = 0), right (x = 0.2), front (z = 0), back (z = 0.05).
SetFactory("Built-in");
L = 0.2; W = 0.05; y0 = 0.02;
DefineConstant[ grading = 0.98 ];  // 1: the box's uniform cells (gmsh -setnumber grading 1)
// turned by `angle` degrees about the axis (ax, ay, az) through the origin (tests/orientation.rs)
DefineConstant[ angle = 0, ax = 1, ay = 0, az = 0 ];
Point(1) = {0, y0, 0}; Point(2) = {0, y0, W}; Point(3) = {L, y0, W}; Point(4) = {L, y0, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
// the loop runs z first, then x: its normal (e_z x e_x) is +y
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = 3;
Transfinite Curve{2} = 41 Using Progression grading;
Transfinite Curve{4} = 41 Using Progression 1 / grading;
Transfinite Surface{1};
Recombine Surface{1};
If (angle != 0)
  Rotate {{ax, ay, az}, {0, 0, 0}, angle * Pi / 180} { Surface{1}; }
EndIf
Physical Curve("left") = {1};
Physical Curve("back") = {2};
Physical Curve("right") = {3};
Physical Curve("front") = {4};
Physical Surface("preform") = {1};
Mesh.MshFileVersion = 4.1;
