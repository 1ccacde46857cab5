// A rigid circular footing of radius a on a soil layer of radius L and depth L (L = 10 a),
// as 6-node triangles (triangle6) graded towards the footing's edge.
//
// The r-z half-section: x = r, y = z (m), r in [0, L], z in [0, L], the ground surface at
// z = L, the footing on it over r < a. The elements are h_edge at the edge (r = a, z = L),
// the stress singularity, and grow to h_far at distance L from it.
// Boundaries: "axis" (r = 0), "far" (r = L), "bottom" (z = 0), "footing" (r < a on the top),
// "free" (r > a on the top); region "soil".
// Make the mesh:  gmsh -2 footing.geo -o footing.msh   (or examples/meshes/make_meshes.py)
// Larger layer, finer edge:
//   gmsh -2 -setnumber ratio 20 -setnumber h_edge 0.01 footing.geo -o big.msh
DefineConstant[
  a = {0.5, Name "footing radius a (m)"},
  ratio = {10, Name "layer radius and depth L / a"},
  h_edge = {0.5 / 8, Name "element size at the footing edge (m)"},
  h_far = {0.5 * 3, Name "element size far from the edge (m)"}
];
L = ratio * a;
Point(1) = {0, 0, 0};
Point(2) = {L, 0, 0};
Point(3) = {L, L, 0};
Point(4) = {a, L, 0};
Point(5) = {0, L, 0};
Line(1) = {1, 2};  // bottom
Line(2) = {2, 3};  // far
Line(3) = {3, 4};  // free surface
Line(4) = {4, 5};  // under the footing
Line(5) = {5, 1};  // axis
Curve Loop(1) = {1, 2, 3, 4, 5};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("far") = {2};
Physical Curve("free") = {3};
Physical Curve("footing") = {4};
Physical Curve("axis") = {5};
Physical Surface("soil") = {1};
// grading: the size grows from h_edge at the edge to h_far at distance L
Field[1] = Distance;
Field[1].PointsList = {4};
Field[2] = Threshold;
Field[2].InField = 1;
Field[2].SizeMin = h_edge;
Field[2].SizeMax = h_far;
Field[2].DistMin = 0;
Field[2].DistMax = L;
Background Field = 2;
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Mesh.Algorithm = 6;  // Frontal-Delaunay
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 0;
Mesh.MshFileVersion = 4.1;
