//! [`super::light_terms`] at `N` shading points for one light, struct of arrays: lane j adds exactly
//! what `light_terms` of point j gives, in the same operation order, so that a block of points
//! shaded together sums to the same bits as each point alone. All of it runs several lanes to
//! an instruction, the specular lobes' powers too ([`super::pow_lobe`], the one power the
//! scalar lobes take as well; libm's `powf` is a call per value).

// Lane loops index several arrays by the same lane (the form a compiler vectorises).
#![allow(clippy::needless_range_loop)]

use glam::Vec3;

use super::{pow_lobe_lanes, specular_norm, Convention, Material, Model};
use crate::light::SampleLanes;

/// The materials of `N` points, struct of arrays (`[axis][lane]`).
#[derive(Debug, Clone, Copy)]
pub struct MaterialLanes<const N: usize> {
    pub diffuse: [[f32; N]; 3],
    pub specular: [[f32; N]; 3],
    pub ambient: [[f32; N]; 3],
    pub model: [Model; N],
    pub shininess: [f32; N],
    /// [`specular_norm`] of the lane's model and shininess.
    pub norm: [f32; N],
}

impl<const N: usize> Default for MaterialLanes<N> {
    fn default() -> Self {
        MaterialLanes {
            diffuse: [[0.0; N]; 3],
            specular: [[0.0; N]; 3],
            ambient: [[0.0; N]; 3],
            model: [Model::Lambert; N],
            shininess: [0.0; N],
            norm: [0.0; N],
        }
    }
}

impl<const N: usize> MaterialLanes<N> {
    /// `m` in every lane.
    #[inline(always)]
    pub fn fill(&mut self, m: &Material) {
        for a in 0..3 {
            self.diffuse[a] = [m.diffuse[a]; N];
            self.specular[a] = [m.specular[a]; N];
            self.ambient[a] = [m.ambient[a]; N];
        }
        self.model = [m.model; N];
        self.shininess = [m.shininess; N];
        self.norm = [specular_norm(m.model, m.shininess); N];
    }

    #[inline(always)]
    pub fn set(&mut self, j: usize, m: &Material) {
        for a in 0..3 {
            self.diffuse[a][j] = m.diffuse[a];
            self.specular[a][j] = m.specular[a];
            self.ambient[a][j] = m.ambient[a];
        }
        self.model[j] = m.model;
        self.shininess[j] = m.shininess;
        self.norm[j] = specular_norm(m.model, m.shininess);
    }
}

/// Reflected radiance by term at `N` points (`[axis][lane]`), W/(m²·sr).
#[derive(Debug, Clone, Copy)]
pub struct TermLanes<const N: usize> {
    pub ambient: [[f32; N]; 3],
    pub diffuse: [[f32; N]; 3],
    pub specular: [[f32; N]; 3],
}

impl<const N: usize> Default for TermLanes<N> {
    fn default() -> Self {
        TermLanes { ambient: [[0.0; N]; 3], diffuse: [[0.0; N]; 3], specular: [[0.0; N]; 3] }
    }
}

