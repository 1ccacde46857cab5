// The footing of footing.geo on two layers: "sand" of thickness t over a "base" layer.
//
// The r-z half-section: x = r, y = z (m), r in [0, L], z in [0, L] (L = ratio * a), the
// ground surface at z = L, the interface at z = L - t. 6-node triangles graded towards the
// footing's edge (r = a, z = L) as in footing.geo.
// Boundaries: "axis", "far", "bottom", "footing", "free" as in footing.geo, and "interface"
// (z = L - t, between the regions); regions "sand" (top) and "base" (below).
// Make the mesh:  gmsh -2 footing_layered.geo -o footing_layered.msh
DefineConstant[
  a = {0.5, Name "footing radius a (m)"},
  ratio = {10, Name "layer radius and depth L / a"},
  t = {1.0, Name "sand thickness t (m)"},
  h_edge = {0.5 / 8, Name "element size at the footing edge (m)"},
  h_far = {0.5 * 3, Name "element size far from the edge (m)"}
];
L = ratio * a;
Point(1) = {0, 0, 0};
Point(2) = {L, 0, 0};
Point(3) = {L, L - t, 0};
Point(4) = {L, L, 0};
Point(5) = {a, L, 0};
Point(6) = {0, L, 0};
Point(7) = {0, L - t, 0};
Line(1) = {1, 2};  // bottom
Line(2) = {2, 3};  // far, base layer
Line(3) = {3, 4};  // far, sand
Line(4) = {4, 5};  // free surface
Line(5) = {5, 6};  // under the footing
Line(6) = {6, 7};  // axis, sand
Line(7) = {7, 1};  // axis, base layer
Line(8) = {7, 3};  // the interface
Curve Loop(1) = {8, 3, 4, 5, 6};
Plane Surface(1) = {1};  // sand
Curve Loop(2) = {1, 2, -8, 7};
Plane Surface(2) = {2};  // base
Physical Curve("bottom") = {1};
Physical Curve("far") = {2, 3};
Physical Curve("free") = {4};
Physical Curve("footing") = {5};
Physical Curve("axis") = {6, 7};
Physical Curve("interface") = {8};
Physical Surface("sand") = {1};
Physical Surface("base") = {2};
Field[1] = Distance;
Field[1].PointsList = {5};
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
