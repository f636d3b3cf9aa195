//! The estimator contract shared by the coding and classifier stages.
//!
//! Every learned stage of drape sees its data as an `n × d` [`MatrixView`] — row `i` is
//! sample `i` — and is one or more of
//!
//! * [`Supervised`]: `fit(X, y)` learns from the rows and one target per row (class ids for
//!   the SVMs, category + grasp label + label geometry for the two-layer classifier);
//! * [`Unsupervised`]: `fit(X)` learns from the rows alone (the dictionary learner);
//! * [`Decide`]: `decision(X)` gives `n × m` real scores, row-major (`m` = machines or pairs);
//! * [`Predict`]: `predict(X)` gives the stage's answer for the rows;
//! * [`Transform`]: `transform(X)` maps the rows to a new representation (sparse codes).
//!
//! The traits live here, below both `sparse_code` and `classifier`, so that a caller (the
//! Python bindings, the pipeline) can drive any estimator through one generic path without
//! either crate depending on the other. Each method has the inherent method of the same
//! name behind it; the traits add no behaviour.

use crate::MatrixView;

/// The error type every method of an estimator returns.
pub trait Estimator {
    type Error;
}

/// Learns from rows `x` and their targets.
pub trait Supervised: Estimator {
    /// What `fit` learns to predict, borrowed for the call (`&[u32]` class ids, …).
    type Target<'t>;
    fn fit(&mut self, x: MatrixView<'_>, y: Self::Target<'_>) -> Result<(), Self::Error>;
}

/// Learns from rows `x` alone.
pub trait Unsupervised: Estimator {
    fn fit(&mut self, x: MatrixView<'_>) -> Result<(), Self::Error>;
}

/// Real-valued scores of rows `x`: `n × m` values, row-major.
pub trait Decide: Estimator {
    fn decision(&self, x: MatrixView<'_>) -> Result<Vec<f64>, Self::Error>;
}

/// The estimator's answer for rows `x`.
pub trait Predict: Estimator {
    type Output;
    fn predict(&self, x: MatrixView<'_>) -> Result<Self::Output, Self::Error>;
}

/// Rows `x` in the representation the estimator learned.
pub trait Transform: Estimator {
    type Output;
    fn transform(&self, x: MatrixView<'_>) -> Result<Self::Output, Self::Error>;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nearest-centroid on one feature: the smallest estimator that is all of the traits.
    #[derive(Default)]
    struct Centroids(Vec<f32>);

    impl Estimator for Centroids {
        type Error = &'static str;
    }
    impl Supervised for Centroids {
        type Target<'t> = &'t [u32];
        fn fit(&mut self, x: MatrixView<'_>, y: &[u32]) -> Result<(), Self::Error> {
            let k = y.iter().max().map_or(0, |&c| c as usize + 1);
            let mut sum = vec![(0.0f32, 0u32); k];
            for (row, &c) in x.iter_rows().zip(y) {
                sum[c as usize].0 += row[0];
                sum[c as usize].1 += 1;
            }
            self.0 = sum.iter().map(|&(s, n)| s / n.max(1) as f32).collect();
            Ok(())
        }
    }
    impl Decide for Centroids {
        fn decision(&self, x: MatrixView<'_>) -> Result<Vec<f64>, Self::Error> {
            Ok(x.iter_rows()
                .flat_map(|r| self.0.iter().map(move |&c| -((r[0] - c).abs() as f64)))
                .collect())
        }
    }
    impl Predict for Centroids {
        type Output = Vec<u32>;
        fn predict(&self, x: MatrixView<'_>) -> Result<Vec<u32>, Self::Error> {
            let k = self.0.len();
            let d = self.decision(x)?;
            Ok(d.chunks_exact(k)
                .map(|s| (0..k).max_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap_or(0) as u32)
                .collect())
        }
    }

    fn fit_predict<E>(e: &mut E, x: MatrixView<'_>, y: &[u32]) -> Result<Vec<u32>, E::Error>
    where
        E: for<'t> Supervised<Target<'t> = &'t [u32]> + Predict<Output = Vec<u32>>,
    {
        e.fit(x, y)?;
        e.predict(x)
    }

    #[test]
    fn a_generic_caller_drives_an_estimator() {
        let x = [0.0f32, 0.2, 1.0, 1.2];
        let m = MatrixView::new(&x, 1).unwrap();
        let mut c = Centroids::default();
        assert_eq!(fit_predict(&mut c, m, &[0, 0, 1, 1]), Ok(vec![0, 0, 1, 1]));
        assert_eq!(c.0, vec![0.1, 1.1]);
        let d = c.decision(m.slice_rows(0, 1)).unwrap();
        assert!((d[0] + 0.1).abs() < 1e-6 && (d[1] + 1.1).abs() < 1e-6);
    }
}
