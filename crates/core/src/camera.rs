//! The pinhole camera of scene files.
//!
//! Pixel (i, j), i counted from the left and j from the top, has its centre at
//!   u = ((i + 0.5)/W·2 − 1)·tan(fov/2)·W/H,   v = (1 − (j + 0.5)/H·2)·tan(fov/2);
//! its ray leaves `position` along normalize(forward + u·right + v·true_up), with
//! forward = normalize(look_at − position), right = normalize(forward × up),
//! true_up = right × forward.

use glam::Vec3;

#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    /// Vertical field of view, degrees (0 < fov < 180).
    pub fov_deg: f32,
}

/// The camera's orthonormal frame, ready to generate rays.
#[derive(Debug, Clone, Copy)]
pub struct CameraFrame {
    pub origin: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// tan(fov/2)
    pub tan_half: f32,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    pub fn frame(&self, width: u32, height: u32) -> CameraFrame {
        let forward = (self.look_at - self.position).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        CameraFrame {
            origin: self.position,
            forward,
            right,
            up,
            tan_half: (self.fov_deg.to_radians() * 0.5).tan(),
            width,
            height,
        }
    }
}

impl CameraFrame {
    /// Unit direction through the image point (x, y) in pixel units (pixel centres at i + 0.5).
    #[inline]
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        let u = (x / w * 2.0 - 1.0) * self.tan_half * w / h;
        let v = (1.0 - y / h * 2.0) * self.tan_half;
        (self.forward + u * self.right + v * self.up).normalize()
    }

    /// [`CameraFrame::direction`] through the points (x_j, y_j), lane by lane in the same
    /// operation order (bit for bit), for a frame loop that forms a pixel block's rays at
    /// once: `out[axis][j]`.
    #[inline(always)]
    pub fn direction_lanes<const N: usize>(&self, x: &[f32; N], y: &[f32; N]) -> [[f32; N]; 3] {
        let (w, h) = (self.width as f32, self.height as f32);
        let mut d = [[0.0f32; N]; 3];
        for j in 0..N {
            let u = (x[j] / w * 2.0 - 1.0) * self.tan_half * w / h;
            let v = (1.0 - y[j] / h * 2.0) * self.tan_half;
            let c: [f32; 3] = std::array::from_fn(|a| self.forward[a] + u * self.right[a] + v * self.up[a]);
            let recip = 1.0 / ((c[0] * c[0] + c[1] * c[1]) + c[2] * c[2]).sqrt();
            for a in 0..3 {
                d[a][j] = c[a] * recip;
            }
        }
        d
    }

    /// The pixel coordinates (x, y) where a world point projects, or None behind the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let d = p - self.origin;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let u = d.dot(self.right) / z;
        let v = d.dot(self.up) / z;
        let x = (u / (self.tan_half * w / h) + 1.0) * 0.5 * w;
        let y = (1.0 - v / self.tan_half) * 0.5 * h;
        Some((x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_forward_and_project_inverts_direction() {
        let cam = Camera { position: Vec3::new(0.0, 1.0, 5.0), look_at: Vec3::ZERO, up: Vec3::Y, fov_deg: 45.0 };
        let f = cam.frame(101, 51);
        let d = f.direction(50.5, 25.5);
        assert!((d - f.forward).length() < 1e-6);
        let p = f.origin + 3.0 * f.direction(10.5, 40.5);
        let (x, y) = f.project(p).unwrap();
        // f32 round trip through normalize and dot products: well under 1e-3 pixel.
        assert!((x - 10.5).abs() < 1e-3 && (y - 40.5).abs() < 1e-3, "{x} {y}");
    }

    #[test]
    fn direction_lanes_are_direction_bit_for_bit() {
        let cam = Camera {
            position: Vec3::new(1.2, 1.9, 4.5),
            look_at: Vec3::new(0.0, 0.65, 0.0),
            up: Vec3::Y,
            fov_deg: 35.0,
        };
        let f = cam.frame(1280, 720);
        for y in [0.5, 17.25, 359.5, 719.5] {
            for x0 in [0.0f32, 8.0, 640.0, 1272.0, 3.3] {
                let xs: [f32; 8] = std::array::from_fn(|j| x0 + j as f32 + 0.5);
                let ys: [f32; 8] = std::array::from_fn(|j| y + (j / 3) as f32);
                let d = f.direction_lanes(&xs, &ys);
                for (j, (&x, &y)) in xs.iter().zip(&ys).enumerate() {
                    let one = f.direction(x, y);
                    assert_eq!(
                        [d[0][j], d[1][j], d[2][j]].map(f32::to_bits),
                        one.to_array().map(f32::to_bits),
                        "({x}, {y})"
                    );
                }
            }
        }
    }
}
