//! The evaluation report: one Markdown file with every table, the Fig. 7 plot (PNG + CSV),
//! confusion matrices, the configuration and the code version; `evaluation.json` beside it
//! holds every trial.

use super::eval::{
    Estimate, Evaluation, Trial, category_accuracy, confusion, cumulative_within, estimates,
};
use super::model::Model;
use super::plot::{Panel, cumulative_plot};
use crate::error::{IoContext, Result};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Fraction of a garment's test grasps within 15 cm, per training set: the label grasps
/// (`random` false) or the random-point grasps, scored by the estimate `e`.
pub fn within_15cm(
    ev: &Evaluation,
    garment: &str,
    group: &str,
    random: bool,
    e: Estimate,
) -> Option<f64> {
    let r = ev.test.iter().find(|r| r.group == group)?;
    let d: Vec<Option<f64>> = r
        .trials
        .iter()
        .filter(|t| t.garment == garment && t.random_grasp == random)
        .map(|t| t.score_of(e))
        .collect();
    if d.is_empty() {
        None
    } else {
        Some(cumulative_within(&d, &[15.0])[0])
    }
}

fn pct(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        format!("{:.1} %", 100.0 * x)
    }
}

/// Table III: the distance summary of every estimate, then one row per trial (also written as
/// `table3.csv`): the paper's label-to-label distance, the flat-plane distances from the true
/// grasp point, and the geodesic ones.
fn table3(md: &mut String, r: &super::eval::TestResult, model: &Model, dir: &Path) -> Result<()> {
    let g = &model.garments;
    for (i, e) in estimates(model).into_iter().enumerate() {
        let d: Vec<f64> = r.trials.iter().filter_map(|t| t.score_of(e)).collect();
        if d.is_empty() {
            continue;
        }
        let what = if i == 0 {
            format!("Distance error ({} estimate, the model's)", e.name())
        } else {
            format!("By the {} estimate", e.name())
        };
        let mut s = d.clone();
        s.sort_by(f64::total_cmp);
        let _ = writeln!(
            md,
            "{what} over {} correctly categorised grasps: mean {:.1} cm, median {:.1} cm, max {:.1} cm.\n",
            d.len(),
            d.iter().sum::<f64>() / d.len() as f64,
            s[s.len() / 2],
            s[s.len() - 1]
        );
    }
    let _ = writeln!(
        md,
        "Distances in cm: `label dist` between the predicted and the true label (the paper's); then from the true grasp point, in the flat plane (`point`, `estimate`) and along the cloth (`geo`: the label's point, the continuous estimate, the grasp point estimator's point).\n\n| # | garment | grasp | true label | category | predicted label | vote share | label dist | point | estimate | geo label | geo continuous | geo point |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut t3 = String::from(
        "trial,garment,grasp,true_label,category,predicted_label,vote_share,views,distance_cm,point_distance_cm,estimate_distance_cm,label_geodesic_cm,continuous_geodesic_cm,point_geodesic_cm,point_euclidean_cm,point_radius_cm\n",
    );
    let fmt = |d: Option<f64>| d.map(|d| format!("{d:.1}")).unwrap_or_else(|| "–".into());
    for (i, t) in r.trials.iter().enumerate() {
        let cat = t
            .category
            .map(|c| g[c as usize].name.clone())
            .unwrap_or_else(|| "discarded".into());
        let lab = t.label.map(|l| l.to_string()).unwrap_or_else(|| "–".into());
        let kind = if t.random_grasp { "random" } else { "label" };
        let d = [
            t.distance_cm,
            t.point_distance_cm,
            t.estimate_distance_cm,
            t.label_geodesic_cm,
            t.continuous_geodesic_cm,
            t.point_geodesic_cm,
        ]
        .map(fmt);
        let _ = writeln!(
            md,
            "| {} | {} | {kind} | {} | {cat} | {lab} | {:.2} | {} |",
            i + 1,
            t.garment,
            t.true_label,
            t.vote_share,
            d.join(" | ")
        );
        let _ = writeln!(
            t3,
            "{},{},{kind},{},{cat},{lab},{:.4},{},{},{},{}",
            i + 1,
            t.garment,
            t.true_label,
            t.vote_share,
            t.views,
            d.join(","),
            fmt(t.point_euclidean_cm),
            fmt(t.point_radius_cm)
        );
    }
    crate::dataset::write_atomic(&dir.join("table3.csv"), t3.as_bytes())
}

