//! Small optimisers on nalgebra: L-BFGS (two-loop recursion, Armijo
//! backtracking). (argmin's L-BFGS does not build for wasm32 here — its
//! `rand` → `getrandom` needs a target cfg flag.)

use nalgebra::DVector;

/// Minimises `f` from `x0` with forward-difference gradients; returns the
/// minimiser, its value, and the iterations taken. Every accepted step
/// decreases `f` (Armijo), so the result is never worse than `x0`. It
/// reports its share of `max_iterations` to [`crate::progress`] and stops
/// early when that is cancelled (the caller then calls
/// [`crate::progress::check`]).
pub fn lbfgs(
    f: &dyn Fn(&DVector<f64>) -> f64,
    x0: DVector<f64>,
    max_iterations: usize,
    tolerance: f64,
) -> (DVector<f64>, f64, usize) {
    let gradient = |x: &DVector<f64>, fx: f64| {
        let mut g = DVector::zeros(x.len());
        let mut probe = x.clone();
        for i in 0..x.len() {
            let h = 1e-6 * x[i].abs().max(1.0);
            probe[i] = x[i] + h;
            g[i] = (f(&probe) - fx) / h;
            probe[i] = x[i];
        }
        g
    };
    let memory = 8;
    let mut x = x0;
    let mut fx = f(&x);
    if !fx.is_finite() {
        return (x, fx, 0);
    }
    let mut g = gradient(&x, fx);
    let mut history: Vec<(DVector<f64>, DVector<f64>, f64)> = Vec::new();
    for iteration in 0..max_iterations {
        if crate::progress::report(iteration as f64 / max_iterations as f64).is_err() {
            return (x, fx, iteration);
        }
        // Two-loop recursion: d = −H g.
        let mut q = g.clone();
        let mut alphas = Vec::with_capacity(history.len());
        for (s, y, rho) in history.iter().rev() {
            let alpha = rho * s.dot(&q);
            q -= y * alpha;
            alphas.push(alpha);
        }
        if let Some((s, y, _)) = history.last() {
            q *= s.dot(y) / y.dot(y);
        }
        for ((s, y, rho), alpha) in history.iter().zip(alphas.iter().rev()) {
            let beta = rho * y.dot(&q);
            q += s * (alpha - beta);
        }
        let mut direction = -q;
        if direction.dot(&g) >= 0.0 {
            direction = -g.clone(); // not a descent direction: steepest descent
            history.clear();
        }
        let slope = direction.dot(&g);
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let candidate = &x + &direction * step;
            let fc = f(&candidate);
            if fc.is_finite() && fc <= fx + 1e-4 * step * slope {
                accepted = Some((candidate, fc));
                break;
            }
            step *= 0.5;
        }
        let Some((next, f_next)) = accepted else {
            return (x, fx, iteration);
        };
        let g_next = gradient(&next, f_next);
        let s = &next - &x;
        let y = &g_next - &g;
        let sy = s.dot(&y);
        if sy > 1e-12 {
            history.push((s, y, 1.0 / sy));
            if history.len() > memory {
                history.remove(0);
            }
        }
        let improvement = fx - f_next;
        x = next;
        fx = f_next;
        g = g_next;
        if improvement <= tolerance * fx.abs().max(1e-12) || g.amax() < 1e-10 {
            return (x, fx, iteration + 1);
        }
    }
    (x, fx, max_iterations)
}
