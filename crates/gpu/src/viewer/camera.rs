//! The viewer's camera control: orbit about `look_at`, pan, zoom (dolly), on the scene's own
//! `Camera` (position, look_at, up, fov), so that a saved scene keeps the view.

use glam::Vec3;
use illum_core::camera::Camera;

/// Rotates the eye about the look-at point: `yaw` about the camera's up axis, `pitch` about
/// its right axis (radians); the elevation stays short of the poles so `up` stays valid.
pub fn orbit(c: &mut Camera, yaw: f32, pitch: f32) {
    let up = c.up.normalize_or(Vec3::Y);
    let offset = c.position - c.look_at;
    let r = offset.length();
    if r.is_nan() || r <= 0.0 {
        return;
    }
    let yawed = glam::Quat::from_axis_angle(up, -yaw) * offset;
    let right = yawed.cross(up).normalize_or_zero();
    let mut pitched = glam::Quat::from_axis_angle(right, pitch) * yawed;
    // Keep at least ~2° from the up axis.
    let cos_max = 2f32.to_radians().cos();
    let dir = pitched / r;
    if dir.dot(up).abs() > cos_max || right == Vec3::ZERO {
        pitched = yawed;
    }
    c.position = c.look_at + pitched.normalize() * r;
}

/// Moves eye and look-at point together in the image plane: `dx`, `dy` as fractions of the
/// image height at the look-at distance (drag right → the scene follows the mouse).
pub fn pan(c: &mut Camera, dx: f32, dy: f32) {
    let forward = (c.look_at - c.position).normalize_or_zero();
    let right = forward.cross(c.up).normalize_or_zero();
    let up = right.cross(forward);
    let dist = (c.look_at - c.position).length();
    let h = 2.0 * dist * (0.5 * c.fov_deg.to_radians()).tan();
    let shift = (-dx * right + dy * up) * h;
    c.position += shift;
    c.look_at += shift;
}

/// Dolly towards (factor < 1) or away from (> 1) the look-at point.
pub fn zoom(c: &mut Camera, factor: f32) {
    let offset = c.position - c.look_at;
    let r = offset.length();
    if r > 0.0 && factor.is_finite() && factor > 0.0 {
        let new_r = (r * factor).max(1e-4);
        c.position = c.look_at + offset * (new_r / r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera { position: Vec3::new(0.0, 2.0, 8.0), look_at: Vec3::ZERO, up: Vec3::Y, fov_deg: 40.0 }
    }

    #[test]
    fn orbit_keeps_the_distance_and_a_full_turn_returns() {
        let mut c = cam();
        let r = c.position.length();
        for _ in 0..360 {
            orbit(&mut c, 1f32.to_radians(), 0.0);
            assert!((c.position.length() - r).abs() < 1e-3 * r);
        }
        assert!((c.position - cam().position).length() < 1e-2, "{:?}", c.position);
        orbit(&mut c, 0.0, 0.3);
        assert!((c.position.length() - r).abs() < 1e-3 * r);
        assert!(c.position.y > 2.0, "pitch up raises the eye: {:?}", c.position);
    }

    #[test]
    fn orbit_stops_short_of_the_pole() {
        let mut c = cam();
        for _ in 0..100 {
            orbit(&mut c, 0.0, 0.1);
        }
        let d = (c.position - c.look_at).normalize();
        assert!(d.dot(Vec3::Y) < 1.0 - 1e-4);
    }

    #[test]
    fn pan_moves_both_points_and_zoom_the_distance() {
        let mut c = cam();
        pan(&mut c, 0.1, 0.0);
        assert!((c.position - c.look_at - cam().position).length() < 1e-5);
        assert!(c.look_at.x < 0.0, "drag right moves the view left: {:?}", c.look_at);
        let mut c = cam();
        zoom(&mut c, 0.5);
        assert!((c.position.length() - 0.5 * cam().position.length()).abs() < 1e-4);
    }
}
