//! Smoothing the motion parameters of [`super::pose`] over time: the online One-Euro filter
//! (Casiez et al. 2012, the usual choice for live hand tracking) and an offline zero-lag
//! local regression (a Savitzky-Golay filter with Gaussian weights, for recorded clips). Both
//! work on channel groups (the wrist, the palm quaternion, each bone direction) and take the
//! frame times, so uneven timestamps are handled.

use glam::{Mat3, Vec3};

use super::MotionError;

/// The One-Euro filter's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroOptions {
    /// Cutoff frequency at rest (Hz): lower is smoother and laggier when still.
    pub min_cutoff_hz: f32,
    /// How fast the cutoff rises with speed (per channel unit: hand lengths or radians):
    /// higher is less laggy in fast moves.
    pub beta: f32,
    /// Cutoff of the speed estimate (Hz).
    pub d_cutoff_hz: f32,
}

impl Default for OneEuroOptions {
    fn default() -> Self {
        OneEuroOptions {
            min_cutoff_hz: 2.0,
            beta: 1.0,
            d_cutoff_hz: 1.0,
        }
    }
}

/// The offline smoother's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfflineOptions {
    /// Standard deviation of the Gaussian weights (seconds); the window is ±3 of them.
    pub sigma_s: f32,
    /// Degree of the local polynomial (0: a plain Gaussian, 1 or 2: Savitzky-Golay-like,
    /// which keeps the peaks of a motion and has no bias at the clip's ends).
    pub degree: usize,
}

impl Default for OfflineOptions {
    fn default() -> Self {
        OfflineOptions {
            sigma_s: 0.2,
            degree: 2,
        }
    }
}

/// The first-order low-pass smoothing factor for `cutoff_hz` over a step `dt` (seconds).
fn lowpass_alpha(cutoff_hz: f32, dt: f32) -> f32 {
    let tau = 1.0 / (std::f32::consts::TAU * cutoff_hz);
    1.0 / (1.0 + tau / dt)
}

