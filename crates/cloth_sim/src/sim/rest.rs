//! The rest test (module docs of [`super`], "At rest"): motion judged on the two-step average
//! positions over a window of steps. The criterion lives here alone.

use super::config::DrapeConfig;
use glam::DVec3;

/// Two-step speeds up to this multiple of `rest_speed` count as jitter inside a rest window;
/// above it the garment is visibly moving and the window starts again.
const REST_JITTER: f64 = 10.0;

/// The window of calm steps under way and the speed over the last complete one.
pub(crate) struct RestDetector {
    rest_speed: f64,
    window: usize,
    dt: f64,
    /// Calm steps in the window so far (0: no window open).
    calm: usize,
    /// The two-step average positions at the window's first step.
    window_start: Vec<DVec3>,
    window_speed: Option<f64>,
}

impl RestDetector {
    pub fn new(cfg: &DrapeConfig, n: usize) -> Self {
        Self {
            rest_speed: cfg.rest_speed,
            window: cfg.rest_steps,
            dt: cfg.dt,
            calm: 0,
            window_start: Vec::with_capacity(n),
            window_speed: None,
        }
    }

    /// Drops the window under way (the garment was moved on purpose).
    pub fn restart(&mut self) {
        self.calm = 0;
    }

    /// The largest net vertex speed over the last complete window, m/s.
    pub fn window_speed(&self) -> Option<f64> {
        self.window_speed
    }

    /// Feeds the step that ended at `x` and started at `x_prev` (`w`: inverse masses, 0 =
    /// held), with `travel2` the largest squared travel of a free vertex over this step and
    /// the one before. True when it completes a window over which the garment was at rest.
    pub fn observe(&mut self, x: &[DVec3], x_prev: &[DVec3], w: &[f64], travel2: f64) -> bool {
        if travel2.sqrt() / (2.0 * self.dt) >= REST_JITTER * self.rest_speed {
            self.calm = 0;
            return false;
        }
        let n = x.len();
        // The two-step average position of vertex i.
        let mid = |i: usize| (x[i] + x_prev[i]) * 0.5;
        if self.calm == 0 {
            self.window_start.clear();
            self.window_start.extend((0..n).map(mid));
        }
        self.calm += 1;
        if self.calm < self.window {
            return false;
        }
        let drift = (0..n)
            .filter(|&i| w[i] > 0.0)
            .map(|i| (mid(i) - self.window_start[i]).length_squared())
            .fold(0.0, f64::max)
            .sqrt();
        let speed = drift / ((self.calm - 1).max(1) as f64 * self.dt);
        self.window_speed = Some(speed);
        self.calm = 0;
        speed < self.rest_speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A still cloth is at rest once a window of `rest_steps` calm steps has passed; a step
    /// faster than the jitter bound starts the window again.
    #[test]
    fn a_window_of_calm_steps_is_rest() {
        let cfg = DrapeConfig {
            rest_steps: 5,
            ..DrapeConfig::default()
        };
        let x = vec![DVec3::new(0.0, 0.0, -0.1), DVec3::ZERO];
        let w = [1.0, 0.0];
        let mut rest = RestDetector::new(&cfg, 2);
        for _ in 0..4 {
            assert!(!rest.observe(&x, &x, &w, 0.0));
        }
        // Two-step travel of 1 mm in 2Δt: 30 mm/s, beyond ten times the rest speed.
        assert!(!rest.observe(&x, &x, &w, 1e-6));
        for _ in 0..4 {
            assert!(!rest.observe(&x, &x, &w, 0.0));
        }
        assert_eq!(rest.window_speed(), None);
        assert!(rest.observe(&x, &x, &w, 0.0));
        assert_eq!(rest.window_speed(), Some(0.0));
    }
}
