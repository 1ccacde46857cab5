// A triaxial specimen, H = 100 mm, D = 50 mm, as 9-node quadrilaterals (quad9).
//
// The r-z half-section: x = r, y = z (m), r in [0, R], z in [0, H]; NR x NZ structured
// quadrilaterals. Boundaries: the axis, the lateral face under the cell pressure ("side"),
// the base pedestal ("base") and the top platen ("top").
// Make the mesh:  gmsh -2 triaxial.geo -o triaxial.msh   (or examples/meshes/make_meshes.py)
DefineConstant[
  R = {0.025, Name "radius R (m)"},
  H = {0.100, Name "height H (m)"},
  NR = {5, Name "elements along r"},
  NZ = {20, Name "elements along z"}
];
Point(1) = {0, 0, 0};
Point(2) = {R, 0, 0};
Point(3) = {R, H, 0};
Point(4) = {0, H, 0};
Line(1) = {1, 2};  // the base, z = 0
Line(2) = {2, 3};  // the lateral face, r = R
Line(3) = {3, 4};  // the top platen, z = H
Line(4) = {4, 1};  // the axis, r = 0
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Curve{1, 3} = NR + 1;
Transfinite Curve{2, 4} = NZ + 1;
Transfinite Surface{1};
Recombine Surface{1};
Physical Curve("base") = {1};
Physical Curve("side") = {2};
Physical Curve("top") = {3};
Physical Curve("axis") = {4};
Physical Surface("soil") = {1};
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 0;
Mesh.MshFileVersion = 4.1;
