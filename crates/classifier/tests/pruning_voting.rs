//! Algorithm 1 (label pruning) on hand-made label sets with known answers, and the
//! layer-1 voting rule at its edges.

use classifier::{Error, label_pruning, label_pruning_trace, vote};

/// Labels 1..=n on the x axis at x = l − 1.
fn line(n: usize) -> Vec<[f64; 3]> {
    (0..n).map(|i| [i as f64, 0.0, 0.0]).collect()
}

#[test]
fn outliers_are_removed() {
    // Labels 2, 3 near the origin; 5 and 6 far away.
    let coords = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [20.0, 0.0, 0.0],
        [0.0, 20.0, 0.0],
    ];
    let omega = [2, 2, 2, 3, 3, 3, 2, 3, 5, 6, 2, 3];
    let t = label_pruning_trace(&omega, &coords, 0.5).unwrap();
    // Iteration 1 drops 6, 5 and three 2s (c₂ = (12/7, 0), shift 2.06 ≥ ξ, 7 ≥ 6 left);
    // iteration 2 drops the other two 2s and three 3s: c₂ = (2, 0), shift 0.29 < ξ.
    assert_eq!(t.iterations, 2);
    assert_eq!(t.kept, vec![3, 3]);
    assert_eq!(t.center, [2.0, 0.0, 0.0]);
    assert_eq!(t.label, 3);
    // Plain majority would say 2 or 3; a mean without pruning would be pulled to (2.9, 1.7).
    assert_eq!(label_pruning(&omega, &coords, 0.5).unwrap(), 3);
}

#[test]
fn stops_when_the_mean_moves_less_than_xi() {
    let coords = line(5);
    let mut omega = vec![3u32; 18];
    omega.push(1);
    omega.push(4);
    // c₁ = 1.95 → drop 1, 4 and three 3s → c₂ = 2.0: shift 0.05.
    let t = label_pruning_trace(&omega, &coords, 1.0).unwrap();
    assert_eq!((t.iterations, t.kept.len(), t.label), (1, 15, 3));
    // With ξ = 0.01 the first shift is too large; the second (0) stops it.
    let t = label_pruning_trace(&omega, &coords, 0.01).unwrap();
    assert_eq!((t.iterations, t.kept.len(), t.label), (2, 10, 3));
}

#[test]
fn stops_when_fewer_than_half_remain() {
    // ξ = 0: only the half rule can stop. 12 labels at x = 0..11.
    let coords = line(12);
    let omega: Vec<u32> = (1..=12).collect();
    let t = label_pruning_trace(&omega, &coords, 0.0).unwrap();
    // 12 → 7 (c₂ = 5) → 2 (x = 4, 5; c₂ = 4.5 < 6 left). 4.5 is equidistant to labels 5
    // and 6: the lower id wins.
    assert_eq!(t.iterations, 2);
    assert_eq!(t.kept, vec![5, 6]);
    assert_eq!(t.center, [4.5, 0.0, 0.0]);
    assert_eq!(t.label, 5);
}

#[test]
fn small_sets_keep_one_label_and_single_prediction_is_returned() {
    let coords = line(5);
    let t = label_pruning_trace(&[2, 4, 4], &coords, 0.5).unwrap();
    assert_eq!((t.kept.clone(), t.label), (vec![4], 4));
    assert_eq!(label_pruning(&[5], &coords, 0.0).unwrap(), 5);
    // Two equidistant predictions: one goes (the later one), label 1 remains.
    assert_eq!(label_pruning(&[1, 3], &coords, 10.0).unwrap(), 1);
}

#[test]
fn pruning_errors() {
    let coords = line(4);
    assert!(matches!(
        label_pruning(&[], &coords, 1.0),
        Err(Error::Empty { .. })
    ));
    assert!(matches!(
        label_pruning(&[0], &coords, 1.0),
        Err(Error::UnknownLabel {
            label: 0,
            n_labels: 4
        })
    ));
    assert!(matches!(
        label_pruning(&[5], &coords, 1.0),
        Err(Error::UnknownLabel { label: 5, .. })
    ));
    let e = label_pruning(&[1], &coords, -1.0).unwrap_err();
    assert!(e.to_string().contains("xi = -1"), "{e}");
    let e = label_pruning(&[1], &[[f64::NAN, 0.0, 0.0]], 1.0).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }));
}

#[test]
fn voting_edges() {
    // Exactly 60 % reaches the default threshold.
    let v = vote(&[1, 1, 1, 2, 0], 0.6).unwrap();
    assert_eq!((v.winner, v.share), (Some(1), 0.6));
    let v = vote(&[7, 7, 7, 7, 7, 7, 1, 2, 3, 4], 0.6).unwrap();
    assert_eq!(v.winner, Some(7));
    let mut hundred = vec![2u32; 60];
    hundred.extend(vec![1u32; 40]);
    assert_eq!(vote(&hundred, 0.6).unwrap().winner, Some(2));
    hundred[0] = 1; // 59 %
    assert_eq!(vote(&hundred, 0.6).unwrap().winner, None);
    // 50 % is below 60 %: undecided — regrasp.
    let v = vote(&[1, 1, 2, 3], 0.6).unwrap();
    assert_eq!((v.winner, v.share), (None, 0.5));
    // A tie is undecided even when both reach a low threshold.
    let v = vote(&[1, 1, 2, 2], 0.5).unwrap();
    assert_eq!(v.winner, None);
    assert_eq!(v.counts, vec![(1, 2), (2, 2)]);
    // Unanimous.
    assert_eq!(vote(&[4], 1.0).unwrap().winner, Some(4));
    assert!(vote(&[], 0.6).is_err());
    assert!(
        vote(&[1], 0.0)
            .unwrap_err()
            .to_string()
            .contains("vote_threshold = 0")
    );
    assert!(vote(&[1], 1.5).is_err());
}
