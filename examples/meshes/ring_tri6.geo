// The oedometer ring of breakmat's FE default as 6-node triangles (triangle6), unstructured.
//
// The r-z half-section: x = r, y = z (m), r in [0, R], z in [0, H]; element size h (default
// R/8, the built-in mesh's column width).
// Make the mesh:  gmsh -2 ring_tri6.geo -o ring_tri6.msh   (or examples/meshes/make_meshes.py)
// Refined:        gmsh -2 -setnumber h 0.001 ring_tri6.geo -o fine.msh
DefineConstant[
  R = {0.025, Name "radius R (m)"},
  H = {0.020, Name "height H (m)"},
  h = {0.025 / 8, Name "element size h (m)"}
];
Point(1) = {0, 0, 0, h};
Point(2) = {R, 0, 0, h};
Point(3) = {R, H, 0, h};
Point(4) = {0, H, 0, h};
Line(1) = {1, 2};  // the base, z = 0
Line(2) = {2, 3};  // the ring, r = R
Line(3) = {3, 4};  // the top (the platen), z = H
Line(4) = {4, 1};  // the axis, r = 0
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("base") = {1};
Physical Curve("ring") = {2};
Physical Curve("top") = {3};
Physical Curve("axis") = {4};
Physical Surface("soil") = {1};
Mesh.Algorithm = 6;  // Frontal-Delaunay
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 0;
Mesh.MshFileVersion = 4.1;