/// Median, mean and the shares within 5, 10 and 15 cm of `d` (a failed grasp — discarded,
/// mis-categorised — is farther than any tolerance; the median and mean are over the scored).
fn error_row(d: &[Option<f64>]) -> String {
    let mut ok: Vec<f64> = d.iter().flatten().copied().collect();
    ok.sort_by(f64::total_cmp);
    let median = if ok.is_empty() {
        f64::NAN
    } else if ok.len() % 2 == 1 {
        ok[ok.len() / 2]
    } else {
        0.5 * (ok[ok.len() / 2 - 1] + ok[ok.len() / 2])
    };
    let mean = ok.iter().sum::<f64>() / ok.len() as f64;
    let w = cumulative_within(d, &[5.0, 10.0, 15.0]);
    let cm = |x: f64| {
        if x.is_nan() {
            "–".to_string()
        } else {
            format!("{x:.1}")
        }
    };
    format!(
        "{} | {} | {} | {} | {}",
        cm(median),
        cm(mean),
        pct(w[0]),
        pct(w[1]),
        pct(w[2])
    )
}

/// The results of the training set "All" (every height group), else the last one's.
fn all_group(ev: &Evaluation) -> Option<&super::eval::TestResult> {
    ev.test
        .iter()
        .find(|r| r.group.starts_with("All"))
        .or(ev.test.last())
}

