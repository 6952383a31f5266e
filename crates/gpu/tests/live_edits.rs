//! The viewer's live edits: `Raster::update_scene` (materials, lights, ambient, convention) and
//! `Raster::set_camera` give exactly the image of a raster engine built anew for the edited
//! scene; a change the buffers cannot take (another light type, so other shadow layers) is
//! refused so that the viewer rebuilds.

use glam::Vec3;
use illum_core::light::LightKind;
use illum_core::scene::Scene;

fn scene() -> Scene {
    let mut s = illum_core::demo::load("spheres").expect("demo");
    s.render.width = 160;
    s.render.height = 90;
    s.render.samples = 1;
    s
}

fn max_diff(a: &illum_core::image::Image, b: &illum_core::image::Image) -> f32 {
    a.pixels.iter().zip(&b.pixels).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f32::max)
}

#[test]
fn live_edits_give_the_image_of_a_new_raster_engine() {
    let Some(gpu) = illum_gpu::context::gpu_for_test("live_edits_give_the_image_of_a_new_raster_engine") else {
        return;
    };
    let a = scene();
    let mut r = illum_gpu::Raster::new(&gpu, &a).expect("raster");
    let before = r.render().expect("render");

    // Materials, a light's position and power, the ambient light and the convention.
    let mut b = a.clone();
    b.materials[3].shininess = 300.0;
    b.materials[1].diffuse = Vec3::new(0.2, 0.8, 0.3);
    if let LightKind::Point { position, power } = &mut b.lights[0].kind {
        *position += Vec3::new(1.0, 0.5, -0.5);
        *power *= 0.5;
    }
    b.ambient.color = Vec3::new(1.0, 0.6, 0.4);
    assert!(r.update_scene(&b), "same lights and layers: the buffers take the edit");
    let edited = r.render().expect("render");
    let fresh = illum_gpu::Raster::new(&gpu, &b).expect("raster").render().expect("render");
    assert!(max_diff(&before, &edited) > 1e-2, "the edit changed nothing");
    assert_eq!(max_diff(&edited, &fresh), 0.0, "update_scene differs from a new engine");

    // The camera.
    let mut c = b.clone();
    c.camera.position += Vec3::new(-1.5, 0.7, 0.4);
    r.set_camera(&c.camera);
    let moved = r.render().expect("render");
    let fresh = illum_gpu::Raster::new(&gpu, &c).expect("raster").render().expect("render");
    assert_eq!(max_diff(&moved, &fresh), 0.0, "set_camera differs from a new engine");

    // Another convention is another specialisation of the pipelines: refused.
    let mut d = c.clone();
    d.render.convention = illum_core::shading::Convention::Lecture;
    assert!(!r.update_scene(&d), "the convention is compiled into the pipelines");
    // A point light that becomes a directional one: other shadow layers, refused.
    let mut e = c.clone();
    e.lights[0].kind = LightKind::Directional { direction: Vec3::new(0.0, -1.0, 0.0), irradiance: 1.0 };
    assert!(!r.update_scene(&e), "a light with other shadow layers needs a new engine");
}
