//! The built-in sewing patterns: sweater, jeans, shorts (the paper's three), t-shirt, towel.
//!
//! Proportions are those of a size-M adult garment laid flat (metres; see each builder), and
//! the grasp point labels sit in the region of interest the garment's symmetry leaves (paper
//! §III-C): the front layer's right half (x ≥ 0) for the four garments — front/back and
//! left/right symmetric, so one quarter of the surface — and the quadrant x ≥ 0, y ≥ 0 of the
//! towel. Tube-shaped parts (sleeves, legs) are cut as two halves, one per layer, sewn along
//! both long edges: the fold lines of the flat-laid garment.
//!
//! Sizes grade the pattern linearly: widths by ±7 % and lengths by ±4 % per size step (a chest
//! step of ≈ 8 cm on ≈ 104 cm, a length step of ≈ 2.5–4 cm), labels included, so a label keeps
//! its place relative to the garment.
//!
//! Label numbering (1-based, as on the paper's label pads): sleeve stations from the cuff
//! towards the armhole (top fold, middle, underarm fold), then the shoulder from the neck
//! outwards, then body rows from the top down, each from the centre line outwards; trousers
//! row by row from the waist down.

use super::panel::{
    Edge, LabelSite, Layer, Panel, Pattern, Seam, bezier, chain, lerp, line, point_along, polyline,
};
use super::{Category, Size};
use serde::{Deserialize, Serialize};

/// Width grading per size step (a chest step of ≈ 8 cm on ≈ 104 cm).
pub const WIDTH_STEP: f64 = 0.07;
/// Length grading per size step (≈ 2.5–4 cm).
pub const LENGTH_STEP: f64 = 0.04;

/// Grading factors (width, length) of a size relative to M: [`WIDTH_STEP`] and
/// [`LENGTH_STEP`] per size step.
pub fn grading(size: Size) -> (f64, f64) {
    match size {
        Size::XS => (0.86, 0.92),
        Size::S => (0.93, 0.96),
        Size::M => (1.0, 1.0),
        Size::L => (1.07, 1.04),
        Size::XL => (1.14, 1.08),
    }
}

/// The built-in pattern of a category at a size, with its region of interest (half-planes
/// n·p ≥ c in panel coordinates).
pub fn pattern(category: Category, size: Size) -> (Pattern, Vec<([f64; 2], f64)>) {
    pattern_with(category, size, &Proportions::default())
}

/// [`pattern`] with the garment's proportions changed continuously before the size grading:
/// another garment of the same category, not the template in another size.
pub(crate) fn pattern_with(
    category: Category,
    size: Size,
    prop: &Proportions,
) -> (Pattern, Vec<([f64; 2], f64)>) {
    let (mut sx, mut sy) = grading(size);
    // A continuous grade on top of the size (factors untouched at 0: the template's bytes).
    if prop.grade != 0.0 {
        sx *= 1.0 + WIDTH_STEP * prop.grade;
        sy *= 1.0 + LENGTH_STEP * prop.grade;
    }
    let (p, roi) = match category {
        Category::Sweater => (top(&SWEATER, prop), vec![([1.0, 0.0], 0.0)]),
        Category::Tshirt => (top(&TSHIRT, prop), vec![([1.0, 0.0], 0.0)]),
        Category::Jeans => (bottom(&JEANS, prop), vec![([1.0, 0.0], 0.0)]),
        Category::Shorts => (bottom(&SHORTS, prop), vec![([1.0, 0.0], 0.0)]),
        Category::Towel => (
            towel(0.50 * prop.width, 0.90 * prop.length),
            vec![([1.0, 0.0], 0.0), ([0.0, 1.0], 0.0)],
        ),
    };
    let graded = Pattern {
        panels: p.panels.iter().map(|q| q.graded(sx, sy)).collect(),
        seams: p.seams,
        openings: p.openings,
        labels: p
            .labels
            .into_iter()
            .map(|l| LabelSite {
                panel: l.panel,
                at: [l.at[0] * sx, l.at[1] * sy],
            })
            .collect(),
    };
    (graded, roi)
}

