//! Mass properties: a link's mass, centre of mass and inertia, and how welded links combine.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Mass, centre of mass and inertia about it, all in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct MassProps {
    pub(super) mass: f64,
    pub(super) com: Vector3<f64>,
    pub(super) inertia: Matrix3<f64>,
}

impl MassProps {
    /// No mass, at the frame's origin.
    pub(super) fn zero() -> MassProps {
        MassProps { mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() }
    }
}

/// `[ixx, iyy, izz, ixy, ixz, iyz]` as a symmetric matrix.
pub(super) fn inertia_matrix(i: &[f64; 6]) -> Matrix3<f64> {
    let [xx, yy, zz, xy, xz, yz] = *i;
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// A symmetric matrix as `[ixx, iyy, izz, ixy, ixz, iyz]`.
pub(super) fn inertia_vector(m: &Matrix3<f64>) -> [f64; 6] {
    [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(0, 1)], m[(0, 2)], m[(1, 2)]]
}

/// R I Rᵀ: an inertia given in rotated axes, in the outer axes.
pub(super) fn rotate_inertia(r: &Rotation3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    r.matrix() * i * r.matrix().transpose()
}

/// Combines parts into one body: masses add, the centre of mass is their weighted mean and the
/// inertias move to it by the parallel-axis theorem, I += m (|d|² E − d dᵀ).
pub(super) fn combine(parts: &[MassProps]) -> MassProps {
    let mass: f64 = parts.iter().map(|p| p.mass).sum();
    let com = if mass > 0.0 {
        parts.iter().fold(Vector3::zeros(), |acc, p| acc + p.com * p.mass) / mass
    } else {
        parts.first().map_or(Vector3::zeros(), |p| p.com)
    };
    let mut inertia = Matrix3::zeros();
    for p in parts {
        let d = p.com - com;
        inertia += p.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass;
    }
    MassProps { mass, com, inertia }
}

/// Whether a symmetric matrix can be the inertia of a rigid body: positive semi-definite (the
/// principal minors are not negative) and its diagonal obeys the triangle inequality
/// (Ixx + Iyy ≥ Izz and its rotations). `tol` absorbs rounding in the printed figures.
pub(super) fn physical_inertia(m: &Matrix3<f64>) -> bool {
    let (a, b, c) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let trace = a + b + c;
    let tol = 1e-6 * trace.abs() + 1e-15;
    let minor = |p: f64, q: f64, r: f64| p * q - r * r;
    a >= -tol
        && b >= -tol
        && c >= -tol
        && a + b >= c - tol
        && b + c >= a - tol
        && a + c >= b - tol
        && minor(a, b, m[(0, 1)]) >= -tol * tol.max(trace)
        && minor(a, c, m[(0, 2)]) >= -tol * tol.max(trace)
        && minor(b, c, m[(1, 2)]) >= -tol * tol.max(trace)
        && m.determinant() >= -tol * trace * trace
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(mass: f64, com: [f64; 3], i: [f64; 6]) -> MassProps {
        MassProps { mass, com: Vector3::from(com), inertia: inertia_matrix(&i) }
    }

    #[test]
    fn parts_combine_by_the_parallel_axis_theorem() {
        // Two unit point masses 2 m apart on x: the mean in the middle, 2 kg·m² about y and z.
        let m = combine(&[part(1.0, [-1.0, 0.0, 0.0], [0.0; 6]), part(1.0, [1.0, 0.0, 0.0], [0.0; 6])]);
        assert_eq!((m.mass, m.com), (2.0, Vector3::zeros()));
        assert_eq!(inertia_vector(&m.inertia), [0.0, 2.0, 2.0, 0.0, 0.0, 0.0]);
        // Off the axes, the products of inertia appear: -m dx dy.
        let m = combine(&[part(2.0, [1.0, 1.0, 0.0], [0.0; 6]), part(2.0, [-1.0, -1.0, 0.0], [0.0; 6])]);
        assert_eq!(inertia_vector(&m.inertia), [4.0, 4.0, 8.0, -4.0, 0.0, 0.0]);
    }

    #[test]
    fn a_quarter_turn_swaps_the_moments() {
        let r = Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let turned = inertia_vector(&rotate_inertia(&r, &inertia_matrix(&[1.0, 2.0, 3.0, 0.0, 0.0, 0.0])));
        for (got, want) in turned.iter().zip([2.0, 1.0, 3.0, 0.0, 0.0, 0.0]) {
            assert!((got - want).abs() < 1e-15, "{turned:?}");
        }
    }

    #[test]
    fn only_physical_inertias_pass() {
        assert!(physical_inertia(&inertia_matrix(&[0.01, 0.01, 0.01, 0.0, 0.0, 0.0])));
        // A thin rod: Izz = 0 is a limit a body can reach.
        assert!(physical_inertia(&inertia_matrix(&[1.0, 1.0, 0.0, 0.0, 0.0, 0.0])));
        assert!(!physical_inertia(&inertia_matrix(&[0.01, 0.01, 0.05, 0.0, 0.0, 0.0])), "triangle");
        assert!(!physical_inertia(&inertia_matrix(&[-0.01, 0.02, 0.02, 0.0, 0.0, 0.0])), "negative");
        assert!(!physical_inertia(&inertia_matrix(&[0.01, 0.01, 0.01, 0.02, 0.0, 0.0])), "indefinite");
    }
}
