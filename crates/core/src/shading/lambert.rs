//! Lambert: f_d = ρd/π (1/sr); the lecture's L = ρd/π · cosθ · Φ/(4πr²).

use glam::Vec3;

/// f_d = ρd/π, independent of direction.
pub fn lambert_f(rho_d: Vec3) -> Vec3 {
    rho_d * std::f32::consts::FRAC_1_PI
}