/// Continuous proportions of a garment relative to its template, as factors (1 = the
/// template), and a continuous size grade: the parameters a pattern maker varies between
/// garments of one category (a slim-fit sweater, long sleeves, a deep neckline, cropped
/// wide-leg trousers). Each acts on the pattern's construction points before the size
/// grading; labels keep their place relative to the panels they sit on. Factors a category's
/// pattern has no use for are ignored (the towel reads only `width` and `length`); the
/// ranges a garment family draws them from are [`super::family`]'s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Proportions {
    /// Body width (chest, waist and hips).
    pub width: f64,
    /// Body length (hem to shoulder; for trousers the rise, waist to crotch).
    pub length: f64,
    /// Sleeve or leg length (shoulder to cuff; crotch to hem: the inseam).
    pub limb_length: f64,
    /// Sleeve or leg width (cuff, leg openings).
    pub limb_width: f64,
    /// Size steps on top of the configured size, continuous (−1 = one size smaller),
    /// graded like the sizes ([`WIDTH_STEP`], [`LENGTH_STEP`]).
    pub grade: f64,
    /// Tops: the shoulder point's distance from the centre line (narrow to dropped shoulders).
    pub shoulder: f64,
    /// Tops: the neck opening's width and depth (crew to scoop neck).
    pub neck: f64,
    /// Tops: the armhole's depth, shoulder to armpit.
    pub armhole: f64,
    /// Tops: the sleeve's angle below the horizontal.
    pub sleeve_angle: f64,
    /// Tops: the hem's width relative to the chest (fitted to boxy).
    pub hem: f64,
    /// Trousers: the waist's width relative to the hips.
    pub waist: f64,
}

impl Default for Proportions {
    fn default() -> Self {
        Proportions {
            width: 1.0,
            length: 1.0,
            limb_length: 1.0,
            limb_width: 1.0,
            grade: 0.0,
            shoulder: 1.0,
            neck: 1.0,
            armhole: 1.0,
            sleeve_angle: 1.0,
            hem: 1.0,
            waist: 1.0,
        }
    }
}

/// Most size steps a grade may take either way (XS−1 … XL+1 from M).
pub const MAX_GRADE: f64 = 3.0;

