"""Oracle for cloth_sim's geometry table: rebuilds the geodesic graph from the mesh alone
(triangle edges plus one link across every interior edge, between the two opposite vertices,
straight-line length) and runs scipy's Dijkstra; recomputes the Euclidean table with numpy.

usage: garment_geodesic.py IN.json OUT.json
IN: {"vertices": [[x,y,z]...], "faces": [[a,b,c]...], "labels": [v...],
     "euclidean_cm": [...], "geodesic_cm": [...]}  (row-major n×n, cm)
OUT: {"max_abs_geodesic_cm": .., "max_abs_euclidean_cm": .., "n_links": ..,
      "boundary_loops": .., "euler": .., "max_faces_per_edge": .., "orientation_ok": ..}
Topology is recounted here from the face list alone (independently of cloth_sim's topology
module): faces per undirected edge, opposite traversal of shared edges, boundary loops as
connected components of the boundary edges, V - E + F.
"""
import json
import sys

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

src = json.load(open(sys.argv[1]))
V = np.asarray(src["vertices"], dtype=np.float32).astype(np.float64)
F = np.asarray(src["faces"], dtype=np.int64)
labels = np.asarray(src["labels"], dtype=np.int64)
n = len(labels)

# Undirected edges with the faces' third vertices.
opp = {}
for f in F:
    for k in range(3):
        a, b, c = f[k], f[(k + 1) % 3], f[(k + 2) % 3]
        opp.setdefault((min(a, b), max(a, b)), []).append(c)
pairs = set(opp.keys())
for (a, b), cs in opp.items():
    if len(cs) == 2 and cs[0] != cs[1]:
        pairs.add((min(cs), max(cs)))
P = np.array(sorted(pairs), dtype=np.int64)
w = np.linalg.norm(V[P[:, 0]] - V[P[:, 1]], axis=1)
G = coo_matrix((w, (P[:, 0], P[:, 1])), shape=(len(V), len(V))).tocsr()
D = dijkstra(G, directed=False, indices=labels)[:, labels] * 100.0

L = V[labels]
E = np.linalg.norm(L[:, None, :] - L[None, :, :], axis=2) * 100.0

geo = np.asarray(src["geodesic_cm"]).reshape(n, n)
euc = np.asarray(src["euclidean_cm"]).reshape(n, n)
# Topology from the face list alone.
directed = {}
for f in F:
    for k in range(3):
        a, b = int(f[k]), int(f[(k + 1) % 3])
        directed[(a, b)] = directed.get((a, b), 0) + 1
max_faces = max(len(cs) for cs in opp.values())
orientation_ok = all(c == 1 for c in directed.values())
boundary = [(a, b) for (a, b), cs in opp.items() if len(cs) == 1]
parent = {}


def find(x):
    while parent.setdefault(x, x) != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


for a, b in boundary:
    ra, rb = find(a), find(b)
    if ra != rb:
        parent[ra] = rb
loops = len({find(a) for e in boundary for a in e})
euler = len(V) - len(opp) + len(F)

json.dump(
    {
        "boundary_loops": loops,
        "euler": euler,
        "max_faces_per_edge": max_faces,
        "orientation_ok": orientation_ok,
        "max_abs_geodesic_cm": float(np.max(np.abs(D - geo))),
        "max_abs_euclidean_cm": float(np.max(np.abs(E - euc))),
        "n_links": int(len(P)),
        "max_geodesic_cm": float(D.max()),
    },
    open(sys.argv[2], "w"),
)