/// `acc[j] += `[`light_terms`](super::light_terms)`(m_j, conv, n_j, v_j, L_j, E_j, c_light, s_j)` for every lane j
/// where `ls.has[j]`, bit for bit; other lanes are left as they are.
///
/// `acc` must hold no −0 (a sum begun at +0, as `Terms::default()` begins, never does): then
/// adding +0 changes nothing, so lanes without a sample add +0 rather than branch, and the
/// physical convention's +0 ambient term is not added at all.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn add_light_terms_lanes<const N: usize>(
    m: &MaterialLanes<N>,
    conv: Convention,
    n: &[[f32; N]; 3],
    v: &[[f32; N]; 3],
    ls: &SampleLanes<N>,
    c_light: Vec3,
    s: &[f32; N],
    acc: &mut TermLanes<N>,
) {
    // Where the physical terms are added at all (`light_terms` returns zeros elsewhere).
    let mut lit = [false; N];
    for j in 0..N {
        let n_dot_l = ((n[0][j] * ls.l[0][j] + n[1][j] * ls.l[1][j]) + n[2][j] * ls.l[2][j]).max(0.0);
        lit[j] = ls.has[j] & !((n_dot_l <= 0.0) | (ls.e[j] <= 0.0) | (s[j] <= 0.0));
    }
    // The specular factor: f_s without ρs (physical, needed only where lit) or spec_i
    // (lecture, needed where N·L > 0); 0 for Lambert. `specular_f` is the material's
    // normalisation times `specular_lobe`'s power of a cosine: the cosines of both lobes for
    // all lanes at once with `phong_lobe`'s and `blinn_phong_lobe`'s operations, then the
    // powers for all lanes at once (`pow_lobe`, as the scalar lobes take them) where any lane
    // needs one.
    let (mut cos, mut spec, mut power) = ([0.0f32; N], [false; N], [false; N]);
    // The cosines first, in a loop of arithmetic alone that vectorises (with the flags in it,
    // and a `match` on the convention, it ran lane by lane: a scalar square root and division
    // a lane); N·L and |H| kept for the flags.
    let (mut n_dot_ls, mut lens) = ([0.0f32; N], [0.0f32; N]);
    for j in 0..N {
        let (nx, ny, nz) = (n[0][j], n[1][j], n[2][j]);
        let (lx, ly, lz) = (ls.l[0][j], ls.l[1][j], ls.l[2][j]);
        let (vx, vy, vz) = (v[0][j], v[1][j], v[2][j]);
        let n_dot_l = (nx * lx + ny * ly) + nz * lz;
        // Phong: R = 2(N·L)N − L (`reflect`), V·R.
        let k = 2.0 * n_dot_l;
        let (rx, ry, rz) = (k * nx - lx, k * ny - ly, k * nz - lz);
        let v_dot_r = (vx * rx + vy * ry) + vz * rz;
        // Blinn-Phong: H = V + L, N·H/|H|; no lobe where |H| ≤ 1e-12.
        let (hx, hy, hz) = (vx + lx, vy + ly, vz + lz);
        let len = ((hx * hx + hy * hy) + hz * hz).sqrt();
        let n_dot_h = ((nx * hx + ny * hy) + nz * hz) / len;
        // f32::clamp(0, 1): NaN stays NaN.
        let x = if m.model[j] == Model::BlinnPhong { n_dot_h } else { v_dot_r };
        let x = if x < 0.0 { 0.0 } else { x };
        cos[j] = if x > 1.0 { 1.0 } else { x };
        (n_dot_ls[j], lens[j]) = (n_dot_l, len);
    }
    // One loop per convention (as below).
    match conv {
        Convention::Physical => {
            for j in 0..N {
                spec[j] = lit[j] & (m.model[j] != Model::Lambert);
                power[j] = spec[j] & ((m.model[j] != Model::BlinnPhong) | (lens[j] > 1e-12));
            }
        }
        Convention::Lecture => {
            for j in 0..N {
                spec[j] = (ls.has[j] & !(n_dot_ls[j] <= 0.0)) & (m.model[j] != Model::Lambert);
                power[j] = spec[j] & ((m.model[j] != Model::BlinnPhong) | (lens[j] > 1e-12));
            }
        }
    }
    let mut f = [0.0f32; N];
    let mut lobes = [0.0f32; N];
    // An OR over the lanes rather than `any`, whose wide load of the flags just stored lane
    // group by lane group waited on those stores.
    if power.iter().fold(false, |a, &p| a | p) {
        pow_lobe_lanes(&cos, &m.shininess, &mut lobes);
    }
    // One loop per convention (a `match` inside the loop kept it from vectorising).
    match conv {
        Convention::Physical => {
            for j in 0..N {
                let lobe = if power[j] { lobes[j] } else { 0.0 };
                let fj = m.norm[j] * lobe;
                f[j] = if spec[j] { fj } else { 0.0 };
            }
        }
        Convention::Lecture => {
            for j in 0..N {
                let lobe = if power[j] { lobes[j] } else { 0.0 };
                f[j] = if spec[j] { lobe } else { 0.0 };
            }
        }
    }
    match conv {
        Convention::Physical => {
            for j in 0..N {
                let (e, sj) = (ls.e[j], s[j]);
                let n_dot_l = ((n[0][j] * ls.l[0][j] + n[1][j] * ls.l[1][j]) + n[2][j] * ls.l[2][j]).max(0.0);
                let k = sj * e * n_dot_l;
                // Where light_terms returns Terms::default(), or there is no sample, +0 is
                // added (no change, see above); so it is to the ambient term always. The +0 is
                // the term's bits masked off: `if lit { x } else { 0.0 }` compiled to masked
                // loads and stores of `acc` (slow on AMD Zen 3; the bench-bunny frame took
                // 0.85 of the time without them).
                let keep = u32::from(lit[j]).wrapping_neg();
                for a in 0..3 {
                    let ka = c_light[a] * k;
                    let d = ka * (m.diffuse[a][j] * std::f32::consts::FRAC_1_PI);
                    let sp = ka * m.specular[a][j] * f[j];
                    acc.diffuse[a][j] += f32::from_bits(d.to_bits() & keep);
                    acc.specular[a][j] += f32::from_bits(sp.to_bits() & keep);
                }
            }
        }
        Convention::Lecture => {
            for j in 0..N {
                let (e, sj) = (ls.e[j], s[j]);
                let n_dot_l = ((n[0][j] * ls.l[0][j] + n[1][j] * ls.l[1][j]) + n[2][j] * ls.l[2][j]).max(0.0);
                // +0 where there is no sample, masked as above.
                let keep = u32::from(ls.has[j]).wrapping_neg();
                let masked = |x: f32| f32::from_bits(x.to_bits() & keep);
                for a in 0..3 {
                    let ambient = m.ambient[a][j] * e;
                    let diffuse = m.diffuse[a][j] * (e * sj * n_dot_l);
                    let specular = m.specular[a][j] * c_light[a] * (e * sj * f[j]);
                    acc.ambient[a][j] += masked(ambient);
                    acc.diffuse[a][j] += masked(diffuse);
                    acc.specular[a][j] += masked(specular);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[inline(always)]
    fn lane<const N: usize>(v: &[[f32; N]; 3], j: usize) -> Vec3 {
        Vec3::new(v[0][j], v[1][j], v[2][j])
    }

    use crate::shading::{light_terms, Terms};

    /// Every lane equals the scalar sum of `light_terms`, light after light, bit for bit:
    /// both conventions, all three models, lit, unlit, shadowed and back-facing lanes, and
    /// the lobes' edge cases.
    #[test]
    fn lanes_add_exactly_the_scalar_terms() {
        const N: usize = 16;
        let mut seed = 0x2545_f491u32;
        let mut rand = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed as f32 / u32::MAX as f32
        };
        let unit = |rand: &mut dyn FnMut() -> f32| Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5).normalize();
        let models = [Model::Lambert, Model::Phong, Model::BlinnPhong];
        for conv in [Convention::Physical, Convention::Lecture] {
            for round in 0..50 {
                let mats: Vec<Material> = (0..N)
                    .map(|j| Material {
                        model: models[(j + round) % 3],
                        diffuse: Vec3::new(0.7, 0.5, 0.3) * (j as f32 / N as f32),
                        specular: Vec3::splat(0.2),
                        ambient: Vec3::new(0.1, 0.2, 0.3),
                        shininess: [1.0, 60.0, 1e4][j % 3],
                        ..Default::default()
                    })
                    .collect();
                let mut ml = MaterialLanes::<N>::default();
                let (mut n, mut v) = ([[0.0; N]; 3], [[0.0; N]; 3]);
                let mut acc = TermLanes::<N>::default();
                let mut scalar = vec![Terms::default(); N];
                let (mut nv, mut vv) = (Vec::new(), Vec::new());
                for (j, m) in mats.iter().enumerate() {
                    ml.set(j, m);
                    let (nj, vj) = (unit(&mut rand), unit(&mut rand));
                    for a in 0..3 {
                        (n[a][j], v[a][j]) = (nj[a], vj[a]);
                    }
                    nv.push(nj);
                    vv.push(vj);
                }
                for light in 0..3 {
                    let c = Vec3::new(1.0, 0.9, 0.8 - 0.1 * light as f32);
                    let mut ls =
                        SampleLanes::<N> { l: [[0.0; N]; 3], distance: [1.0; N], e: [0.0; N], has: [false; N] };
                    let mut s = [0.0; N];
                    for j in 0..N {
                        // Some lanes at the lobes' edge cases: V + L = 0 (no half vector), L
                        // the mirror direction (V·R and N·H at the clamp's 1), L along N.
                        let l = match (j + light) % 8 {
                            2 => -vv[j],
                            5 => super::super::reflect(vv[j], nv[j]),
                            6 => nv[j],
                            _ => unit(&mut rand),
                        };
                        for a in 0..3 {
                            ls.l[a][j] = l[a];
                        }
                        ls.e[j] = if j % 5 == 0 { 0.0 } else { 10.0 * rand() };
                        ls.has[j] = j % 7 != 3;
                        s[j] = if rand() < 0.3 { 0.0 } else { 1.0 };
                        if ls.has[j] {
                            scalar[j] += light_terms(&mats[j], conv, nv[j], vv[j], l, ls.e[j], c, s[j]);
                        }
                    }
                    add_light_terms_lanes(&ml, conv, &n, &v, &ls, c, &s, &mut acc);
                }
                for (j, t) in scalar.iter().enumerate() {
                    let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                    assert_eq!(bits(lane(&acc.ambient, j)), bits(t.ambient), "{conv:?} lane {j}");
                    assert_eq!(bits(lane(&acc.diffuse, j)), bits(t.diffuse), "{conv:?} lane {j}");
                    assert_eq!(bits(lane(&acc.specular, j)), bits(t.specular), "{conv:?} lane {j}");
                }
            }
        }
    }
}
