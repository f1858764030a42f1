//! Sorting and selection of integer keys without a path to a panic (docs/kernel.md §9): core's
//! `sort_unstable` and `select_nth_unstable` keep calls to `panic_on_ord_violation`, to their
//! index assertions and to `swap`'s bounds checks in the linked embedded harness, which the
//! optimiser cannot prove dead. Every read and write here is a `get`/`get_mut`, whose miss
//! (unreachable by the loop bounds) leaves the slice as it is.

/// Sorts descending in place: an insertion sort up to [`INSERTION_MAX`] keys, a heapsort above,
/// with no path to a panic. Equal keys are indistinguishable, so any correct sort gives the same
/// slice. On a whole large frame the heapsort is slower than core's sort (1.85x the exact
/// solver's `refine_knn` at 1024 x 2048, docs/kernel.md §9), so the exact solver sorts only
/// what its quickselect leaves (at most [`INSERTION_MAX`] keys, but for a pathological run of
/// pivots).
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn sort_descending(keys: &mut [u64]) {
    let n = keys.len();
    if n <= INSERTION_MAX {
        insertion_sort_descending(keys);
        return;
    }
    for root in (0..n / 2).rev() {
        sift_down_min(keys, root);
    }
    // A min-heap: its least element goes to the end, so the slice ends descending.
    for end in (1..n).rev() {
        let Some((last, heap)) = keys.get_mut(..=end).and_then(|keys| keys.split_last_mut()) else {
            return;
        };
        if let Some(least) = heap.first_mut() {
            core::mem::swap(least, last);
        }
        sift_down_min(heap, 0);
    }
}

/// Up to this length an insertion sort, which beats the heap on short slices (the exact
/// solver's quickselect ends with one).
pub(crate) const INSERTION_MAX: usize = 24;

#[cfg_attr(feature = "inline-stages", inline(always))]
fn insertion_sort_descending(keys: &mut [u64]) {
    for i in 1..keys.len() {
        let Some(&value) = keys.get(i) else {
            return;
        };
        let mut hole = i;
        while let Some(&before) = hole.checked_sub(1).and_then(|j| keys.get(j)) {
            if before >= value {
                break;
            }
            if let Some(slot) = keys.get_mut(hole) {
                *slot = before;
            }
            hole -= 1;
        }
        if let Some(slot) = keys.get_mut(hole) {
            *slot = value;
        }
    }
}

/// Restores the min-heap below `root` (children of i at 2i + 1 and 2i + 2).
#[cfg_attr(feature = "inline-stages", inline(always))]
#[cfg_attr(not(feature = "inline-stages"), inline)]
fn sift_down_min(heap: &mut [u64], mut root: usize) {
    loop {
        let left = 2 * root + 1;
        let (Some(&value), Some(&left_value)) = (heap.get(root), heap.get(left)) else {
            return;
        };
        let (child, child_value) = match heap.get(left + 1) {
            Some(&right_value) if right_value < left_value => (left + 1, right_value),
            _ => (left, left_value),
        };
        if value <= child_value {
            return;
        }
        // Both were read above: `get_mut` writes them back without a panic path (`swap` has one).
        if let Some(slot) = heap.get_mut(root) {
            *slot = child_value;
        }
        if let Some(slot) = heap.get_mut(child) {
            *slot = value;
        }
        root = child;
    }
}

/// The value of rank `nth` (0-based) of `keys` in descending order, reordering `keys`; `None`
/// when `nth >= keys.len()`. An introselect: three-way partitions around a median of three,
/// with the heapsort once the depth budget (twice the bit length) is spent, so O(n log n) at
/// worst. Equal keys are indistinguishable, so the value is that of any correct selection.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn nth_largest(keys: &mut [u64], nth: usize) -> Option<u64> {
    let (mut window, mut nth) = (keys, nth);
    let mut budget = 2 * (usize::BITS - window.len().leading_zeros());
    loop {
        if nth >= window.len() {
            return None;
        }
        if window.len() <= 16 || budget == 0 {
            sort_descending(window);
            return window.get(nth).copied();
        }
        budget -= 1;
        let pivot = median_of_three(window)?;
        let (greater, equal) = partition_descending(window, pivot);
        if nth < greater {
            window = window.get_mut(..greater)?;
        } else if nth < greater + equal {
            return Some(pivot);
        } else {
            nth -= greater + equal;
            window = window.get_mut(greater + equal..)?;
        }
    }
}

