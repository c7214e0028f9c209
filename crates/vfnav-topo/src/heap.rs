//! The priority-queue entry shared by the searches (D* Lite, the Dijkstras; A*'s kept search packs
//! the same order into integer keys, and its test compares against a plain A* on this entry).

use std::cmp::Ordering;

/// Keys compared by `f64::total_cmp`, lexicographically for arrays.
pub(crate) trait TotalKey: Copy {
    fn total_cmp(&self, other: &Self) -> Ordering;
}

impl TotalKey for f64 {
    fn total_cmp(&self, other: &Self) -> Ordering {
        f64::total_cmp(self, other)
    }
}

impl<const N: usize> TotalKey for [f64; N] {
    fn total_cmp(&self, other: &Self) -> Ordering {
        self.iter().zip(other).map(|(a, b)| a.total_cmp(b)).find(|o| o.is_ne()).unwrap_or(Ordering::Equal)
    }
}

/// An entry of `std::collections::BinaryHeap` that pops the smallest key first, equal keys by
/// the smaller cell (or node) index, so searches are deterministic.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MinEntry<K> {
    pub key: K,
    pub cell: usize,
}

impl<K: TotalKey> PartialEq for MinEntry<K> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o).is_eq()
    }
}
impl<K: TotalKey> Eq for MinEntry<K> {}
impl<K: TotalKey> PartialOrd for MinEntry<K> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<K: TotalKey> Ord for MinEntry<K> {
    fn cmp(&self, o: &Self) -> Ordering {
        o.key.total_cmp(&self.key).then_with(|| o.cell.cmp(&self.cell))
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BinaryHeap;

    use super::MinEntry;

    #[test]
    fn pops_the_smallest_key_then_the_smallest_cell() {
        let mut h = BinaryHeap::new();
        for (key, cell) in
            [([1.0, 2.0], 5), ([1.0, 1.0], 9), ([0.5, 9.0], 3), ([1.0, 1.0], 2), ([-0.0, 0.0], 7)]
        {
            h.push(MinEntry { key, cell });
        }
        let order: Vec<usize> = std::iter::from_fn(|| h.pop().map(|e| e.cell)).collect();
        assert_eq!(order, [7, 3, 2, 9, 5]);
        let mut h = BinaryHeap::new();
        for (key, cell) in [(3.0, 1), (f64::INFINITY, 0), (1.0, 4), (1.0, 2)] {
            h.push(MinEntry { key, cell });
        }
        let order: Vec<usize> = std::iter::from_fn(|| h.pop().map(|e| e.cell)).collect();
        assert_eq!(order, [2, 4, 1, 0]);
    }
}
