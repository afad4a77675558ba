// A quarter of a flat plate around a round gate, in the plane y = 0 facing +y: the annulus
// r_w = 5 mm < r < R = 0.1 m between the x and z axes (symmetry walls), unstructured
// triangles (Gmsh's Frontal-Delaunay; `quads = 1` recombines them into quadrangles) of size
// `size` at the rim, graded to size / 5 at the gate. Groups: "gate" (the arc r = r_w),
// "rim" (r = R), "plate".
SetFactory("Built-in");
DefineConstant[ size = 0.004, quads = 0 ];
rw = 0.005; R = 0.1;
Point(1) = {0, 0, 0, size};
Point(2) = {rw, 0, 0, size / 5}; Point(3) = {R, 0, 0, size};
Point(4) = {0, 0, R, size}; Point(5) = {0, 0, rw, size / 5};
Circle(1) = {2, 1, 5};   // gate arc, x towards z
Line(2) = {5, 4};
Circle(3) = {4, 1, 3};   // rim arc, z towards x
Line(4) = {3, 2};
// the loop runs z first, then x (as seen along +y): its normal is +y
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Mesh.Algorithm = 6;
If (quads == 1)
  Recombine Surface{1};
EndIf
Physical Curve("gate") = {1};
Physical Curve("rim") = {3};
Physical Surface("plate") = {1};
Mesh.MshFileVersion = 4.1;
