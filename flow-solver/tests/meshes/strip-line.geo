// The 2D reference strip's base: a polyline along x at y = 0.02 (0.2 m), segments graded
// from 3 mm to 7 mm; its end points are the sides left and right.
SetFactory("Built-in");
DefineConstant[ grading = 1.02 ];  // 1: the box's uniform cells (gmsh -setnumber grading 1)
DefineConstant[ tilt = 0 ];  // degrees about the z axis through the origin (tests/orientation.rs)
Point(1) = {0, 0.02, 0}; Point(2) = {0.2, 0.02, 0};
Line(1) = {1, 2};
Transfinite Curve{1} = 41 Using Progression grading;
If (tilt != 0)
  Rotate {{0, 0, 1}, {0, 0, 0}, tilt * Pi / 180} { Curve{1}; }
EndIf
Physical Point("left") = {1};
Physical Point("right") = {2};
Physical Curve("preform") = {1};
Mesh.MshFileVersion = 4.1;
