//! Planar mirrors by the reflected-camera pass: a mirror quad reflects a mesh (a cube), a
//! sphere and the floor; in the mirror's pixels the raster engine agrees with the trace engine
//! (which reflects by ray tracing) within 1e-3 on ≥ 99.5 % of the pixels away from the edges of
//! what the mirror shows. The cube must be seen in the mirror (meshes are not in the analytic
//! ray cast that mirror spheres use), so the test fails if the reflected pass is missing.

use glam::Vec3;
use illum_cpu::{RenderOptions, World};

const CUBE_OBJ: &str = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n";

const SCENE: &str = r#"
[render]
width = 240
height = 160
samples = 1
max_depth = 2

[camera]
position = [0.4, 1.3, 4.2]
look_at = [0.0, 0.8, -2.0]
fov = 50

[ambient]
irradiance = 0.2

[[material]]
name = "floor"
diffuse = [0.5, 0.5, 0.45]

[[material]]
name = "mirror"
diffuse = [0.02, 0.02, 0.02]
mirror = [0.9, 0.9, 0.9]

[[material]]
name = "red"
model = "blinn-phong"
diffuse = [0.6, 0.1, 0.1]
specular = [0.3, 0.3, 0.3]
shininess = 40

[[material]]
name = "blue"
diffuse = [0.1, 0.2, 0.6]

[[object]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"

[[object]]
type = "quad"
corner = [-2.0, 0.0, -2.0]
edge1 = [4.0, 0.0, 0.0]
edge2 = [0.0, 2.5, 0.0]
material = "mirror"

[[object]]
type = "mesh"
file = "cube.obj"
smooth = false
material = "red"
translate = [0.9, 0.4, 0.3]
rotate = [0, 30, 0]
scale = 0.4

[[object]]
type = "sphere"
center = [-0.9, 0.5, 0.2]
radius = 0.5
material = "blue"

[[light]]
type = "point"
position = [1.0, 3.0, 3.0]
power = 300
shadows = false
"#;

#[test]
fn a_planar_mirror_shows_meshes_as_the_trace_engine_does() {
    let Some(gpu) = illum_gpu::context::gpu_for_test("a_planar_mirror_shows_meshes_as_the_trace_engine_does") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("illum-planar-mirror-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cube.obj"), CUBE_OBJ).unwrap();
    std::fs::write(dir.join("scene.toml"), SCENE).unwrap();
    let scene = illum_core::scene::load_file(&dir.join("scene.toml")).expect("scene");
    let world = World::new(&scene);
    let trace = illum_cpu::render(&scene, &world, &RenderOptions::default()).expect("trace").image;
    let raster = illum_gpu::Raster::new(&gpu, &scene).expect("raster").render().expect("render");

    // Per pixel: the primary hit's material and, in the mirror, what the reflected ray hits.
    let (w, h) = (scene.render.width as i64, scene.render.height as i64);
    let f = scene.camera.frame(w as u32, h as u32);
    let mirror = 1u32;
    let cube = 2u32;
    let mut seen = vec![(u32::MAX, u32::MAX, f32::INFINITY, Vec3::ZERO); (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let d = f.direction(x as f32 + 0.5, y as f32 + 0.5);
            let Some(hit) = world.intersect(f.origin, d, 0.0, f32::INFINITY) else { continue };
            let mut s = (hit.material, u32::MAX, f32::INFINITY, Vec3::ZERO);
            if hit.material == mirror {
                let r = d - 2.0 * d.dot(hit.ns) * hit.ns;
                if let Some(h2) = world.intersect(world.offset(hit.p, hit.ng, r), r, 0.0, f32::INFINITY) {
                    s = (mirror, h2.material, h2.t, h2.ns);
                }
            }
            seen[(y * w + x) as usize] = s;
        }
    }
    let (mut n, mut ok, mut cube_px, mut worst) = (0usize, 0usize, 0usize, 0f32);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let (m, m2, t2, n2) = seen[i];
            if m != mirror {
                continue;
            }
            // Away from the edges of the mirror and of what it reflects.
            let mut edge = false;
            for dy in -1..=1i64 {
                for dx in -1..=1i64 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        edge = true;
                        continue;
                    }
                    let (mm, mm2, tt2, nn2) = seen[(ny * w + nx) as usize];
                    let jump = t2.is_finite() != tt2.is_finite() || (t2 - tt2).abs() > 0.05 * t2.min(tt2);
                    let crease = m2 != u32::MAX && n2.dot(nn2) < 0.9;
                    edge |= mm != m || mm2 != m2 || jump || crease;
                }
            }
            if edge {
                continue;
            }
            n += 1;
            cube_px += (m2 == cube) as usize;
            let (a, b) = (raster.pixels[i], trace.pixels[i]);
            let err = ((a - b).abs() / b.abs().max(Vec3::ONE)).max_element();
            worst = worst.max(err);
            ok += (err <= 1e-3) as usize;
        }
    }
    let frac = ok as f64 / n.max(1) as f64;
    eprintln!(
        "planar mirror: {n} mirror pixels compared, {cube_px} show the cube; {:.3} % within 1e-3 (worst {worst:e})",
        100.0 * frac
    );
    assert!(n > 2000, "the mirror covers only {n} comparable pixels");
    assert!(cube_px > 100, "the cube shows in only {cube_px} mirror pixels");
    assert!(frac >= 0.995, "only {:.3} % of mirror pixels agree within 1e-3", 100.0 * frac);
    let _ = std::fs::remove_dir_all(&dir);
}
