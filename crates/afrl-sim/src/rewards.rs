//! Reward terms of unitree_rl_gym's G1 task and of the paper's Table 3, as raw (unscaled) values.
//! The environment multiplies each by its scale, the policy dt and, for the configured penalty
//! terms, the robot's penalty multiplier.

use serde::{Deserialize, Serialize};

/// Every reward term once: its variant, its TOML/log name and its default scale
/// (unitree_rl_gym's G1 values, facts sheet). The enum, the list, the names and the scales table
/// are all generated from this, so a term is added in one place.
macro_rules! reward_terms {
    ($( $variant:ident, $field:ident, $default:expr; )*) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum RewardTerm {
            $($variant),*
        }

        pub const ALL_TERMS: [RewardTerm; [$(stringify!($variant)),*].len()] = [$(RewardTerm::$variant),*];

        impl RewardTerm {
            pub fn name(self) -> &'static str {
                match self {
                    $(RewardTerm::$variant => stringify!($field)),*
                }
            }
        }

        /// Reward scales per term (each multiplied by the policy dt, as legged_gym does).
        #[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
        #[serde(deny_unknown_fields, default)]
        pub struct RewardScales {
            $(pub $field: f64),*
        }

        impl Default for RewardScales {
            fn default() -> Self {
                Self { $($field: $default),* }
            }
        }

        impl RewardScales {
            pub fn get(&self, t: RewardTerm) -> f64 {
                match t {
                    $(RewardTerm::$variant => self.$field),*
                }
            }
        }
    };
}

reward_terms! {
    TrackingLinVel, tracking_lin_vel, 1.0;
    TrackingAngVel, tracking_ang_vel, 0.5;
    LinVelZ, lin_vel_z, -2.0;
    AngVelXy, ang_vel_xy, -0.05;
    Orientation, orientation, -1.0;
    BaseHeight, base_height, -10.0;
    DofAcc, dof_acc, -2.5e-7;
    DofVel, dof_vel, -1e-3;
    ActionRate, action_rate, -0.01;
    DofPosLimits, dof_pos_limits, -5.0;
    Alive, alive, 0.15;
    HipPos, hip_pos, -1.0;
    ContactNoVel, contact_no_vel, -0.2;
    FeetSwingHeight, feet_swing_height, -20.0;
    Contact, contact, 0.18;
    // Listed in the paper's Table 3 / legged_gym; 0 in the public G1 task.
    FeetAirTime, feet_air_time, 0.0;
    Collision, collision, 0.0;
    Torques, torques, 0.0;
}

impl RewardScales {
    pub fn to_array(&self) -> [f64; NUM_TERMS] {
        ALL_TERMS.map(|t| self.get(t))
    }
}

pub const NUM_TERMS: usize = ALL_TERMS.len();

impl RewardTerm {
    /// Position in `ALL_TERMS` (the macro declares the variants in that order).
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_name(name: &str) -> Option<Self> {
        ALL_TERMS.iter().copied().find(|t| t.name() == name)
    }
}

/// Everything the terms need about one robot after one policy step (SI units, base frame where
/// noted).
pub struct RewardInputs<'a> {
    pub command: [f64; 3],
    /// Base linear velocity in the base frame.
    pub lin_vel: [f64; 3],
    /// Base angular velocity in the base frame.
    pub ang_vel: [f64; 3],
    pub projected_gravity: [f64; 3],
    /// Base height above the terrain under it.
    pub base_height: f64,
    pub dof_pos: &'a [f64; 12],
    pub dof_vel: &'a [f64; 12],
    pub last_dof_vel: &'a [f64; 12],
    pub actions: &'a [f32; 12],
    pub last_actions: &'a [f32; 12],
    pub torques: &'a [f64; 12],
    pub soft_limits: &'a [[f64; 2]; 12],
    pub policy_dt: f64,
    /// Per foot (left, right): net contact force (world), linear velocity (world), height of the
    /// ankle_roll origin above the terrain (under it, or the highest ground near it with
    /// `feet_swing_clearance_radius`).
    pub foot_force: [[f64; 3]; 2],
    pub foot_vel: [[f64; 3]; 2],
    pub foot_height: [f64; 2],
    /// Per foot: the gait clock says this leg should be in stance.
    pub stance: [bool; 2],
    /// legged_gym's feet_air_time term, computed by the caller's air-time tracker.
    pub air_time_reward: f64,
    /// Penalized bodies touching something with |F| > 0.1 N.
    pub collisions: usize,
    pub tracking_sigma: f64,
    pub base_height_target: f64,
    pub swing_height_target: f64,
}

fn sq(x: f64) -> f64 {
    x * x
}