/// The grasp point's error along the cloth: for every estimate, per garment and kind of grasp,
/// the geodesic error's median, mean and shares within 5, 10, 15 cm, the flat-plane share
/// within 15 cm beside it, and the uncertainty radius's coverage.
fn point_distance_section(md: &mut String, model: &Model, ev: &Evaluation) {
    let Some(r) = all_group(ev) else {
        return;
    };
    if !r
        .trials
        .iter()
        .any(|t| t.label_geodesic_cm.is_some() || t.point_euclidean_cm.is_some())
    {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Grasp point error along the cloth (training set: {})\n\nGeodesic distance (cm) on the test garment, both layers joined at the seams, from the true grasp point to the estimate's nearest symmetric image; a discarded or mis-categorised grasp counts as beyond every tolerance (median and mean are over the grasps scored). Beside it, the share within 15 cm in the flat garment's plane (the paper's measure).\n\n| estimate | grasps | garment | n | median | mean | ≤ 5 cm | ≤ 10 cm | ≤ 15 cm | ≤ 15 cm flat |\n|---|---|---|---|---|---|---|---|---|---|",
        r.group
    );
    for e in estimates(model) {
        for random in [false, true] {
            let kind = if random { "random points" } else { "labels" };
            let names: Vec<&str> = model.garments.iter().map(|g| g.name.as_str()).collect();
            for name in names.iter().copied().chain(["all"]) {
                let ts: Vec<&Trial> = r
                    .trials
                    .iter()
                    .filter(|t| t.random_grasp == random && (name == "all" || t.garment == name))
                    .collect();
                if ts.is_empty() {
                    continue;
                }
                let d: Vec<Option<f64>> = ts.iter().map(|t| t.score_of(e)).collect();
                let flat: Vec<Option<f64>> = ts.iter().map(|t| t.euclidean_of(e)).collect();
                let _ = writeln!(
                    md,
                    "| {} | {kind} | {name} | {} | {} | {} |",
                    e.name(),
                    ts.len(),
                    error_row(&d),
                    pct(cumulative_within(&flat, &[15.0])[0])
                );
            }
        }
    }
    let covered: Vec<bool> = r
        .trials
        .iter()
        .filter_map(|t| {
            t.point_radius_cm
                .zip(t.point_geodesic_cm)
                .map(|(rad, d)| d <= rad)
        })
        .collect();
    if let Some(radius) = r.trials.iter().find_map(|t| t.point_radius_cm) {
        let _ = writeln!(
            md,
            "\nThe estimator's uncertainty radius, {radius:.1} cm (calibrated on validation: the split-conformal 90 % quantile of its errors), holds {} of the {} right-category grasps' errors here.",
            pct(covered.iter().filter(|&&c| c).count() as f64 / covered.len().max(1) as f64),
            covered.len()
        );
    }
}

/// The slices of a test set that held-out garments are judged by: its garments' cuts and its
/// cloths inside or outside the training box, and its sizes.
fn held_out_slices(trials: &[Trial]) -> Vec<(String, Vec<&Trial>)> {
    use crate::dataset::variation::Region;
    let mut slices: Vec<(String, Vec<&Trial>)> = Vec::new();
    for region in [Region::Inside, Region::Outside] {
        let name = region.name();
        slices.push((
            format!("cut {name} training's"),
            trials
                .iter()
                .filter(|t| t.garment_region == Some(region))
                .collect(),
        ));
        slices.push((
            format!("cloth {name} training's"),
            trials
                .iter()
                .filter(|t| t.cloth_region == Some(region))
                .collect(),
        ));
    }
    for size in cloth_sim::Size::ALL {
        slices.push((
            format!("size {}", size.name()),
            trials.iter().filter(|t| t.size == Some(size)).collect(),
        ));
    }
    slices.retain(|(_, ts)| !ts.is_empty());
    slices
}

/// Results per region (the garment's cut and its cloth inside or outside what training drew)
/// and per size, for each garment: category accuracy of decided grasps, the discarded share,
/// and the share within 15 cm (the model's estimate for label grasps, the grasp point
/// estimator's where there is one for random grasps).
fn held_out_section(md: &mut String, model: &Model, ev: &Evaluation) {
    let Some(r) = all_group(ev) else {
        return;
    };
    let slices = held_out_slices(&r.trials);
    if slices.is_empty() {
        return;
    }
    let label_e = model.config.grasp_estimate;
    let random_e = if model.point.is_some() {
        Estimate::Point
    } else {
        label_e
    };
    let _ = writeln!(
        md,
        "\n## Held-out garments, cloths and sizes ({})\n\nEach test garment's cut and cloth were drawn inside the box of its family's and its fabric class's ranges that training draws from, or from the shell outside it (every parameter beyond what training saw); the size is the one the garment would be sold as. Label grasps scored by the {} estimate, random grasps by the {} estimate (geodesic where the test set says on which garment the grasp was).\n\n| slice | garment | grasps | category (decided) | discarded | label grasps ≤ 15 cm | random grasps ≤ 15 cm |\n|---|---|---|---|---|---|---|",
        r.group,
        label_e.name(),
        random_e.name()
    );
    let names: Vec<&str> = model.garments.iter().map(|g| g.name.as_str()).collect();
    for (slice, ts) in &slices {
        for name in names.iter().copied().chain(["all"]) {
            let ts: Vec<&&Trial> = ts
                .iter()
                .filter(|t| name == "all" || t.garment == name)
                .collect();
            if ts.is_empty() {
                continue;
            }
            let pairs: Vec<(u32, Option<u32>)> =
                ts.iter().map(|t| (t.true_category, t.category)).collect();
            let (acc, discard, _, _) = category_accuracy(&pairs);
            let within = |random: bool, e: Estimate| {
                let d: Vec<Option<f64>> = ts
                    .iter()
                    .filter(|t| t.random_grasp == random)
                    .map(|t| t.score_of(e))
                    .collect();
                if d.is_empty() {
                    "–".to_string()
                } else {
                    format!("{} of {}", pct(cumulative_within(&d, &[15.0])[0]), d.len())
                }
            };
            let _ = writeln!(
                md,
                "| {slice} | {name} | {} | {} | {} | {} | {} |",
                ts.len(),
                pct(acc),
                pct(discard),
                within(false, label_e),
                within(true, random_e)
            );
        }
    }
}

/// Writes `report.md`, `fig7.png`, `fig7.csv`, `table1.csv`, `table3.csv` and `evaluation.json`
/// into `dir`; returns the report's path.
pub fn write_report(
    dir: &Path,
    model: &Model,
    ev: &Evaluation,
    model_path: &Path,
    train_dir: &Path,
    test_dir: &Path,
) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).at(dir)?;
    let mut md = String::new();
    report_header(&mut md, model, ev, model_path, train_dir, test_dir);
    table1_section(&mut md, model, ev, dir)?;
    table2_section(&mut md, model, ev);
    within_15cm_section(&mut md, model, ev);
    label_ceiling_note(&mut md, model, ev);
    fig7_plot(model, ev, dir)?;
    point_distance_section(&mut md, model, ev);
    held_out_section(&mut md, model, ev);
    table3_and_confusion(&mut md, model, ev, dir)?;
    configuration_section(&mut md, model);
    let path = dir.join("report.md");
    crate::dataset::write_atomic(&path, md.as_bytes())?;
    let json = dir.join("evaluation.json");
    crate::dataset::write_atomic(
        &json,
        serde_json::to_string_pretty(ev)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(path)
}

