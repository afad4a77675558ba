// Issue 13's benchmark plate: 0.5 m x 0.5 m in the plane z = 0 facing +z, structured quads,
// `n` elements per side (even: the centre is a node). Four quadrants meet at the centre node,
// the point gate. Groups: "gate" (the centre), "vent_sw", "vent_se", "vent_ne", "vent_nw" (the
// corners), "plate". Cells of the flow mesh: 4 n^2 with 4 layers, e.g.
//   gmsh -2 plate.geo -setnumber n 158 -o plate.msh   (99 856 cells)
SetFactory("Built-in");
DefineConstant[ n = 158 ];
L = 0.5;
m = Round(n / 2) + 1;  // nodes per quadrant edge
For i In {0:2}
  For j In {0:2}
    Point(1 + i + 3 * j) = {i * L / 2, j * L / 2, 0};
  EndFor
EndFor
// lines along x: 10 + i + 2 j; along y: 20 + i + 3 j
For j In {0:2}
  For i In {0:1}
    Line(10 + i + 2 * j) = {1 + i + 3 * j, 2 + i + 3 * j};
  EndFor
EndFor
For i In {0:2}
  For j In {0:1}
    Line(20 + i + 3 * j) = {1 + i + 3 * j, 1 + i + 3 * (j + 1)};
  EndFor
EndFor
Transfinite Curve{10:15, 20:25} = m;
// each quadrant's loop runs +x, +y, -x, -y: its normal is +z
For i In {0:1}
  For j In {0:1}
    Curve Loop(30 + i + 2 * j) = {10 + i + 2 * j, 21 + i + 3 * j, -(10 + i + 2 * (j + 1)), -(20 + i + 3 * j)};
    Plane Surface(30 + i + 2 * j) = {30 + i + 2 * j};
    Transfinite Surface{30 + i + 2 * j};
    Recombine Surface{30 + i + 2 * j};
  EndFor
EndFor
Physical Point("gate") = {5};
Physical Point("vent_sw") = {1};
Physical Point("vent_se") = {3};
Physical Point("vent_ne") = {9};
Physical Point("vent_nw") = {7};
Physical Surface("plate") = {30:33};
Mesh.MshFileVersion = 4.1;
