//! A whole fit: the hypotheses (or the given keypoints), the pose phase, then the full fit
//! with the shape code, under the time limit.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use rayon::prelude::*;

use crate::fit::error::FitError;
use crate::fit::shared::cloud::Cloud;
use crate::fit::shared::energy::Hints;
use crate::fit::shared::fitter::Fitter;
use crate::fit::shared::optimise::{Descent, Start, Steps};
use crate::fit::shared::options::{FitOptions, Task};
use crate::fit::shared::params::{self, Parameterisation, Params};
use crate::fit::shared::report::{FitResult, Progress, StageClock};
use crate::hand::Hand;
use crate::skeleton::kinematics::{Articulation, NamedPose};

/// A finger alternative whose six angles all lie within this of the finger's (rad, about
/// 11°) is not tried: it would descend into the same configuration.
const SAME_FINGER_RAD: f32 = 0.2;

/// Neighbouring fingers (index 1 to pinky 4) whose angles the finger search also tries
/// swapped: two curled neighbours can end on each other's surface, a configuration neither
/// can leave alone (docs/fitting.md has the scans that showed it).
const SWAPPED_PAIRS: [(usize, usize); 3] = [(1, 2), (2, 3), (3, 4)];

/// A starting point: its label, its parameterisation and parameters.
type Hypothesis = (String, Parameterisation, Params);

/// A hypothesis after its descent: its data energy, where it ended, and the descent's
/// nearest-point hints ([`crate::fit::shared::optimise::Descent::hints`]).
type Scored = (f32, Hypothesis, Hints);

/// Runs `work` on each of `jobs` side by side on the thread pool, passing their progress on to
/// `progress` from this thread as steps `done + 1, done + 2, …` of a `stage` of `total`; a
/// `false` from `progress` cancels them all. The results come in the jobs' order.
fn in_parallel<J: Send, T: Send>(
    jobs: Vec<J>,
    stage: &'static str,
    done: usize,
    total: usize,
    progress: &mut dyn FnMut(&Progress) -> bool,
    work: impl Fn(J, &mut dyn FnMut(&Progress) -> bool) -> T + Sync,
) -> Result<Vec<T>, FitError> {
    // A job's k-th reported step (counted over all the jobs) as a step of the stage.
    let renumber = |k: usize, p: Progress| Progress {
        stage,
        step: (done + k).min(total.saturating_sub(1)),
        steps: total,
        ..p
    };
    if rayon::current_thread_index().is_some() {
        // Already on the pool (a caller fitting several clouds at once): waiting here for
        // the pool could leave no thread to run the jobs, so they run one after another.
        let (mut k, mut stopped) = (0, false);
        let mut out = Vec::with_capacity(jobs.len());
        for job in jobs {
            let mut report = |p: &Progress| {
                stopped = stopped || !progress(&renumber(k, p.clone()));
                k += 1;
                !stopped
            };
            out.push(work(job, &mut report));
            if stopped {
                return Err(FitError::Cancelled);
            }
        }
        return Ok(out);
    }
    let cancelled = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Progress>();
    std::thread::scope(|scope| {
        let workers = scope.spawn(|| {
            jobs.into_par_iter()
                .map_with(tx, |tx, job| {
                    let mut report = |p: &Progress| {
                        if cancelled.load(Ordering::Relaxed) {
                            return false;
                        }
                        let _ = tx.send(p.clone());
                        true
                    };
                    work(job, &mut report)
                })
                .collect::<Vec<T>>()
        });
        // The channel closes when the last job is done. Once cancelled, what the jobs had
        // already sent is drained without being reported.
        for (k, p) in rx.iter().enumerate() {
            if !cancelled.load(Ordering::Relaxed) && !progress(&renumber(k, p)) {
                cancelled.store(true, Ordering::Relaxed);
            }
        }
        let out = workers
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        if cancelled.load(Ordering::Relaxed) {
            Err(FitError::Cancelled)
        } else {
            Ok(out)
        }
    })
}

