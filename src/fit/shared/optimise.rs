//! The optimiser: Adam with per-parameter learning rates, and gradient descent from one
//! starting state (a pose phase that holds the palm and bone lengths, then everything).

use std::time::Instant;

use glam::Vec3;
use rand::SeedableRng;

use crate::fit::error::FitError;
use crate::fit::shared::energy::{At, DescentCache, Hints};
use crate::fit::shared::fitter::Fitter;
use crate::fit::shared::options::Task;
use crate::fit::shared::params::{DIM, Parameterisation, Params, shape_parameter};
use crate::fit::shared::report::Progress;
use crate::fit::shared::report::Terms;
use crate::fit::shared::surface::DiffSurface;
use crate::skeleton::NUM_KEYPOINTS;

/// Per-parameter Adam learning rates (units as in [`params`]).
pub(in crate::fit) fn learning_rates() -> Params {
    let mut lr = [0.0f32; DIM];
    for (i, l) in lr.iter_mut().enumerate() {
        *l = match i {
            0..3 => 0.02,
            3..6 => 1.5e-3,
            6 => 0.01,
            7..10 => 0.01,
            10..30 => 0.008,
            _ => 0.03,
        };
    }
    lr
}

/// Adam with per-parameter rates.
pub(in crate::fit) struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    pub(in crate::fit) fn new(n: usize) -> Adam {
        Adam {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }
    pub(in crate::fit) fn step(&mut self, x: &mut [f32], g: &[f32], lr: &dyn Fn(usize) -> f32) {
        self.t += 1;
        let (b1, b2) = (0.9f32, 0.999f32);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        for i in 0..x.len() {
            let gi = if g[i].is_finite() { g[i] } else { 0.0 };
            self.m[i] = b1 * self.m[i] + (1.0 - b1) * gi;
            self.v[i] = b2 * self.v[i] + (1.0 - b2) * gi * gi;
            x[i] -= lr(i) * (self.m[i] / c1) / ((self.v[i] / c2).sqrt() + 1e-12);
        }
    }
}

/// Which steps of a schedule one descent runs: `from..to` of `total` (the learning rates'
/// cosine decay runs over all `total`), the shape held still for the first `pose_phase`, and
/// optionally `give_up = (k, e)`: stop after `k` steps if no step's data energy was below `e`
/// (a try that cannot win).
#[derive(Clone, Copy, Debug)]
pub(in crate::fit) struct Steps {
    pub(in crate::fit) from: usize,
    pub(in crate::fit) to: usize,
    pub(in crate::fit) total: usize,
    pub(in crate::fit) pose_phase: usize,
    pub(in crate::fit) give_up: Option<(usize, f32)>,
    /// The stage the steps are reported as.
    pub(in crate::fit) stage: &'static str,
}

impl Steps {
    /// All `n` steps of a schedule of `n`, reported as `stage`.
    pub(in crate::fit) fn all(n: usize, pose_phase: usize, stage: &'static str) -> Steps {
        Steps {
            from: 0,
            to: n,
            total: n,
            pose_phase,
            give_up: None,
            stage,
        }
    }

    /// Whether the descent stops before `step`, its data energy so far never below
    /// `best_data` (see `give_up`); never before its first step, which has no energy yet.
    fn gives_up(&self, step: usize, best_data: f32) -> bool {
        self.give_up
            .is_some_and(|(k, e)| step > self.from && step == self.from + k && best_data >= e)
    }
}

/// Where a descent starts: the parameters under their parameterisation, the shape code, and
/// the nearest-point hints of the descent that found them (or none).
pub(in crate::fit) struct Start<'a> {
    /// What the parameters mean.
    pub(in crate::fit) param: &'a Parameterisation,
    /// The parameters.
    pub(in crate::fit) q: Params,
    /// The shape code.
    pub(in crate::fit) gamma: Vec<f32>,
    /// The hints of the descent that found them.
    pub(in crate::fit) hints: Hints,
}

/// Where a descent ended: the best state seen, and what the next descent can start from.
pub(in crate::fit) struct Descent {
    /// The best parameters seen.
    pub(in crate::fit) q: Params,
    /// Their shape code.
    pub(in crate::fit) gamma: Vec<f32>,
    /// Their energy terms.
    pub(in crate::fit) terms: Terms,
    /// Steps run.
    pub(in crate::fit) steps: usize,
    /// Whether the deadline cut the descent short.
    pub(in crate::fit) timed_out: bool,
    /// Each model vertex's last nearest-point search: hints for a next descent on the same
    /// surface and cloud.
    pub(in crate::fit) hints: Hints,
}

