//! The G1's left-right symmetry as maps on observations and actions: reflecting the world in
//! the robot's sagittal (x-z) plane swaps the legs and flips what points sideways. A learner
//! can use the maps to augment its batch with mirrored transitions or to penalize an asymmetric
//! policy (rsl_rl and legged_gym setups do both); the maps themselves are robot facts and live
//! here, next to the observation layout they follow.
//!
//! Under the reflection M = diag(1, -1, 1): positions and linear velocities map by M, angular
//! velocities (pseudo-vectors) by -M, i.e. (-wx, wy, -wz); a hinge angle maps to its partner
//! joint's angle times the sign `-(M a_left) . a_right` of their axes: pitch joints keep their
//! sign, roll and yaw joints change it. The gait clock of the observation is the left leg's;
//! the mirrored robot's left leg is the right one, half a period later, so sin and cos change
//! sign.

use crate::model::NUM_DOF;
use crate::obs;

/// Sign of each joint of one leg under the mirror, in leg order (hip pitch, hip roll, hip yaw,
/// knee, ankle pitch, ankle roll).
pub const JOINT_MIRROR_SIGN: [f32; 6] = [1.0, -1.0, -1.0, 1.0, 1.0, -1.0];

/// y[i] = sign[i] * x[index[i]]: a permutation with signs.
#[derive(Clone, Debug, PartialEq)]
pub struct SignedPermutation {
    pub index: Vec<usize>,
    pub sign: Vec<f32>,
}

impl SignedPermutation {
    fn identity(n: usize) -> Self {
        Self { index: (0..n).collect(), sign: vec![1.0; n] }
    }

    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Mirrors one vector (`x` and `y` of this map's length).
    pub fn apply(&self, x: &[f32], y: &mut [f32]) {
        for (i, (&k, &s)) in self.index.iter().zip(&self.sign).enumerate() {
            y[i] = s * x[k];
        }
    }

    /// Mirrors rows of a row-major batch in place (each row this map's length).
    pub fn apply_rows(&self, rows: &mut [f32]) {
        let n = self.len();
        let mut tmp = vec![0.0; n];
        for row in rows.chunks_exact_mut(n) {
            self.apply(row, &mut tmp);
            row.copy_from_slice(&tmp);
        }
    }

    fn set(&mut self, at: usize, from: usize, sign: f32) {
        self.index[at] = from;
        self.sign[at] = sign;
    }

    /// The 12 joint entries starting at `offset`: legs swapped, signs from the joint axes.
    fn joints(&mut self, offset: usize) {
        for leg in 0..2 {
            for j in 0..6 {
                self.set(offset + 6 * leg + j, offset + 6 * (1 - leg) + j, JOINT_MIRROR_SIGN[j]);
            }
        }
    }

    /// The height scan's points (x-major, `points_y` per x): y index reversed.
    fn scan(&mut self, offset: usize, points_x: usize, points_y: usize) {
        for ix in 0..points_x {
            for iy in 0..points_y {
                self.set(offset + ix * points_y + iy, offset + ix * points_y + (points_y - 1 - iy), 1.0);
            }
        }
    }
}

/// The three maps of the G1 task: actor observation, critic observation, action.
#[derive(Clone, Debug, PartialEq)]
pub struct Mirror {
    pub actor_obs: SignedPermutation,
    pub critic_obs: SignedPermutation,
    pub actions: SignedPermutation,
}

/// The proprioceptive 47 entries at `offset` (actor layout).
fn proprioception(p: &mut SignedPermutation, offset: usize) {
    let at = |g: obs::Segment| offset + g.offset;
    for (k, s) in [-1.0, 1.0, -1.0].into_iter().enumerate() {
        p.set(at(obs::ANG_VEL) + k, at(obs::ANG_VEL) + k, s);
    }
    for (k, s) in [1.0, -1.0, 1.0].into_iter().enumerate() {
        p.set(at(obs::GRAVITY) + k, at(obs::GRAVITY) + k, s);
    }
    // vx, vy, yaw rate.
    for (k, s) in [1.0, -1.0, -1.0].into_iter().enumerate() {
        p.set(at(obs::COMMAND) + k, at(obs::COMMAND) + k, s);
    }
    p.joints(at(obs::DOF_POS));
    p.joints(at(obs::DOF_VEL));
    p.joints(at(obs::LAST_ACTION));
    p.set(at(obs::PHASE), at(obs::PHASE), -1.0);
    p.set(at(obs::PHASE) + 1, at(obs::PHASE) + 1, -1.0);
}

impl Mirror {
    /// The maps for the env's observation sizes: height-scan entries (`points_x` × `points_y`)
    /// follow the actor's 47 and the critic's 50 when present.
    pub fn g1(actor_scan: bool, critic_scan: bool, points_x: usize, points_y: usize) -> Self {
        let scan = points_x * points_y;
        let mut actor = SignedPermutation::identity(obs::NUM_OBS + if actor_scan { scan } else { 0 });
        proprioception(&mut actor, 0);
        if actor_scan {
            actor.scan(obs::NUM_OBS, points_x, points_y);
        }
        let mut critic = SignedPermutation::identity(obs::NUM_CRITIC_OBS + if critic_scan { scan } else { 0 });
        for (k, s) in [1.0, -1.0, 1.0].into_iter().enumerate() {
            critic.set(obs::CRITIC_LIN_VEL.offset + k, obs::CRITIC_LIN_VEL.offset + k, s);
        }
        proprioception(&mut critic, obs::CRITIC_LIN_VEL.len);
        if critic_scan {
            critic.scan(obs::NUM_CRITIC_OBS, points_x, points_y);
        }
        let mut actions = SignedPermutation::identity(NUM_DOF);
        actions.joints(0);
        Self { actor_obs: actor, critic_obs: critic, actions }
    }

    /// The maps of an env config.
    pub fn for_config(cfg: &crate::EnvConfig) -> Self {
        let h = &cfg.height_scan;
        Self::g1(h.actor, h.critic, h.points_x, h.points_y)
    }
}
