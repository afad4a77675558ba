// A block 0.1 m x 0.02 m x 0.04 m (x: length, y: height, z: width) in 10-node tetrahedra, its
// faces named as the generated box's (left/right x, bottom/top y, front/back z).
// Mesh: gmsh -3 -order 2 -format msh41 -setnumber refine R block_tet10.geo -o block_tet10_rR.msh
// (block_tet4.msh: -order 1 -setnumber refine 0.25, first-order elements for a bad-input test)
SetFactory("OpenCASCADE");
If (!Exists(refine)) refine = 1; EndIf
Box(1) = {0, 0, 0, 0.1, 0.02, 0.04};
Mesh.CharacteristicLengthMax = 0.01 / refine;
Mesh.HighOrderOptimize = 0;
Physical Surface("left") = {1};
Physical Surface("right") = {2};
Physical Surface("bottom") = {3};
Physical Surface("top") = {4};
Physical Surface("front") = {5};
Physical Surface("back") = {6};
Physical Volume("core") = {1};
