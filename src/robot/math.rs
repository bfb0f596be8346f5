//! What nalgebra does not give the robot code: roll, pitch and yaw read straight from a quaternion.
//!
//! Rotations come from rapier in f32, so widened to f64 they are unit quaternions only to about
//! 1e-7. nalgebra's `euler_angles` goes through the rotation matrix, whose diagonal carries the
//! norm, so its angles differ from these by up to that much; a walking robot amplifies such a
//! difference in its sensor readings within seconds. These formulas are the ones the robot loop
//! has always used, so runs, and the figures measured with them, stay bit for bit the same.

use nalgebra::UnitQuaternion;

/// URDF's roll, pitch and yaw of a rotation: R = Rz(yaw) Ry(pitch) Rx(roll), the inverse of
/// `UnitQuaternion::from_euler_angles`; pitch is in [-π/2, π/2].
pub fn rpy_of(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_angles_read_back_are_urdfs() {
        for rpy in [[0.3, -0.4, 1.2], [-2.0, 1.2, 3.0], [0.0, 0.0, -0.1], [1e-6, -2e-6, 3e-6]] {
            let back = rpy_of(&UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]));
            for (a, b) in back.iter().zip(rpy) {
                assert!((a - b).abs() < 1e-12, "{rpy:?}: {back:?}");
            }
        }
        // Pitch clamps at the poles instead of failing.
        let pole = rpy_of(&UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0));
        assert!((pole[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-7, "{pole:?}");
    }
}