impl Fitter {
    /// Gradient descent on `surface` from `start` over `steps`, its nearest-point searches
    /// started from the start's hints (a previous [`Descent`]'s on the same surface, or empty);
    /// returns the best state seen.
    pub(in crate::fit) fn descend(
        &self,
        task: &Task,
        surface: &DiffSurface,
        start: Start,
        steps: Steps,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<Descent, FitError> {
        let Task {
            cloud,
            opts,
            deadline,
        } = *task;
        let Start {
            param,
            q: q0,
            gamma: gamma0,
            hints,
        } = start;
        let stage = steps.stage;
        let lr = learning_rates();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
        // A descent posing throughout never moves the shape parameters.
        let shape_held = steps.pose_phase >= steps.to;
        let mut cache = DescentCache::with_hints(hints, shape_held);
        let (mut q, mut gamma) = (q0, gamma0);
        let mut adam_q = Adam::new(DIM);
        let mut adam_g = Adam::new(gamma.len());
        let mut best: Option<(f32, Params, Vec<f32>, Terms)> = None;
        let mut timed_out = false;
        let mut done = 0;
        let gamma_lr = 0.02
            * (self.mean_gamma.iter().map(|g| g * g).sum::<f32>()
                / self.mean_gamma.len().max(1) as f32)
                .sqrt()
                .max(0.05);
        let mut best_data = f32::INFINITY;
        for step in steps.from..steps.to {
            if Instant::now() > deadline {
                timed_out = true;
                break;
            }
            if steps.gives_up(step, best_data) {
                break;
            }
            let n = cloud.points.len();
            let samples = rand::seq::index::sample(&mut rng, n, opts.samples.min(n)).into_vec();
            let at = At {
                surface,
                param,
                q: &q,
                gamma: &gamma,
            };
            let Some(ev) = self.evaluate(at, task, &samples, &mut cache) else {
                // Left the valid region: go back to the best state with smaller steps.
                if let Some((_, bq, bg, _)) = &best {
                    q = *bq;
                    gamma = bg.clone();
                    adam_q = Adam::new(DIM);
                    continue;
                }
                return Err(FitError::Input {
                    name: "fit".into(),
                    problem: "the initial hand is not valid".into(),
                });
            };
            best_data = best_data.min(ev.terms.data());
            let e = ev.terms.total();
            if best.as_ref().is_none_or(|b| e < b.0) {
                best = Some((e, q, gamma.clone(), ev.terms));
            }
            done = step + 1 - steps.from;
            let kp = param.keypoints(&q).unwrap_or([Vec3::ZERO; NUM_KEYPOINTS]);
            let keep_going = progress(&Progress {
                stage,
                step,
                steps: steps.total,
                terms: ev.terms,
                keypoints: kp.map(|p| opts.hand.mirror_point(p)),
                gamma: gamma.clone(),
            });
            if !keep_going {
                return Err(FitError::Cancelled);
            }
            let t = step as f32 / steps.total.max(1) as f32;
            let decay = 0.1 + 0.9 * 0.5 * (1.0 + (std::f32::consts::PI * t).cos());
            let posing = step < steps.pose_phase;
            adam_q.step(&mut q, &ev.dq, &|i| {
                if posing && shape_parameter(i) {
                    0.0
                } else {
                    lr[i] * decay
                }
            });
            if opts.fit_shape && !posing && ev.dgamma.len() == gamma.len() {
                adam_g.step(&mut gamma, &ev.dgamma, &|_| gamma_lr * decay);
            }
        }
        let (_, q, gamma, terms) = best.ok_or_else(|| FitError::Input {
            name: "fit".into(),
            problem: "no fitting step could be evaluated".into(),
        })?;
        Ok(Descent {
            q,
            gamma,
            terms,
            steps: done,
            timed_out,
            hints: cache.into_hints(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A try gives up at its checkpoint only, and only when it never came below the bar.
    #[test]
    fn a_try_gives_up_at_its_checkpoint_when_still_above_the_bar() {
        let steps = Steps {
            from: 5,
            give_up: Some((10, 2.0)),
            ..Steps::all(30, 30, "test")
        };
        assert!(steps.gives_up(15, 2.0));
        assert!(steps.gives_up(15, f32::INFINITY));
        assert!(!steps.gives_up(15, 1.99));
        assert!(!steps.gives_up(14, 3.0) && !steps.gives_up(16, 3.0));
        assert!(!Steps::all(30, 30, "test").gives_up(10, 3.0));
        // A checkpoint at 0 (fewer than 3 finger steps) cannot stop a try before it starts.
        let at_once = Steps {
            give_up: Some((0, 2.0)),
            ..steps
        };
        assert!(!at_once.gives_up(5, f32::INFINITY));
    }
}
