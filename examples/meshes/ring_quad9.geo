// The oedometer ring of breakmat's FE default as 9-node quadrilaterals (quad9).
//
// The r-z half-section of the specimen: x = r, y = z (m), r in [0, R], z in [0, H], the same
// NR x NZ structured mesh as the built-in one ([geometry] radius = 0.025, height = 0.02,
// [mesh] nr = 8, nz = 6): the same node positions, to rounding.
// Make the mesh:  gmsh -2 ring_quad9.geo -o ring_quad9.msh   (or examples/meshes/make_meshes.py)
// Another size:   gmsh -2 -setnumber NR 16 -setnumber NZ 12 ring_quad9.geo -o fine.msh
DefineConstant[
  R = {0.025, Name "radius R (m)"},
  H = {0.020, Name "height H (m)"},
  NR = {8, Name "elements along r"},
  NZ = {6, Name "elements along z"}
];
Point(1) = {0, 0, 0};
Point(2) = {R, 0, 0};
Point(3) = {R, H, 0};
Point(4) = {0, H, 0};
Line(1) = {1, 2};  // the base, z = 0
Line(2) = {2, 3};  // the ring, r = R
Line(3) = {3, 4};  // the top (the platen), z = H
Line(4) = {4, 1};  // the axis, r = 0
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
// a structured mesh: NR x NZ quadrilaterals
Transfinite Curve{1, 3} = NR + 1;
Transfinite Curve{2, 4} = NZ + 1;
Transfinite Surface{1};
Recombine Surface{1};
// the names breakmat's conditions refer to (only elements of physical groups are saved)
Physical Curve("base") = {1};
Physical Curve("ring") = {2};
Physical Curve("top") = {3};
Physical Curve("axis") = {4};
Physical Surface("soil") = {1};
// quadratic elements, with the centre node (quad9, not quad8)
Mesh.ElementOrder = 2;
Mesh.SecondOrderIncomplete = 0;
Mesh.MshFileVersion = 4.1;
