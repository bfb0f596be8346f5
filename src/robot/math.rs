//! The little 3D algebra the robot code needs in f64: vectors, unit quaternions `[w, x, y, z]`
//! and rigid poses. (Physics runs in rapier's f32; models, kinematics and records stay in f64.)

/// A 3-vector.
pub type V3 = [f64; 3];
/// A unit quaternion `[w, x, y, z]`.
pub type Q = [f64; 4];

/// The identity rotation.
pub const QI: Q = [1.0, 0.0, 0.0, 0.0];

/// a + b.
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a - b.
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// s * a.
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a · b.
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b.
pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// |a|.
pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// The quaternion product p * q (apply q first, then p).
pub fn qmul(p: Q, q: Q) -> Q {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// The inverse of a unit quaternion.
pub fn qconj(q: Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Rotates v by q.
pub fn qrot(q: Q, v: V3) -> V3 {
    let u = [q[1], q[2], q[3]];
    let t = scale(cross(u, v), 2.0);
    add(add(v, scale(t, q[0])), cross(u, t))
}

/// Rotation by `angle` about the unit `axis`.
pub fn qaxis(axis: V3, angle: f64) -> Q {
    let (s, c) = (angle * 0.5).sin_cos();
    [c, axis[0] * s, axis[1] * s, axis[2] * s]
}

/// URDF roll-pitch-yaw: R = Rz(yaw) * Ry(pitch) * Rx(roll).
pub fn qrpy(rpy: V3) -> Q {
    let rx = qaxis([1.0, 0.0, 0.0], rpy[0]);
    let ry = qaxis([0.0, 1.0, 0.0], rpy[1]);
    let rz = qaxis([0.0, 0.0, 1.0], rpy[2]);
    qmul(rz, qmul(ry, rx))
}

/// Roll, pitch, yaw of a rotation (the inverse of [`qrpy`]; pitch in [-π/2, π/2]).
pub fn rpy_of(q: Q) -> V3 {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// The shortest rotation taking unit vector `from` onto unit vector `to`.
pub fn qbetween(from: V3, to: V3) -> Q {
    let d = dot(from, to);
    if d < -1.0 + 1e-12 {
        // Opposite: any axis perpendicular to `from` does.
        let mut axis = cross([1.0, 0.0, 0.0], from);
        if norm(axis) < 1e-6 {
            axis = cross([0.0, 1.0, 0.0], from);
        }
        return qaxis(scale(axis, 1.0 / norm(axis)), std::f64::consts::PI);
    }
    let c = cross(from, to);
    let q = [1.0 + d, c[0], c[1], c[2]];
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// A rigid transform: rotate, then translate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iso {
    /// Translation.
    pub t: V3,
    /// Rotation.
    pub r: Q,
}

impl Iso {
    /// The identity.
    pub const ID: Iso = Iso { t: [0.0; 3], r: QI };

    /// From a URDF origin.
    pub fn from_pose(p: &super::model::Pose) -> Iso {
        Iso { t: p.xyz, r: qrpy(p.rpy) }
    }

    /// self ∘ other: first other, then self.
    pub fn mul(&self, other: &Iso) -> Iso {
        Iso { t: add(self.t, qrot(self.r, other.t)), r: qmul(self.r, other.r) }
    }

    /// Maps a point.
    pub fn apply(&self, p: V3) -> V3 {
        add(self.t, qrot(self.r, p))
    }

    /// The inverse transform.
    pub fn inv(&self) -> Iso {
        let r = qconj(self.r);
        Iso { t: scale(qrot(r, self.t), -1.0), r }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: V3, b: V3) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
    }

    #[test]
    fn rpy_round_trip_and_axis_conventions() {
        let rpy = [0.3, -0.4, 1.2];
        assert!(close(rpy_of(qrpy(rpy)), rpy));
        // +90° about z takes x to y; about y takes z to x; about x takes y to z.
        let h = std::f64::consts::FRAC_PI_2;
        assert!(close(qrot(qaxis([0.0, 0.0, 1.0], h), [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
        assert!(close(qrot(qaxis([0.0, 1.0, 0.0], h), [0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]));
        assert!(close(qrot(qaxis([1.0, 0.0, 0.0], h), [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]));
    }

    #[test]
    fn poses_compose_and_invert() {
        let a = Iso { t: [1.0, 2.0, 3.0], r: qrpy([0.1, 0.2, 0.3]) };
        let b = Iso { t: [-0.5, 0.0, 0.25], r: qrpy([-0.7, 0.0, 0.4]) };
        let p = [0.3, -0.2, 0.9];
        assert!(close(a.mul(&b).apply(p), a.apply(b.apply(p))));
        assert!(close(a.inv().apply(a.apply(p)), p));
        let q = qbetween([1.0, 0.0, 0.0], [0.0, 0.0, -1.0]);
        assert!(close(qrot(q, [1.0, 0.0, 0.0]), [0.0, 0.0, -1.0]));
        let q = qbetween([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]);
        assert!(close(qrot(q, [1.0, 0.0, 0.0]), [-1.0, 0.0, 0.0]));
    }
}