/// The report's head: the model, the data (with the test set's content fingerprint), the
/// garments, the "no garment" screening and the times.
fn report_header(
    md: &mut String,
    model: &Model,
    ev: &Evaluation,
    model_path: &Path,
    train_dir: &Path,
    test_dir: &Path,
) {
    let g = &model.garments;
    let _ = writeln!(md, "# drape evaluation report\n");
    let _ = writeln!(
        md,
        "- model: `{}` (drape {}, model format {})",
        model_path.display(),
        model.code_version,
        model.format
    );
    let _ = writeln!(
        md,
        "- training / Table I data: `{}` ({} views)",
        train_dir.display(),
        ev.train_views
    );
    if let Some(f) = &ev.test_fingerprint {
        let _ = writeln!(
            md,
            "- test data content (SHA-256 of its shards or truth file): `{f}`"
        );
    }
    let _ = writeln!(
        md,
        "- test data (Tables II, III, Fig. 7): `{}` ({} views){}",
        test_dir.display(),
        ev.test_views,
        if ev.unseen_test_set {
            ""
        } else {
            " — **the training data itself, not an unseen set**"
        }
    );
    let _ = writeln!(
        md,
        "- garments: {}",
        g.iter()
            .map(|g| format!(
                "{} ({} labels, max distance {:.1} cm)",
                g.name,
                g.labels,
                g.max_distance_cm()
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(sc) = &ev.screening {
        let _ = writeln!(
            md,
            "- \"no garment\" check (`drape recognize`'s rule, not applied in the tables below): {} of {} test grasps would be answered \"no garment\" ({} of {} views unlike every garment training saw)",
            sc.no_garment, sc.grasps, sc.views_unlike, sc.views
        );
    }
    let _ = writeln!(
        md,
        "- training time {:.1} s; evaluation {:.1} s\n",
        model.training.seconds_total, ev.seconds
    );
}

/// Table I (leave one grasp point out), with its trials written as `table1.csv`.
fn table1_section(md: &mut String, model: &Model, ev: &Evaluation, dir: &Path) -> Result<()> {
    let g = &model.garments;
    // Table I.
    let _ = writeln!(
        md,
        "## Table I — leave-one-grasp-point-out rank (simulation)\n"
    );
    let _ = writeln!(
        md,
        "Layer 2 trained on every label of the dataset but one; the held-out label's views are predicted and reduced to one label by Algorithm 1; rank = position of that label among the remaining labels of the dataset ordered by flat-garment distance to the held-out one (1 = the nearest remaining label; equal distances share the best rank). In parentheses: the mean rank of the per-view predictions. Paper (best group): sweater 4.52, jeans 4.44, shorts 5.48.\n"
    );
    let groups: Vec<String> = super::eval::table1_groups()
        .into_iter()
        .map(|g| g.0)
        .collect();
    let _ = write!(md, "| Height group | views / label |");
    for x in g {
        let _ = write!(md, " {} |", x.name);
    }
    let _ = writeln!(md);
    let _ = writeln!(md, "|---|---|{}", "---|".repeat(g.len()));
    let mut t1csv = String::from("garment,group,held_out,predicted,rank,mean_view_rank,views\n");
    for grp in &groups {
        let cells: Vec<_> = g
            .iter()
            .map(|x| {
                ev.table1
                    .iter()
                    .find(|c| &c.group == grp && c.garment == x.name)
            })
            .collect();
        if cells.iter().all(|c| c.is_none()) {
            continue;
        }
        let views = cells
            .iter()
            .flatten()
            .map(|c| c.cameras_per_label)
            .next()
            .unwrap_or(0.0);
        let best: Vec<bool> = g
            .iter()
            .map(|x| {
                let mine = ev
                    .table1
                    .iter()
                    .find(|c| &c.group == grp && c.garment == x.name)
                    .map(|c| c.mean_rank);
                let min = ev
                    .table1
                    .iter()
                    .filter(|c| c.garment == x.name)
                    .map(|c| c.mean_rank)
                    .fold(f64::INFINITY, f64::min);
                mine == Some(min)
            })
            .collect();
        let _ = write!(md, "| {grp} | {views:.0} |");
        for (c, b) in cells.iter().zip(best) {
            match c {
                Some(c) if b => drop(write!(
                    md,
                    " **{:.2}** ({:.2}) |",
                    c.mean_rank, c.mean_view_rank
                )),
                Some(c) => drop(write!(
                    md,
                    " {:.2} ({:.2}) |",
                    c.mean_rank, c.mean_view_rank
                )),
                None => drop(write!(md, " – |")),
            }
            if let Some(c) = c {
                for t in &c.trials {
                    let _ = writeln!(
                        t1csv,
                        "{},\"{}\",{},{},{},{:.4},{}",
                        c.garment,
                        c.group,
                        t.held_out,
                        t.predicted,
                        t.rank,
                        t.mean_view_rank,
                        t.views
                    );
                }
            }
        }
        let _ = writeln!(md);
    }
    crate::dataset::write_atomic(&dir.join("table1.csv"), t1csv.as_bytes())?;
    Ok(())
}

/// Table II: category accuracy and discards per training set and garment.
fn table2_section(md: &mut String, model: &Model, ev: &Evaluation) {
    let g = &model.garments;
    // Table II.
    let _ = writeln!(
        md,
        "\n## Table II — category accuracy on the test set (vote threshold {:.0} %)\n",
        100.0 * model.config.classifier.vote_threshold
    );
    let _ = writeln!(
        md,
        "Each test grasp's views vote with layer 1; below the threshold the grasp is discarded (regrasp). Accuracy over the decided grasps; discard rate over all. Paper (Kinect): 63–91 %, about 20 % discarded.\n"
    );
    let _ = write!(md, "| Training set |");
    for x in g {
        let _ = write!(md, " {} acc. | discarded |", x.name);
    }
    let _ = writeln!(md, " all acc. | all discarded |");
    let _ = writeln!(md, "|---|{}---|---|", "---|---|".repeat(g.len()));
    for r in &ev.test {
        let _ = write!(md, "| {} |", r.group);
        for (c, _) in g.iter().enumerate() {
            let pairs: Vec<_> = r
                .trials
                .iter()
                .filter(|t| t.true_category == c as u32)
                .map(|t| (t.true_category, t.category))
                .collect();
            let (a, d, _, n) = category_accuracy(&pairs);
            if n == 0 {
                let _ = write!(md, " – | – |");
            } else {
                let _ = write!(md, " {} | {} |", pct(a), pct(d));
            }
        }
        let pairs: Vec<_> = r
            .trials
            .iter()
            .map(|t| (t.true_category, t.category))
            .collect();
        let (a, d, dec, n) = category_accuracy(&pairs);
        let _ = writeln!(md, " {} ({dec}/{n} decided) | {} |", pct(a), pct(d));
    }
}

/// Fig. 7's text and the within-15-cm tables, one per estimate (the model's first).
fn within_15cm_section(md: &mut String, model: &Model, ev: &Evaluation) {
    let g = &model.garments;
    // Within 15 cm and Fig. 7.
    let _ = writeln!(
        md,
        "\n## Fig. 7 — grasp labels recognised within a tolerance\n"
    );
    let _ = writeln!(
        md,
        "Fraction of a garment's test grasps whose predicted grasp point (the model's `{}` estimate) lies within the tolerance of the true one — along the cloth (geodesic) where the test set says on which garment each grasp was, else in the flat garment's plane; discarded or mis-categorised grasps count as failures. Paper: about 70 % within 15 cm.\n",
        model.config.grasp_estimate.name()
    );
    let _ = writeln!(md, "![Fig. 7](fig7.png)\n\nNumbers: `fig7.csv`.\n");
    let scored_by_point = ev
        .test
        .iter()
        .flat_map(|r| &r.trials)
        .any(|t| t.point_distance_cm.is_some());
    if scored_by_point {
        let _ = writeln!(
            md,
            "The test set records where each grasp really was: distances run from the true grasp point to the predicted label's point on the test garment laid flat (Euclidean in the flat garment's plane, to the nearest left/right or front/back symmetric image of the grasp point, since the labels cover one quarter of the garment), not between labels.\n"
        );
    }
    let all = estimates(model);
    let first = all[0];
    let estimate_text = |e: Estimate| match e {
        Estimate::Label => "the predicted label's point (the paper)",
        Estimate::Continuous => {
            "the continuous estimate (beyond the paper): Algorithm 1's final mean of the labels it kept, their points taken on the test garment, instead of the label nearest that mean"
        }
        Estimate::Point => {
            "the grasp point estimator (beyond the paper): a point of the whole garment, from sites over every quarter"
        }
    };
    for &e in &all {
        let _ = writeln!(
            md,
            "{}Scored by {}{}:\n",
            if e == first { "" } else { "\n" },
            estimate_text(e),
            if e == first {
                " — the model's grasp estimate (chosen on validation)"
            } else {
                ""
            }
        );
        let _ = write!(md, "| Within 15 cm | grasps |");
        for x in g {
            let _ = write!(md, " {} |", x.name);
        }
        let _ = writeln!(md, " all |\n|---|---|{}---|", "---|".repeat(g.len()));
        for r in &ev.test {
            for random in [false, true] {
                let trials: Vec<&Trial> = r
                    .trials
                    .iter()
                    .filter(|t| t.random_grasp == random)
                    .collect();
                if trials.is_empty() {
                    continue;
                }
                let kind = if random { "random points" } else { "labels" };
                let _ = write!(md, "| {} | {kind} |", r.group);
                for x in g {
                    match within_15cm(ev, &x.name, &r.group, random, e) {
                        Some(v) => drop(write!(md, " {} |", pct(v))),
                        None => drop(write!(md, " – |")),
                    }
                }
                let d: Vec<Option<f64>> = trials.iter().map(|t| t.score_of(e)).collect();
                let _ = writeln!(md, " {} |", pct(cumulative_within(&d, &[15.0])[0]));
            }
        }
    }
}

/// How many random grasps any estimate among the labels could place within 15 cm.
fn label_ceiling_note(md: &mut String, model: &Model, ev: &Evaluation) {
    let g = &model.garments;
    // How many random grasps any estimate among the labels could place within 15 cm.
    if let Some(r) = ev.test.first() {
        let random: Vec<&Trial> = r.trials.iter().filter(|t| t.random_grasp).collect();
        if random.iter().all(|t| t.nearest_label_cm.is_some()) && !random.is_empty() {
            let near = |ts: &[&Trial]| {
                ts.iter()
                    .filter(|t| t.nearest_label_cm.is_some_and(|d| d <= 15.0))
                    .count()
            };
            let per: Vec<String> = g
                .iter()
                .map(|x| {
                    let ts: Vec<&Trial> = random
                        .iter()
                        .copied()
                        .filter(|t| t.garment == x.name)
                        .collect();
                    format!("{} {} of {}", x.name, near(&ts), ts.len())
                })
                .collect();
            let _ = writeln!(
                md,
                "\nOf the {} random-point grasps, {} lie within 15 cm of some grasp point label of their garment ({}): the labels cover part of one quarter of the garment, so no estimate among them — a label's point or a mean of labels' points — places the others within 15 cm.",
                random.len(),
                near(&random),
                per.join(", ")
            );
        }
    }
}

/// Fig. 7: the cumulative share within each tolerance per garment, as `fig7.png` and
/// `fig7.csv`, scored by the model's estimate.
fn fig7_plot(model: &Model, ev: &Evaluation, dir: &Path) -> Result<()> {
    let g = &model.garments;
    let first = estimates(model)[0];
    let any_random = ev
        .test
        .iter()
        .flat_map(|r| &r.trials)
        .any(|t| t.random_grasp);
    let mut panels = Vec::new();
    for x in g {
        let max = x.max_distance_cm().ceil();
        let xs: Vec<f64> = (0..=(max * 2.0) as usize).map(|i| i as f64 * 0.5).collect();
        let mut curves: Vec<(String, Vec<f64>)> = Vec::new();
        for r in &ev.test {
            for random in [false, true] {
                let d: Vec<Option<f64>> = r
                    .trials
                    .iter()
                    .filter(|t| t.garment == x.name && t.random_grasp == random)
                    .map(|t| t.score_of(first))
                    .collect();
                if d.is_empty() {
                    continue;
                }
                let name = if any_random {
                    format!(
                        "{} ({})",
                        r.group,
                        if random { "random points" } else { "labels" }
                    )
                } else {
                    r.group.clone()
                };
                curves.push((name, cumulative_within(&d, &xs)));
            }
        }
        if !curves.is_empty() {
            panels.push(Panel {
                title: x.name.clone(),
                x: xs,
                curves,
            });
        }
    }
    cumulative_plot(
        &panels,
        "tolerance (cm)",
        "fraction of grasp labels",
        &dir.join("fig7.png"),
        &dir.join("fig7.csv"),
    )?;
    Ok(())
}

/// Table III and the confusion matrices, with the "All" training set (or the last one).
fn table3_and_confusion(md: &mut String, model: &Model, ev: &Evaluation, dir: &Path) -> Result<()> {
    let g = &model.garments;
    // Table III and confusion, with the "All" training set (or the last one).
    if let Some(r) = ev.test.last() {
        let _ = writeln!(
            md,
            "\n## Table III — per-trial results (training set: {})\n",
            r.group
        );
        table3(md, r, model, dir)?;

        let _ = writeln!(md, "\n## Confusion matrices (training set: {})\n", r.group);
        let _ = writeln!(md, "Per grasp (after voting; rows = true category):\n");
        let pairs: Vec<_> = r
            .trials
            .iter()
            .map(|t| (t.true_category, t.category))
            .collect();
        write_confusion(
            md,
            &confusion(&pairs, g.len()),
            g.iter().map(|x| x.name.as_str()).collect(),
            true,
        );
        let _ = writeln!(md, "\nPer view (layer 1 alone):\n");
        let views: Vec<_> = r
            .trials
            .iter()
            .flat_map(|t| {
                t.view_categories
                    .iter()
                    .map(move |&c| (t.true_category, Some(c)))
            })
            .collect();
        write_confusion(
            md,
            &confusion(&views, g.len()),
            g.iter().map(|x| x.name.as_str()).collect(),
            false,
        );
    }
    Ok(())
}

/// The model's configuration, its training summary and the "no garment" check's ranges.
fn configuration_section(md: &mut String, model: &Model) {
    let _ = writeln!(
        md,
        "\n## Configuration\n\n```json\n{}\n```",
        serde_json::to_string_pretty(&model.config).unwrap_or_default()
    );
    let _ = writeln!(
        md,
        "\nTraining summary:\n\n```json\n{}\n```",
        serde_json::to_string_pretty(&model.training).unwrap_or_default()
    );
    if model.range.bounds.len() == super::range::STATS.len() {
        let _ = writeln!(
            md,
            "\n## The \"no garment\" check\n\nRanges over the {} training views (quantiles {} and {}). `drape recognize` calls a view unlike every garment when its statistics' exceedances (how far outside their ranges, in log widths of the range) add up to more than {}, and a grasp \"no garment\" when more than half of its views are.\n\n| statistic | training range |\n|---|---|",
            model.range.views,
            super::range::QUANTILE,
            1.0 - super::range::QUANTILE,
            model.range.threshold
        );
        for (j, name) in super::range::STATS.iter().enumerate() {
            let [lo, hi] = model.range.bounds[j];
            let _ = writeln!(md, "| {name} | {lo:.3} – {hi:.3} |");
        }
    }
}

fn write_confusion(md: &mut String, m: &[Vec<usize>], names: Vec<&str>, undecided: bool) {
    let _ = write!(md, "| true \\ predicted |");
    for n in &names {
        let _ = write!(md, " {n} |");
    }
    if undecided {
        let _ = write!(md, " discarded |");
    }
    let cols = names.len() + usize::from(undecided);
    let _ = writeln!(md, "\n|---|{}", "---|".repeat(cols));
    for (row, n) in m.iter().zip(&names) {
        let _ = write!(md, "| {n} |");
        for v in &row[..cols] {
            let _ = write!(md, " {v} |");
        }
        let _ = writeln!(md);
    }
}
