// Foam core of the 3D demonstrator (issue 14), half model: core.geo mirrored at x = 0 (the
// plate 0.3 m x 0.2 m, 20 mm thick, its outer top edges chamfered at 45 degrees, 10 mm legs),
// meshed as one volume, for the check of the quarter model's symmetry planes. Symmetry plane
// y = 0; the mould under z = 0; the preform lies on the top face and the three chamfers.
// Mesh: gmsh -3 -order 2 -format msh41 core-half.geo -o core-half.msh  (10-node tetrahedra)
a = 0.15;  // half length (m)
b = 0.10;  // half width (m)
h = 0.02;  // thickness (m)
c = 0.01;  // chamfer leg (m): the vertical outer sides are h - c high
lc = 0.006; // element size (m), as core.geo's
If (!Exists(refine)) refine = 1; EndIf
lc = lc / refine;

Point(1) = {-a, 0, 0, lc};          Point(2) = {a, 0, 0, lc};
Point(3) = {a, b, 0, lc};           Point(4) = {-a, b, 0, lc};
Point(5) = {a, 0, h - c, lc};       Point(6) = {a, b, h - c, lc};
Point(7) = {-a, b, h - c, lc};      Point(8) = {-a, 0, h - c, lc};
Point(9) = {a - c, 0, h, lc};       Point(10) = {a - c, b - c, h, lc};
Point(11) = {c - a, b - c, h, lc};  Point(12) = {c - a, 0, h, lc};

Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Line(5) = {2, 5}; Line(6) = {3, 6}; Line(7) = {4, 7}; Line(8) = {1, 8};
Line(9) = {5, 6}; Line(10) = {6, 7}; Line(11) = {7, 8}; Line(12) = {8, 5};
Line(13) = {5, 9}; Line(14) = {6, 10}; Line(15) = {7, 11}; Line(16) = {8, 12};
Line(17) = {9, 10}; Line(18) = {10, 11}; Line(19) = {11, 12}; Line(20) = {12, 9};

Curve Loop(1) = {1, 2, 3, 4};             Plane Surface(1) = {1};  // bottom
Curve Loop(2) = {1, 5, 13, -20, -16, -8}; Plane Surface(2) = {2};  // y = 0
Curve Loop(3) = {2, 6, -9, -5};           Plane Surface(3) = {3};  // side x = a
Curve Loop(4) = {3, 7, -10, -6};          Plane Surface(4) = {4};  // side y = b
Curve Loop(5) = {4, 8, -11, -7};          Plane Surface(5) = {5};  // side x = -a
Curve Loop(6) = {9, 14, -17, -13};        Plane Surface(6) = {6};  // chamfer along x = a
Curve Loop(7) = {10, 15, -18, -14};       Plane Surface(7) = {7};  // chamfer along y = b
Curve Loop(8) = {11, 16, -19, -15};       Plane Surface(8) = {8};  // chamfer along x = -a
Curve Loop(9) = {17, 18, 19, 20};         Plane Surface(9) = {9};  // top
Surface Loop(1) = {1, 2, 3, 4, 5, 6, 7, 8, 9};
Volume(1) = {1};

Physical Surface("bottom") = {1};
Physical Surface("symmetry-y") = {2};
Physical Surface("sides") = {3, 4, 5};
Physical Surface("interface") = {6, 7, 8, 9};
Physical Volume("core") = {1};
Mesh.ElementOrder = 2;
Mesh.HighOrderOptimize = 0;