/// Checks that `times` increase and the options are usable.
fn check(times: &[f32], what: &[(&'static str, f32)]) -> Result<(), MotionError> {
    for &(name, value) in what {
        if !(value.is_finite() && value >= 0.0) {
            return Err(MotionError::BadParameter {
                name,
                expected: "a finite number ≥ 0",
                value,
            });
        }
    }
    for (i, w) in times.windows(2).enumerate() {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err(MotionError::TimesNotIncreasing {
                frame: i + 1,
                t: w[1],
                previous: w[0],
            });
        }
    }
    Ok(())
}

/// The One-Euro filter run forwards over `signal` (frames × channels) at `times`. Each
/// group `(start, len)` of channels shares one adaptive cutoff, from the norm of its
/// filtered velocity, so a vector is filtered as a whole.
pub fn one_euro<const C: usize>(
    signal: &[[f32; C]],
    times: &[f32],
    groups: &[(usize, usize)],
    opts: &OneEuroOptions,
) -> Result<Vec<[f32; C]>, MotionError> {
    check(
        times,
        &[("min cutoff", opts.min_cutoff_hz), ("beta", opts.beta)],
    )?;
    if opts.min_cutoff_hz <= 0.0 || opts.d_cutoff_hz <= 0.0 {
        return Err(MotionError::BadParameter {
            name: "cutoff",
            expected: "above 0 Hz",
            value: opts.min_cutoff_hz.min(opts.d_cutoff_hz),
        });
    }
    let Some(first) = signal.first() else {
        return Ok(Vec::new());
    };
    let mut out = vec![*first];
    let mut x_hat = *first;
    let mut dx_hat = [0.0f32; C];
    for i in 1..signal.len().min(times.len()) {
        let dt = times[i] - times[i - 1];
        let x = &signal[i];
        let a_d = lowpass_alpha(opts.d_cutoff_hz, dt);
        for &(s, n) in groups {
            let mut speed2 = 0.0;
            for k in s..s + n {
                let dx = (x[k] - x_hat[k]) / dt;
                dx_hat[k] += a_d * (dx - dx_hat[k]);
                speed2 += dx_hat[k] * dx_hat[k];
            }
            let cutoff = opts.min_cutoff_hz + opts.beta * speed2.sqrt();
            let a = lowpass_alpha(cutoff, dt);
            for k in s..s + n {
                x_hat[k] += a * (x[k] - x_hat[k]);
            }
        }
        out.push(x_hat);
    }
    Ok(out)
}

/// The weights that give the local polynomial fit at `times[i]`: the value there is
/// `Σ_k h_k · y_k` over the returned `(k, h_k)`. Weighted least squares with Gaussian
/// weights `w_k = exp(−u_k²/2)`, `u_k = (t_k − t_i)/σ`, on the basis `1, u, u²` (up to
/// `degree`): `h_k = w_k φ_kᵀ A⁻¹ e₀` with `A = Σ w_k φ_k φ_kᵀ`. A degree the window cannot
/// support (too few frames, near the ends of a short clip) is lowered.
fn local_fit_weights(times: &[f32], i: usize, sigma: f32, degree: usize) -> Vec<(usize, f32)> {
    let reach = 3.0 * sigma;
    let t0 = times[i];
    let lo = times[..i]
        .iter()
        .rposition(|&t| t0 - t > reach)
        .map_or(0, |k| k + 1);
    let hi = times[i..]
        .iter()
        .position(|&t| t - t0 > reach)
        .map_or(times.len(), |k| i + k);
    let window: Vec<(usize, f32, Vec3)> = (lo..hi)
        .map(|k| {
            let u = (times[k] - t0) / sigma;
            (k, (-0.5 * u * u).exp(), Vec3::new(1.0, u, u * u))
        })
        .collect();
    for d in (0..=degree.min(2)).rev() {
        let mask = |v: Vec3| {
            Vec3::new(
                v.x,
                if d >= 1 { v.y } else { 0.0 },
                if d >= 2 { v.z } else { 0.0 },
            )
        };
        let mut a = Mat3::ZERO;
        for &(_, w, phi) in &window {
            let p = mask(phi);
            a += Mat3::from_cols(p * p.x, p * p.y, p * p.z) * w;
        }
        // Unused basis functions get an identity row so that A stays invertible.
        if d < 2 {
            a.z_axis.z = 1.0;
        }
        if d < 1 {
            a.y_axis.y = 1.0;
        }
        // A well-conditioned A has a determinant of order one (u is in units of σ).
        if a.determinant().abs() < 1e-6 {
            continue;
        }
        let z = a.inverse() * Vec3::X;
        return window
            .iter()
            .map(|&(k, w, phi)| (k, w * mask(phi).dot(z)))
            .collect();
    }
    vec![(i, 1.0)]
}

/// The offline zero-lag smoother over `signal` (frames × channels) at `times`: a local
/// polynomial fit around each frame, using frames on both sides.
pub fn offline<const C: usize>(
    signal: &[[f32; C]],
    times: &[f32],
    opts: &OfflineOptions,
) -> Result<Vec<[f32; C]>, MotionError> {
    check(times, &[("sigma", opts.sigma_s)])?;
    let n = signal.len().min(times.len());
    if opts.sigma_s == 0.0 {
        return Ok(signal[..n].to_vec());
    }
    Ok((0..n)
        .map(|i| {
            let mut y = [0.0f32; C];
            for (k, h) in local_fit_weights(times, i, opts.sigma_s, opts.degree) {
                for (c, v) in y.iter_mut().zip(&signal[k]) {
                    *c += h * v;
                }
            }
            y
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn ramp_times(n: usize) -> Vec<f32> {
        (0..n).map(|i| i as f32 / 30.0).collect()
    }

    #[test]
    fn offline_keeps_a_parabola_to_the_ends() {
        let t = ramp_times(40);
        let s: Vec<[f32; 1]> = t.iter().map(|&x| [1.0 + 2.0 * x - 3.0 * x * x]).collect();
        let out = offline(&s, &t, &OfflineOptions::default()).expect("smooths");
        for (a, b) in out.iter().zip(&s) {
            assert_relative_eq!(a[0], b[0], epsilon = 1e-3);
        }
    }

    #[test]
    fn one_euro_holds_a_constant_and_follows_a_step() {
        let t = ramp_times(60);
        let s: Vec<[f32; 2]> = (0..60)
            .map(|i| [2.0, if i < 10 { 0.0 } else { 1.0 }])
            .collect();
        let out = one_euro(&s, &t, &[(0, 2)], &OneEuroOptions::default()).expect("filters");
        assert_relative_eq!(out[59][0], 2.0, epsilon = 1e-6);
        assert!(out[59][1] > 0.95 && out[11][1] < 1.0);
    }

    #[test]
    fn bad_times_are_an_error() {
        let s = vec![[0.0f32; 1]; 3];
        let r = offline(&s, &[0.0, 0.1, 0.1], &OfflineOptions::default());
        assert!(matches!(
            r,
            Err(MotionError::TimesNotIncreasing { frame: 2, .. })
        ));
    }
}
