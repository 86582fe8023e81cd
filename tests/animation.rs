//! Camera paths: keyframes interpolate linearly and hold outside their range; bad paths
//! are refused with their location.

mod common;

use common::*;
use glam::DVec3;

#[test]
fn camera_path_interpolates_between_keyframes() {
    let scene = load_scene("scenes/orbit.toml");
    let a = scene.animation.as_ref().expect("orbit.toml is animated");
    assert_eq!(a.frames, 24);
    // Positions are in render space; add the render origin back to compare with the file.
    let p = |f| scene.camera_at(f).position + scene.render_origin;
    assert_eq!(p(0), DVec3::new(0.0, 2.5, 7.0));
    assert_eq!(p(12), DVec3::new(7.0, 3.5, 0.0));
    assert!((p(6) - DVec3::new(3.5, 3.0, 3.5)).length() < 1e-12);
    assert_eq!(p(23), DVec3::new(0.0, 2.5, -7.0));
    assert_eq!(p(40), p(23));
    let look_at = scene.camera_at(5).look_at + scene.render_origin;
    assert!((look_at - DVec3::new(0.0, 0.8, 0.0)).length() < 1e-12);
}

#[test]
fn keyframes_out_of_order_are_refused() {
    let text = "[animation]\nframes = 4\n[[animation.camera]]\nframe = 2\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[animation.camera]]\nframe = 1\nposition = [0, 1, 5]\nlook_at = [0, 0, 0]\n";
    let err = prism::scene::parse_str(
        text,
        std::path::Path::new("a.toml"),
        std::path::Path::new("."),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.starts_with("a.toml:8:9:") && err.contains("increasing frame order"),
        "{err}"
    );
}
