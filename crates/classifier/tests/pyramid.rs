//! Spatial pyramid max pooling against hand-computed values.

use classifier::{CodesView, Error, MatrixView, PyramidConfig, ShapeError, spatial_pyramid_pool};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `codes` as rows of `k` atoms (the tests' buffers hold whole rows).
fn view(codes: &[f32], k: usize) -> MatrixView<'_> {
    MatrixView::new(codes, k).unwrap()
}

#[test]
fn hand_computed_two_levels() {
    let codes = [1.0, -2.0, -3.0, 0.5, 0.5, 0.25];
    let pos = [[0.1, 0.1], [0.9, 0.2], [1.0, 1.0]];
    let cfg = PyramidConfig {
        levels: vec![1, 2],
        normalize: false,
    };
    let r = spatial_pyramid_pool(CodesView::Dense(view(&codes, 2)), &pos, &cfg).unwrap();
    // Level 1: max |w| overall; level 2 row-major cells (y outer): (0,0), (1,0), (0,1) empty, (1,1).
    assert_eq!(r, vec![3.0, 2.0, 1.0, 2.0, 3.0, 0.5, 0.0, 0.0, 0.5, 0.25]);

    let cfg = PyramidConfig {
        levels: vec![1, 2],
        normalize: true,
    };
    let n = spatial_pyramid_pool(CodesView::Dense(view(&codes, 2)), &pos, &cfg).unwrap();
    let norm = (9.0f64 + 4.0 + 1.0 + 4.0 + 9.0 + 0.25 + 0.25 + 0.0625).sqrt();
    for (a, b) in n.iter().zip(&r) {
        assert!((*a as f64 - *b as f64 / norm).abs() < 1e-7);
    }
}

#[test]
fn default_pyramid_is_21k_with_unit_norm_and_fine_cells() {
    let k = 3;
    // One descriptor at (0.9, 0.2): 4×4 cell x = 3, y = 0 → cell 3 of level 4.
    let codes = [0.0, 2.0, 0.0];
    let r = spatial_pyramid_pool(
        CodesView::Dense(view(&codes, k)),
        &[[0.9, 0.2]],
        &PyramidConfig::default(),
    )
    .unwrap();
    assert_eq!(r.len(), 21 * k);
    let nz: Vec<usize> = (0..r.len()).filter(|&i| r[i] != 0.0).collect();
    // level 1 cell 0, level 2 cell 1 (x = 1, y = 0), level 4 cell 3.
    assert_eq!(nz, vec![1, k + k + 1, (1 + 4 + 3) * k + 1]);
    let norm: f64 = r.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-6);
}

#[test]
fn csr_equals_dense_and_no_descriptors_gives_zeros() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (n, k) = (200, 16);
    let mut dense = vec![0.0f32; n * k];
    let (mut indptr, mut indices, mut values) = (vec![0usize], vec![], vec![]);
    let mut pos = vec![];
    for i in 0..n {
        for j in 0..k {
            if rng.random::<f64>() < 0.2 {
                let v = rng.random::<f32>() * 2.0 - 1.0;
                dense[i * k + j] = v;
                indices.push(j as u32);
                values.push(v);
            }
        }
        indptr.push(indices.len());
        pos.push([rng.random::<f32>(), rng.random::<f32>()]);
    }
    let cfg = PyramidConfig::default();
    let a = spatial_pyramid_pool(CodesView::Dense(view(&dense, k)), &pos, &cfg).unwrap();
    let b = spatial_pyramid_pool(
        CodesView::Csr {
            indptr: &indptr,
            indices: &indices,
            values: &values,
            k,
        },
        &pos,
        &cfg,
    )
    .unwrap();
    assert_eq!(a, b);
    let empty = spatial_pyramid_pool(CodesView::Dense(view(&[], k)), &[], &cfg).unwrap();
    assert_eq!(empty, vec![0.0; 21 * k]);
}

#[test]
fn bad_inputs_are_errors() {
    let cfg = PyramidConfig::default();
    let e = spatial_pyramid_pool(CodesView::Dense(view(&[1.0, 2.0], 2)), &[[1.5, 0.0]], &cfg)
        .unwrap_err();
    assert!(
        matches!(e, Error::PositionOutOfCrop { index: 0, .. }),
        "{e}"
    );
    let e = spatial_pyramid_pool(
        CodesView::Dense(view(&[1.0, 2.0], 2)),
        &[[f32::NAN, 0.0]],
        &cfg,
    )
    .unwrap_err();
    assert!(matches!(e, Error::PositionOutOfCrop { .. }), "{e}");
    let e = spatial_pyramid_pool(
        CodesView::Dense(view(&[1.0, f32::NAN], 2)),
        &[[0.5, 0.5]],
        &cfg,
    )
    .unwrap_err();
    assert!(matches!(e, Error::NonFinite { row: 0, col: 1, .. }), "{e}");
    // Three values are not whole rows of two codes: the view refuses them before pooling.
    let e = Error::from(MatrixView::new(&[1.0f32, 2.0, 3.0], 2).unwrap_err());
    assert!(
        matches!(e, Error::Shape(ShapeError::PartialRow { len: 3, cols: 2 })),
        "{e}"
    );
    let e = spatial_pyramid_pool(CodesView::Dense(view(&[1.0, 2.0], 2)), &[], &cfg).unwrap_err();
    assert!(matches!(e, Error::DimensionMismatch { .. }), "{e}");
    let bad = PyramidConfig {
        levels: vec![1, 0],
        normalize: true,
    };
    let e =
        spatial_pyramid_pool(CodesView::Dense(view(&[1.0], 1)), &[[0.5, 0.5]], &bad).unwrap_err();
    assert!(e.to_string().contains("levels = 0"), "{e}");
    let e = spatial_pyramid_pool(
        CodesView::Csr {
            indptr: &[0, 1],
            indices: &[5],
            values: &[1.0],
            k: 2,
        },
        &[[0.5, 0.5]],
        &cfg,
    )
    .unwrap_err();
    assert!(matches!(e, Error::MalformedCsr(_)), "{e}");
}
