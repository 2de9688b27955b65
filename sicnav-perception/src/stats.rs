//! Small statistics helpers: normal and chi-square quantiles, RMSE accumulators.

/// The error function, Abramowitz & Stegun 7.1.26 (absolute error < 1.5e-7).
pub fn erf(x: f64) -> f64 {
    let s = x.signum();
    let x = x.abs();
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    s * (1.0 - poly * (-x * x).exp())
}

/// The standard normal CDF `Phi(x)`.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2))
}

/// The standard normal quantile `Phi^-1(p)` by bisection on [`normal_cdf`]
/// (accurate to about 1e-6 for `p` in `[1e-6, 1 - 1e-6]`).
pub fn normal_quantile(p: f64) -> f64 {
    let p = p.clamp(1e-12, 1.0 - 1e-12);
    let (mut lo, mut hi) = (-9.0, 9.0);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if normal_cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The chi-square quantile with `k` degrees of freedom: exact for `k = 2`
/// (`-2 ln(1 - p)`), otherwise the Wilson-Hilferty approximation
/// `k (1 - 2/(9k) + z_p sqrt(2/(9k)))^3`: about 2 % high for `k = 3` at
/// `p = 0.999`, below 0.5 % for `k >= 6` in the usual tails and negligible for the
/// large `k` of NEES bands (`k = 6000`).
pub fn chi2_quantile(p: f64, k: f64) -> f64 {
    if (k - 2.0).abs() < 1e-12 {
        return -2.0 * (1.0 - p.clamp(0.0, 1.0 - 1e-16)).ln();
    }
    let z = normal_quantile(p);
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + z * c.sqrt()).powi(3)
}

/// Running root-mean-square of errors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rms {
    sum_sq: f64,
    n: usize,
}

impl Rms {
    /// Adds one error (a squared norm is added for a vector error).
    pub fn push(&mut self, e_sq: f64) {
        self.sum_sq += e_sq;
        self.n += 1;
    }
    /// Adds the squared Euclidean norm of `a - b`.
    pub fn push_diff(&mut self, a: [f64; 2], b: [f64; 2]) {
        self.push((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2));
    }
    /// The RMS (NaN when empty).
    pub fn value(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }
    /// Number of samples.
    pub fn count(&self) -> usize {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_quantiles() {
        assert!((normal_quantile(0.975) - 1.959_964).abs() < 1e-4);
        assert!((chi2_quantile(0.99, 2.0) - 9.210_34).abs() < 1e-4);
        // chi2(3, 0.999) = 16.266, chi2(6, 0.975) = 14.449.
        assert!((chi2_quantile(0.999, 3.0) - 16.266).abs() < 0.35);
        assert!((chi2_quantile(0.975, 6000.0) - 6215.6).abs() < 1.0);
        assert!((chi2_quantile(0.975, 6.0) - 14.449).abs() < 0.05);
        let mut r = Rms::default();
        r.push_diff([3.0, 0.0], [0.0, 4.0]);
        assert_eq!(r.value(), 5.0);
    }
}
