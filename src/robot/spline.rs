//! Natural cubic spline through samples at arbitrary increasing times, used to
//! resample recorded joint angles (Sunrise logs are not on a fixed clock) onto
//! the base-motion grid with continuous velocity and acceleration.

/// A natural cubic spline (zero second derivative at both ends).
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl CubicSpline {
    /// `t` strictly increasing, same length as `y`, at least two points.
    pub fn natural(t: &[f64], y: &[f64]) -> Self {
        let n = t.len();
        debug_assert!(n >= 2 && y.len() == n);
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the interior second derivatives (Thomas algorithm).
            let mut c_prime = vec![0.0; n];
            let mut d_prime = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                let a = h0 / 6.0;
                let b = (h0 + h1) / 3.0;
                let c = h1 / 6.0;
                let d = (y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0;
                let denom = b - a * c_prime[i - 1];
                c_prime[i] = c / denom;
                d_prime[i] = (d - a * d_prime[i - 1]) / denom;
            }
            for i in (1..n - 1).rev() {
                m[i] = d_prime[i] - c_prime[i] * m[i + 1];
            }
        }
        Self { t: t.to_vec(), y: y.to_vec(), m }
    }

    /// Value at `x` (clamped to the knot range: the value is held outside it).
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.t.len();
        if x <= self.t[0] {
            return self.y[0];
        }
        if x >= self.t[n - 1] {
            return self.y[n - 1];
        }
        let i = match self.t.binary_search_by(|v| v.total_cmp(&x)) {
            Ok(i) => return self.y[i],
            Err(i) => i - 1,
        };
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - x) / h;
        let b = (x - self.t[i]) / h;
        a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[i + 1]) * h * h / 6.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_line_exactly_and_a_sine_closely() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let line: Vec<f64> = t.iter().map(|x| 2.0 * x - 1.0).collect();
        let s = CubicSpline::natural(&t, &line);
        assert!((s.eval(0.437) - (2.0 * 0.437 - 1.0)).abs() < 1e-14);
        let sine: Vec<f64> = t.iter().map(|x| (std::f64::consts::PI * x).sin()).collect();
        let s = CubicSpline::natural(&t, &sine);
        // sin(π t) has zero curvature at t = 0 and 1, so the natural ends fit;
        // the interpolation error is O(h⁴) ≈ 1e-4.
        assert!((s.eval(0.55) - (std::f64::consts::PI * 0.55).sin()).abs() < 2e-4);
        assert_eq!(s.eval(-1.0), 0.0);
    }
}
