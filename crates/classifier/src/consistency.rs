//! Internal consistency of a trained model that was read back from a file.
//!
//! A checksum says a file is the one that was written, not that what was written is
//! coherent: a payload edited and re-checksummed (or written by a buggy build) deserialised
//! into models whose indices pointed past their tables, and prediction panicked (a support
//! vector index past the kernel row, a category past the geometry list) or answered with a
//! category no table names. `check_fitted` verifies every length, index, ordering and
//! finiteness that prediction relies on, so a loaded model either predicts or is refused.

use crate::data::{Csr, FeatureMatrix};
use crate::error::{Error, Result};
use crate::linear::{LinearModel, LinearSvm};
use crate::rbf::{RbfModel, RbfSvm};
use crate::two_layer::TwoLayerClassifier;

pub(crate) fn bad(reason: impl Into<String>) -> Error {
    Error::Inconsistent(reason.into())
}

fn finite64(what: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(bad(format!("{what}[{i}] = {} is not finite", v[i]))),
        None => Ok(()),
    }
}

fn finite32(what: &str, v: &[f32]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(bad(format!("{what}[{i}] = {} is not finite", v[i]))),
        None => Ok(()),
    }
}

fn sorted_unique(what: &str, classes: &[u32]) -> Result<()> {
    if classes.is_empty() {
        return Err(bad(format!("{what}: no class")));
    }
    if classes.windows(2).any(|w| w[0] >= w[1]) {
        return Err(bad(format!(
            "{what} {classes:?} are not sorted and distinct"
        )));
    }
    Ok(())
}

impl Csr {
    fn check_shape(&self, rows: usize, d: usize) -> Result<()> {
        if self.d != d || self.indptr.len() != rows + 1 {
            return Err(bad(format!(
                "sparse support vectors are {} × {}, expected {rows} × {d}",
                self.indptr.len().saturating_sub(1),
                self.d
            )));
        }
        FeatureMatrix::csr(&self.indptr, &self.indices, &self.values, self.d)?;
        finite32("sparse support vector values", &self.values)
    }
}

impl RbfModel {
    /// Checks every table prediction indexes (see the module documentation).
    pub fn check(&self) -> Result<()> {
        sorted_unique("layer-1 classes", &self.classes)?;
        let (k, d, nsv) = (
            self.classes.len(),
            self.n_features,
            self.support_indices.len(),
        );
        if d == 0 {
            return Err(bad("RBF model with 0 features"));
        }
        if !(self.gamma > 0.0 && self.gamma.is_finite()) {
            return Err(bad(format!(
                "RBF gamma = {} is not finite and > 0",
                self.gamma
            )));
        }
        if nsv.checked_mul(d) != Some(self.support_vectors.len()) || self.sv_sq_norms.len() != nsv {
            return Err(bad(format!(
                "{} support vector values and {} norms for {nsv} support vectors of {d} features",
                self.support_vectors.len(),
                self.sv_sq_norms.len()
            )));
        }
        finite32("support vectors", &self.support_vectors)?;
        finite64("support vector norms", &self.sv_sq_norms)?;
        if let Some(c) = &self.sparse_support_vectors {
            c.check_shape(nsv, d)?;
        }
        let pairs = k * (k - 1) / 2;
        if self.pairs.len() != pairs {
            return Err(bad(format!(
                "{} pair machines for {k} classes (expected {pairs})",
                self.pairs.len()
            )));
        }
        for (i, p) in self.pairs.iter().enumerate() {
            if p.a >= k || p.b >= k || p.a == p.b {
                return Err(bad(format!(
                    "pair machine {i} votes for classes {} and {} of {k}",
                    p.a, p.b
                )));
            }
            if p.sv.len() != p.coef.len() {
                return Err(bad(format!(
                    "pair machine {i}: {} support vectors, {} coefficients",
                    p.sv.len(),
                    p.coef.len()
                )));
            }
            if let Some(&s) = p.sv.iter().find(|&&s| s as usize >= nsv) {
                return Err(bad(format!(
                    "pair machine {i}: support vector {s} of {nsv}"
                )));
            }
            finite64("pair coefficients", &p.coef)?;
            finite64("pair offsets", &[p.rho])?;
            if let Some((a, b)) = p.platt {
                finite64("Platt parameters", &[a, b])?;
            }
        }
        Ok(())
    }
}