/// The first `n` of `ranked` (best first) whose hands point in different directions (wrist
/// to middle knuckle more than 60° apart): a second start the same way round as the first
/// would end in the same place.
fn distinct_starts(ranked: Vec<Scored>, n: usize) -> Vec<Scored> {
    let direction = |(_, param, q): &Hypothesis| {
        param
            .keypoints(q)
            .ok()
            .map(|kp| (kp[9] - kp[0]).normalize_or_zero())
    };
    let mut out: Vec<Scored> = Vec::with_capacity(n);
    let mut taken: Vec<glam::Vec3> = Vec::new();
    for (e, h, hints) in ranked {
        if out.len() == n {
            break;
        }
        let d = direction(&h).unwrap_or(glam::Vec3::ZERO);
        if out.is_empty() || taken.iter().all(|t| t.dot(d) < 0.5) {
            taken.push(d);
            out.push((e, h, hints));
        }
    }
    out
}

/// Finger `f`'s alternatives from `q`: its six angles set to each of `families`' (parameters
/// of the flat, relaxed and fist poses), but for any within [`SAME_FINGER_RAD`] of them on
/// every angle, which would start in the same basin.
fn finger_tries(q: &Params, families: &[Params; 3], f: usize) -> Vec<Params> {
    let a = params::angle_index(f, 0);
    families
        .iter()
        .map(|alt| {
            let mut qf = *q;
            qf[a..a + 6].copy_from_slice(&alt[a..a + 6]);
            qf
        })
        .filter(|qf| (a..a + 6).any(|i| (qf[i] - q[i]).abs() > SAME_FINGER_RAD))
        .collect()
}

/// `q` with each pair of [`SWAPPED_PAIRS`] exchanging its six angles, but for pairs already
/// within [`SAME_FINGER_RAD`] of each other on every angle.
fn swap_tries(q: &Params) -> Vec<Params> {
    SWAPPED_PAIRS
        .iter()
        .map(|&(f0, f1)| (params::angle_index(f0, 0), params::angle_index(f1, 0)))
        .filter(|&(a, b)| (0..6).any(|k| (q[a + k] - q[b + k]).abs() > SAME_FINGER_RAD))
        .map(|(a, b)| {
            let mut qs = *q;
            for k in 0..6 {
                (qs[a + k], qs[b + k]) = (q[b + k], q[a + k]);
            }
            qs
        })
        .collect()
}