/// The highest ground within `radius` of (x, y): the point itself and eight points on the
/// circle around it. What a swing foot must clear next to a riser, which the ground straight
/// under it does not show until the foot is already over the step.
pub fn highest_ground_near(height: impl Fn(f64, f64) -> f64, x: f64, y: f64, radius: f64) -> f64 {
    let mut top = height(x, y);
    if radius > 0.0 {
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            top = top.max(height(x + radius * a.cos(), y + radius * a.sin()));
        }
    }
    top
}

/// Raw value of every term, in `ALL_TERMS` order.
pub fn raw_terms(x: &RewardInputs) -> [f64; NUM_TERMS] {
    let mut out = [0.0; NUM_TERMS];
    for t in ALL_TERMS {
        out[t.index()] = raw_term(t, x);
    }
    out
}

fn raw_term(t: RewardTerm, x: &RewardInputs) -> f64 {
    use RewardTerm::*;
    let foot_contact_norm = |i: usize| {
        let f = x.foot_force[i];
        (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() > 1.0
    };
    match t {
        TrackingLinVel => {
            let e = sq(x.command[0] - x.lin_vel[0]) + sq(x.command[1] - x.lin_vel[1]);
            (-e / x.tracking_sigma).exp()
        }
        TrackingAngVel => (-sq(x.command[2] - x.ang_vel[2]) / x.tracking_sigma).exp(),
        LinVelZ => sq(x.lin_vel[2]),
        AngVelXy => sq(x.ang_vel[0]) + sq(x.ang_vel[1]),
        Orientation => sq(x.projected_gravity[0]) + sq(x.projected_gravity[1]),
        BaseHeight => sq(x.base_height - x.base_height_target),
        DofAcc => (0..12).map(|i| sq((x.last_dof_vel[i] - x.dof_vel[i]) / x.policy_dt)).sum(),
        DofVel => x.dof_vel.iter().map(|v| v * v).sum(),
        ActionRate => (0..12).map(|i| sq((x.last_actions[i] - x.actions[i]) as f64)).sum(),
        DofPosLimits => (0..12)
            .map(|i| {
                let [lo, hi] = x.soft_limits[i];
                let q = x.dof_pos[i];
                (lo - q).max(0.0) + (q - hi).max(0.0)
            })
            .sum(),
        Alive => 1.0,
        HipPos => [1, 2, 7, 8].iter().map(|&i| sq(x.dof_pos[i])).sum(),
        ContactNoVel => (0..2)
            .filter(|&i| foot_contact_norm(i))
            .map(|i| x.foot_vel[i].iter().map(|v| v * v).sum::<f64>())
            .sum(),
        FeetSwingHeight => (0..2)
            .filter(|&i| !foot_contact_norm(i))
            .map(|i| sq(x.foot_height[i] - x.swing_height_target))
            .sum(),
        Contact => (0..2).filter(|&i| (x.foot_force[i][2] > 1.0) == x.stance[i]).count() as f64,
        FeetAirTime => x.air_time_reward,
        Collision => x.collisions as f64,
        Torques => x.torques.iter().map(|t| t * t).sum(),
    }
}

/// legged_gym's feet air-time bookkeeping: reward (t_air - 0.5) at first contact, only when the
/// planar command is non-zero. Contact is filtered with the previous step's because PhysX (and
/// MuJoCo) contacts flicker on the first frame.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct AirTime {
    pub air_time: [f64; 2],
    pub last_contact: [bool; 2],
}

impl AirTime {
    pub fn update(&mut self, contact_z: [bool; 2], dt: f64, planar_command_norm: f64) -> f64 {
        let mut rew = 0.0;
        for i in 0..2 {
            let filt = contact_z[i] || self.last_contact[i];
            let first_contact = self.air_time[i] > 0.0 && filt;
            self.air_time[i] += dt;
            if first_contact {
                rew += self.air_time[i] - 0.5;
            }
            if filt {
                self.air_time[i] = 0.0;
            }
            self.last_contact[i] = contact_z[i];
        }
        if planar_command_norm > 0.1 {
            rew
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_highest_ground_near_a_foot_sees_the_step_ahead_of_it() {
        // A riser 0.15 m high at x = 1: everything at x >= 1 is the upper step.
        let step = |x: f64, _y: f64| if x >= 1.0 { 0.15 } else { 0.0 };
        assert_eq!(highest_ground_near(step, 0.9, 0.0, 0.0), 0.0);
        assert_eq!(highest_ground_near(step, 0.9, 0.0, 0.15), 0.15);
        assert_eq!(highest_ground_near(step, 0.8, 0.0, 0.15), 0.0);
        assert_eq!(highest_ground_near(step, 1.2, 0.0, 0.15), 0.15);
    }

    fn inputs<'a>(z: &'a [f64; 12], a: &'a [f32; 12], lim: &'a [[f64; 2]; 12]) -> RewardInputs<'a> {
        RewardInputs {
            command: [0.5, 0.0, 0.0],
            lin_vel: [0.5, 0.0, 0.0],
            ang_vel: [0.0; 3],
            projected_gravity: [0.0, 0.0, -1.0],
            base_height: 0.78,
            dof_pos: z,
            dof_vel: z,
            last_dof_vel: z,
            actions: a,
            last_actions: a,
            torques: z,
            soft_limits: lim,
            policy_dt: 0.02,
            foot_force: [[0.0, 0.0, 200.0], [0.0; 3]],
            foot_vel: [[0.0; 3]; 2],
            foot_height: [0.03, 0.08],
            stance: [true, false],
            air_time_reward: 0.0,
            collisions: 0,
            tracking_sigma: 0.25,
            base_height_target: 0.78,
            swing_height_target: 0.08,
        }
    }

