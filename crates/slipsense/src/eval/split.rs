//! Random splits and folds (METHOD.md §6), every one from a seed.
//!
//! - [`train_test_split`]: a random permutation of the rows (Fisher-Yates, ChaCha8 seeded by the
//!   seed); the first `round(frac * n)` rows of it train, the rest test. Both index lists are
//!   returned sorted, so a fit sees its rows in data order.
//! - [`kfold`]: a random permutation cut into `k` folds of sizes differing by at most one
//!   (the first `n mod k` folds get one extra row); fold `i` is the test set of round `i`.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::EvalError;

/// Split `0..n` into (train, test) with `frac` of the rows training, from `seed`.
pub fn train_test_split(n: usize, frac: f64, seed: u64) -> Result<(Vec<usize>, Vec<usize>), EvalError> {
    if !(frac > 0.0 && frac < 1.0) {
        return Err(EvalError::InvalidFraction { frac });
    }
    let n_train = (frac * n as f64).round() as usize;
    if n_train < 2 || n - n_train < 2 {
        return Err(EvalError::TooFewRows { what: "train/test split", n, need: 4 });
    }
    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut train = perm[..n_train].to_vec();
    let mut test = perm[n_train..].to_vec();
    train.sort_unstable();
    test.sort_unstable();
    Ok((train, test))
}

/// Assign `0..n` to `k` folds at random from `seed`; each fold's indices sorted.
pub fn kfold(n: usize, k: usize, seed: u64) -> Result<Vec<Vec<usize>>, EvalError> {
    if k < 2 {
        return Err(EvalError::InvalidFolds { k });
    }
    if n < 2 * k {
        return Err(EvalError::TooFewRows { what: "k-fold cross-validation", n, need: 2 * k });
    }
    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let (base, extra) = (n / k, n % k);
    let mut folds = Vec::with_capacity(k);
    let mut at = 0;
    for i in 0..k {
        let size = base + usize::from(i < extra);
        let mut f = perm[at..at + size].to_vec();
        f.sort_unstable();
        folds.push(f);
        at += size;
    }
    Ok(folds)
}

/// The complement of `test` in `0..n` (the training rows of a fold), sorted.
pub fn complement(n: usize, test: &[usize]) -> Vec<usize> {
    let mut in_test = vec![false; n];
    for &i in test {
        if i < n {
            in_test[i] = true;
        }
    }
    (0..n).filter(|&i| !in_test[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_is_a_partition_of_the_right_size_and_repeatable() {
        let (tr, te) = train_test_split(1082, 0.7, 7).unwrap();
        assert_eq!(tr.len(), 757);
        assert_eq!(te.len(), 325);
        let mut all: Vec<usize> = tr.iter().chain(&te).copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..1082).collect::<Vec<_>>());
        assert_eq!(train_test_split(1082, 0.7, 7).unwrap().0, tr);
        assert_ne!(train_test_split(1082, 0.7, 8).unwrap().0, tr);
    }

    #[test]
    fn folds_partition_with_sizes_within_one() {
        let folds = kfold(2218, 10, 3).unwrap();
        assert_eq!(folds.len(), 10);
        let sizes: Vec<usize> = folds.iter().map(Vec::len).collect();
        assert_eq!(sizes.iter().sum::<usize>(), 2218);
        assert!(sizes.iter().all(|&s| s == 221 || s == 222));
        let mut all: Vec<usize> = folds.concat();
        all.sort_unstable();
        assert_eq!(all, (0..2218).collect::<Vec<_>>());
        assert_eq!(complement(2218, &folds[0]).len(), 2218 - folds[0].len());
    }

    #[test]
    fn bad_split_arguments_are_errors() {
        assert!(train_test_split(100, 1.0, 0).is_err());
        assert!(train_test_split(100, 0.0, 0).is_err());
        assert!(train_test_split(100, 0.98, 0).is_ok());
        assert!(train_test_split(100, 0.99, 0).is_err(), "one test row is too few");
        assert!(train_test_split(3, 0.7, 0).is_err());
        assert!(kfold(100, 1, 0).is_err());
        assert!(kfold(19, 10, 0).is_err());
        assert!(kfold(20, 10, 0).is_ok());
    }
}
