//! A whole fit: the hypotheses (or the given keypoints), the pose phase, then the full fit
//! with the shape code, under the time limit.

use std::time::Instant;

use super::cloud::Cloud;
use super::fitter::Fitter;
use super::optimise::Steps;
use super::options::{FitError, FitOptions};
use super::params::{self, Parameterisation, Params};
use super::report::{FitResult, Progress};
use crate::hand::Hand;
use crate::skeleton::kinematics::{Articulation, NamedPose};

impl Fitter {
    /// Fits the model to `cloud`. `progress` is called once per step; returning `false`
    /// cancels.
    pub fn fit(
        &self,
        cloud: &Cloud,
        opts: &FitOptions,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<FitResult, FitError> {
        let start = Instant::now();
        let deadline = start + opts.time_limit;
        let (mirrored, mirrored_opts);
        let (cloud, opts) = if opts.hand == Hand::Left {
            mirrored = cloud.mirrored()?;
            mirrored_opts = FitOptions {
                viewpoint: opts.viewpoint.map(|e| opts.hand.mirror_point(e)),
                ..opts.clone()
            };
            (&mirrored, &mirrored_opts)
        } else {
            (cloud, opts)
        };
        let gamma0 = if self.surface.has_shape_code() {
            self.mean_gamma.clone()
        } else {
            Vec::new()
        };
        let (label, param, q) = match &opts.keypoints {
            Some(kp) => {
                let kp = kp.map(|p| opts.hand.mirror_point(p));
                let (param, q, _) = Parameterisation::from_keypoints(&self.rest, &kp)?;
                ("keypoints".to_string(), param, q)
            }
            None => {
                // Successive halving: every hypothesis a few steps, then only the most
                // promising ones the rest of the way.
                let hyps = self.hypotheses(cloud, opts.viewpoint);
                let n = opts.hypothesis_iterations;
                let probe = opts.hypothesis_probe.clamp(1, n.max(1));
                let total = hyps.len() * probe + opts.hypotheses_kept * (n - probe);
                let mut done = 0;
                // Each hypothesis follows one 30-step schedule (the cosine decay continues
                // where the probe stopped).
                let mut run = |param: &Parameterisation, q: Params, from: usize, to: usize| {
                    let start = done;
                    let mut inner = |p: &Progress| {
                        progress(&Progress {
                            stage: "hypotheses",
                            step: start + p.step - from,
                            steps: total,
                            ..p.clone()
                        })
                    };
                    done += to - from;
                    self.descend(
                        &self.lbs,
                        param,
                        q,
                        Vec::new(),
                        cloud,
                        opts,
                        Steps {
                            from,
                            to,
                            total: n,
                            pose_phase: n,
                        },
                        deadline,
                        "hypotheses",
                        &mut inner,
                    )
                };
                let mut scored: Vec<(f32, String, Parameterisation, Params)> = Vec::new();
                for (label, param, q) in hyps {
                    match run(&param, q, 0, probe) {
                        Ok((q, _, terms, _, _)) => scored.push((terms.data(), label, param, q)),
                        Err(FitError::Cancelled) => return Err(FitError::Cancelled),
                        Err(_) if Instant::now() > deadline => break,
                        Err(_) => continue,
                    }
                }
                scored.sort_by(|a, b| a.0.total_cmp(&b.0));
                scored.truncate(opts.hypotheses_kept.max(1));
                let mut best: Option<(f32, String, Parameterisation, Params)> = None;
                for (e0, label, param, q) in scored {
                    let (e, q) = if n > probe {
                        match run(&param, q, probe, n) {
                            Ok((q, _, terms, _, _)) => (terms.data(), q),
                            Err(FitError::Cancelled) => return Err(FitError::Cancelled),
                            Err(_) => (e0, q),
                        }
                    } else {
                        (e0, q)
                    };
                    if best.as_ref().is_none_or(|b| e < b.0) {
                        best = Some((e, label, param, q));
                    }
                }
                let (mut e_best, label, param, mut q) = best.ok_or_else(|| FitError::Input {
                    name: "fit".into(),
                    problem: "no initial hypothesis could be evaluated".into(),
                })?;
                // Per finger, try the other pose families' angles (a curled finger read as a
                // straight one is a local minimum the descent cannot leave).
                let n = opts.hypothesis_iterations / 2;
                let families = [NamedPose::Flat, NamedPose::Relaxed, NamedPose::Fist].map(|pose| {
                    let mut qa = q;
                    param.set_articulation(
                        &mut qa,
                        &pose.articulation(&Articulation::of(&self.rest)),
                    );
                    qa
                });
                for f in 0..5 {
                    for (k, alt) in families.iter().enumerate() {
                        let mut qf = q;
                        let a = params::angle_index(f, 0);
                        qf[a..a + 6].copy_from_slice(&alt[a..a + 6]);
                        if qf == q {
                            continue;
                        }
                        let mut inner = |p: &Progress| {
                            progress(&Progress {
                                stage: "fingers",
                                step: (f * 3 + k) * n + p.step,
                                steps: 15 * n,
                                ..p.clone()
                            })
                        };
                        match self.descend(
                            &self.lbs,
                            &param,
                            qf,
                            Vec::new(),
                            cloud,
                            opts,
                            Steps::all(n, n),
                            deadline,
                            "fingers",
                            &mut inner,
                        ) {
                            Ok((qn, _, terms, _, _)) if terms.data() < e_best => {
                                e_best = terms.data();
                                q = qn;
                            }
                            Err(FitError::Cancelled) => return Err(FitError::Cancelled),
                            _ => {}
                        }
                    }
                }
                (label, param, q)
            }
        };
        // Coarse to fine: most steps on the coarse canonical mesh, the last ones on the fine.
        let steps = opts.iterations;
        let pose_phase = steps * 3 / 10;
        let mut q = q;
        let mut gamma = gamma0;
        let mut first = 0;
        let mut fit_iterations = 0;
        if let Some(coarse) = &self.coarse {
            first = steps * 6 / 10;
            let (qc, gc, _, n, timed_out) = self.descend(
                coarse,
                &param,
                q,
                gamma,
                cloud,
                opts,
                Steps {
                    from: 0,
                    to: first,
                    total: steps,
                    pose_phase,
                },
                deadline,
                "fit",
                progress,
            )?;
            (q, gamma, fit_iterations) = (qc, gc, n);
            if timed_out {
                first = steps;
            }
        }
        let (q, gamma, terms, iterations, timed_out) = self.descend(
            &self.surface,
            &param,
            q,
            gamma,
            cloud,
            opts,
            Steps {
                from: first.min(steps.saturating_sub(1)),
                to: steps,
                total: steps,
                pose_phase,
            },
            deadline,
            "fit",
            progress,
        )?;
        let iterations = iterations + fit_iterations;
        let kp = param.keypoints(&q)?;
        Ok(FitResult {
            keypoints: kp.map(|p| opts.hand.mirror_point(p)),
            hand: opts.hand,
            gamma: self.surface.has_shape_code().then_some(gamma),
            terms,
            iterations,
            seconds: start.elapsed().as_secs_f32(),
            hypothesis: label,
            timed_out,
        })
    }
}
