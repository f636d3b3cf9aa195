//! The classifier stage's estimators under the shared contract of [`matrix::estimator`]:
//! the SVMs are `Supervised` on class ids, `Decide` (one-vs-rest machines or one-vs-one
//! pairs) and `Predict` (class ids); the two-layer classifier is `Supervised` on
//! [`GraspTargets`] and `Predict`s one grasp's [`Decision`] from its images.

use matrix::MatrixView;
use matrix::estimator::{Decide, Estimator, Predict, Supervised};

use crate::error::{Error, Result};
use crate::linear::LinearSvm;
use crate::rbf::RbfSvm;
use crate::two_layer::{Decision, TwoLayerClassifier};

impl Estimator for LinearSvm {
    type Error = Error;
}

impl Supervised for LinearSvm {
    type Target<'t> = &'t [u32];
    fn fit(&mut self, x: MatrixView<'_>, y: &[u32]) -> Result<()> {
        LinearSvm::fit(self, x, y)
    }
}

impl Decide for LinearSvm {
    fn decision(&self, x: MatrixView<'_>) -> Result<Vec<f64>> {
        self.decision_function(x)
    }
}

impl Predict for LinearSvm {
    type Output = Vec<u32>;
    fn predict(&self, x: MatrixView<'_>) -> Result<Vec<u32>> {
        LinearSvm::predict(self, x)
    }
}

impl Estimator for RbfSvm {
    type Error = Error;
}

impl Supervised for RbfSvm {
    type Target<'t> = &'t [u32];
    fn fit(&mut self, x: MatrixView<'_>, y: &[u32]) -> Result<()> {
        RbfSvm::fit(self, x, y)
    }
}

impl Decide for RbfSvm {
    fn decision(&self, x: MatrixView<'_>) -> Result<Vec<f64>> {
        self.decision_function(x)
    }
}

impl Predict for RbfSvm {
    type Output = Vec<u32>;
    fn predict(&self, x: MatrixView<'_>) -> Result<Vec<u32>> {
        RbfSvm::predict(self, x)
    }
}

/// What the two-layer classifier learns from, per image: its garment `category` (0-based),
/// its grasp point `label` (1-based, 0 = layer 1 only), and per category the 3-D
/// coordinates of its labels (`geometry[c][l − 1]`).
#[derive(Clone, Copy, Debug)]
pub struct GraspTargets<'t> {
    pub category: &'t [u32],
    pub label: &'t [u32],
    pub geometry: &'t [Vec<[f64; 3]>],
}

impl Estimator for TwoLayerClassifier {
    type Error = Error;
}

impl Supervised for TwoLayerClassifier {
    type Target<'t> = GraspTargets<'t>;
    fn fit(&mut self, x: MatrixView<'_>, y: GraspTargets<'_>) -> Result<()> {
        TwoLayerClassifier::fit(self, x, y.category, y.label, y.geometry.to_vec())
    }
}

impl Predict for TwoLayerClassifier {
    /// The rows are the images of one grasp.
    type Output = Decision;
    fn predict(&self, x: MatrixView<'_>) -> Result<Decision> {
        self.predict_group(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear_config::LinearSvmConfig;
    use crate::rbf::RbfSvmConfig;

    /// Three classes at the corners of a triangle, four points each.
    fn blobs() -> (Vec<f32>, Vec<u32>) {
        let centres = [[0.0f32, 0.0], [3.0, 0.0], [0.0, 3.0]];
        let offsets = [[0.1f32, 0.2], [-0.2, 0.1], [0.15, -0.1], [-0.1, -0.2]];
        let mut x = Vec::new();
        let mut y = Vec::new();
        for (c, centre) in centres.iter().enumerate() {
            for o in &offsets {
                x.extend_from_slice(&[centre[0] + o[0], centre[1] + o[1]]);
                y.push(c as u32 * 2 + 1);
            }
        }
        (x, y)
    }

    /// What a caller that knows only the contract does.
    fn fit_decide_predict<E>(e: &mut E, x: MatrixView<'_>, y: &[u32]) -> (Vec<f64>, Vec<u32>)
    where
        E: for<'t> Supervised<Target<'t> = &'t [u32]> + Decide + Predict<Output = Vec<u32>>,
        E::Error: std::fmt::Debug,
    {
        Supervised::fit(e, x, y).unwrap();
        (e.decision(x).unwrap(), Predict::predict(e, x).unwrap())
    }

    #[test]
    fn the_svms_under_the_contract_are_their_inherent_methods() {
        let (x, y) = blobs();
        let m = MatrixView::new(&x, 2).unwrap();

        let mut lin = LinearSvm::new(LinearSvmConfig::default());
        let (d, p) = fit_decide_predict(&mut lin, m, &y);
        assert_eq!(p, y);
        // One-vs-rest over 3 classes: 3 machines per row.
        assert_eq!(d.len(), 12 * 3);
        let mut direct = LinearSvm::new(LinearSvmConfig::default());
        direct.fit(m, &y).unwrap();
        assert_eq!(direct.decision_function(m).unwrap(), d);

        let mut rbf = RbfSvm::new(RbfSvmConfig::default());
        let (d, p) = fit_decide_predict(&mut rbf, m, &y);
        assert_eq!(p, y);
        // One-vs-one over 3 classes: 3 pairs per row.
        assert_eq!(d.len(), 12 * 3);
        assert_eq!(rbf.decision_function(m).unwrap(), d);
    }

    #[test]
    fn an_unfitted_estimator_says_so_through_the_contract() {
        let x = [0.0f32, 1.0];
        let m = MatrixView::new(&x, 2).unwrap();
        assert!(matches!(
            Decide::decision(&LinearSvm::new(LinearSvmConfig::default()), m),
            Err(Error::NotFitted)
        ));
        assert!(matches!(
            Predict::predict(&TwoLayerClassifier::new(Default::default()), m),
            Err(Error::NotFitted)
        ));
    }
}
