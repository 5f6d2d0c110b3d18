//! ACTOR's protocol on recognizer features: FID between two sets, diversity (mean distance of
//! random pairs), multimodality (mean distance of random pairs that share a label value), and
//! a mean with its 95% interval over repetitions.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};

use crate::rng::Rng;

/// Mean and covariance (unbiased) of feature rows, in f64. Summed row by row in this order
/// (each term already divided), as the shipped table was computed, so it reproduces to the bit.
fn mean_cov(x: &[Vec<f32>]) -> (DVector<f64>, DMatrix<f64>) {
    let n = x.len().max(1);
    let d = x.first().map_or(0, Vec::len);
    let mut mu = DVector::<f64>::zeros(d);
    for r in x {
        for (m, v) in mu.iter_mut().zip(r) {
            *m += *v as f64 / n as f64;
        }
    }
    let mut cov = DMatrix::<f64>::zeros(d, d);
    let k = (n.max(2) - 1) as f64;
    for r in x {
        for i in 0..d {
            let di = r[i] as f64 - mu[i];
            for j in 0..d {
                cov[(i, j)] += di * (r[j] as f64 - mu[j]) / k;
            }
        }
    }
    (mu, cov)
}

/// The square root of a symmetric positive semi-definite matrix (negative eigenvalues from
/// rounding count as 0).
fn sqrt_psd(m: DMatrix<f64>) -> DMatrix<f64> {
    let e = SymmetricEigen::new(m);
    let root = e.eigenvalues.map(|w| w.max(0.0).sqrt());
    &e.eigenvectors * DMatrix::from_diagonal(&root) * e.eigenvectors.transpose()
}

/// Fréchet distance between Gaussians fitted to two feature sets:
/// |mu1 - mu2|^2 + tr(S1 + S2 - 2 (S1^1/2 S2 S1^1/2)^1/2).
pub fn fid(a: &[Vec<f32>], b: &[Vec<f32>]) -> f32 {
    let (m1, s1) = mean_cov(a);
    let (m2, s2) = mean_cov(b);
    let diff: f64 = m1.iter().zip(m2.iter()).map(|(x, y)| (x - y).powi(2)).sum();
    let root = sqrt_psd(s1.clone());
    let inner = &root * &s2 * &root;
    // Symmetric in exact arithmetic; rounding is folded out before the eigen-solver.
    let sym = (&inner + inner.transpose()) * 0.5;
    let tr_sqrt: f64 = SymmetricEigen::new(sym).eigenvalues.iter().map(|w| w.max(0.0).sqrt()).sum();
    let tr: f64 = (0..m1.len()).map(|i| s1[(i, i)] + s2[(i, i)]).sum();
    (diff + tr - 2.0 * tr_sqrt).max(0.0) as f32
}

fn dist(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f32>().sqrt()
}

/// Mean distance between `pairs` random pairs of features (ACTOR's diversity).
pub fn diversity(x: &[Vec<f32>], pairs: usize, r: &mut Rng) -> f32 {
    if x.len() < 2 {
        return 0.0;
    }
    let mut s = 0.0;
    for _ in 0..pairs {
        let i = r.below(x.len());
        let mut j = r.below(x.len() - 1);
        if j >= i {
            j += 1;
        }
        s += dist(&x[i], &x[j]);
    }
    s / pairs as f32
}

/// Mean distance between random pairs that share a value, `pairs` pairs per value, averaged
/// over the values that have at least two motions (`values[i]`: motion i's value of each group).
pub fn multimodality(x: &[Vec<f32>], values: &[Vec<usize>], pairs: usize, r: &mut Rng) -> f32 {
    let groups = values.first().map_or(0, Vec::len);
    let (mut total, mut count) = (0.0, 0usize);
    for g in 0..groups {
        let mut by: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
        for (i, v) in values.iter().enumerate() {
            by.entry(v[g]).or_default().push(i);
        }
        for members in by.values().filter(|m| m.len() >= 2) {
            let sub: Vec<Vec<f32>> = members.iter().map(|&i| x[i].clone()).collect();
            total += diversity(&sub, pairs, r);
            count += 1;
        }
    }
    if count == 0 { 0.0 } else { total / count as f32 }
}

/// A mean over repetitions and its 95% interval (half width).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub mean: f32,
    pub ci95: f32,
}

pub fn interval(xs: &[f32]) -> Interval {
    let n = xs.len().max(1) as f32;
    let mean = xs.iter().sum::<f32>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / (n - 1.0).max(1.0);
    Interval { mean, ci95: 1.96 * var.sqrt() / n.sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_square_root_squares_back() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0]);
        let r = sqrt_psd(m.clone());
        assert!((&r * &r - m).abs().max() < 1e-9);
    }

    #[test]
    fn fid_is_zero_for_one_set_and_grows_with_a_shift() {
        let mut r = Rng::new(3);
        let a: Vec<Vec<f32>> = (0..300).map(|_| (0..4).map(|_| r.range(-1.0, 1.0)).collect()).collect();
        assert!(fid(&a, &a) < 1e-3);
        let b: Vec<Vec<f32>> = a.iter().map(|x| x.iter().map(|v| v + 1.0).collect()).collect();
        // A shift of 1 in 4 dimensions: |mu1 - mu2|^2 = 4, same covariance.
        assert!((fid(&a, &b) - 4.0).abs() < 1e-2, "{}", fid(&a, &b));
        let c: Vec<Vec<f32>> = a.iter().map(|x| x.iter().map(|v| v * 2.0).collect()).collect();
        assert!(fid(&a, &c) > 0.1);
    }

    #[test]
    fn diversity_and_multimodality_see_spread() {
        let mut r = Rng::new(1);
        let x: Vec<Vec<f32>> = (0..50).map(|i| vec![(i % 2) as f32 * 10.0, r.unit()]).collect();
        let v: Vec<Vec<usize>> = (0..50).map(|i| vec![i % 2]).collect();
        let d = diversity(&x, 200, &mut r);
        let m = multimodality(&x, &v, 20, &mut r);
        assert!(d > 3.0 && m < 1.0, "{d} {m}");
        let i = interval(&[1.0, 2.0, 3.0]);
        assert!((i.mean - 2.0).abs() < 1e-6 && i.ci95 > 0.0);
    }
}
