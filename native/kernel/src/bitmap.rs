//! The S_eta bitmap: bit j of the pilot image's raster order is bit `j % 8` (least significant
//! first) of byte `j / 8`, the layout of `numpy.packbits(..., bitorder="little")`.

use crate::{need, Result};

/// Bytes needed for a bitmap of `bits` bits.
#[inline]
pub const fn bitmap_bytes(bits: usize) -> usize {
    bits.div_ceil(8)
}

/// Whether bit `j` is set.
#[inline]
pub fn get(bitmap: &[u8], j: usize) -> bool {
    // `get`, not an index: callers check the length first, and a checked read has no panic path.
    bitmap.get(j >> 3).is_some_and(|byte| byte & (1 << (j & 7)) != 0)
}

/// Sets bit `j`.
#[inline]
pub fn set(bitmap: &mut [u8], j: usize) {
    if let Some(byte) = bitmap.get_mut(j >> 3) {
        *byte |= 1 << (j & 7);
    }
}

/// Clears the first `bits` bits (whole bytes), after checking the length.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn clear(bitmap: &mut [u8], bits: usize) -> Result<()> {
    let bytes = bitmap_bytes(bits);
    need(bitmap, bytes)?;
    bitmap[..bytes].fill(0);
    Ok(())
}

/// Number of set bits among the first `bits`.
#[cfg_attr(feature = "inline-stages", inline(always))]
pub fn count_ones(bitmap: &[u8], bits: usize) -> usize {
    let full = bits / 8;
    // Eight bytes a word: without a popcount instruction (the x86-64 baseline has none) a
    // word's count costs about what a byte's does.
    let bytes = bitmap.get(..full).unwrap_or(bitmap);
    let words = bytes.chunks_exact(8);
    let tail = words.remainder();
    let mut total: usize = words.map(|w| <[u8; 8]>::try_from(w).map_or(0, |w| u64::from_le_bytes(w).count_ones() as usize)).sum();
    total += tail.iter().map(|b| b.count_ones() as usize).sum::<usize>();
    if let (true, Some(&last)) = (bits % 8 != 0, bitmap.get(full)) {
        total += (last & ((1u8 << (bits % 8)) - 1)).count_ones() as usize;
    }
    total
}

/// Calls `visit(j)` for every set bit j < `bits`, in increasing order.
#[cfg_attr(feature = "inline-stages", inline(always))]
#[cfg_attr(not(feature = "inline-stages"), inline)]
pub fn for_each_one(bitmap: &[u8], bits: usize, mut visit: impl FnMut(usize)) {
    for (byte_index, &byte) in bitmap.iter().take(bitmap_bytes(bits)).enumerate() {
        let mut rest = byte;
        while rest != 0 {
            let j = byte_index * 8 + rest.trailing_zeros() as usize;
            if j >= bits {
                return;
            }
            visit(j);
            rest &= rest - 1;
        }
    }
}
