//! When the supervisor starts on a plateau (`method.supervisor.start_on_plateau`): the
//! in-training evaluations say when the robots stand but their forward speed has stopped
//! rising, and from the next iteration on the multipliers apply.
//!
//! Why a plateau and not a fixed iteration: on flat ground most runs of the default walk by
//! iteration 400–550 on their own, and switching the supervisor on earlier only redraws them
//! (seeds 6 and 7 needed 100 and 275 more iterations with it from iteration 400); about one run
//! in six stands, then creeps under the walking speed for a thousand iterations, and there a
//! multiplier that follows each robot's tracking error lifts the speed (docs/method.md,
//! docs/results/training-speed.md, session 23). A run that keeps gaining speed is left alone, so
//! up to its plateau it is the run without the rule, bit for bit.
//!
//! The detector knows only numbers: iterations, a survival rate and a speed per evaluation.

/// The rule's settings (part of `[method.supervisor]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlateauRule {
    /// An evaluation with at least this survival rate counts as standing; the rule watches the
    /// speed from the first one on.
    pub min_survival: f64,
    /// A speed above the best so far by more than this (m/s) is progress.
    pub min_gain_mps: f64,
    /// This many iterations without progress since standing or the last progress make a plateau.
    pub iterations: u64,
}

/// What the detector has seen, evaluation by evaluation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlateauDetector {
    /// Iteration of the first evaluation that stood.
    pub standing_since: Option<u64>,
    /// Best evaluated speed counted as progress, and the iteration it was seen at.
    pub best_mps: f64,
    pub last_progress_at: u64,
    /// Iteration of the evaluation that found the plateau (then the detector stops changing).
    pub found_at: Option<u64>,
}

impl PlateauDetector {
    /// Feeds the evaluation after `iteration`; true once a plateau has been found (at this
    /// evaluation or before). Evaluations must come in increasing iteration order.
    pub fn observe(&mut self, rule: &PlateauRule, iteration: u64, survival_rate: f64, speed_mps: f64) -> bool {
        if self.found_at.is_some() {
            return true;
        }
        match self.standing_since {
            None => {
                if survival_rate >= rule.min_survival {
                    self.standing_since = Some(iteration);
                    self.best_mps = speed_mps;
                    self.last_progress_at = iteration;
                }
            }
            Some(_) => {
                if speed_mps > self.best_mps + rule.min_gain_mps {
                    self.best_mps = speed_mps;
                    self.last_progress_at = iteration;
                }
                if iteration - self.last_progress_at >= rule.iterations {
                    self.found_at = Some(iteration);
                }
            }
        }
        self.found_at.is_some()
    }

    pub fn found(&self) -> bool {
        self.found_at.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: PlateauRule = PlateauRule { min_survival: 0.95, min_gain_mps: 0.05, iterations: 150 };

    fn run(evals: &[(u64, f64, f64)]) -> Option<u64> {
        let mut d = PlateauDetector::default();
        evals.iter().find(|&&(i, s, v)| d.observe(&RULE, i, s, v)).map(|e| e.0)
    }

    #[test]
    fn a_fallen_run_has_no_plateau_however_flat_its_speed() {
        let evals: Vec<_> = (1..=40).map(|k| (25 * k, 0.6, 0.2)).collect();
        assert_eq!(run(&evals), None);
    }

    #[test]
    fn a_standing_run_without_progress_starts_the_supervisor_after_the_window() {
        // Stands at 300, speed stuck near 0.1 (small wobbles under the gain do not count).
        let evals: Vec<_> = (1..=40).map(|k| (25 * k, if k >= 12 { 1.0 } else { 0.5 }, 0.10 + 0.01 * (k % 3) as f64)).collect();
        assert_eq!(run(&evals), Some(300 + 150));
    }

    #[test]
    fn progress_restarts_the_window_and_a_run_that_keeps_gaining_never_starts_it() {
        // Gains of 0.06 every 100 iterations: never 150 without progress.
        let gaining: Vec<_> = (0..30).map(|k| (100 + 25 * k, 1.0, 0.06 * (k / 4) as f64)).collect();
        assert_eq!(run(&gaining), None);
        // One gain at 400, then flat: the plateau is counted from 400.
        let mut once = vec![(300, 1.0, 0.05), (325, 1.0, 0.05), (350, 1.0, 0.07), (375, 1.0, 0.08), (400, 1.0, 0.2)];
        once.extend((17..40).map(|k| (25 * k, 1.0, 0.22)));
        assert_eq!(run(&once), Some(550));
    }

    #[test]
    fn once_found_the_plateau_stays_found() {
        let mut d = PlateauDetector::default();
        assert!(!d.observe(&RULE, 100, 1.0, 0.1));
        assert!(d.observe(&RULE, 250, 1.0, 0.1));
        assert!(d.observe(&RULE, 275, 0.0, 0.9), "a later evaluation does not undo the start");
        assert_eq!(d.found_at, Some(250));
    }
}