/// The median of the first, middle and last keys: a pivot for a selection (`None` when empty).
#[cfg_attr(feature = "inline-stages", inline(always))]
pub(crate) fn median_of_three(keys: &[u64]) -> Option<u64> {
    let (Some(&a), Some(&b), Some(&c)) = (keys.first(), keys.get(keys.len() / 2), keys.last()) else {
        return None;
    };
    Some(a.max(b).min(a.min(b).max(c)))
}

/// Reorders `values` into those above `pivot`, those equal to it, and those below (a Dutch
/// national flag pass); returns the lengths of the first two parts.
#[cfg_attr(feature = "inline-stages", inline(always))]
fn partition_descending(values: &mut [u64], pivot: u64) -> (usize, usize) {
    // [0, greater) > pivot, [greater, i) == pivot, [i, upper) not yet seen, [upper, len) < pivot.
    let (mut greater, mut i, mut upper) = (0usize, 0usize, values.len());
    while i < upper {
        let Some(&value) = values.get(i) else {
            break;
        };
        if value > pivot {
            // values[greater] is the pivot's value when greater < i, and `value` itself when not.
            if let Some(slot) = values.get_mut(i) {
                *slot = pivot;
            }
            if let Some(slot) = values.get_mut(greater) {
                *slot = value;
            }
            greater += 1;
            i += 1;
        } else if value < pivot {
            upper -= 1;
            let Some(&other) = values.get(upper) else {
                break;
            };
            if let Some(slot) = values.get_mut(upper) {
                *slot = value;
            }
            if let Some(slot) = values.get_mut(i) {
                *slot = other;
            }
        } else {
            i += 1;
        }
    }
    (greater, i - greater)
}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::vec::Vec;

    /// A SplitMix64 stream folded into a few distinct values, so that ties are common.
    fn keys(n: usize, seed: u64, distinct: u64) -> Vec<u64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                (z ^ (z >> 31)) % distinct
            })
            .collect()
    }

    #[test]
    fn sort_and_selection_agree_with_core() {
        for n in [0usize, 1, 2, 3, 16, 17, 100, 1000, 4097] {
            for distinct in [1u64, 2, 7, u64::MAX] {
                let original = keys(n, (n as u64 * 31).wrapping_add(distinct), distinct);
                let mut expected = original.clone();
                expected.sort_unstable_by(|x, y| y.cmp(x));
                let mut sorted = original.clone();
                sort_descending(&mut sorted);
                assert_eq!(sorted, expected, "sort n={n} distinct={distinct}");
                for nth in [0, n / 3, n / 2, n.saturating_sub(1), n] {
                    let mut work = original.clone();
                    assert_eq!(nth_largest(&mut work, nth), expected.get(nth).copied(), "n={n} distinct={distinct} nth={nth}");
                    work.sort_unstable();
                    let mut same = original.clone();
                    same.sort_unstable();
                    assert_eq!(work, same, "the selection permutes n={n}");
                }
            }
        }
    }

    #[test]
    fn selection_of_sorted_and_reversed_runs() {
        // Sorted input is the median-of-three's easy case and its reverse; both stay exact.
        let ascending: Vec<u64> = (0..5000).collect();
        let descending: Vec<u64> = (0..5000).rev().collect();
        for input in [ascending, descending] {
            for nth in [0usize, 1, 2499, 4999] {
                let mut work = input.clone();
                assert_eq!(nth_largest(&mut work, nth), Some(4999 - nth as u64));
            }
        }
    }
}
