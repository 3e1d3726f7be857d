//! Sub-seeds: every random choice of a run comes from the one printed seed through
//! [`derive_seed`], so that each part (a split, a fold, a fit, the spread's forests, the unseen
//! runs) draws its own stream and any one of them can be repeated alone. A leaf module: `learn`
//! and `eval` both derive seeds, and neither depends on the other for it.

/// SplitMix64 of `seed` mixed with a tag and an index: independent, reproducible sub-seeds.
pub fn derive_seed(seed: u64, tag: &str, index: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in tag.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let mut z = seed ^ h.rotate_left(17) ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_seeds_differ_by_tag_and_index_and_repeat() {
        let s = 20221024;
        assert_eq!(derive_seed(s, "spread", 0), derive_seed(s, "spread", 0));
        assert_ne!(derive_seed(s, "spread", 0), derive_seed(s, "unseen", 0));
        assert_ne!(derive_seed(s, "table2-split", 1), derive_seed(s, "table2-split", 2));
        assert_ne!(derive_seed(s, "spread", 0), derive_seed(s + 1, "spread", 0));
    }
}
