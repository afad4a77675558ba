// Foam core of the extruded reference strip (issue 14 case (a)): the 2D reference's core
// (cases/sandwich/reference.toml: 0.2 m x 20 mm, quad8 100 x 10) extruded 5 cm along z, in
// hexahedra of 20 nodes, 100 x 10 x `nz`. With sliding walls on every side (rollers left and
// right, symmetry at the bottom and on both side walls z = 0, z = W) the plane-strain answer
// is the 3D one, so this case must reproduce the 2D reference (the equivalence case).
// Mesh: gmsh -3 -order 2 -format msh41 strip-core.geo -o strip-core.msh  (20-node hexahedra)
SetFactory("Built-in");
L = 0.2;   // length along x, the flow direction (m)
H = 0.02;  // thickness along y, the press direction (m)
W = 0.05;  // width along z (m)
DefineConstant[ nx = 100, ny = 10, nz = 1 ];
Point(1) = {0, 0, 0}; Point(2) = {L, 0, 0}; Point(3) = {L, H, 0}; Point(4) = {0, H, 0};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = nx + 1;
Transfinite Curve{2, 4} = ny + 1;
Transfinite Surface{1};
Recombine Surface{1};
// out[0]: the face z = W, out[1]: the volume, out[2..5]: the faces swept by lines 1..4
out[] = Extrude {0, 0, W} { Surface{1}; Layers{nz}; Recombine; };
Physical Surface("bottom") = {out[2]};     // y = 0
Physical Surface("right") = {out[3]};      // x = L
Physical Surface("interface") = {out[4]};  // y = H, under the preform
Physical Surface("left") = {out[5]};       // x = 0
Physical Surface("front") = {1};           // z = 0
Physical Surface("back") = {out[0]};       // z = W
Physical Volume("core") = {out[1]};
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 1;