/// `progress` as seen by the `k`-th of `n` starts fitted one after another: each stage's steps
/// counted over all `n`, so that a progress bar runs on instead of starting again.
fn of_start<'a>(
    k: usize,
    n: usize,
    progress: &'a mut dyn FnMut(&Progress) -> bool,
) -> impl FnMut(&Progress) -> bool + 'a {
    move |p| {
        progress(&Progress {
            step: k * p.steps + p.step,
            steps: n * p.steps,
            ..p.clone()
        })
    }
}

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
        let mut clock = StageClock::start();
        let mut tracked = |p: &Progress| {
            clock.tick(p.stage);
            progress(p)
        };
        let progress: &mut dyn FnMut(&Progress) -> bool = &mut tracked;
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
        let task = Task {
            cloud,
            opts,
            deadline,
        };
        let gamma0 = if self.surface.has_shape_code() {
            self.mean_gamma.clone()
        } else {
            Vec::new()
        };
        let starts: Vec<(Hypothesis, Hints)> = match &opts.keypoints {
            Some(kp) => {
                let kp = kp.map(|p| opts.hand.mirror_point(p));
                let (param, q, _) = Parameterisation::from_keypoints(&self.rest, &kp)?;
                vec![(("keypoints".to_string(), param, q), Vec::new())]
            }
            None => self.search_starts(cloud, opts, deadline, progress)?,
        };
        // Each start is fitted in full and the lowest energy kept.
        let mut best: Option<FitResult> = None;
        let count = starts.len();
        for (k, ((label, param, q), hints)) in starts.into_iter().enumerate() {
            let progress = &mut of_start(k, count, progress);
            let from = Start {
                param: &param,
                q,
                gamma: gamma0.clone(),
                hints,
            };
            let r = self.fit_from(&task, label, from, progress)?;
            if best
                .as_ref()
                .is_none_or(|b| r.terms.data() < b.terms.data())
            {
                best = Some(r);
            }
        }
        let mut result = best.expect("at least one start was fitted");
        result.seconds = start.elapsed().as_secs_f32();
        result.stages = clock.finish();
        Ok(result)
    }

    /// The starts a fit without keypoints goes on from: the hypotheses from the cloud's
    /// principal axes by successive halving, the best few each with its fingers tried in the
    /// other pose families' angles.
    fn search_starts(
        &self,
        cloud: &Cloud,
        opts: &FitOptions,
        deadline: Instant,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<Vec<(Hypothesis, Hints)>, FitError> {
        let choosing = FitOptions {
            samples: opts.hypothesis_samples,
            model_stride: opts.hypothesis_model_stride,
            ..opts.clone()
        };
        let opts = &choosing;
        let task = Task {
            cloud,
            opts,
            deadline,
        };
        // Successive halving: every hypothesis a few steps, then only the most
        // promising ones the rest of the way, each stage's descents side by side.
        let hyps = self.hypotheses(cloud, opts.viewpoint);
        let n = opts.hypothesis_iterations;
        let probe = opts.hypothesis_probe.clamp(1, n.max(1));
        let kept = opts.hypotheses_kept.max(1);
        let total = hyps.len() * probe + kept.min(hyps.len()) * (n - probe);
        // Each hypothesis follows one schedule of n steps (the cosine decay continues
        // where the probe stopped).
        let run = |(label, param, q): Hypothesis,
                   hints: Hints,
                   from: usize,
                   to: usize,
                   report: &mut dyn FnMut(&Progress) -> bool| {
            let steps = Steps {
                from,
                to,
                total: n,
                pose_phase: n,
                give_up: None,
                stage: "hypotheses",
            };
            let start = Start {
                param: &param,
                q,
                gamma: Vec::new(),
                hints,
            };
            let r = self.descend(&task, &self.lbs, start, steps, report);
            r.map(|d| (d.terms.data(), (label, param, d.q), d.hints))
        };
        let probed = in_parallel(hyps, "hypotheses", 0, total, progress, |h, report| {
            run(h, Vec::new(), 0, probe, report)
        })?;
        let mut scored: Vec<Scored> = probed.into_iter().filter_map(Result::ok).collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        scored.truncate(kept);
        let done = total - scored.len() * (n - probe);
        let finished = if n > probe {
            in_parallel(
                scored,
                "hypotheses",
                done,
                total,
                progress,
                |(e0, h, hints), report| {
                    run(h.clone(), hints, probe, n, report).unwrap_or((e0, h, Vec::new()))
                },
            )?
        } else {
            scored
        };
        let mut finished = finished;
        finished.sort_by(|a, b| a.0.total_cmp(&b.0));
        let finished = distinct_starts(finished, opts.final_starts.max(1));
        if finished.is_empty() {
            return Err(FitError::Input {
                name: "fit".into(),
                problem: "no initial hypothesis could be evaluated".into(),
            });
        }
        let count = finished.len();
        let mut starts = Vec::with_capacity(count);
        for (k, (e, (label, param, q), hints)) in finished.into_iter().enumerate() {
            let progress = &mut of_start(k, count, progress);
            let from = Start {
                param: &param,
                q,
                gamma: Vec::new(),
                hints,
            };
            let (q, hints) = self.refine_fingers(&task, from, e, progress)?;
            starts.push(((label, param, q), hints));
        }
        Ok(starts)
    }

    /// Per finger, tries the other pose families' angles from `q` (energy `e_best`): a curled
    /// finger read as a straight one is a local minimum the descent cannot leave. The three
    /// run side by side (but for any within [`SAME_FINGER_RAD`] of the finger's angles); the
    /// best one that lowers the energy is kept. Then the same for neighbouring fingers'
    /// angles swapped ([`SWAPPED_PAIRS`]). `hints` (the start's
    /// nearest-point hints) start every alternative's searches; the kept state's come back.
    fn refine_fingers(
        &self,
        task: &Task,
        start: Start,
        mut e_best: f32,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<(Params, Hints), FitError> {
        let opts = task.opts;
        let Start {
            param,
            mut q,
            mut hints,
            ..
        } = start;
        let n = opts.finger_iterations;
        let families = [NamedPose::Flat, NamedPose::Relaxed, NamedPose::Fist].map(|pose| {
            let mut qa = q;
            param.set_articulation(&mut qa, &pose.articulation(&Articulation::of(&self.rest)));
            qa
        });
        // Each finger alone against the three families, then each neighbour pair swapped.
        let total = (5 * 3 + SWAPPED_PAIRS.len()) * n;
        for f in 0..=5 {
            let tries = if f < 5 {
                finger_tries(&q, &families, f)
            } else {
                swap_tries(&q)
            };
            let done = f * 3 * n;
            let results = in_parallel(tries, "fingers", done, total, progress, |qf, report| {
                let start = Start {
                    param,
                    q: qf,
                    gamma: Vec::new(),
                    hints: hints.clone(),
                };
                let steps = Steps {
                    give_up: opts.finger_give_up.map(|r| (n / 3, r * e_best)),
                    ..Steps::all(n, n, "fingers")
                };
                self.descend(task, &self.lbs, start, steps, report)
            })?;
            for d in results.into_iter().filter_map(Result::ok) {
                if d.terms.data() < e_best {
                    (e_best, q, hints) = (d.terms.data(), d.q, d.hints);
                }
            }
        }
        Ok((q, hints))
    }

    /// The fit itself from a start (`label`, `param`, `q`, γ, and the nearest-point `hints` of
    /// the descent that found it): coarse to fine, most steps on the coarse canonical mesh, the
    /// last ones on the fine. The result's `seconds` and `stages` are left for
    /// [`Fitter::fit`], which times the whole fit.
    fn fit_from(
        &self,
        task: &Task,
        label: String,
        start: Start,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<FitResult, FitError> {
        let opts = task.opts;
        let Start {
            param,
            mut q,
            mut gamma,
            mut hints,
        } = start;
        let steps = opts.iterations;
        let pose_phase = steps * 3 / 10;
        let mut first = 0;
        let mut fit_iterations = 0;
        if let Some(coarse) = &self.coarse {
            first = steps * 6 / 10;
            let start = Start {
                param,
                q,
                gamma,
                hints,
            };
            let coarse_steps = Steps {
                from: 0,
                to: first,
                total: steps,
                pose_phase,
                give_up: None,
                stage: "fit, coarse",
            };
            let d = self.descend(task, coarse, start, coarse_steps, progress)?;
            (q, gamma, fit_iterations, hints) = (d.q, d.gamma, d.steps, d.hints);
            if d.timed_out {
                first = steps;
            }
        }
        let Descent {
            q,
            gamma,
            terms,
            steps: iterations,
            timed_out,
            ..
        } = self.descend(
            task,
            &self.surface,
            Start {
                param,
                q,
                gamma,
                hints,
            },
            Steps {
                from: first.min(steps.saturating_sub(1)),
                to: steps,
                total: steps,
                pose_phase,
                give_up: None,
                stage: "fit",
            },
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
            seconds: 0.0,
            hypothesis: label,
            timed_out,
            stages: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::fit::shared::report::Terms;
    use crate::skeleton::NUM_KEYPOINTS;

    /// A job of three steps that returns ten times its number (or `None` once cancelled).
    fn job(k: usize, report: &mut dyn FnMut(&Progress) -> bool) -> Option<usize> {
        for step in 0..3 {
            let p = Progress {
                stage: "job",
                step,
                steps: 3,
                terms: Terms::default(),
                keypoints: [Vec3::ZERO; NUM_KEYPOINTS],
                gamma: Vec::new(),
            };
            if !report(&p) {
                return None;
            }
        }
        Some(k * 10)
    }

    #[test]
    fn jobs_side_by_side_keep_their_order_report_every_step_and_cancel() {
        let run = || {
            let mut seen = Vec::new();
            let out = in_parallel(
                (0..4).collect(),
                "stage",
                5,
                17,
                &mut |p| {
                    seen.push((p.stage, p.step, p.steps));
                    true
                },
                job,
            );
            (out.ok(), seen)
        };
        let (out, seen) = run();
        assert_eq!(out, Some(vec![Some(0), Some(10), Some(20), Some(30)]));
        let steps: Vec<usize> = seen.iter().map(|s| s.1).collect();
        assert_eq!(steps, (5..17).collect::<Vec<_>>());
        assert!(seen.iter().all(|s| s.0 == "stage" && s.2 == 17));
        // On a pool already busy with this caller, the jobs run in turn instead of waiting.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(pool.install(run), (out, seen));
        // A `false` from the progress callback cancels them all.
        let mut calls = 0;
        let cancelled = in_parallel(
            (0..4).collect(),
            "stage",
            0,
            12,
            &mut |_| {
                calls += 1;
                calls < 2
            },
            job,
        );
        assert!(matches!(cancelled, Err(FitError::Cancelled)));
    }

    /// The second of two starts counts its steps on from the first's.
    #[test]
    fn a_second_start_continues_the_count() {
        let mut seen = Vec::new();
        let mut record = |p: &Progress| {
            seen.push((p.step, p.steps));
            true
        };
        for k in 0..2 {
            job(k, &mut of_start(k, 2, &mut record));
        }
        assert_eq!(seen, (0..6).map(|s| (s, 6)).collect::<Vec<_>>());
    }

    /// Neighbouring fingers' angles are exchanged whole, the rest left alone, and a pair
    /// already alike is not tried; a finger's alternatives skip a family it is close to.
    #[test]
    fn finger_and_swap_tries_change_only_their_fingers() {
        let mut q = [0.0f32; params::DIM];
        for f in 0..5 {
            let a = params::angle_index(f, 0);
            for k in 0..6 {
                q[a + k] = 0.1 * f as f32 + 0.01 * k as f32;
            }
        }
        // Index and middle alike (0.1 apart), middle-ring and ring-pinky not.
        let (m, r) = (params::angle_index(2, 0), params::angle_index(3, 0));
        for k in 0..6 {
            q[r + k] += 0.5;
        }
        let tries = swap_tries(&q);
        assert_eq!(tries.len(), 2, "index-middle are alike");
        let swapped = &tries[0];
        for i in 0..params::DIM {
            let expect = if (m..m + 6).contains(&i) {
                q[i - m + r]
            } else if (r..r + 6).contains(&i) {
                q[i - r + m]
            } else {
                q[i]
            };
            assert_eq!(swapped[i], expect, "parameter {i}");
        }
        // A family equal to the finger is skipped; the others change that finger only.
        let mut far = q;
        far[m..m + 6].fill(1.5);
        let tries = finger_tries(&q, &[q, far, far], 2);
        assert_eq!(tries.len(), 2);
        for t in &tries {
            for i in 0..params::DIM {
                let inside = (m..m + 6).contains(&i);
                assert_eq!(t[i], if inside { 1.5 } else { q[i] }, "parameter {i}");
            }
        }
    }

    /// A second start is only taken when it points another way than the first.
    #[test]
    fn distinct_starts_skip_a_start_the_same_way_round() {
        let rest = crate::Template::bundled().expect("template").rest;
        let start = |turn: f32, label: &str| -> Scored {
            let param = Parameterisation::new(&rest).with_base(glam::Mat3::from_rotation_z(turn));
            let q = param.rest_params();
            (0.0, (label.to_string(), param, q), Vec::new())
        };
        let ranked = vec![
            start(0.0, "best"),
            start(0.2, "the same way, turned 11°"),
            start(std::f32::consts::PI, "turned round"),
        ];
        let labels =
            |v: Vec<Scored>| -> Vec<String> { v.into_iter().map(|(_, h, _)| h.0).collect() };
        assert_eq!(
            labels(distinct_starts(ranked.clone(), 2)),
            ["best", "turned round"]
        );
        assert_eq!(labels(distinct_starts(ranked, 1)), ["best"]);
        assert!(distinct_starts(Vec::new(), 2).is_empty());
    }
}
