//! Running moments of a series (count, mean, variance) that take constant memory, and the
//! moments of a later part of it from a snapshot taken where that part begins.

/// The count, and the sums of the values and of their squares, each value taken from the
/// first one added (a shift that keeps the sums small, so the variance loses no digits to
/// cancellation when the mean is large against the spread).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moments {
    count: u64,
    reference: f64,
    sum: f64,
    sum_of_squares: f64,
}

impl Moments {
    pub fn add(&mut self, value: f64) {
        if self.count == 0 {
            self.reference = value;
        }
        let shifted = value - self.reference;
        self.count += 1;
        self.sum += shifted;
        self.sum_of_squares += shifted * shifted;
    }

    /// The moments of the values added after `before` was taken (a copy of these moments
    /// at an earlier point).
    pub fn since(&self, before: &Moments) -> Moments {
        Moments {
            count: self.count - before.count,
            reference: self.reference,
            sum: self.sum - before.sum,
            sum_of_squares: self.sum_of_squares - before.sum_of_squares,
        }
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.reference + self.sum / self.count as f64)
    }

    /// The sample variance (n - 1 in the denominator); `None` for fewer than two values.
    pub fn variance(&self) -> Option<f64> {
        (self.count > 1).then(|| {
            let n = self.count as f64;
            ((self.sum_of_squares - self.sum * self.sum / n) / (n - 1.0)).max(0.0)
        })
    }

    /// Standard deviation over the mean's magnitude; `None` for fewer than two values or a
    /// mean of zero.
    pub fn coefficient_of_variation(&self) -> Option<f64> {
        let (mean, variance) = (self.mean()?, self.variance()?);
        (mean.abs() > 1e-9).then(|| variance.sqrt() / mean.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_pass(values: &[f64]) -> (f64, f64) {
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64;
        (mean, variance)
    }

    #[test]
    fn running_moments_equal_the_two_pass_figures_and_so_do_those_of_a_later_part() {
        let values: Vec<f64> = (0..20_000).map(|i| 0.1 + 0.004 * (i as f64 * 0.37).sin() + 1e-4 * (i % 7) as f64).collect();
        let mut moments = Moments::default();
        let mut at_5000 = Moments::default();
        for (i, &value) in values.iter().enumerate() {
            if i == 5000 {
                at_5000 = moments;
            }
            moments.add(value);
        }
        for (running, batch) in [(moments, &values[..]), (moments.since(&at_5000), &values[5000..])] {
            let (mean, variance) = two_pass(batch);
            assert_eq!(running.count(), batch.len() as u64);
            assert!((running.mean().unwrap() - mean).abs() < 1e-15, "{} {mean}", running.mean().unwrap());
            assert!((running.variance().unwrap() / variance - 1.0).abs() < 1e-9, "{} {variance}", running.variance().unwrap());
        }
        assert_eq!(Moments::default().coefficient_of_variation(), None);
    }
}
