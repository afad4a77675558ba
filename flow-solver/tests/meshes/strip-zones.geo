// A 2D strip's base, a polyline along x at y = 0.02 (0.2 m, 80 equal segments): the left half
// is the preform's own fabric, the right half the zone "stiff"; a gate group at each end
// ("left", "right").
SetFactory("Built-in");
Point(1) = {0, 0.02, 0}; Point(2) = {0.1, 0.02, 0}; Point(3) = {0.2, 0.02, 0};
Line(1) = {1, 2}; Line(2) = {2, 3};
Transfinite Curve{1, 2} = 41;
Physical Point("left") = {1};
Physical Point("right") = {3};
Physical Curve("own") = {1};
Physical Curve("stiff") = {2};
Mesh.MshFileVersion = 4.1;
