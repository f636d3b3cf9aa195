//! The geometry table T of a garment (paper Algorithm 1): where every grasp point label lies
//! on the garment laid flat, and the pairwise label distances in cm.
//!
//! - `euclidean_cm[i·n + j] = 100·‖p_i − p_j‖` on the flat rest mesh: what Algorithm 1 (label
//!   pruning) and the paper's "distance between two labels" (Fig. 6, 7) use.
//! - `geodesic_cm[i·n + j]`: shortest path along the surface, by Dijkstra on the mesh's edge
//!   graph augmented with one link across every interior edge (between the two vertices
//!   opposite it, straight-line length). On a flat equilateral mesh these 12 link directions
//!   lie 30° apart, so the graph distance overestimates the true geodesic by at most
//!   1/cos 15° − 1 ≈ 3.5 % plus about one edge length (mesh edges alone: 1/cos 30° − 1 ≈ 15 %);
//!   it is never shorter than the straight line. Going from the front layer to the back goes
//!   round a fold (a seam) or an opening's rim, as on the real garment.

use super::GeometryTable;
use super::topology::edge_map;
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Weighted adjacency (compressed rows) of the geodesic graph.
pub struct SurfaceGraph {
    start: Vec<usize>,
    links: Vec<(u32, f64)>,
}

impl SurfaceGraph {
    /// Mesh edges plus the across-edge links, lengths in metres (f64).
    pub fn new(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Self {
        let p = |i: u32| vertices[i as usize].map(|c| c as f64);
        let len = |a: u32, b: u32| {
            let (x, y) = (p(a), p(b));
            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt()
        };
        let edges = edge_map(faces);
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(edges.len() * 2);
        for (&(a, b), users) in &edges {
            pairs.push((a, b));
            if users.len() == 2 {
                let opposite = |f: u32| {
                    *faces[f as usize]
                        .iter()
                        .find(|&&v| v != a && v != b)
                        .expect("triangle")
                };
                let (c, d) = (opposite(users[0].0), opposite(users[1].0));
                if c != d {
                    pairs.push((c.min(d), c.max(d)));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let n = vertices.len();
        let mut degree = vec![0usize; n + 1];
        for &(a, b) in &pairs {
            degree[a as usize + 1] += 1;
            degree[b as usize + 1] += 1;
        }
        for i in 0..n {
            degree[i + 1] += degree[i];
        }
        let start = degree.clone();
        let mut fill = degree;
        let mut links = vec![(0u32, 0.0f64); 2 * pairs.len()];
        for &(a, b) in &pairs {
            let l = len(a, b);
            links[fill[a as usize]] = (b, l);
            fill[a as usize] += 1;
            links[fill[b as usize]] = (a, l);
            fill[b as usize] += 1;
        }
        SurfaceGraph { start, links }
    }

    /// Number of (undirected) links.
    pub fn link_count(&self) -> usize {
        self.links.len() / 2
    }

    /// Shortest path lengths (m) from `source` to every vertex (∞ where unreachable).
    pub fn dijkstra(&self, source: u32) -> Vec<f64> {
        #[derive(PartialEq)]
        struct Item(f64, u32);
        impl Eq for Item {}
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> Ordering {
                o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
            }
        }
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                Some(self.cmp(o))
            }
        }
        let n = self.start.len() - 1;
        let mut dist = vec![f64::INFINITY; n];
        let mut heap = BinaryHeap::new();
        dist[source as usize] = 0.0;
        heap.push(Item(0.0, source));
        while let Some(Item(d, v)) = heap.pop() {
            if d > dist[v as usize] {
                continue;
            }
            for &(w, l) in &self.links[self.start[v as usize]..self.start[v as usize + 1]] {
                let nd = d + l;
                if nd < dist[w as usize] {
                    dist[w as usize] = nd;
                    heap.push(Item(nd, w));
                }
            }
        }
        dist
    }
}

impl GeometryTable {
    /// The table of the labels at `label_vertices` (label id i+1 at index i).
    pub fn compute(vertices: &[[f32; 3]], faces: &[[u32; 3]], label_vertices: &[u32]) -> Self {
        let n = label_vertices.len();
        let flat: Vec<[f64; 3]> = label_vertices
            .iter()
            .map(|&v| vertices[v as usize].map(|c| c as f64))
            .collect();
        let mut euclidean_cm = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let (a, b) = (flat[i], flat[j]);
                euclidean_cm[i * n + j] = 100.0
                    * ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                        .sqrt();
            }
        }
        let graph = SurfaceGraph::new(vertices, faces);
        let rows: Vec<Vec<f64>> = label_vertices
            .par_iter()
            .map(|&s| {
                let d = graph.dijkstra(s);
                label_vertices
                    .iter()
                    .map(|&t| 100.0 * d[t as usize])
                    .collect()
            })
            .collect();
        let mut geodesic_cm = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                // Dijkstra is exact on its graph, so both directions agree up to rounding;
                // take the smaller so the table is exactly symmetric.
                geodesic_cm[i * n + j] = rows[i][j].min(rows[j][i]);
            }
        }
        GeometryTable {
            flat,
            euclidean_cm,
            geodesic_cm,
        }
    }

    /// Number of labels.
    pub fn len(&self) -> usize {
        self.flat.len()
    }

    pub fn is_empty(&self) -> bool {
        self.flat.is_empty()
    }

    /// Euclidean flat distance between labels `a` and `b` (1-based ids), cm.
    pub fn euclidean(&self, a: u32, b: u32) -> f64 {
        self.euclidean_cm[(a as usize - 1) * self.len() + b as usize - 1]
    }

    /// Geodesic distance between labels `a` and `b` (1-based ids), cm.
    pub fn geodesic(&self, a: u32, b: u32) -> f64 {
        self.geodesic_cm[(a as usize - 1) * self.len() + b as usize - 1]
    }

    /// Largest Euclidean distance between two labels, cm (Fig. 7's "maximum distance").
    pub fn max_euclidean_cm(&self) -> f64 {
        self.euclidean_cm.iter().copied().fold(0.0, f64::max)
    }
}