    #[test]
    fn terms_are_listed_once_in_index_order_with_their_toml_names() {
        for (i, t) in ALL_TERMS.iter().enumerate() {
            assert_eq!(t.index(), i);
            assert_eq!(RewardTerm::from_name(t.name()), Some(*t));
        }
        let d = RewardScales::default();
        assert_eq!((d.tracking_lin_vel, d.contact, d.dof_acc, d.feet_swing_height), (1.0, 0.18, -2.5e-7, -20.0));
        let t: RewardScales = toml::from_str("contact_no_vel = -0.5").unwrap();
        assert_eq!(t.get(RewardTerm::ContactNoVel), -0.5);
        assert_eq!(t.get(RewardTerm::Alive), 0.15);
    }

    #[test]
    fn perfect_state_gives_maximal_tracking_and_no_penalty() {
        let z = [0.0; 12];
        let a = [0.0f32; 12];
        let lim = [[-1.0, 1.0]; 12];
        let r = raw_terms(&inputs(&z, &a, &lim));
        assert_eq!(r[RewardTerm::TrackingLinVel.index()], 1.0);
        assert_eq!(r[RewardTerm::Contact.index()], 2.0);
        assert_eq!(r[RewardTerm::FeetSwingHeight.index()], 0.0);
        assert_eq!(r[RewardTerm::BaseHeight.index()], 0.0);
        assert_eq!(r[RewardTerm::DofPosLimits.index()], 0.0);
    }

    #[test]
    fn formulas_match_the_sheet() {
        let mut q = [0.0; 12];
        q[1] = 0.1;
        q[2] = -0.2;
        q[0] = 1.5; // 0.5 beyond the soft upper limit of 1.0
        let a = [0.0f32; 12];
        let lim = [[-1.0, 1.0]; 12];
        let mut x = inputs(&q, &a, &lim);
        x.lin_vel = [0.0, 0.5, 0.3];
        x.ang_vel = [0.1, 0.2, 0.5];
        let r = raw_terms(&x);
        let e: f64 = 0.25 + 0.25;
        assert!((r[RewardTerm::TrackingLinVel.index()] - (-e / 0.25).exp()).abs() < 1e-12);
        assert!((r[RewardTerm::TrackingAngVel.index()] - (-0.25f64 / 0.25).exp()).abs() < 1e-12);
        assert!((r[RewardTerm::LinVelZ.index()] - 0.09).abs() < 1e-12);
        assert!((r[RewardTerm::AngVelXy.index()] - 0.05).abs() < 1e-12);
        assert!((r[RewardTerm::HipPos.index()] - 0.05).abs() < 1e-12);
        assert!((r[RewardTerm::DofPosLimits.index()] - 0.5).abs() < 1e-12);
        assert!((r[RewardTerm::DofVel.index()] - (2.25 + 0.01 + 0.04)).abs() < 1e-12);
    }

    #[test]
    fn air_time_rewards_first_contact_after_a_swing() {
        let mut at = AirTime::default();
        let mut total = 0.0;
        // Left foot swings for 30 steps of 0.02 s, then lands.
        for _ in 0..30 {
            total += at.update([false, true], 0.02, 0.5);
        }
        assert_eq!(total, 0.0);
        let r = at.update([true, true], 0.02, 0.5);
        assert!((r - (31.0 * 0.02 - 0.5)).abs() < 1e-9, "{r}");
        // Without a moving command nothing is rewarded.
        let mut at2 = AirTime::default();
        for _ in 0..30 {
            at2.update([false, true], 0.02, 0.0);
        }
        assert_eq!(at2.update([true, true], 0.02, 0.0), 0.0);
    }
}
