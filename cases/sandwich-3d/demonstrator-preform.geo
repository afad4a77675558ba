// Base surface of the 3D demonstrator's preform (issue 14) for the coupled scenes
// demonstrator.toml (quarter model, half = 0) and demonstrator-half.toml (half = 1): the face
// of the 4 mm preform on the core's top and its 45-degree chamfers (core.geo's and
// core-half.geo's interface planes), in structured quads (transfinite), so that the half
// model's mesh is the quarter's and its mirror image at x = 0, node for node: the quarter
// against the half then checks the symmetry planes, not two meshes. Normals out of the core.
// Mesh: gmsh -2 -format msh41 demonstrator-preform.geo -o demonstrator-preform.msh
//       gmsh -2 -format msh41 -setnumber half 1 demonstrator-preform.geo -o demonstrator-preform-half.msh
a = 0.15;  // half length (m)
b = 0.10;  // half width (m)
h = 0.02;  // core thickness (m): the preform's base
c = 0.01;  // chamfer leg (m)
lc = 0.008; // element size (m)
If (!Exists(half)) half = 0; EndIf
If (!Exists(refine)) refine = 1; EndIf
lc = lc / refine;
nx = Ceil((a - c) / lc);         // cells along x on the top (per half)
ny = Ceil((b - c) / lc);         // cells along y on the top
nc = Ceil(Sqrt(2) * c / lc);     // cells across a chamfer

Point(5) = {a, 0, h - c};   Point(6) = {a, b, h - c};   Point(7) = {0, b, h - c};
Point(8) = {0, 0, h};       Point(9) = {a - c, 0, h};
Point(10) = {a - c, b - c, h}; Point(11) = {0, b - c, h};

Line(9) = {5, 6}; Line(10) = {6, 7};
Line(11) = {5, 9}; Line(12) = {6, 10}; Line(13) = {7, 11};
Line(14) = {8, 9}; Line(15) = {9, 10}; Line(16) = {10, 11}; Line(17) = {11, 8};

Curve Loop(6) = {-11, 9, 12, -15};       Plane Surface(6) = {6};  // chamfer along x = a
Curve Loop(7) = {-12, 10, 13, -16};      Plane Surface(7) = {7};  // chamfer along y = b
Curve Loop(8) = {14, 15, 16, 17};        Plane Surface(8) = {8};  // top
Transfinite Curve{10, 14, 16} = nx + 1;
Transfinite Curve{9, 15, 17} = ny + 1;
Transfinite Curve{11, 12, 13} = nc + 1;

If (half == 0)
  Physical Curve("symmetry-x") = {13, 17};  // x = 0
  Physical Curve("symmetry-y") = {11, 14};  // y = 0
  Physical Curve("edge") = {9, 10};         // the outer foot of the chamfers
  Physical Point("vent") = {6};             // the corner
  Physical Surface("preform") = {6, 7, 8};
EndIf
If (half == 1)
  // the mirror image at x = 0: points 7, 8 and 11 are shared
  Point(25) = {-a, 0, h - c};   Point(26) = {-a, b, h - c};
  Point(29) = {c - a, 0, h};    Point(30) = {c - a, b - c, h};
  Line(29) = {25, 26}; Line(30) = {26, 7};
  Line(31) = {25, 29}; Line(32) = {26, 30};
  Line(34) = {8, 29}; Line(35) = {29, 30}; Line(36) = {30, 11};
  Curve Loop(26) = {-32, -29, 31, 35};     Plane Surface(26) = {26};  // chamfer along x = -a
  Curve Loop(27) = {-13, -30, 32, 36};     Plane Surface(27) = {27};  // chamfer along y = b, x < 0
  Curve Loop(28) = {-17, -36, -35, -34};   Plane Surface(28) = {28};  // top, x < 0
  Transfinite Curve{30, 34, 36} = nx + 1;
  Transfinite Curve{29, 35} = ny + 1;
  Transfinite Curve{31, 32} = nc + 1;
  Transfinite Surface{26, 27, 28};
  Recombine Surface{26, 27, 28};
  Physical Curve("symmetry-y") = {11, 14, 31, 34};  // y = 0
  Physical Curve("edge") = {9, 10, 29, 30};         // the outer foot of the chamfers
  Physical Point("vent") = {6};                     // the corner x = a
  Physical Point("vent-left") = {26};               // the corner x = -a
  Physical Surface("preform") = {6, 7, 8, 26, 27, 28};
EndIf
Transfinite Surface{6, 7, 8};
Recombine Surface{6, 7, 8};
Physical Point("gate") = {8};             // the plate's centre
