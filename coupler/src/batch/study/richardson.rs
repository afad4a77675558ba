//! Richardson extrapolation and Roache's grid convergence index (GCI) from the three finest
//! levels of a study with a constant refinement ratio r (Roache 1994, J. Fluids Eng. 116;
//! Celik et al. 2008, J. Fluids Eng. 130, 078001, with r constant):
//!
//! ```text
//! f1 finest, f2, f3 coarser;  e21 = f2 - f1,  e32 = f3 - f2
//! observed order   p = ln(e32 / e21) / ln r         (monotone convergence: e32 / e21 > 0)
//! extrapolated     f_ext = f1 + (f1 - f2) / (r^p - 1)
//! GCI of a level i with its coarser neighbour c:  Fs |(f_c - f_i) / f_i| / (r^p - 1), Fs = 1.25
//! ```

/// Roache's safety factor for studies of three or more levels.
pub const SAFETY_FACTOR: f64 = 1.25;

/// What the three finest levels say about one quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrapolation {
    /// Observed order of convergence p.
    pub order: f64,
    /// Richardson-extrapolated value (the estimate of the value at zero spacing).
    pub value: f64,
    /// r^p - 1, the denominator of the extrapolation and of the GCI.
    denominator: f64,
}

/// Why no extrapolation was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum NoExtrapolation {
    #[error("fewer than three levels with a value")]
    TooFewLevels,
    #[error("the two finest levels agree exactly (no change to extrapolate)")]
    NoChange,
    #[error("the differences change sign (oscillatory convergence: no observed order)")]
    Oscillatory,
    #[error("the differences do not shrink (observed order 0 or below)")]
    NotConverging,
}

impl Extrapolation {
    /// From the values of the levels, coarsest first (the last three are used), and the ratio
    /// of spacings of consecutive levels, r > 1.
    pub fn from_levels(values: &[f64], ratio: f64) -> Result<Self, NoExtrapolation> {
        let [f3, f2, f1] = match values {
            [.., a, b, c] => [*a, *b, *c],
            _ => return Err(NoExtrapolation::TooFewLevels),
        };
        let (e21, e32) = (f2 - f1, f3 - f2);
        if e21 == 0.0 {
            return Err(NoExtrapolation::NoChange);
        }
        let quotient = e32 / e21;
        if quotient.is_nan() || quotient <= 0.0 {
            return Err(NoExtrapolation::Oscillatory);
        }
        let order = quotient.ln() / ratio.ln();
        let denominator = ratio.powf(order) - 1.0;
        if !(order > 0.0 && denominator.is_finite()) {
            return Err(NoExtrapolation::NotConverging);
        }
        Ok(Self { order, value: f1 + (f1 - f2) / denominator, denominator })
    }

    /// The GCI of a level's value `fine` against its next coarser level's `coarse`, relative.
    pub fn gci(&self, fine: f64, coarse: f64) -> Option<f64> {
        (fine != 0.0).then(|| SAFETY_FACTOR * ((coarse - fine) / fine).abs() / self.denominator.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(h) = limit + c h^p on h = 1, 1/r, 1/r^2, 1/r^3: the three finest give back p and the
    /// limit to round-off (1e-12 relative for these O(1) numbers).
    #[test]
    fn a_manufactured_sequence_gives_back_its_order_and_limit() {
        for (order, ratio, c) in [(1.0f64, 2.0f64, 0.4f64), (2.0, 2.0, -3.0), (1.5, 1.5, 0.7)] {
            let limit = 6.93;
            let values: Vec<f64> = (0..4).map(|k| limit + c * ratio.powi(-k).powf(order)).collect();
            let e = Extrapolation::from_levels(&values, ratio).expect("monotone");
            assert!((e.order - order).abs() < 1e-9, "order {} vs {order}", e.order);
            assert!((e.value - limit).abs() < 1e-12 * limit, "limit {} vs {limit}", e.value);
            // the GCI of the finest level bounds its true error with the safety factor exactly
            let (f1, f2) = (values[3], values[2]);
            let true_error = ((f1 - limit) / f1).abs();
            let gci = e.gci(f1, f2).expect("non-zero");
            assert!((gci / true_error - SAFETY_FACTOR).abs() < 1e-6, "GCI {gci} vs true error {true_error}");
        }
    }

    #[test]
    fn the_issue_example_extrapolates_near_6_93_bar() {
        // issue 12: differences 0.42, 0.21, 0.11 bar between the levels, 6.815 bar finest
        let finest = 6.815;
        let values = [finest - 0.11 - 0.21 - 0.42, finest - 0.11 - 0.21, finest - 0.11, finest];
        let e = Extrapolation::from_levels(&values, 2.0).expect("monotone");
        // p = log2(0.21 / 0.11) = 0.933; f_ext = 6.815 + 0.11 / (2^p - 1) = 6.936
        assert!((e.order - (0.21f64 / 0.11).log2()).abs() < 1e-12);
        assert!((e.value - (finest + 0.11 / (0.21 / 0.11 - 1.0))).abs() < 1e-12, "{}", e.value);
        assert!((e.value - 6.93).abs() < 0.01, "{}", e.value);
    }

    #[test]
    fn oscillating_equal_or_too_few_levels_give_no_extrapolation() {
        assert_eq!(Extrapolation::from_levels(&[1.0, 2.0, 1.5], 2.0), Err(NoExtrapolation::Oscillatory));
        assert_eq!(Extrapolation::from_levels(&[1.0, 2.0, 2.0], 2.0), Err(NoExtrapolation::NoChange));
        assert_eq!(Extrapolation::from_levels(&[1.0, 2.0, 3.0], 2.0), Err(NoExtrapolation::NotConverging));
        assert_eq!(Extrapolation::from_levels(&[1.0, 1.5, 2.5], 2.0), Err(NoExtrapolation::NotConverging));
        assert_eq!(Extrapolation::from_levels(&[1.0, 2.0], 2.0), Err(NoExtrapolation::TooFewLevels));
    }
}
