// A square plate (0.1 m, in the plane z = 0 facing +z) whose slow core (the square
// 0.01..0.09) is ringed by a fast race-tracking band 1 cm wide: unstructured triangles.
// Groups: "left" (the edge x = 0, a gate), "vent" (the node in the middle of the edge
// x = 0.1), "core", "ring".
SetFactory("Built-in");
DefineConstant[ size = 0.0025 ];
a = 0.01; b = 0.09; L = 0.1;
Point(1) = {0, 0, 0, size}; Point(2) = {L, 0, 0, size}; Point(3) = {L, L / 2, 0, size};
Point(4) = {L, L, 0, size}; Point(5) = {0, L, 0, size};
Point(6) = {a, a, 0, size}; Point(7) = {b, a, 0, size}; Point(8) = {b, b, 0, size}; Point(9) = {a, b, 0, size};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 5}; Line(5) = {5, 1};
Line(6) = {6, 7}; Line(7) = {7, 8}; Line(8) = {8, 9}; Line(9) = {9, 6};
Curve Loop(1) = {1, 2, 3, 4, 5};
Curve Loop(2) = {6, 7, 8, 9};
Plane Surface(1) = {1, 2};  // the ring
Plane Surface(2) = {2};     // the core
Physical Curve("left") = {5};
Physical Point("vent") = {3};
Physical Surface("ring") = {1};
Physical Surface("core") = {2};
Mesh.MshFileVersion = 4.1;
