// A triaxial specimen, H = 100 mm, D = 50 mm, as unstructured 6-node triangles (triangle6).
//
// The r-z half-section: x = r, y = z (m), r in [0, R], z in [0, H]; element size h.
// Boundaries: the axis, the lateral face under the cell pressure ("side"), the base
// pedestal ("base") and the top platen ("top").
// Make the mesh:  gmsh -2 triaxial_tri6.geo -o triaxial_tri6.msh   (or make_meshes.py)
DefineConstant[
  R = {0.025, Name "radius R (m)"},
  H = {0.100, Name "height H (m)"},
  h = {0.00625, Name "element size h (m)"}
];
Point(1) = {0, 0, 0, h};
Point(2) = {R, 0, 0, h};
Point(3) = {R, H, 0, h};
Point(4) = {0, H, 0, h};
Line(1) = {1, 2};  // the base, z = 0
Line(2) = {2, 3};  // the lateral face, r = R
Line(3) = {3, 4};  // the top platen, z = H
Line(4) = {4, 1};  // the axis, r = 0
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("base") = {1};
Physical Curve("side") = {2};
Physical Curve("top") = {3};
Physical Curve("axis") = {4};
Physical Surface("soil") = {1};
Mesh.Algorithm = 6;               // Frontal-Delaunay
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 0;
Mesh.MshFileVersion = 4.1;
