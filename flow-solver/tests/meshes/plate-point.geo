// A 0.2 m x 0.2 m plate in the plane y = 0.02, facing +y, as four structured quadrants of
// 10 x 10 quads (1 cm) around its centre node, the point gate "gate"; its four corners are
// the point group "corners".
SetFactory("Built-in");
y0 = 0.02;
For i In {0:2}
  For k In {0:2}
    Point(1 + i + 3 * k) = {0.1 * i, y0, 0.1 * k};
  EndFor
EndFor
// lines along z (p -> p + 3) and along x (p -> p + 1)
For i In {0:2}
  For k In {0:1}
    Line(10 + i + 3 * k) = {1 + i + 3 * k, 4 + i + 3 * k};
  EndFor
EndFor
For i In {0:1}
  For k In {0:2}
    Line(20 + i + 3 * k) = {1 + i + 3 * k, 2 + i + 3 * k};
  EndFor
EndFor
// each quadrant's loop runs z first, then x: its normal (e_z x e_x) is +y
For i In {0:1}
  For k In {0:1}
    p = 1 + i + 3 * k;
    Curve Loop(30 + i + 2 * k) = {10 + i + 3 * k, 20 + i + 3 * (k + 1), -(11 + i + 3 * k), -(20 + i + 3 * k)};
    Plane Surface(30 + i + 2 * k) = {30 + i + 2 * k};
  EndFor
EndFor
Transfinite Curve{10:15, 20:27} = 11;
Transfinite Surface{30:33};
Recombine Surface{30:33};
Physical Point("gate") = {5};
Physical Point("corners") = {1, 3, 7, 9};
Physical Surface("plate") = {30:33};
Mesh.MshFileVersion = 4.1;