impl Proportions {
    /// The factors by name, in declaration order (the grade is not a factor).
    pub fn factors(&self) -> [(&'static str, f64); 10] {
        [
            ("width", self.width),
            ("length", self.length),
            ("limb_length", self.limb_length),
            ("limb_width", self.limb_width),
            ("shoulder", self.shoulder),
            ("neck", self.neck),
            ("armhole", self.armhole),
            ("sleeve_angle", self.sleeve_angle),
            ("hem", self.hem),
            ("waist", self.waist),
        ]
    }

    /// This garment's proportions followed by `other`'s: factors multiply, grades add.
    pub fn then(&self, other: &Proportions) -> Proportions {
        Proportions {
            width: self.width * other.width,
            length: self.length * other.length,
            limb_length: self.limb_length * other.limb_length,
            limb_width: self.limb_width * other.limb_width,
            grade: self.grade + other.grade,
            shoulder: self.shoulder * other.shoulder,
            neck: self.neck * other.neck,
            armhole: self.armhole * other.armhole,
            sleeve_angle: self.sleeve_angle * other.sleeve_angle,
            hem: self.hem * other.hem,
            waist: self.waist * other.waist,
        }
    }

    /// Each factor must lie in [0.5, 2] (outside that the panels are no longer the garment),
    /// the grade in ±[`MAX_GRADE`].
    pub fn validate(&self) -> crate::error::Result<()> {
        for (name, v) in self.factors() {
            if !(v.is_finite() && (0.5..=2.0).contains(&v)) {
                return Err(crate::error::Error::invalid(
                    format!("proportions.{name}"),
                    v,
                    "must be a factor in [0.5, 2] (1 = the template)",
                ));
            }
        }
        if !(self.grade.is_finite() && self.grade.abs() <= MAX_GRADE) {
            return Err(crate::error::Error::invalid(
                "proportions.grade",
                self.grade,
                format!("must lie in [-{MAX_GRADE}, {MAX_GRADE}] size steps"),
            ));
        }
        Ok(())
    }
}

/// `p` moved away from `anchor` by the factor `f`: exactly `p` at `f` = 1, so the template's
/// own pattern keeps its bytes.
fn stretch_from(anchor: f64, p: f64, f: f64) -> f64 {
    if f == 1.0 {
        p
    } else {
        anchor + (p - anchor) * f
    }
}

/// A top (sweater, t-shirt) laid flat, size M, metres; x across (0 = centre), y up from the hem.
pub(crate) struct TopSpec {
    /// Half the flat body width (half the chest circumference / 2).
    half_width: f64,
    /// Height of the armpit above the hem.
    armpit_y: f64,
    /// Shoulder point (where the sleeve's top fold starts).
    shoulder: [f64; 2],
    /// Side of the neck opening on the shoulder line.
    neck_side: [f64; 2],
    /// Height of the neckline's lowest point, front and back.
    front_neck_y: f64,
    back_neck_y: f64,
    /// Angle of the sleeve below the horizontal, degrees.
    sleeve_angle: f64,
    /// Straight distance from the shoulder point to the cuff's top corner.
    sleeve_length: f64,
    /// Flat width of the cuff (half its circumference).
    cuff_width: f64,
    /// Length of the sleeve cap's horizontal tangent at the shoulder point.
    cap: f64,
    /// Sleeve label stations (fractions of the sleeve length from the armhole).
    sleeve_stations: &'static [f64],
    /// Body label rows below the armpit (count, including hem and armpit rows) and columns.
    body_rows: usize,
    body_cols: usize,
    /// Rows between armpit and shoulder (heights), each with `body_cols` labels.
    upper_rows: &'static [f64],
}

/// Sweater, size M: 54 cm flat chest, 68 cm long, 60 cm sleeves with 10 cm ribbed cuffs.
/// 50 labels: 5 sleeve stations × 3, 3 on the shoulder, 6 body rows × 4 below the armpit and
/// 2 rows × 4 above it.
pub(crate) const SWEATER: TopSpec = TopSpec {
    half_width: 0.27,
    armpit_y: 0.44,
    shoulder: [0.215, 0.655],
    neck_side: [0.09, 0.68],
    front_neck_y: 0.60,
    back_neck_y: 0.66,
    sleeve_angle: 45.0,
    sleeve_length: 0.56,
    cuff_width: 0.10,
    cap: 0.15,
    sleeve_stations: &[1.0, 0.8, 0.6, 0.4, 0.2],
    body_rows: 6,
    body_cols: 4,
    upper_rows: &[0.60, 0.52],
};

/// T-shirt, size M: 52 cm flat chest, 70 cm long, 20 cm short sleeves with 17 cm openings.
/// 30 labels: 2 sleeve stations × 3, 3 on the shoulder, the neckline's centre and 5 body rows
/// × 4 from the armpit to the hem.
pub(crate) const TSHIRT: TopSpec = TopSpec {
    half_width: 0.26,
    armpit_y: 0.47,
    shoulder: [0.22, 0.68],
    neck_side: [0.085, 0.70],
    front_neck_y: 0.62,
    back_neck_y: 0.68,
    sleeve_angle: 25.0,
    sleeve_length: 0.20,
    cuff_width: 0.17,
    cap: 0.08,
    sleeve_stations: &[1.0, 0.5],
    body_rows: 5,
    body_cols: 4,
    upper_rows: &[],
};

fn mirror_x(p: [f64; 2]) -> [f64; 2] {
    [-p[0], p[1]]
}

fn top(s: &TopSpec, p: &Proportions) -> Pattern {
    let (pw, pl) = (p.width, p.length);
    let w = s.half_width * pw;
    let sh = [s.shoulder[0] * pw * p.shoulder, s.shoulder[1] * pl];
    // The armhole deepens from the shoulder down; the neck widens from the centre line and
    // drops from the shoulder line.
    let a = [w, stretch_from(sh[1], s.armpit_y * pl, p.armhole)];
    let n = [s.neck_side[0] * pw * p.neck, s.neck_side[1] * pl];
    let (front_neck_y, back_neck_y) = (
        stretch_from(n[1], s.front_neck_y * pl, p.neck),
        stretch_from(n[1], s.back_neck_y * pl, p.neck),
    );
    // The hem's half width; the side seam runs straight from it to the armpit.
    let wh = w * p.hem;
    let (sleeve_length, cuff_width) =
        (s.sleeve_length * p.limb_length, s.cuff_width * p.limb_width);
    let cap = s.cap * p.limb_width;
    let th = (s.sleeve_angle * p.sleeve_angle).to_radians();
    let ct = [
        sh[0] + sleeve_length * th.cos(),
        sh[1] - sleeve_length * th.sin(),
    ];
    let cb = [ct[0] - cuff_width * th.sin(), ct[1] - cuff_width * th.cos()];
    let neck = |y: f64| {
        chain(&[
            bezier(n, [n[0], y], [0.0, y]),
            bezier([0.0, y], [-n[0], y], mirror_x(n)),
        ])
    };
    let body_edges = |neck_y: f64| -> Vec<Edge> {
        vec![
            line("hem", [-wh, 0.0], [wh, 0.0]),
            line("side_right", [wh, 0.0], a),
            line("armhole_right", a, sh),
            line("shoulder_right", sh, n),
            polyline("neck", &neck(neck_y)),
            line("shoulder_left", mirror_x(n), mirror_x(sh)),
            line("armhole_left", mirror_x(sh), mirror_x(a)),
            line("side_left", mirror_x(a), [-wh, 0.0]),
        ]
    };
    let front = Panel::new("front", Layer::Front, body_edges(front_neck_y));
    let back = Panel::new("back", Layer::Back, body_edges(back_neck_y));
    let top_fold = bezier(sh, [sh[0] + cap, sh[1]], ct);
    let sleeve_rf = Panel::new(
        "sleeve_right_front",
        Layer::Front,
        vec![
            line("underarm", a, cb),
            line("cuff", cb, ct),
            polyline("top", &top_fold.iter().rev().copied().collect::<Vec<_>>()),
            line("armhole", sh, a),
        ],
    );
    let sleeve_rb = sleeve_rf.on_layer("sleeve_right_back", Layer::Back);
    let sleeve_lf = sleeve_rf.mirrored("sleeve_left_front");
    let sleeve_lb = sleeve_rf
        .mirrored("sleeve_left_back")
        .on_layer("sleeve_left_back", Layer::Back);
    let seam = |pa: &str, ea: &'static str, pb: &str, eb: &'static str| Seam {
        a: (pa.to_string(), ea),
        b: (pb.to_string(), eb),
    };
    let mut seams = Vec::new();
    for side in ["right", "left"] {
        let (sf, sb) = (
            format!("sleeve_{side}_front"),
            format!("sleeve_{side}_back"),
        );
        let (side_e, shoulder_e, armhole_e): (&'static str, &'static str, &'static str) =
            if side == "right" {
                ("side_right", "shoulder_right", "armhole_right")
            } else {
                ("side_left", "shoulder_left", "armhole_left")
            };
        seams.push(seam("front", side_e, "back", side_e));
        seams.push(seam("front", shoulder_e, "back", shoulder_e));
        seams.push(seam("front", armhole_e, &sf, "armhole"));
        seams.push(seam("back", armhole_e, &sb, "armhole"));
        seams.push(seam(&sf, "underarm", &sb, "underarm"));
        seams.push(seam(&sf, "top", &sb, "top"));
    }

    let frame = TopFrame {
        w,
        wh,
        a,
        sh,
        n,
        cb,
        front_neck_y,
    };
    let labels = top_labels(s, p, &frame, &top_fold);
    Pattern {
        panels: vec![front, back, sleeve_rf, sleeve_rb, sleeve_lf, sleeve_lb],
        seams,
        openings: vec!["neck", "hem", "right cuff", "left cuff"],
        labels,
    }
}

/// The construction points of a top that its labels are placed by.
struct TopFrame {
    /// Half the chest width and half the hem width.
    w: f64,
    wh: f64,
    /// Armpit, shoulder point, neck side, the cuff's bottom corner.
    a: [f64; 2],
    sh: [f64; 2],
    n: [f64; 2],
    cb: [f64; 2],
    /// Height of the front neckline's lowest point.
    front_neck_y: f64,
}

impl TopFrame {
    /// The side seam's distance from the centre line at height `y` (straight from the hem to
    /// the armpit).
    fn side_x(&self, y: f64, p: &Proportions) -> f64 {
        if p.hem == 1.0 {
            self.w
        } else {
            self.wh + (self.w - self.wh) * (y / self.a[1]).min(1.0)
        }
    }
}

/// A top's labels: sleeve (cuff → armhole), shoulder (neck → shoulder point), body (top →
/// hem), on the right front panels.
fn top_labels(s: &TopSpec, p: &Proportions, f: &TopFrame, top_fold: &[[f64; 2]]) -> Vec<LabelSite> {
    let (a, sh, n, cb, front_neck_y, pl) = (f.a, f.sh, f.n, f.cb, f.front_neck_y, p.length);
    let mut labels = Vec::new();
    let mut site = |panel: &str, at: [f64; 2]| {
        labels.push(LabelSite {
            panel: panel.to_string(),
            at,
        })
    };
    for &t in s.sleeve_stations {
        let upper = point_along(top_fold, t);
        let lower = lerp(a, cb, t);
        site("sleeve_right_front", upper);
        site("sleeve_right_front", lerp(upper, lower, 0.5));
        site("sleeve_right_front", lower);
    }
    site("front", n);
    site("front", lerp(n, sh, 0.5));
    site("front", sh);
    let armhole_x = |y: f64| a[0] + (sh[0] - a[0]) * (y - a[1]) / (sh[1] - a[1]);
    let cols = s.body_cols;
    for &y in s.upper_rows {
        // The rows keep their place between the armpit and the front neck's lowest point
        // when the armhole deepens or the neck drops (a row must not fall into the neck).
        let y = if p.neck == 1.0 && p.armhole == 1.0 {
            y * pl
        } else {
            let (a0, n0) = (s.armpit_y * pl, s.front_neck_y * pl);
            a[1] + (front_neck_y - a[1]) * (y * pl - a0) / (n0 - a0)
        };
        let xo = armhole_x(y);
        for c in 0..cols {
            site("front", [xo * c as f64 / (cols - 1) as f64, y]);
        }
    }
    if s.upper_rows.is_empty() {
        // The centre of the neckline.
        site("front", [0.0, front_neck_y]);
    }
    for r in (0..s.body_rows).rev() {
        let y = a[1] * r as f64 / (s.body_rows - 1) as f64;
        let xs = f.side_x(y, p);
        for c in 0..cols {
            site("front", [xs * c as f64 / (cols - 1) as f64, y]);
        }
    }
    labels
}

/// Trousers (jeans, shorts) laid flat, size M, metres; x across (0 = centre seams), y up from
/// the leg openings.
pub(crate) struct BottomSpec {
    /// Height of the front waist's centre (the outseam length).
    waist_y: f64,
    /// Half the flat waist width.
    waist_half: f64,
    /// Hip: height and half width.
    hip: [f64; 2],
    /// Crotch height (waist_y − front rise).
    crotch_y: f64,
    /// Leg opening: inner and outer corner x.
    hem_inner: f64,
    hem_outer: f64,
    /// How much higher the back waist rises at the centre seam.
    back_rise: f64,
    /// Label rows: heights from the waist down to `label_bottom`, `label_cols` per row.
    label_rows: usize,
    label_cols: usize,
    label_bottom: f64,
}

/// Jeans, size M: 80 cm waist, 100 cm hips, 27 cm front rise, 104 cm outseam, 77 cm inseam,
/// 38 cm leg openings. 40 labels: 8 rows × 5 from the waistband down to just below the knee
/// (44 cm above the hem) — the span that makes Fig. 7's ≈ 65 cm largest label distance.
pub(crate) const JEANS: BottomSpec = BottomSpec {
    waist_y: 1.04,
    waist_half: 0.20,
    hip: [0.84, 0.25],
    crotch_y: 0.77,
    hem_inner: 0.065,
    hem_outer: 0.255,
    back_rise: 0.03,
    label_rows: 8,
    label_cols: 5,
    label_bottom: 0.44,
};

/// Shorts, size M: 82 cm waist, 106 cm hips, 26 cm front rise, 45 cm outseam, 19 cm inseam,
/// 50 cm leg openings. 25 labels: 5 rows × 5 from the waistband to 1.5 cm above the hem.
pub(crate) const SHORTS: BottomSpec = BottomSpec {
    waist_y: 0.45,
    waist_half: 0.205,
    hip: [0.25, 0.265],
    crotch_y: 0.19,
    hem_inner: 0.045,
    hem_outer: 0.295,
    back_rise: 0.03,
    label_rows: 5,
    label_cols: 5,
    label_bottom: 0.015,
};

fn bottom(s: &BottomSpec, p: &Proportions) -> Pattern {
    // Heights below the crotch scale with the legs' length, those above it with the body's.
    let crotch_y = s.crotch_y * p.limb_length;
    let up = |y: f64| {
        if y <= s.crotch_y {
            y * p.limb_length
        } else {
            // = crotch_y + (y − s.crotch_y)·length, in the form that is exact at factors 1.
            y * p.length + s.crotch_y * (p.limb_length - p.length)
        }
    };
    let waist_y = up(s.waist_y);
    let back_rise = s.back_rise * p.length;
    let k = [0.0, crotch_y];
    let hi = [s.hem_inner * p.limb_width, 0.0];
    let ho = [s.hem_outer * p.limb_width, 0.0];
    let hip = [s.hip[1] * p.width, up(s.hip[0])];
    let ws = [s.waist_half * p.width * p.waist, waist_y];
    let leg = |name: &str, layer: Layer, centre_y: f64| {
        let wc = [0.0, centre_y];
        Panel::new(
            name,
            layer,
            vec![
                line("centre", wc, k),
                line("inseam", k, hi),
                line("hem", hi, ho),
                polyline("outseam", &[ho, hip, ws]),
                line("waist", ws, wc),
            ],
        )
    };
    let fr = leg("front_right", Layer::Front, waist_y);
    let br = leg("back_right", Layer::Back, waist_y + back_rise);
    let fl = fr.mirrored("front_left");
    let bl = br.mirrored("back_left");
    let seam = |pa: &str, e: &'static str, pb: &str| Seam {
        a: (pa.to_string(), e),
        b: (pb.to_string(), e),
    };
    let seams = vec![
        seam("front_right", "centre", "front_left"),
        seam("back_right", "centre", "back_left"),
        seam("front_right", "inseam", "back_right"),
        seam("front_right", "outseam", "back_right"),
        seam("front_left", "inseam", "back_left"),
        seam("front_left", "outseam", "back_left"),
    ];
    let inner_x = |y: f64| {
        if y >= k[1] {
            0.0
        } else {
            hi[0] * (k[1] - y) / k[1]
        }
    };
    let outer_x = |y: f64| {
        if y <= hip[1] {
            ho[0] + (hip[0] - ho[0]) * y / hip[1]
        } else {
            hip[0] + (ws[0] - hip[0]) * (y - hip[1]) / (ws[1] - hip[1])
        }
    };
    let mut labels = Vec::new();
    for r in 0..s.label_rows {
        let bottom = up(s.label_bottom);
        let y = waist_y + (bottom - waist_y) * r as f64 / (s.label_rows - 1) as f64;
        let (x0, x1) = (inner_x(y), outer_x(y));
        for c in 0..s.label_cols {
            let x = x0 + (x1 - x0) * c as f64 / (s.label_cols - 1) as f64;
            labels.push(LabelSite {
                panel: "front_right".into(),
                at: [x, y],
            });
        }
    }
    Pattern {
        panels: vec![fr, fl, br, bl],
        seams,
        openings: vec!["waist", "right leg opening", "left leg opening"],
        labels,
    }
}

/// Towel, size M: a 50 cm × 90 cm single sheet centred on the origin. 12 labels on a 3 × 4 grid
/// over the quadrant x ≥ 0, y ≥ 0 (corner, edge midpoints, centre included).
fn towel(width: f64, length: f64) -> Pattern {
    let (hx, hy) = (width / 2.0, length / 2.0);
    let sheet = Panel::new(
        "towel",
        Layer::Single,
        vec![
            line("bottom", [-hx, -hy], [hx, -hy]),
            line("right", [hx, -hy], [hx, hy]),
            line("top", [hx, hy], [-hx, hy]),
            line("left", [-hx, hy], [-hx, -hy]),
        ],
    );
    let mut labels = Vec::new();
    for r in (0..4).rev() {
        for c in 0..3 {
            labels.push(LabelSite {
                panel: "towel".into(),
                at: [hx * c as f64 / 2.0, hy * r as f64 / 3.0],
            });
        }
    }
    Pattern {
        panels: vec![sheet],
        seams: Vec::new(),
        openings: vec!["edge"],
        labels,
    }
}
