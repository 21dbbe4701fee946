//! Writes `assets/sample-session.json`: five demonstrations of one
//! handwriting-like stroke (a wave with a loop-free flourish), each with its
//! own speed profile, duration, size and a little tremor, sampled at 60 Hz as
//! the pointer would be. Run: `cargo run -p lfd-studio --example make_sample`.

use lfd_core::trajectory::{Demonstration, Stroke};
use lfd_studio::session::Content;
use lfd_studio::Session;

/// A small deterministic generator (no RNG dependency for one asset).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn main() {
    let mut rng = Lcg(2018);
    let variations = [
        (1.00, 1.00, 1.10, 0.0, 0.0),
        (1.06, 0.85, 1.25, 6.0, -5.0),
        (0.95, 1.20, 0.95, -5.0, 4.0),
        (1.03, 1.05, 1.40, 3.0, 8.0),
        (0.97, 0.92, 1.05, -7.0, -3.0),
    ];
    let mut demos = Vec::new();
    for (scale, warp, duration, dx, dy) in variations {
        let n = (duration * 60.0) as usize;
        let mut times = Vec::with_capacity(n);
        let mut pos = Vec::with_capacity(2 * n);
        for i in 0..n {
            let u = i as f64 / (n - 1) as f64;
            // Minimum-jerk progress, warped: each demo speeds up differently.
            let v: f64 = u.powf(warp);
            let s = 10.0 * v.powi(3) - 15.0 * v.powi(4) + 6.0 * v.powi(5);
            let x = -160.0 + 320.0 * s;
            let y = -70.0 * (std::f64::consts::TAU * s).sin()
                + 25.0 * (3.0 * std::f64::consts::PI * s).sin();
            times.push(u * duration);
            pos.push(scale * x + dx + 0.8 * rng.next());
            pos.push(scale * y + dy + 0.8 * rng.next());
        }
        let stroke = Stroke::new(2, times, pos).expect("finite, increasing samples");
        demos.push(Demonstration::single(stroke));
    }
    let session = Session {
        content: Content {
            demos: lfd_studio::session::shared_demos(demos),
            ..Content::default()
        },
        ..Session::default()
    };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/sample-session.json");
    std::fs::write(path, session.to_json() + "\n").expect("write the sample session");
    println!("wrote {path}");
}
