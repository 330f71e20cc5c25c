//! Exact Pareto fronts over any number of objectives (all turned into "smaller is
//! better"), kept online so a sweep's memory does not grow with its size.
//! Equal objective vectors do not dominate each other; of such a tie only the point with
//! the lowest index is kept, so the front is deterministic.

/// Most objectives a front compares.
pub const MAX_OBJECTIVES: usize = 8;

/// An objective vector, smaller is better in every coordinate.
pub type Key = [f64; MAX_OBJECTIVES];

/// `a` dominates `b`: no worse anywhere, strictly better somewhere (first `n` coordinates).
#[inline]
pub fn dominates(a: &Key, b: &Key, n: usize) -> bool {
    let mut strictly = false;
    for i in 0..n {
        if a[i] > b[i] {
            return false;
        }
        if a[i] < b[i] {
            strictly = true;
        }
    }
    strictly
}

#[inline]
fn equal(a: &Key, b: &Key, n: usize) -> bool {
    (0..n).all(|i| a[i] == b[i])
}

/// Whether member (ka, ia) removes candidate (kb, ib): it dominates it, or ties with a lower index.
#[inline]
fn beats(ka: &Key, ia: u64, kb: &Key, ib: u64, n: usize) -> bool {
    dominates(ka, kb, n) || (equal(ka, kb, n) && ia < ib)
}

/// A front of items with their keys and indices.
#[derive(Debug, Clone)]
pub struct Front<T> {
    n: usize,
    members: Vec<(Key, u64, T)>,
}

impl<T> Front<T> {
    pub fn new(objectives: usize) -> Self {
        assert!((1..=MAX_OBJECTIVES).contains(&objectives));
        Front {
            n: objectives,
            members: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Offers a point; returns whether it joined the front.
    pub fn insert(&mut self, key: Key, index: u64, item: T) -> bool {
        let n = self.n;
        // Most rejected points are beaten by a recent member: look from the back.
        if self
            .members
            .iter()
            .rev()
            .any(|(k, i, _)| beats(k, *i, &key, index, n))
        {
            return false;
        }
        self.members
            .retain(|(k, i, _)| !beats(&key, index, k, *i, n));
        self.members.push((key, index, item));
        true
    }

    /// Merges another front (e.g. of another chunk) into this one.
    pub fn merge(&mut self, other: Front<T>) {
        for (k, i, t) in other.members {
            self.insert(k, i, t);
        }
    }

    /// The members sorted by index.
    pub fn into_sorted(mut self) -> Vec<(Key, u64, T)> {
        self.members.sort_by_key(|m| m.1);
        self.members
    }

    pub fn iter(&self) -> impl Iterator<Item = &(Key, u64, T)> {
        self.members.iter()
    }
}

/// The front by brute force: every point checked against every other (the test oracle).
pub fn brute_force(points: &[(Key, u64)], n: usize) -> Vec<u64> {
    let mut v: Vec<u64> = points
        .iter()
        .filter(|(k, i)| !points.iter().any(|(k2, i2)| beats(k2, *i2, k, *i, n)))
        .map(|(_, i)| *i)
        .collect();
    v.sort_unstable();
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn key(v: &[f64]) -> Key {
        let mut k = [0.0; MAX_OBJECTIVES];
        k[..v.len()].copy_from_slice(v);
        k
    }

    #[test]
    fn simple_front_in_two_objectives() {
        let pts = [
            (key(&[1.0, 5.0]), 0),
            (key(&[2.0, 2.0]), 1),
            (key(&[3.0, 3.0]), 2),
            (key(&[5.0, 1.0]), 3),
            (key(&[2.0, 2.0]), 4),
        ];
        let mut f = Front::new(2);
        for (k, i) in pts {
            f.insert(k, i, ());
        }
        let got: Vec<u64> = f.into_sorted().into_iter().map(|m| m.1).collect();
        assert_eq!(got, vec![0, 1, 3]);
        assert_eq!(brute_force(&pts, 2), vec![0, 1, 3]);
    }

    proptest! {
        #[test]
        fn online_front_equals_brute_force(
            n in 1usize..5,
            raw in prop::collection::vec(prop::collection::vec(0u8..6, 4), 0..120),
            split in 0usize..120,
        ) {
            // Small integer values make ties and dominance frequent.
            let pts: Vec<(Key, u64)> = raw.iter().enumerate()
                .map(|(i, v)| (key(&v.iter().map(|&x| x as f64).collect::<Vec<_>>()), i as u64))
                .collect();
            let expect = brute_force(&pts, n);
            // Online, in index order.
            let mut f = Front::new(n);
            for (k, i) in &pts { f.insert(*k, *i, ()); }
            let got: Vec<u64> = f.into_sorted().into_iter().map(|m| m.1).collect();
            prop_assert_eq!(&got, &expect);
            // Two chunk fronts merged, in either order.
            let s = split.min(pts.len());
            let mut a = Front::new(n);
            let mut b = Front::new(n);
            for (k, i) in &pts[..s] { a.insert(*k, *i, ()); }
            for (k, i) in &pts[s..] { b.insert(*k, *i, ()); }
            b.merge(a);
            let got: Vec<u64> = b.into_sorted().into_iter().map(|m| m.1).collect();
            prop_assert_eq!(&got, &expect);
        }
    }
}
