"""The paper's bridge (10 simply supported 24 m spans on 9 piers, Table 3) as an OpenSeesPy
model, written as an OpenSees user writes it, for ``bridge.model = "opensees"``
(examples/imported_paper.toml, docs/imported.md).

* Girders: ``elasticBeamColumn`` along X with consistent mass, 20 elements per span; node
  ``1000·(s + 1) + i`` is node i of span s (the deck line). Two spans meet at a joint with
  two nodes at one x.
* Piers: 4 elements from the base (z = −10 m) to the top (z = 0); pier j's nodes are
  ``100000 + 100·j + i``, base i = 0 (a ground node, fixed), top i = 4.
* Abutments: ground nodes 1 (x = 0) and 2 (x = 240 m), fixed.
* Bearings (``equalDOF``): each span's left end held in x, y, z and torsion by the support,
  its right end in y, z and torsion (sliding along x); bending rotations free.
* Torsional inertia: vbipem's girder carries the polar inertia ρ(I_y + I_z) per length,
  OpenSees' consistent mass (m/A)·J; the section is given J' = I_y + I_z and G' = G J/J', so
  that G'J' = GJ and the two element formulations assemble the same matrices.
"""

import openseespy.opensees as ops

N_SPANS = 10
SPAN = 24.0
ELEMENTS_PER_SPAN = 20
PIER_HEIGHT = 10.0
PIER_ELEMENTS = 4
NU = 0.25

# girder (Table 3)
A_G, RHO_G, E_G, J_G, IY_G, IZ_G = 7.66, 3892.0, 3.5e10, 1.55, 6.5629, 43.4514
# pier (Table 3; E read as 3.15e4 MPa)
A_P, RHO_P, E_P, J_P, IY_P, IZ_P = 9.27, 2549.0, 3.15e10, 51.056, 17.82, 57.41


def section(E, A, J, Iy, Iz):
    """(A, E, G', J', Iy, Iz) of elasticBeamColumn with the polar inertia as torsional mass."""
    G = E / (2 * (1 + NU))
    ip = Iy + Iz
    return A, E, G * J / ip, ip, Iy, Iz


ops.wipe()
ops.model("basic", "-ndm", 3, "-ndf", 6)
ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)  # girders along X: local z = Z, local y = Y
ops.geomTransf("Linear", 2, 1.0, 0.0, 0.0)  # piers along Z: local z = X
girder = section(E_G, A_G, J_G, IY_G, IZ_G)
pier = section(E_P, A_P, J_P, IY_P, IZ_P)

# abutments
ops.node(1, 0.0, 0.0, 0.0)
ops.node(2, N_SPANS * SPAN, 0.0, 0.0)
ops.fix(1, 1, 1, 1, 1, 1, 1)
ops.fix(2, 1, 1, 1, 1, 1, 1)

ele = 0
for s in range(N_SPANS):
    for i in range(ELEMENTS_PER_SPAN + 1):
        ops.node(1000 * (s + 1) + i, s * SPAN + i * SPAN / ELEMENTS_PER_SPAN, 0.0, 0.0)
    for i in range(ELEMENTS_PER_SPAN):
        ele += 1
        a, b = 1000 * (s + 1) + i, 1000 * (s + 1) + i + 1
        ops.element("elasticBeamColumn", ele, a, b, *girder, 1, "-mass", RHO_G * A_G, "-cMass")

tops = {0: 1, N_SPANS: 2}  # support index -> the node the bearings sit on
for j in range(1, N_SPANS):
    for i in range(PIER_ELEMENTS + 1):
        z = -PIER_HEIGHT + i * PIER_HEIGHT / PIER_ELEMENTS
        ops.node(100000 + 100 * j + i, j * SPAN, 0.0, z)
    ops.fix(100000 + 100 * j, 1, 1, 1, 1, 1, 1)
    for i in range(PIER_ELEMENTS):
        ele += 1
        a, b = 100000 + 100 * j + i, 100000 + 100 * j + i + 1
        ops.element("elasticBeamColumn", ele, a, b, *pier, 2, "-mass", RHO_P * A_P, "-cMass")
    tops[j] = 100000 + 100 * j + PIER_ELEMENTS

for s in range(N_SPANS):
    ops.equalDOF(tops[s], 1000 * (s + 1), 1, 2, 3, 4)  # fixed bearing
    ops.equalDOF(tops[s + 1], 1000 * (s + 1) + ELEMENTS_PER_SPAN, 2, 3, 4)  # sliding
