// A square plate (0.1 m, in the plane z = 0 facing +z) whose slow core (the square
// 0.01..0.09) is ringed by a fast race-tracking band 1 cm wide: structured quads of 2.5 mm,
// symmetric about y = 0.05 so that the band's two fronts meet on the vent. Groups: "left"
// (the edge x = 0, a gate), "vent" (the node in the middle of the edge x = 0.1), "core",
// "ring".
SetFactory("Built-in");
xs[] = {0, 0.01, 0.09, 0.1}; ys[] = {0, 0.01, 0.05, 0.09, 0.1};
nxs[] = {5, 33, 5}; nys[] = {5, 17, 17, 5};  // nodes per curve
For i In {0:3}
  For j In {0:4}
    Point(1 + i + 4 * j) = {xs[i], ys[j], 0};
  EndFor
EndFor
For j In {0:4}
  For i In {0:2}
    Line(100 + i + 3 * j) = {1 + i + 4 * j, 2 + i + 4 * j};
    Transfinite Curve{100 + i + 3 * j} = nxs[i];
  EndFor
EndFor
For i In {0:3}
  For j In {0:3}
    Line(200 + i + 4 * j) = {1 + i + 4 * j, 1 + i + 4 * (j + 1)};
    Transfinite Curve{200 + i + 4 * j} = nys[j];
  EndFor
EndFor
// each patch's loop runs +x, +y, -x, -y: its normal is +z
For i In {0:2}
  For j In {0:3}
    Curve Loop(300 + i + 3 * j) = {100 + i + 3 * j, 201 + i + 4 * j, -(100 + i + 3 * (j + 1)), -(200 + i + 4 * j)};
    Plane Surface(300 + i + 3 * j) = {300 + i + 3 * j};
    Transfinite Surface{300 + i + 3 * j};
    Recombine Surface{300 + i + 3 * j};
  EndFor
EndFor
Physical Curve("left") = {200, 204, 208, 212};
Physical Point("vent") = {12};
Physical Surface("core") = {304, 307};
Physical Surface("ring") = {300, 301, 302, 303, 305, 306, 308, 309, 310, 311};
Mesh.MshFileVersion = 4.1;