impl RbfSvm {
    /// A fitted model whose tables are consistent (see [`RbfModel::check`]).
    pub fn check_fitted(&self) -> Result<&RbfModel> {
        self.config.validate()?;
        let m = self.model().ok_or(Error::NotFitted)?;
        m.check()?;
        Ok(m)
    }
}

impl LinearModel {
    /// Checks the machines' shapes against the classes and features.
    pub fn check(&self) -> Result<()> {
        sorted_unique("layer-2 classes", &self.classes)?;
        let k = self.classes.len();
        if k < 2 {
            return Err(bad(format!("linear model with {k} class")));
        }
        // Binary: one machine voting classes[0] / classes[1]; otherwise one per class.
        let machines = if k == 2 { 1 } else { k };
        if self.machines.len() != machines {
            return Err(bad(format!(
                "{} linear machines for {k} classes (expected {machines})",
                self.machines.len()
            )));
        }
        if self.n_features == 0 {
            return Err(bad("linear model with 0 features"));
        }
        if let Some(b) = self.bias
            && !(b > 0.0 && b.is_finite())
        {
            return Err(bad(format!("linear bias = {b} is not finite and > 0")));
        }
        let w = self.n_features + usize::from(self.bias.is_some());
        for (i, m) in self.machines.iter().enumerate() {
            if m.w.len() != w {
                return Err(bad(format!(
                    "linear machine {i} has {} weights, expected {w}",
                    m.w.len()
                )));
            }
            finite64("linear weights", &m.w)?;
        }
        Ok(())
    }
}

impl LinearSvm {
    /// A fitted model whose tables are consistent (see [`LinearModel::check`]).
    pub fn check_fitted(&self) -> Result<&LinearModel> {
        self.config.validate()?;
        let m = self.model().ok_or(Error::NotFitted)?;
        m.check()?;
        Ok(m)
    }
}

impl TwoLayerClassifier {
    /// Checks both layers against each other and against the geometry tables: every category
    /// layer 1 can vote has a layer-2 model and a geometry table, every label layer 2 can
    /// predict is in that table, and the feature dimensions agree.
    pub fn check_fitted(&self) -> Result<()> {
        self.config.validate()?;
        let d = self.n_features();
        if d == 0 {
            return Err(bad("classifier with 0 features"));
        }
        let l1 = self.layer1().ok_or(Error::NotFitted)?.check_fitted()?;
        let d1 = match self.config.layer1_features {
            crate::Layer1Features::Same => d,
            crate::Layer1Features::Columns { start, len } => {
                if len == 0 || start.checked_add(len).is_none_or(|e| e > d) {
                    return Err(bad(format!(
                        "layer-1 columns {start}..+{len} outside {d} features"
                    )));
                }
                len
            }
        };
        if l1.n_features != d1 {
            return Err(bad(format!(
                "layer 1 takes {} features, the configuration gives it {d1}",
                l1.n_features
            )));
        }
        let geometry = self.geometry();
        for (c, g) in geometry.iter().enumerate() {
            if g.is_empty() {
                return Err(bad(format!("category {c} has an empty geometry table")));
            }
            for p in g {
                finite64("geometry", p)?;
            }
        }
        let layer2 = self.layer2_ids();
        if layer2.windows(2).any(|w| w[0] >= w[1]) {
            return Err(bad(format!(
                "layer-2 categories {layer2:?} are not sorted and distinct"
            )));
        }
        for &c in &l1.classes {
            let labels = geometry.get(c as usize).map_or(0, Vec::len);
            if labels == 0 {
                return Err(bad(format!(
                    "layer 1 votes category {c}, which has no geometry table ({} tables)",
                    geometry.len()
                )));
            }
            let in_table = |l: u32| l >= 1 && l as usize <= labels;
            match self.layer2_of(c) {
                None => {
                    return Err(bad(format!(
                        "layer 1 votes category {c}, which has no layer-2 model"
                    )));
                }
                Some(Err(l)) if !in_table(l) => {
                    return Err(bad(format!(
                        "category {c}: constant label {l} outside 1..={labels}"
                    )));
                }
                Some(Err(_)) => {}
                Some(Ok(svm)) => {
                    let m = svm.check_fitted()?;
                    if m.n_features != d {
                        return Err(bad(format!(
                            "category {c}: layer 2 takes {} features, the classifier {d}",
                            m.n_features
                        )));
                    }
                    if let Some(&l) = m.classes.iter().find(|&&l| !in_table(l)) {
                        return Err(bad(format!(
                            "category {c}: layer-2 label {l} outside 1..={labels}"
                        )));
                    }
                }
            }
        }
        Ok(())
    }
}
