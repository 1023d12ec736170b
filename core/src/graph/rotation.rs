//! Rotation conversions of the g2o formats: planar angles and unit quaternions.

/// R(theta) = [[c, -s], [s, c]], column-major with leading dimension 2.
pub fn rotation_2d(theta: f64) -> [f64; 9] {
    let (s, c) = (libm::sin(theta), libm::cos(theta));
    [c, s, -s, c, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// Rotation (column-major 3x3) of the quaternion (qx, qy, qz, qw) after normalising it;
/// `None` for a zero or non-finite quaternion.
pub fn quaternion_to_rotation(q: [f64; 4]) -> Option<[f64; 9]> {
    unit_quaternion(q).map(|u| unit_quaternion_rotation(&u))
}

/// The quaternion (qx, qy, qz, qw) scaled to unit length; `None` for a zero or non-finite one.
pub fn unit_quaternion(q: [f64; 4]) -> Option<[f64; 4]> {
    // Scale by the largest component first so huge or tiny quaternions neither overflow nor vanish.
    let big = q.iter().fold(0.0f64, |m, x| m.max(libm::fabs(*x)));
    if !(big > 0.0 && big.is_finite()) || q.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let [x, y, z, w] = q.map(|c| c / big);
    let norm = libm::sqrt(x * x + y * y + z * z + w * w);
    Some([x / norm, y / norm, z / norm, w / norm])
}

/// Rotation (column-major 3x3) of a unit quaternion (qx, qy, qz, qw), not normalised again: the
/// decoding of a stored 3D edge, so it must stay the same operations as the reader's.
#[inline]
pub fn unit_quaternion_rotation(q: &[f64; 4]) -> [f64; 9] {
    let [x, y, z, w] = *q;
    let r00 = 1.0 - 2.0 * (y * y + z * z);
    let r11 = 1.0 - 2.0 * (x * x + z * z);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    let r01 = 2.0 * (x * y - z * w);
    let r10 = 2.0 * (x * y + z * w);
    let r02 = 2.0 * (x * z + y * w);
    let r20 = 2.0 * (x * z - y * w);
    let r12 = 2.0 * (y * z - x * w);
    let r21 = 2.0 * (y * z + x * w);
    [r00, r10, r20, r01, r11, r21, r02, r12, r22]
}

/// A rotation as an edge stores it: in 2D its first column (cos, sin, 0, 0), in 3D its unit
/// quaternion (qx, qy, qz, qw) with qw >= 0. `r` is column-major with leading dimension d.
pub fn pack_rotation(d: usize, r: &[f64; 9]) -> [f64; 4] {
    if d == 2 {
        [r[0], r[1], 0.0, 0.0]
    } else {
        rotation_to_quaternion(r)
    }
}

/// The rotation matrix (column-major, leading dimension d) of a packed rotation
/// ([`pack_rotation`]).
#[inline]
pub fn unpack_rotation(d: usize, q: &[f64; 4]) -> [f64; 9] {
    if d == 2 {
        [q[0], q[1], -q[1], q[0], 0.0, 0.0, 0.0, 0.0, 0.0]
    } else {
        unit_quaternion_rotation(q)
    }
}

/// The packed rotation of the planar angle theta: (cos, sin, 0, 0), as [`rotation_2d`].
pub fn planar_rotation(theta: f64) -> [f64; 4] {
    let (s, c) = (libm::sin(theta), libm::cos(theta));
    [c, s, 0.0, 0.0]
}

/// Unit quaternion (qx, qy, qz, qw), qw >= 0, of a column-major 3x3 rotation (Shepperd's method:
/// divide by the largest of the four candidates, so it is accurate for every rotation).
pub fn rotation_to_quaternion(r: &[f64; 9]) -> [f64; 4] {
    let at = |row: usize, col: usize| r.get(col * 3 + row).copied().unwrap_or(0.0);
    let (r00, r11, r22) = (at(0, 0), at(1, 1), at(2, 2));
    let trace = r00 + r11 + r22;
    let q = if trace >= r00 && trace >= r11 && trace >= r22 {
        let w = 0.5 * libm::sqrt(1.0 + trace);
        let f = 0.25 / w;
        [
            (at(2, 1) - at(1, 2)) * f,
            (at(0, 2) - at(2, 0)) * f,
            (at(1, 0) - at(0, 1)) * f,
            w,
        ]
    } else if r00 >= r11 && r00 >= r22 {
        let x = 0.5 * libm::sqrt(1.0 + r00 - r11 - r22);
        let f = 0.25 / x;
        [
            x,
            (at(0, 1) + at(1, 0)) * f,
            (at(0, 2) + at(2, 0)) * f,
            (at(2, 1) - at(1, 2)) * f,
        ]
    } else if r11 >= r22 {
        let y = 0.5 * libm::sqrt(1.0 - r00 + r11 - r22);
        let f = 0.25 / y;
        [
            (at(0, 1) + at(1, 0)) * f,
            y,
            (at(1, 2) + at(2, 1)) * f,
            (at(0, 2) - at(2, 0)) * f,
        ]
    } else {
        let z = 0.5 * libm::sqrt(1.0 - r00 - r11 + r22);
        let f = 0.25 / z;
        [
            (at(0, 2) + at(2, 0)) * f,
            (at(1, 2) + at(2, 1)) * f,
            z,
            (at(1, 0) - at(0, 1)) * f,
        ]
    };
    let norm = libm::sqrt(q.iter().map(|c| c * c).sum::<f64>());
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    if norm > 0.0 && norm.is_finite() {
        q.map(|c| sign * c / norm)
    } else {
        // Only reachable for non-finite input; NaN components make that visible in the output.
        q
    }
}
