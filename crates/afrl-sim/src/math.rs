//! Small rotation helpers on MuJoCo's (w, x, y, z) quaternions.

pub type Quat = [f64; 4];

/// Rotates a world vector into the frame of `q` (q^-1 v q).
pub fn rotate_inverse(q: Quat, v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    rotate([w, -x, -y, -z], v)
}

/// Rotates a frame vector into the world (q v q^-1).
pub fn rotate(q: Quat, v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // t = 2 (u x v); v' = v + w t + u x t
    let u = [x, y, z];
    let t = [2.0 * (u[1] * v[2] - u[2] * v[1]), 2.0 * (u[2] * v[0] - u[0] * v[2]), 2.0 * (u[0] * v[1] - u[1] * v[0])];
    [
        v[0] + w * t[0] + (u[1] * t[2] - u[2] * t[1]),
        v[1] + w * t[1] + (u[2] * t[0] - u[0] * t[2]),
        v[2] + w * t[2] + (u[0] * t[1] - u[1] * t[0]),
    ]
}

/// Roll and pitch (x-y-z Euler convention, as Isaac Gym's get_euler_xyz).
pub fn roll_pitch(q: Quat) -> (f64, f64) {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    (roll, pitch)
}

/// Heading of the body x axis in the world xy plane.
pub fn heading(q: Quat) -> f64 {
    let f = rotate(q, [1.0, 0.0, 0.0]);
    f[1].atan2(f[0])
}

pub fn wrap_to_pi(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut r = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if r < -std::f64::consts::PI {
        r += two_pi;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
    }

    #[test]
    fn yaw_of_90_degrees() {
        let h = std::f64::consts::FRAC_PI_4;
        let q = [h.cos(), 0.0, 0.0, h.sin()];
        assert!(close(rotate(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
        assert!(close(rotate_inverse(q, [0.0, 1.0, 0.0]), [1.0, 0.0, 0.0]));
        assert!((heading(q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn pitch_forward_gives_gravity_along_minus_x_in_body() {
        // Pitch +0.3 rad about y: the nose dips, gravity in the body frame gains a +x part.
        let a = 0.15f64;
        let q = [a.cos(), 0.0, a.sin(), 0.0];
        let g = rotate_inverse(q, [0.0, 0.0, -1.0]);
        assert!((g[0] - 0.3f64.sin()).abs() < 1e-12, "{g:?}");
        let (r, p) = roll_pitch(q);
        assert!(r.abs() < 1e-12 && (p - 0.3).abs() < 1e-12);
    }

    #[test]
    fn wrap() {
        assert!((wrap_to_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12 || (wrap_to_pi(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_to_pi(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_to_pi(-0.5 - 2.0 * std::f64::consts::PI) + 0.5).abs() < 1e-12);
    }
}
