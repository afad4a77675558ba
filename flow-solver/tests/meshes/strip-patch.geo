// A 2D strip's base, a polyline along x at y = 0.02 (0.2 m, 80 equal segments of 2.5 mm):
// its first 5 cm are the area gate "patch" (resin through the mould face), the rest "rest";
// end points "left" and "right".
SetFactory("Built-in");
Point(1) = {0, 0.02, 0}; Point(2) = {0.05, 0.02, 0}; Point(3) = {0.2, 0.02, 0};
Line(1) = {1, 2}; Line(2) = {2, 3};
Transfinite Curve{1} = 21;
Transfinite Curve{2} = 61;
Physical Point("left") = {1};
Physical Point("right") = {3};
Physical Curve("patch") = {1};
Physical Curve("rest") = {2};
Mesh.MshFileVersion = 4.1;
