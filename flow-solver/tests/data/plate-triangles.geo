// A flat plate 0.2 m x 0.2 m in the plane y = 0, facing +y, as triangles: 40 x 40 structured
// quads, each split along a diagonal, alternating (the mesh lines run along x and z). Sides
// left (x = 0), right (x = 0.2), front (z = 0), back (z = 0.2). Made by
//   gmsh -2 plate-triangles.geo -o plate-triangles.msh
// (the anisotropy test of tests/anisotropy.rs reads the committed .msh).
SetFactory("Built-in");
L = 0.2; n = 41;
Point(1) = {0, 0, 0}; Point(2) = {0, 0, L}; Point(3) = {L, 0, L}; Point(4) = {L, 0, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
// the loop runs z first, then x: its normal (e_z x e_x) is +y
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 2, 3, 4} = n;
Transfinite Surface{1} Alternate;
Physical Curve("left") = {1};
Physical Curve("back") = {2};
Physical Curve("right") = {3};
Physical Curve("front") = {4};
Physical Surface("preform") = {1};
Mesh.MshFileVersion = 4.1;
