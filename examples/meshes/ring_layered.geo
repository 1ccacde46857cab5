// The oedometer ring of breakmat's FE default in two layers, 9-node quadrilaterals (quad9).
//
// The r-z half-section: x = r, y = z (m), r in [0, R], z in [0, H]; the layer "lower" below
// z = HB and the layer "upper" above it, each a structured NR x NZ/2 mesh: together the same
// node positions as the built-in 8 x 6 mesh ([geometry] radius = 0.025, height = 0.02), so
// that [[region]] tables by group on this mesh and by z_top on the built-in one select the
// same elements. The line between them is the physical curve "interface".
// Make the mesh:  gmsh -2 ring_layered.geo -o ring_layered.msh   (or make_meshes.py)
DefineConstant[
  R = {0.025, Name "radius R (m)"},
  H = {0.020, Name "height H (m)"},
  HB = {0.010, Name "height of the lower layer (m)"},
  NR = {8, Name "elements along r"},
  NZ = {6, Name "elements along z (even)"}
];
Point(1) = {0, 0, 0};
Point(2) = {R, 0, 0};
Point(3) = {R, HB, 0};
Point(4) = {0, HB, 0};
Point(5) = {R, H, 0};
Point(6) = {0, H, 0};
Line(1) = {1, 2};  // the base, z = 0
Line(2) = {2, 3};  // the ring, lower layer
Line(3) = {3, 4};  // the interface, z = HB
Line(4) = {4, 1};  // the axis, lower layer
Line(5) = {3, 5};  // the ring, upper layer
Line(6) = {5, 6};  // the top (the platen), z = H
Line(7) = {6, 4};  // the axis, upper layer
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Curve Loop(2) = {-3, 5, 6, 7};
Plane Surface(2) = {2};
Transfinite Curve{1, 3, 6} = NR + 1;
Transfinite Curve{2, 4, 5, 7} = NZ / 2 + 1;
Transfinite Surface{1, 2};
Recombine Surface{1, 2};
Physical Curve("base") = {1};
Physical Curve("ring") = {2, 5};
Physical Curve("top") = {6};
Physical Curve("axis") = {4, 7};
Physical Curve("interface") = {3};
Physical Surface("lower") = {1};
Physical Surface("upper") = {2};
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 0;
Mesh.MshFileVersion = 4.1;
