"""A structure the native builder cannot describe: a three-span continuous concrete girder
(40 + 56 + 40 m) of variable depth, 2.6 m at midspan and the abutments, 4.2 m over the
piers (parabolic haunches), on two 14 m piers, for ``bridge.model = "opensees"``
(docs/imported.md).

* Deck line: nodes ``1 … 69`` at the top of the girder (z = 0) every 2 m; each element has the
  section of the depth at its middle, its centroid below the deck line ignored (the
  girder is modelled on its deck line, as is common for a track model).
* Bearings: under the deck line at the soffit (z = −depth), joined to the deck node above by
  a massless arm 1000 times stiffer than the girder; pier tops and abutment ground nodes
  carry them by ``equalDOF`` (lateral, vertical, torsion; along x at the left pier only).
* Piers: 7 elements each, bases fixed (ground nodes 201, 301); abutments: ground nodes 101,
  102, fixed.
"""

import openseespy.opensees as ops

SPANS = (40.0, 56.0, 40.0)
STEP = 2.0
E, NU, RHO = 3.45e10, 0.2, 2600.0
DEPTH_MID, DEPTH_PIER = 2.6, 4.2
PIER_H, PIER_ELEMENTS = 14.0, 7
PIER = dict(A=8.0, Iy=10.7, Iz=24.0, J=24.0)  # 2 m × 4 m solid pier


def depth(x):
    """Girder depth at x: parabolic from DEPTH_MID at the span middle to DEPTH_PIER over the
    inner supports, DEPTH_MID at the abutments."""
    x1, x2 = SPANS[0], SPANS[0] + SPANS[1]
    if x <= x1:
        u = x / x1
    elif x <= x2:
        u = 1.0 - abs(x - 0.5 * (x1 + x2)) / (0.5 * SPANS[1])
        return DEPTH_MID + (DEPTH_PIER - DEPTH_MID) * (1.0 - u) ** 2
    else:
        u = (sum(SPANS) - x) / SPANS[2]
    return DEPTH_MID + (DEPTH_PIER - DEPTH_MID) * max(0.0, (u - 0.4) / 0.6) ** 2


def box(h):
    """A single-cell box, 12 m deck, 6 m bottom flange, 0.3 m slabs, two 0.5 m webs:
    (A, I_vertical, I_lateral, J) at depth h."""
    b_top, b_bot, t, tw = 12.0, 6.0, 0.3, 0.5
    parts = [(b_top * t, h - t / 2), (b_bot * t, t / 2), (2 * tw * (h - 2 * t), h / 2)]
    a = sum(p for p, _ in parts)
    zc = sum(p * z for p, z in parts) / a
    iv = sum(p * (z - zc) ** 2 for p, z in parts) + 2 * tw * (h - 2 * t) ** 3 / 12
    il = t * b_top**3 / 12 + t * b_bot**3 / 12 + 2 * (h - 2 * t) * tw * (b_bot / 2) ** 2
    area = (b_bot + 0.5 * (b_top - b_bot)) * (h - t)
    j = 4 * area**2 / (2 * (h - t) / tw + b_bot / t + b_bot / t)
    return a, iv, il, j


ops.wipe()
ops.model("basic", "-ndm", 3, "-ndf", 6)
ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
ops.geomTransf("Linear", 2, 1.0, 0.0, 0.0)
G = E / (2 * (1 + NU))
length = sum(SPANS)
n = round(length / STEP)
for i in range(n + 1):
    ops.node(1 + i, i * STEP, 0.0, 0.0)
for i in range(n):
    a, iv, il, j = box(depth((i + 0.5) * STEP))
    # torsional mass as the polar inertia: J' = Iv + Il, G' = G J / J'
    ops.element(
        "elasticBeamColumn",
        1 + i,
        1 + i,
        2 + i,
        a,
        E,
        G * j / (iv + il),
        iv + il,
        iv,
        il,
        1,
        "-mass",
        RHO * a,
        "-cMass",
    )

supports = [0.0, SPANS[0], SPANS[0] + SPANS[1], length]
bearing = {}
for k, xs in enumerate(supports):
    deck = 1 + round(xs / STEP)
    tag = 400 + k
    ops.node(tag, xs, 0.0, -depth(xs))
    ops.element(
        "elasticBeamColumn", 900 + k, tag, deck, 10.0, 1e3 * E, 1e3 * G, 20.0, 10.0, 10.0, 2
    )
    bearing[k] = tag
for k in (0, 3):  # abutments
    g = 101 if k == 0 else 102
    ops.node(g, supports[k], 0.0, -depth(supports[k]))
    ops.fix(g, 1, 1, 1, 1, 1, 1)
    ops.equalDOF(g, bearing[k], 2, 3, 4)
ele = 1000
for k, base in ((1, 201), (2, 301)):
    z0 = -depth(supports[k]) - PIER_H
    for i in range(PIER_ELEMENTS + 1):
        ops.node(base + i, supports[k], 0.0, z0 + i * PIER_H / PIER_ELEMENTS)
    ops.fix(base, 1, 1, 1, 1, 1, 1)
    for i in range(PIER_ELEMENTS):
        ele += 1
        ops.element(
            "elasticBeamColumn",
            ele,
            base + i,
            base + i + 1,
            PIER["A"],
            E,
            G * PIER["J"] / (PIER["Iy"] + PIER["Iz"]),
            PIER["Iy"] + PIER["Iz"],
            PIER["Iy"],
            PIER["Iz"],
            2,
            "-mass",
            RHO * PIER["A"],
            "-cMass",
        )
    dofs = (1, 2, 3, 4) if k == 1 else (2, 3, 4)
    ops.equalDOF(base + PIER_ELEMENTS, bearing[k], *dofs)
