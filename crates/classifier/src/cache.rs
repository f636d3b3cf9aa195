//! Memory-bounded LRU cache of kernel rows.
//!
//! Rows are shared (`Arc`) so a solver may hold Q_i while fetching Q_j even if the
//! fetch evicts Q_i; the bound is on rows held by the cache (at least two), so peak
//! memory is `capacity + 2` rows and never the full l × l kernel matrix.

use std::sync::Arc;

pub(crate) struct RowCache {
    rows: Vec<Option<Arc<[f32]>>>,
    stamp: Vec<u64>,
    resident: Vec<usize>,
    clock: u64,
    capacity: usize,
    pub(crate) misses: u64,
    pub(crate) hits: u64,
}

impl RowCache {
    /// Cache for `l` rows of length `row_len` within `bytes` (at least two rows).
    pub(crate) fn new(l: usize, row_len: usize, bytes: usize) -> Self {
        let per_row = row_len.max(1) * std::mem::size_of::<f32>();
        let capacity = (bytes / per_row).clamp(2, l.max(2));
        RowCache {
            rows: vec![None; l],
            stamp: vec![0; l],
            resident: Vec::with_capacity(capacity.min(l)),
            clock: 0,
            capacity,
            misses: 0,
            hits: 0,
        }
    }

    /// Row `i`, computed by `compute` on a miss.
    pub(crate) fn get(&mut self, i: usize, compute: impl FnOnce() -> Vec<f32>) -> Arc<[f32]> {
        self.clock += 1;
        self.stamp[i] = self.clock;
        if let Some(r) = &self.rows[i] {
            self.hits += 1;
            return r.clone();
        }
        self.misses += 1;
        if self.resident.len() >= self.capacity {
            // Least recently used resident row.
            let (pos, _) = self
                .resident
                .iter()
                .enumerate()
                .min_by_key(|(_, r)| self.stamp[**r])
                .unwrap();
            let victim = self.resident.swap_remove(pos);
            self.rows[victim] = None;
        }
        let row: Arc<[f32]> = compute().into();
        self.rows[i] = Some(row.clone());
        self.resident.push(i);
        row
    }

    #[cfg(test)]
    pub(crate) fn resident_rows(&self) -> usize {
        self.resident.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evicts_least_recent_and_respects_bound() {
        let mut c = RowCache::new(10, 4, 3 * 16);
        let mk = |v: f32| move || vec![v; 4];
        c.get(0, mk(0.0));
        c.get(1, mk(1.0));
        c.get(2, mk(2.0));
        c.get(0, mk(9.0)); // hit, refreshes 0
        assert_eq!(c.hits, 1);
        let r = c.get(3, mk(3.0)); // evicts 1
        assert_eq!(r[0], 3.0);
        assert_eq!(c.resident_rows(), 3);
        let r1 = c.get(1, mk(11.0)); // recomputed
        assert_eq!(r1[0], 11.0);
        assert_eq!(c.misses, 5);
        // Fetching 1 evicted 2 (then least recent); 0 is still resident.
        assert_eq!(c.get(0, mk(7.0))[0], 0.0);
        assert_eq!(c.get(2, mk(12.0))[0], 12.0);
        assert_eq!(c.resident_rows(), 3);
    }
}
