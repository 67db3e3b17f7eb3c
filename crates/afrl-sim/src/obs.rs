//! The observation layout, named once: what each slice of the actor's and critic's vectors
//! holds and how it is scaled. The actor's 47 entries are unitree_rl_gym's G1 layout (the
//! paper's Table 5), so a policy trained here reads the same vector as one trained there;
//! deployment code (`afrl export`, `afrl sim2sim`) documents and rebuilds it from this table.

use crate::model::NUM_DOF;

/// Base angular velocity (rad/s) is multiplied by this.
pub const ANG_VEL_SCALE: f64 = 0.25;
/// Joint velocities (rad/s) are multiplied by this.
pub const DOF_VEL_SCALE: f64 = 0.05;
/// Command (vx m/s, vy m/s, wz rad/s) scales.
pub const COMMAND_SCALE: [f64; 3] = [2.0, 2.0, 0.25];
/// The critic's privileged base linear velocity (m/s) scale.
pub const LIN_VEL_SCALE: f64 = 2.0;

/// One slice of the observation vector.
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    pub name: &'static str,
    pub offset: usize,
    pub len: usize,
    /// What the raw quantity is and how it is turned into the entries.
    pub meaning: &'static str,
}

pub const ANG_VEL: Segment = Segment { name: "base_ang_vel", offset: 0, len: 3, meaning: "base angular velocity in the base frame (rad/s) x 0.25" };
pub const GRAVITY: Segment = Segment { name: "projected_gravity", offset: 3, len: 3, meaning: "unit gravity vector in the base frame" };
pub const COMMAND: Segment = Segment { name: "command", offset: 6, len: 3, meaning: "vx, vy (m/s) x 2, yaw rate (rad/s) x 0.25" };
pub const DOF_POS: Segment = Segment { name: "dof_pos", offset: 9, len: NUM_DOF, meaning: "leg joint angles minus the default pose (rad), MJCF joint order" };
pub const DOF_VEL: Segment = Segment { name: "dof_vel", offset: 21, len: NUM_DOF, meaning: "leg joint velocities (rad/s) x 0.05" };
pub const LAST_ACTION: Segment = Segment { name: "last_action", offset: 33, len: NUM_DOF, meaning: "the previous action (unscaled policy output)" };
pub const PHASE: Segment = Segment { name: "gait_phase", offset: 45, len: 2, meaning: "sin, cos of 2 pi x gait phase (period rewards.gait_period, 0.8 s by default)" };

/// The actor's proprioceptive vector, in order.
pub const ACTOR: [Segment; 7] = [ANG_VEL, GRAVITY, COMMAND, DOF_POS, DOF_VEL, LAST_ACTION, PHASE];
pub const NUM_OBS: usize = 47;
/// The critic's vector: privileged linear velocity, then the actor's 47 entries (noise-free).
pub const CRITIC_LIN_VEL: Segment = Segment { name: "base_lin_vel", offset: 0, len: 3, meaning: "base linear velocity in the base frame (m/s) x 2 (critic only)" };
pub const NUM_CRITIC_OBS: usize = 3 + NUM_OBS;
/// Height-scan entries, appended after the 47 (actor) or 50 (critic) entries when enabled.
pub const HEIGHT_SCAN_MEANING: &str = "clip(base z - offset - terrain height, -1, 1) x scale at each scan point, x-major (config env.height_scan)";

/// The layout as text, one `name[start..end]: meaning` per line, for model metadata and docs.
pub fn describe_actor(height_scan_points: usize) -> String {
    let mut s: Vec<String> = ACTOR.iter().map(|g| format!("{}[{}..{}]: {}", g.name, g.offset, g.offset + g.len, g.meaning)).collect();
    if height_scan_points > 0 {
        s.push(format!("height_scan[{}..{}]: {}", NUM_OBS, NUM_OBS + height_scan_points, HEIGHT_SCAN_MEANING));
    }
    s.join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_tile_the_actor_vector() {
        let mut next = 0;
        for g in ACTOR {
            assert_eq!(g.offset, next, "{} starts where the previous one ends", g.name);
            next += g.len;
        }
        assert_eq!(next, NUM_OBS);
    }
}
