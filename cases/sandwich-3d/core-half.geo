// Foam core of the 3D demonstrator (issue 14), half model: core.geo's quarter (the same points,
// curves, surfaces and volume, so it is meshed as core.msh is) and its mirror image at x = 0
// (the plate 0.3 m x 0.2 m, 20 mm thick, its outer top edges chamfered at 45 degrees, 10 mm
// legs), for the check of the quarter model's symmetry planes. Each surface of the mirror
// image is periodic with its quarter's under the reflection x -> -x, so the half's surface
// mesh is the quarter's and its mirror image node for node; the two volumes are meshed from
// them (at refine 0.5, 30 of the 2500 nodes of x >= 0 differ from core.msh's, inside the
// volume, where Gmsh's 3D mesher does not keep the mirror image). The quarter against the half
// then checks the symmetry planes, not two meshes. Symmetry plane y = 0; the mould under z = 0;
// the preform lies on the top face and the three chamfers.
// Mesh: gmsh -3 -order 2 -format msh41 core-half.geo -o core-half.msh  (10-node tetrahedra)
a = 0.15;  // half length (m)
b = 0.10;  // half width (m)
h = 0.02;  // thickness (m)
c = 0.01;  // chamfer leg (m): the vertical outer sides are h - c high
lc = 0.006; // element size (m), as core.geo's
If (!Exists(refine)) refine = 1; EndIf
lc = lc / refine;

// the quarter x >= 0, as core.geo
Point(1) = {0, 0, 0, lc};       Point(2) = {a, 0, 0, lc};
Point(3) = {a, b, 0, lc};       Point(4) = {0, b, 0, lc};
Point(5) = {a, 0, h - c, lc};   Point(6) = {a, b, h - c, lc};   Point(7) = {0, b, h - c, lc};
Point(8) = {0, 0, h, lc};       Point(9) = {a - c, 0, h, lc};
Point(10) = {a - c, b - c, h, lc}; Point(11) = {0, b - c, h, lc};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Line(5) = {2, 5}; Line(6) = {3, 6}; Line(7) = {4, 7}; Line(8) = {1, 8};
Line(9) = {5, 6}; Line(10) = {6, 7};
Line(11) = {5, 9}; Line(12) = {6, 10}; Line(13) = {7, 11};
Line(14) = {8, 9}; Line(15) = {9, 10}; Line(16) = {10, 11}; Line(17) = {11, 8};
Curve Loop(1) = {1, 2, 3, 4};            Plane Surface(1) = {1};  // bottom
Curve Loop(2) = {1, 5, 11, -14, -8};     Plane Surface(2) = {2};  // y = 0
Curve Loop(3) = {-4, 7, 13, 17, -8};     Plane Surface(3) = {3};  // x = 0, between the two volumes
Curve Loop(4) = {2, 6, -9, -5};          Plane Surface(4) = {4};  // side x = a
Curve Loop(5) = {3, 7, -10, -6};         Plane Surface(5) = {5};  // side y = b
Curve Loop(6) = {9, 12, -15, -11};       Plane Surface(6) = {6};  // chamfer along x = a
Curve Loop(7) = {10, 13, -16, -12};      Plane Surface(7) = {7};  // chamfer along y = b
Curve Loop(8) = {14, 15, 16, 17};        Plane Surface(8) = {8};  // top
Surface Loop(1) = {1, 2, 3, 4, 5, 6, 7, 8};
Volume(1) = {1};

// its mirror image x <= 0: tags + 100; the surface x = 0 (3) and the curves and points on it
// are shared
Point(102) = {-a, 0, 0, lc}; Point(103) = {-a, b, 0, lc};
Point(105) = {-a, 0, h - c, lc}; Point(106) = {-a, b, h - c, lc};
Point(109) = {c - a, 0, h, lc}; Point(110) = {c - a, b - c, h, lc};
Line(101) = {1, 102}; Line(102) = {102, 103}; Line(103) = {103, 4};
Line(105) = {102, 105}; Line(106) = {103, 106};
Line(109) = {105, 106}; Line(110) = {106, 7};
Line(111) = {105, 109}; Line(112) = {106, 110};
Line(114) = {8, 109}; Line(115) = {109, 110}; Line(116) = {110, 11};
Curve Loop(101) = {101, 102, 103, 4};         Plane Surface(101) = {101};  // bottom
Curve Loop(102) = {101, 105, 111, -114, -8};  Plane Surface(102) = {102};  // y = 0
Curve Loop(104) = {102, 106, -109, -105};     Plane Surface(104) = {104};  // side x = -a
Curve Loop(105) = {103, 7, -110, -106};       Plane Surface(105) = {105};  // side y = b
Curve Loop(106) = {109, 112, -115, -111};     Plane Surface(106) = {106};  // chamfer along x = -a
Curve Loop(107) = {110, 13, -116, -112};      Plane Surface(107) = {107};  // chamfer along y = b
Curve Loop(108) = {114, 115, 116, 17};        Plane Surface(108) = {108};  // top
Surface Loop(2) = {101, 102, 3, 104, 105, 106, 107, 108};
Volume(2) = {2};
// the reflection x -> -x (row-major 4 x 4): each mirrored surface takes its quarter's mesh
m[] = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
Periodic Surface {101} = {1} Affine m[];
Periodic Surface {102} = {2} Affine m[];
Periodic Surface {104} = {4} Affine m[];
Periodic Surface {105} = {5} Affine m[];
Periodic Surface {106} = {6} Affine m[];
Periodic Surface {107} = {7} Affine m[];
Periodic Surface {108} = {8} Affine m[];
Physical Surface("bottom") = {1, 101};
Physical Surface("symmetry-y") = {2, 102};
Physical Surface("sides") = {4, 5, 104, 105};
Physical Surface("interface") = {6, 7, 8, 106, 107, 108};
Physical Volume("core") = {1, 2};
Mesh.ElementOrder = 2;
Mesh.HighOrderOptimize = 0;
