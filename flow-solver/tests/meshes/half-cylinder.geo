// The strip's base bent to a half cylinder of radius 0.1 m about the z axis (0.05 m wide),
// facing outwards (the preform lies on a convex core), structured quads: 30 per quarter
// around, 2 across. Sides: left the straight edge at x = -R, right at x = +R, front the arc at
// z = 0, back at z = W.
SetFactory("Built-in");
R = 0.1; W = 0.05;
Point(1) = {R, 0, 0}; Point(2) = {0, R, 0}; Point(3) = {-R, 0, 0}; Point(4) = {0, 0, 0};
Point(5) = {R, 0, W}; Point(6) = {0, R, W}; Point(7) = {-R, 0, W}; Point(8) = {0, 0, W};
Circle(1) = {1, 4, 2}; Circle(2) = {2, 4, 3};
Circle(3) = {5, 8, 6}; Circle(4) = {6, 8, 7};
Line(5) = {1, 5}; Line(6) = {2, 6}; Line(7) = {3, 7};
// loops run around first, then along z: their normals point away from the axis
Curve Loop(1) = {1, 6, -3, -5}; Surface(1) = {1};
Curve Loop(2) = {2, 7, -4, -6}; Surface(2) = {2};
Transfinite Curve{1, 2, 3, 4} = 31;
Transfinite Curve{5, 6, 7} = 3;
Transfinite Surface{1, 2};
Recombine Surface{1, 2};
Physical Curve("right") = {5};
Physical Curve("left") = {7};
Physical Curve("front") = {1, 2};
Physical Curve("back") = {3, 4};
Physical Surface("preform") = {1, 2};
Mesh.MshFileVersion = 4.1;
