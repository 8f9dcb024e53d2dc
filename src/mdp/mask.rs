//! The blocked mask of a grid problem, one bit a cell.
//!
//! A problem keeps its mask for as long as its plan lives, and every goal of a scenario has
//! one. As a byte a cell (`Vec<bool>`) it was 1 of the 17.6 bytes a cell at the paper model's
//! peak (two `f64` value arrays and the temporal blocking's rings are the rest), which put the
//! whole `plan_goal` path at 25.0 bytes per admissible state on rooms-and-doors 1024 x 1024;
//! with a bit a cell it is 23.8, within the 24 of issue #11 (BENCHMARKS.md). The bits are
//! `bit-vec`'s (already in the build through rerun), read through [`Mask::get`]: a bounds
//! check, a shift and an and.

use bit_vec::BitVec;

/// Which cells of a grid are blocked (flat index `row * width + col`), one bit a cell.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct Mask {
    bits: BitVec<u64>,
}

static TRUE: bool = true;
static FALSE: bool = false;

impl Mask {
    /// `len` cells, cell `i` blocked when `f(i)`.
    pub fn from_fn(len: usize, f: impl FnMut(usize) -> bool) -> Self {
        Self {
            bits: BitVec::from_fn_general(len, f),
        }
    }
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.bits.len()
    }
    /// No cells.
    pub fn is_empty(&self) -> bool {
        self.bits.is_empty()
    }
    /// Whether cell `i` is blocked. Panics when `i >= len()`, as a slice index does.
    #[inline]
    pub fn get(&self, i: usize) -> bool {
        assert!(i < self.bits.len(), "cell {i} of a mask of {}", self.len());
        (self.bits.storage()[i / 64] >> (i % 64)) & 1 == 1
    }
    /// Every cell's bit, in index order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = bool> + '_ {
        self.bits.iter()
    }
    /// Number of blocked cells.
    pub fn count_blocked(&self) -> usize {
        self.bits.count_ones() as usize
    }
    /// The mask as one `bool` a cell.
    pub fn to_vec(&self) -> Vec<bool> {
        self.iter().collect()
    }
}

impl std::ops::Index<usize> for Mask {
    type Output = bool;
    #[inline]
    fn index(&self, i: usize) -> &bool {
        if self.get(i) {
            &TRUE
        } else {
            &FALSE
        }
    }
}

impl From<&[bool]> for Mask {
    fn from(b: &[bool]) -> Self {
        Self::from_fn(b.len(), |i| b[i])
    }
}

impl From<Vec<bool>> for Mask {
    fn from(b: Vec<bool>) -> Self {
        Self::from(b.as_slice())
    }
}

impl FromIterator<bool> for Mask {
    fn from_iter<I: IntoIterator<Item = bool>>(it: I) -> Self {
        Self {
            bits: it.into_iter().collect(),
        }
    }
}

impl PartialEq<[bool]> for Mask {
    fn eq(&self, other: &[bool]) -> bool {
        self.len() == other.len() && self.iter().zip(other).all(|(a, &b)| a == b)
    }
}

impl std::fmt::Debug for Mask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Mask {{ cells: {}, blocked: {} }}",
            self.len(),
            self.count_blocked()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_round_trip_at_word_edges() {
        for len in [0usize, 1, 63, 64, 65, 127, 128, 129, 1000] {
            let bools: Vec<bool> = (0..len).map(|i| (i * 7 + i / 3) % 5 < 2).collect();
            let m = Mask::from(bools.as_slice());
            assert_eq!(m.len(), len);
            assert_eq!(m.to_vec(), bools);
            assert!(m == *bools.as_slice());
            for (i, &b) in bools.iter().enumerate() {
                assert_eq!(m.get(i), b, "len {len} cell {i}");
                assert_eq!(m[i], b);
            }
            assert_eq!(m.count_blocked(), bools.iter().filter(|&&b| b).count());
            assert_eq!(bools.iter().copied().collect::<Mask>(), m);
        }
    }

    #[test]
    #[should_panic(expected = "cell 64 of a mask of 64")]
    fn out_of_range_panics_like_a_slice() {
        Mask::from_fn(64, |_| false).get(64);
    }
}
