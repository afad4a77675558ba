// Base surface of the 3D demonstrator's preform (issue 14), quarter model: the face of the
// 4 mm preform that lies on the core's top and its two 45-degree chamfers (core.geo's
// interface group, the same planes), meshed in quads coarser than the core and independently
// of it, so the coupler maps between non-matching interfaces with a kink at the chamfers.
// Mesh: gmsh -2 -format msh41 preform.geo -o preform.msh  (first-order quads)
a = 0.15;  // half length (m)
b = 0.10;  // half width (m)
h = 0.02;  // core thickness (m): the preform's base
c = 0.01;  // chamfer leg (m)
lc = 0.008; // element size (m), the core's is 0.006

Point(5) = {a, 0, h - c, lc};   Point(6) = {a, b, h - c, lc};   Point(7) = {0, b, h - c, lc};
Point(8) = {0, 0, h, lc};       Point(9) = {a - c, 0, h, lc};
Point(10) = {a - c, b - c, h, lc}; Point(11) = {0, b - c, h, lc};

Line(9) = {5, 6}; Line(10) = {6, 7};
Line(11) = {5, 9}; Line(12) = {6, 10}; Line(13) = {7, 11};
Line(14) = {8, 9}; Line(15) = {9, 10}; Line(16) = {10, 11}; Line(17) = {11, 8};

// oriented with the normal out of the core (+z on the top)
Curve Loop(6) = {-11, 9, 12, -15};       Plane Surface(6) = {6};  // chamfer along x = a
Curve Loop(7) = {-12, 10, 13, -16};      Plane Surface(7) = {7};  // chamfer along y = b
Curve Loop(8) = {14, 15, 16, 17};        Plane Surface(8) = {8};  // top

Physical Surface("preform") = {6, 7, 8};
Physical Curve("symmetry-x") = {13, 17};  // x = 0
Physical Curve("symmetry-y") = {11, 14};  // y = 0
Physical Curve("edge") = {9, 10};         // the outer foot of the chamfers
Physical Point("gate") = {8};             // the plate's centre
Physical Point("vent") = {6};             // the corner
Mesh.RecombineAll = 1;
