// Temporary profiling helper (removed before hand-off).
use std::time::Instant;
fn main() {
    let (w, h) = (640usize, 480usize);
    let im: Vec<f32> = (0..w * h).map(|i| (((i % w) as f32 * 0.05).sin() * ((i / w) as f32 * 0.03).cos()) * 0.5 + 0.5).collect();
    for fast in [true, false] {
        for step in [4, 8] {
        let s = features::DenseSift::new(features::DsiftConfig { fast, step, ..Default::default() }).unwrap();
        let mut best = f64::MAX;
        for _ in 0..15 {
            let t = Instant::now();
            std::hint::black_box(s.extract(&im, w, h).unwrap());
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("fast={fast} step={step} best {:.2} ms", best * 1e3);
        }
    }
}
