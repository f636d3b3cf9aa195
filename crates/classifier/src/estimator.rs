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
