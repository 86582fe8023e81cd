//! The scene file's meaning, from docs/scene-format.md alone. The CPU oracle
//! (src/reference.rs) reads the same loaded `Scene` as the GPU, so a loader bug in a
//! transform, a plane normal, torus radii or the camera basis passes every oracle test.
//! Here every expected value is computed by hand from the docs (as literals or closed forms
//! written in the test), never from a `Scene`'s matrices or any prism function that
//! interprets the scene; the scene goes in as TOML text and the observable comes back from
//! the GPU (traced hits, or the pixels of a one-ray-per-pixel render).

use crate::{gpu, render_exact};
use glam::DVec3;
use prism::Prepared;
use prism::gpu::layout::{GpuHit, GpuRay, NONE};

/// A scene from text (no asset files).
fn parse(text: &str) -> prism::scene::Scene {
    let dir = std::env::temp_dir();
    prism::scene::parse_str(text, &dir.join("meaning.toml"), &dir).unwrap()
}

/// A world-space ray over the whole line ahead, in f32 (most numbers below are exact in f32).
fn ray(origin: [f64; 3], direction: [f64; 3]) -> GpuRay {
    GpuRay {
        origin: origin.map(|x| x as f32),
        t_min: 0.0,
        direction: direction.map(|x| x as f32),
        t_max: f32::MAX,
    }
}

/// What a ray should meet: nothing, or prim `prim` at `t` with geometric normal `normal`.
enum Expect {
    Miss,
    Hit { prim: u32, t: f64, normal: [f64; 3] },
}
use Expect::{Hit, Miss};

/// A hit on prim `prim` at `t` with normal `normal`.
fn hit(prim: u32, t: f64, normal: [f64; 3]) -> Expect {
    Hit { prim, t, normal }
}

/// Traces `cases` through `scene` on the GPU and checks each answer; returns the largest
/// relative t error and the largest normal component error, or None without a GPU.
fn check_hits(what: &str, scene: &str, cases: &[(GpuRay, Expect)]) -> Option<(f64, f64)> {
    let gpu = gpu()?;
    let prepared = Prepared::new(parse(scene));
    let rays: Vec<GpuRay> = cases.iter().map(|(r, _)| *r).collect();
    let hits: Vec<GpuHit> = prepared.trace(gpu, &rays, false).expect("trace");
    let (mut worst_t, mut worst_n) = (0.0f64, 0.0f64);
    for (i, ((r, expect), h)) in cases.iter().zip(&hits).enumerate() {
        let at = format!(
            "{what}: ray {i} from {:?} along {:?}",
            r.origin, r.direction
        );
        match expect {
            Miss => assert_eq!(h.prim, NONE, "{at}: expected a miss, hit {h:?}"),
            Hit { prim, t, normal } => {
                assert_eq!(
                    h.prim, *prim,
                    "{at}: expected prim {prim} at t {t}, got {h:?}"
                );
                let t_error = (h.t as f64 - t).abs() / t;
                let n_error = (0..3)
                    .map(|k| (h.normal[k] as f64 - normal[k]).abs())
                    .fold(0.0, f64::max);
                assert!(t_error < 2e-6, "{at}: t {} expected {t}", h.t);
                assert!(
                    n_error < 1e-6,
                    "{at}: normal {:?} expected {normal:?}",
                    h.normal
                );
                worst_t = worst_t.max(t_error);
                worst_n = worst_n.max(n_error);
            }
        }
    }
    eprintln!(
        "{what}: {} rays as computed by hand; max rel t error {worst_t:.2e}, max normal error {worst_n:.2e}",
        cases.len()
    );
    Some((worst_t, worst_n))
}

/// Straight down (−y) from height 5 at (x, z).
fn down(x: f64, z: f64) -> GpuRay {
    ray([x, 5.0, z], [0.0, -1.0, 0.0])
}

const UP: [f64; 3] = [0.0, 1.0, 0.0];

/// R_y(θ) = [[cos θ, 0, sin θ], [0, 1, 0], [−sin θ, 0, cos θ]] (right-handed, as the docs
/// state), so at 90° object (x, y, z) goes to (z, y, −x): +x to −z, +z to +x.
/// The box [−1, 1]³ scaled by [2, 0.1, 0.1] therefore lies along z, |z| ≤ 2, |x|, |y| ≤ 0.1
/// (top face y = 0.1: a ray down from y = 5 hits at t = 4.9; end face z = 2: from z = 10,
/// t = 8). A marker sphere of centre [2.5, 0, 0] (object space) and radius 0.25 ends up
/// at (0, 0, −2.5) (top at y = 0.25: t = 4.75), not at +z and not on the x axis.
#[test]
fn rotate_y_by_90_degrees_turns_object_x_to_world_minus_z() {
    let scene = r#"
        [[objects]]
        type = "box"
        scale = [2, 0.1, 0.1]
        rotate = [0, 90, 0]
        [[objects]]
        type = "sphere"
        center = [2.5, 0, 0]
        radius = 0.25
        rotate = [0, 90, 0]
    "#;
    let cases = [
        (down(0.0, 1.5), hit(0, 4.9, UP)),
        (down(0.0, -1.5), hit(0, 4.9, UP)),
        (down(0.05, 1.9), hit(0, 4.9, UP)),
        (down(1.5, 0.0), Miss),
        (down(-1.5, 0.0), Miss),
        (down(0.0, 2.1), Miss),
        (down(0.15, 1.0), Miss),
        (
            ray([0.0, 0.0, 10.0], [0.0, 0.0, -1.0]),
            hit(0, 8.0, [0.0, 0.0, 1.0]),
        ),
        (
            ray([10.0, 0.0, 1.0], [-1.0, 0.0, 0.0]),
            hit(0, 9.9, [1.0, 0.0, 0.0]),
        ),
        (down(0.0, -2.5), hit(1, 4.75, UP)),
        (down(0.0, 2.5), Miss),
        (down(2.5, 0.0), Miss),
    ];
    check_hits("rotate y 90", scene, &cases);
}

/// R_x(θ) = [[1, 0, 0], [0, cos θ, −sin θ], [0, sin θ, cos θ]]: at 90° (x, y, z) goes to
/// (x, −z, y), +y to +z. A box scaled [0.1, 2, 0.1] (long along y) then lies along z,
/// |z| ≤ 2, |x|, |y| ≤ 0.1: a ray down at (0, ·, ±1.5) hits its top y = 0.1 at t = 4.9,
/// one from z = −10 its end z = −2 at t = 8, and a ray along −z at y = 1.5 (where it stood
/// before turning) misses. The marker sphere at object [0, 2.5, 0], radius 0.25, goes to
/// (0, 0, 2.5) (top at t = 4.75), not to −z. Swapping the x and z angles would leave the
/// box standing along y (turned about z it lies along −x).
#[test]
fn rotate_x_by_90_degrees_turns_object_y_to_world_plus_z() {
    let scene = r#"
        [[objects]]
        type = "box"
        scale = [0.1, 2, 0.1]
        rotate = [90, 0, 0]
        [[objects]]
        type = "sphere"
        center = [0, 2.5, 0]
        radius = 0.25
        rotate = [90, 0, 0]
    "#;
    let cases = [
        (down(0.0, 1.5), hit(0, 4.9, UP)),
        (down(0.0, -1.5), hit(0, 4.9, UP)),
        (down(1.5, 0.0), Miss),
        (down(-1.5, 0.0), Miss),
        (ray([0.0, 1.5, 10.0], [0.0, 0.0, -1.0]), Miss),
        (
            ray([0.0, 0.0, -10.0], [0.0, 0.0, 1.0]),
            hit(0, 8.0, [0.0, 0.0, -1.0]),
        ),
        (down(0.0, 2.5), hit(1, 4.75, UP)),
        (down(0.0, -2.5), Miss),
    ];
    check_hits("rotate x 90", scene, &cases);
}

/// R_z(θ) = [[cos θ, −sin θ, 0], [sin θ, cos θ, 0], [0, 0, 1]]: at 90° (x, y, z) goes to
/// (−y, x, z), +x to +y. A box scaled [2, 0.1, 0.1] then stands along y, |y| ≤ 2: a ray
/// up from y = −5 hits its bottom y = −2 at t = 3, a ray along −z at height y = 1.5 hits its
/// face z = 0.1 at t = 9.9, and rays down at x = ±1.5 miss. The marker sphere at object
/// [2.5, 0, 0], radius 0.25, goes to (0, 2.5, 0): a ray along −z at y = 2.5 hits its front
/// z = 0.25 at t = 9.75, one at y = −2.5 misses. Swapped x and z angles would leave the box
/// along x (about x it does not move).
#[test]
fn rotate_z_by_90_degrees_turns_object_x_to_world_plus_y() {
    let scene = r#"
        [[objects]]
        type = "box"
        scale = [2, 0.1, 0.1]
        rotate = [0, 0, 90]
        [[objects]]
        type = "sphere"
        center = [2.5, 0, 0]
        radius = 0.25
        rotate = [0, 0, 90]
    "#;
    let back = |y: f64| ray([0.0, y, 10.0], [0.0, 0.0, -1.0]);
    let front = [0.0, 0.0, 1.0];
    let cases = [
        (
            ray([0.05, -5.0, 0.05], [0.0, 1.0, 0.0]),
            hit(0, 3.0, [0.0, -1.0, 0.0]),
        ),
        (back(1.5), hit(0, 9.9, front)),
        (back(-1.5), hit(0, 9.9, front)),
        (down(1.5, 0.0), Miss),
        (down(-1.5, 0.0), Miss),
        (back(2.5), hit(1, 9.75, front)),
        (back(-2.5), Miss),
        (ray([-2.5, 0.0, 10.0], [0.0, 0.0, -1.0]), Miss),
    ];
    check_hits("rotate z 90", scene, &cases);
}

/// The sense at an angle that is not a multiple of 90°: rotate = [0, 30, 0] takes object +x
/// to (cos 30°, 0, −sin 30°) = (√3/2, 0, −1/2), so the thin box (scale [2, 0.1, 0.1]) lies
/// along that line: a ray down through the point 1.5 · (√3/2, 0, −1/2) hits its top at
/// t = 4.9; through the mirror point 1.5 · (√3/2, 0, +1/2) (a clockwise turn) it misses.
/// Horizontally, a ray from 10 · (√3/2, 0, −1/2) back to the origin meets the end face
/// (object x = 1, at distance 2 from the centre along the axis) at t = 8 with normal
/// (√3/2, 0, −1/2).
#[test]
fn positive_rotation_angles_turn_counter_clockwise_about_the_axis() {
    let (c, s) = (3f64.sqrt() / 2.0, 0.5);
    let scene = r#"
        [[objects]]
        type = "box"
        scale = [2, 0.1, 0.1]
        rotate = [0, 30, 0]
    "#;
    // f32 origins: t is measured from where the ray really starts.
    let along = |k: f64| [k * c, 0.0, -k * s].map(|x| x as f32 as f64);
    let o = along(10.0);
    let t_end = (DVec3::from_array(o).length()) - 2.0;
    let cases = [
        (down(1.5 * c, -1.5 * s), hit(0, 4.9, UP)),
        (down(-1.5 * c, 1.5 * s), hit(0, 4.9, UP)),
        (down(1.5 * c, 1.5 * s), Miss),
        (ray(o, [-c, 0.0, s]), hit(0, t_end, [c, 0.0, -s])),
    ];
    check_hits("rotate y 30", scene, &cases);
    let scene_z = r#"
        [[objects]]
        type = "box"
        scale = [2, 0.1, 0.1]
        rotate = [0, 0, 30]
    "#;
    // R_z(30°) takes +x to (√3/2, 1/2, 0): rays along −z through 1.5 of that hit the
    // front face z = 0.1 at t = 9.9; through the clockwise image (√3/2, −1/2) they miss.
    let back = |x: f64, y: f64| ray([x, y, 10.0], [0.0, 0.0, -1.0]);
    let cases_z = [
        (back(1.5 * c, 1.5 * s), hit(0, 9.9, [0.0, 0.0, 1.0])),
        (back(1.5 * c, -1.5 * s), Miss),
    ];
    check_hits("rotate z 30", scene_z, &cases_z);
    let scene_x = r#"
        [[objects]]
        type = "box"
        scale = [0.1, 2, 0.1]
        rotate = [30, 0, 0]
    "#;
    // R_x(30°) takes +y to (0, √3/2, 1/2): rays along −x through 1.5 of that hit the face
    // x = 0.1 at t = 9.9; through (0, √3/2, −1/2) they miss.
    let side = |y: f64, z: f64| ray([10.0, y, z], [-1.0, 0.0, 0.0]);
    let cases_x = [
        (side(1.5 * c, 1.5 * s), hit(0, 9.9, [1.0, 0.0, 0.0])),
        (side(1.5 * c, -1.5 * s), Miss),
    ];
    check_hits("rotate x 30", scene_x, &cases_x);
}

/// world_from_object = translate · Rz · Ry · Rx · scale with scale [0.5, 1, 2],
/// rotate [90, 0, 90], translate [1, 2, 3]. The cube [−1, 1]³ scaled has half-extents
/// (0.5, 1, 2); R_x(90°) maps (x, y, z) to (x, −z, y): half-extents (0.5, 2, 1); R_z(90°)
/// maps (x, y, z) to (−y, x, z): half-extents (2, 0.5, 1). Translated: the world box
/// [−1, 3] × [1.5, 2.5] × [2, 4], corner (3, 2.5, 4). (Rx after Rz would give
/// half-extents (1, 2, 0.5); translating before scaling and rotating would move the
/// centre to R·S·t = (−4, 0.5, 2).) Rays along each axis hit each face at the
/// hand-computed distance with its outward axis normal, and rays 0.01 inside and outside
/// the corner hit and miss.
#[test]
fn box_is_scaled_then_rotated_x_then_z_then_translated() {
    let scene = r#"
        [[objects]]
        type = "box"
        scale = [0.5, 1, 2]
        rotate = [90, 0, 90]
        translate = [1, 2, 3]
    "#;
    let cases = [
        (
            ray([10.0, 2.1, 3.2], [-1.0, 0.0, 0.0]),
            hit(0, 7.0, [1.0, 0.0, 0.0]),
        ),
        (
            ray([-10.0, 2.1, 3.2], [1.0, 0.0, 0.0]),
            hit(0, 9.0, [-1.0, 0.0, 0.0]),
        ),
        (
            ray([1.3, 10.0, 3.2], [0.0, -1.0, 0.0]),
            hit(0, 7.5, [0.0, 1.0, 0.0]),
        ),
        (
            ray([1.3, -10.0, 3.2], [0.0, 1.0, 0.0]),
            hit(0, 11.5, [0.0, -1.0, 0.0]),
        ),
        (
            ray([1.3, 2.1, 10.0], [0.0, 0.0, -1.0]),
            hit(0, 6.0, [0.0, 0.0, 1.0]),
        ),
        (
            ray([1.3, 2.1, -10.0], [0.0, 0.0, 1.0]),
            hit(0, 12.0, [0.0, 0.0, -1.0]),
        ),
        // The corner (3, 2.5, 4), from +z.
        (
            ray([2.99, 2.49, 10.0], [0.0, 0.0, -1.0]),
            hit(0, 6.0, [0.0, 0.0, 1.0]),
        ),
        (ray([3.01, 2.49, 10.0], [0.0, 0.0, -1.0]), Miss),
        (ray([2.99, 2.51, 10.0], [0.0, 0.0, -1.0]), Miss),
        // ... and from +x, just inside its z = 4 edge.
        (
            ray([10.0, 2.49, 3.99], [-1.0, 0.0, 0.0]),
            hit(0, 7.0, [1.0, 0.0, 0.0]),
        ),
        (ray([10.0, 2.49, 4.01], [-1.0, 0.0, 0.0]), Miss),
    ];
    check_hits("box scale/rotate/translate", scene, &cases);
}

/// A plane's `point` and `normal` are in object space. normal = [0, 0, 2] (normalised to
/// +z) and point = [0, 0, 1] give the object plane z = 1 facing +z; rotate = [0, 90, 0]
/// (R_y(90°): (x, y, z) → (z, y, −x)) turns the point to (1, 0, 0) and the normal to +x;
/// translate = [0.5, 0, 0] moves it to x = 1.5. A ray from x = 10 along −x hits at t = 8.5,
/// one from x = −3 along +x at t = 4.5, both with normal +x (the geometric normal faces
/// where the surface faces, whichever side the ray comes from); along (−1, 0, 1)/√2 from
/// x = 10, t = 8.5 √2. Second scene: normal = [1, 0, 0], point = [1, 0, 0],
/// rotate = [0, 0, 60] (R_z: +x → (cos 60°, sin 60°, 0)) is the plane n·p = 1 with
/// n = (1/2, √3/2, 0): a ray from the origin along n hits at t = 1, one from 3n along −n at
/// t = 2, and one along +x from the origin at t = 1 / (n·x) = 2.
#[test]
fn plane_normal_and_point_turn_with_rotate() {
    let scene = r#"
        [[objects]]
        type = "plane"
        point = [0, 0, 1]
        normal = [0, 0, 2]
        rotate = [0, 90, 0]
        translate = [0.5, 0, 0]
    "#;
    let px = [1.0, 0.0, 0.0];
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let cases = [
        (ray([10.0, 1.0, 1.0], [-1.0, 0.0, 0.0]), hit(0, 8.5, px)),
        (ray([-3.0, 0.2, 0.4], [1.0, 0.0, 0.0]), hit(0, 4.5, px)),
        (
            ray([10.0, 0.0, 0.0], [-h, 0.0, h]),
            hit(0, 8.5 * 2f64.sqrt(), px),
        ),
        (ray([10.0, 0.0, 0.0], [0.0, 1.0, 0.0]), Miss),
        (ray([10.0, 0.0, 0.0], [1.0, 0.0, 0.0]), Miss),
    ];
    check_hits("plane rotated y 90", scene, &cases);
    let scene_60 = r#"
        [[objects]]
        type = "plane"
        point = [1, 0, 0]
        normal = [1, 0, 0]
        rotate = [0, 0, 60]
    "#;
    let n = [0.5, 3f64.sqrt() / 2.0, 0.0];
    let cases_60 = [
        (ray([0.0; 3], n), hit(0, 1.0, n)),
        (ray(n.map(|x| 3.0 * x), n.map(|x| -x)), hit(0, 2.0, n)),
        (ray([0.0; 3], [1.0, 0.0, 0.0]), hit(0, 2.0, n)),
        (ray([0.0; 3], n.map(|x| -x)), Miss),
    ];
    check_hits("plane rotated z 60", scene_60, &cases_60);
}

/// A torus of major radius 2 and minor radius 0.5 (object space, about the y axis),
/// scale 1.5 (so R = 3, r = 0.75 in the world), rotate = [90, 0, 0] (R_x(90°) takes its
/// axis +y to +z, so the ring lies in a plane z = const) and translate [1, −2, 4]: the ring
/// centre is c = (1, −2, 4), the axis z. In the ring plane, a ray from c + (10, 0, 0)
/// along −x meets the outer equator at distance R + r = 3.75 from c: t = 6.25, normal +x;
/// from c along +x it meets the inner equator at R − r = 2.25: t = 2.25, normal −x
/// (towards the axis); along (−1, −1, 0)/√2 from c + (5, 5, 0): t = 5√2 − 3.75, normal
/// (1, 1, 0)/√2; from c along −y the inner equator at t = 2.25, normal +y. Parallel to the
/// axis at distance R from it, a ray from z = 10 meets the top of the tube, z = 4 + r:
/// t = 5.25, normal +z (from z = −10 the bottom, z = 4 − r: t = 13.25, normal −z); down the
/// axis through the hole it misses, and so does a ray along −y at x = 1 that stays 1.5 > r
/// above the ring's plane (it would cut a ring lying in the plane x = 1).
#[test]
fn transformed_torus_has_its_radii_scaled_and_its_axis_turned() {
    let scene = r#"
        [[objects]]
        type = "torus"
        major_radius = 2
        minor_radius = 0.5
        scale = 1.5
        rotate = [90, 0, 0]
        translate = [1, -2, 4]
    "#;
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let cases = [
        (
            ray([11.0, -2.0, 4.0], [-1.0, 0.0, 0.0]),
            hit(0, 6.25, [1.0, 0.0, 0.0]),
        ),
        (
            ray([1.0, -2.0, 4.0], [1.0, 0.0, 0.0]),
            hit(0, 2.25, [-1.0, 0.0, 0.0]),
        ),
        (
            ray([1.0, -2.0, 4.0], [0.0, -1.0, 0.0]),
            hit(0, 2.25, [0.0, 1.0, 0.0]),
        ),
        (
            ray([6.0, 3.0, 4.0], [-h, -h, 0.0]),
            hit(0, 5.0 * 2f64.sqrt() - 3.75, [h, h, 0.0]),
        ),
        (
            ray([1.0, 1.0, 10.0], [0.0, 0.0, -1.0]),
            hit(0, 5.25, [0.0, 0.0, 1.0]),
        ),
        (
            ray([4.0, -2.0, -10.0], [0.0, 0.0, 1.0]),
            hit(0, 13.25, [0.0, 0.0, -1.0]),
        ),
        (ray([1.0, -2.0, 10.0], [0.0, 0.0, -1.0]), Miss),
        (ray([1.0, 10.0, 4.0 + 1.5], [0.0, -1.0, 0.0]), Miss),
    ];
    check_hits("torus", scene, &cases);
}

/// The camera ray through the centre of pixel (x, y) of an n × n image, as the camera
/// section of the docs defines it: forward = normalize(look_at − position),
/// right = normalize(forward × up), up' = right × forward, x from the left column and y
/// from the top row, direction forward + sx·right + sy·up' with
/// sx = (2(x + ½)/n − 1)·tan(fov/2)·(width/height = 1) and sy = (1 − 2(y + ½)/n)·tan(fov/2).
fn documented_ray(
    position: DVec3,
    look_at: DVec3,
    up: DVec3,
    fov_deg: f64,
    n: u32,
    (x, y): (u32, u32),
) -> DVec3 {
    let forward = (look_at - position).normalize();
    let right = forward.cross(up).normalize();
    let up = right.cross(forward);
    let tan = (fov_deg.to_radians() / 2.0).tan();
    let sx = (2.0 * (x as f64 + 0.5) / n as f64 - 1.0) * tan;
    let sy = (1.0 - 2.0 * (y as f64 + 0.5) / n as f64) * tan;
    (forward + sx * right + sy * up).normalize()
}

/// Checker value f = (⌊uu⌋ + ⌊vv⌋) mod 2, and the distance of (uu, vv) from the nearest
/// cell edge (in uv units).
fn checker(uu: f64, vv: f64) -> (f64, f64) {
    let f = ((uu.floor() + vv.floor()) as i64).rem_euclid(2) as f64;
    let edge = |a: f64| (a - a.round()).abs();
    (f, edge(uu).min(edge(vv)))
}

const CAMERA_SIZE: u32 = 48;

/// The camera basis and pixel convention: an oblique camera (position [1.3, 2.2, 4.1],
/// look_at [0.2, 0.1, −0.3], up [0.3, 1, 0.2] — not perpendicular to the view —, fov 50°,
/// 48 × 48) over the plane y = 0 with a checker of repeat [2, 2] (uv = world (x, z), so
/// f = (⌊2x⌋ + ⌊2z⌋) mod 2) under ambient light 1 only, so every pixel is exactly the
/// material's colour (f = 0), the checker colour (f = 1) or the background (a ray that does
/// not point down). Each pixel's ray is the docs' (`documented_ray`), its hit
/// position + t·d with t = −position.y / d.y; every pixel whose hit lies nearer than 30 and
/// at least 10⁻³ (uv units, 5·10⁻⁴ world) from a cell edge must show the predicted colour
/// within 10⁻⁶. Swapping right and up, flipping the image or a wrong fov moves the checker
/// in most of them.
#[test]
fn camera_rays_follow_the_documented_basis_and_pixel_convention() {
    let n = CAMERA_SIZE;
    let scene = parse(&format!(
        r#"
        [camera]
        position = [1.3, 2.2, 4.1]
        look_at = [0.2, 0.1, -0.3]
        up = [0.3, 1, 0.2]
        fov_deg = 50
        width = {n}
        height = {n}
        [render]
        background = [0, 0, 1]
        [materials.t]
        diffuse = [0.9, 0.6, 0.2]
        [materials.t.texture]
        type = "checker"
        color = [0.1, 0.3, 0.7]
        repeat = [2, 2]
        [[objects]]
        type = "plane"
        material = "t"
        [[lights]]
        type = "ambient"
        "#
    ));
    let Some(image) = render_exact(&scene, n) else {
        return;
    };
    let image = image.mean();
    let (position, look_at, up) = (
        DVec3::new(1.3, 2.2, 4.1),
        DVec3::new(0.2, 0.1, -0.3),
        DVec3::new(0.3, 1.0, 0.2),
    );
    let colours = [[0.9, 0.6, 0.2], [0.1, 0.3, 0.7]];
    let (mut checked, mut sky, mut per_colour, mut worst) = (0, 0, [0; 2], 0.0f64);
    for y in 0..n {
        for x in 0..n {
            let d = documented_ray(position, look_at, up, 50.0, n, (x, y));
            let got = image[(y * n + x) as usize];
            let expected = if d.y >= -1e-3 {
                if d.y > 1e-3 {
                    sky += 1;
                    [0.0, 0.0, 1.0]
                } else {
                    continue;
                }
            } else {
                let t = -position.y / d.y;
                let p = position + t * d;
                let (f, edge) = checker(2.0 * p.x, 2.0 * p.z);
                if t > 30.0 || edge < 1e-3 {
                    continue;
                }
                per_colour[f as usize] += 1;
                colours[f as usize]
            };
            let error = (0..3)
                .map(|k| (got[k] as f64 - expected[k]).abs())
                .fold(0.0, f64::max);
            assert!(
                error < 1e-6,
                "pixel ({x}, {y}): {got:?}, expected {expected:?} (ray {d:?})"
            );
            worst = worst.max(error);
            checked += 1;
        }
    }
    eprintln!(
        "camera: {checked} of {} pixels checked ({sky} background, {per_colour:?} per checker colour), max error {worst:.2e}",
        n * n
    );
    assert!(
        checked as u32 > n * n * 8 / 10,
        "only {checked} pixels checked"
    );
    assert!(
        sky > 10 && per_colour.iter().all(|&c| c > 200),
        "{sky} {per_colour:?}"
    );
}

const UV_SIZE: u32 = 64;

/// The uv transform. The camera looks straight down from (0.3, 4, 0.2) with up −z and fov
/// 60°: forward (0, −1, 0), right = forward × up = (1, 0, 0), up' = (0, 0, −1), so pixel
/// (x, y) sees p = (0.3 + 4 sx, 0, 0.2 − 4 sy), sx, sy as in `documented_ray` (tan 30°).
/// The plane is translated by [0.25, 0, −0.5], so its object-space (u, v) = (x, z) is
/// (p.x − 0.25, p.z + 0.5). The checker has repeat [2, 3], rotation 30° and offset
/// [0.1, 0.7]: scaled, then turned counter-clockwise, then offset,
///   uu = cos 30°·2u − sin 30°·3v + 0.1,   vv = sin 30°·2u + cos 30°·3v + 0.7,
/// f = (⌊uu⌋ + ⌊vv⌋) mod 2, and under ambient light 1 the pixel is exactly
/// diffuse·(1 − f) + color·f. Worked example, pixel (32, 32): sx = tan 30°/64 = 0.0090211,
/// sy = −0.0090211, p = (0.336084, 0, 0.236084), (u, v) = (0.086084, 0.736084),
/// uu = −0.85502, vv = 2.69849, ⌊uu⌋ + ⌊vv⌋ = 1: the checker colour. Every pixel at least
/// 0.01 from a cell edge is checked within 10⁻⁶, and the image must contradict each
/// plausible misreading (clockwise rotation, no offset, repeat after the rotation, offset
/// before the repeat, world instead of object uv) in at least 5 % of the pixels.
#[test]
fn texture_repeat_rotation_and_offset_transform_plane_uv() {
    let n = UV_SIZE;
    let scene = parse(&format!(
        r#"
        [camera]
        position = [0.3, 4, 0.2]
        look_at = [0.3, 0, 0.2]
        up = [0, 0, -1]
        fov_deg = 60
        width = {n}
        height = {n}
        [render]
        background = [0, 0, 1]
        [materials.t]
        diffuse = [0.9, 0.6, 0.2]
        [materials.t.texture]
        type = "checker"
        color = [0.1, 0.3, 0.7]
        repeat = [2, 3]
        rotation = 30
        offset = [0.1, 0.7]
        [[objects]]
        type = "plane"
        material = "t"
        translate = [0.25, 0, -0.5]
        [[lights]]
        type = "ambient"
        "#
    ));
    let Some(image) = render_exact(&scene, n) else {
        return;
    };
    let image = image.mean();
    let colours = [[0.9, 0.6, 0.2], [0.1, 0.3, 0.7]];
    let tan = (30f64).to_radians().tan();
    let (c, s) = (3f64.sqrt() / 2.0, 0.5);
    let seen = |x: u32, y: u32| {
        let sx = (2.0 * (x as f64 + 0.5) / n as f64 - 1.0) * tan;
        let sy = (1.0 - 2.0 * (y as f64 + 0.5) / n as f64) * tan;
        (0.3 + 4.0 * sx, 0.2 - 4.0 * sy)
    };
    // The documented transform and the misreadings it must be told apart from.
    type Map = fn(f64, f64, f64, f64) -> (f64, f64);
    let documented: Map = |u, v, c, s| {
        (
            c * 2.0 * u - s * 3.0 * v + 0.1,
            s * 2.0 * u + c * 3.0 * v + 0.7,
        )
    };
    let misreadings: [(&str, Map); 4] = [
        ("clockwise", |u, v, c, s| {
            (
                c * 2.0 * u + s * 3.0 * v + 0.1,
                -s * 2.0 * u + c * 3.0 * v + 0.7,
            )
        }),
        ("no offset", |u, v, c, s| {
            (c * 2.0 * u - s * 3.0 * v, s * 2.0 * u + c * 3.0 * v)
        }),
        ("repeat after rotation", |u, v, c, s| {
            (2.0 * (c * u - s * v) + 0.1, 3.0 * (s * u + c * v) + 0.7)
        }),
        ("offset before repeat", |u, v, c, s| {
            let (u, v) = (u + 0.1, v + 0.7);
            (c * 2.0 * u - s * 3.0 * v, s * 2.0 * u + c * 3.0 * v)
        }),
    ];
    let (x, z) = seen(32, 32);
    let (uu, vv) = documented(x - 0.25, z + 0.5, c, s);
    assert!(
        (uu + 0.85502).abs() < 1e-4 && (vv - 2.69849).abs() < 1e-4,
        "{uu} {vv}"
    );
    let centre = image[(32 * n + 32) as usize];
    assert!(
        (0..3).all(|k| (centre[k] as f64 - colours[1][k]).abs() < 1e-6),
        "pixel (32, 32): {centre:?}"
    );
    let (mut checked, mut worst, mut per_colour) = (0, 0.0f64, [0; 2]);
    let mut contradicted = [0; 5];
    for y in 0..n {
        for x in 0..n {
            let (px, pz) = seen(x, y);
            let (u, v) = (px - 0.25, pz + 0.5);
            let (uu, vv) = documented(u, v, c, s);
            let (f, edge) = checker(uu, vv);
            if edge < 0.01 {
                continue;
            }
            let got = image[(y * n + x) as usize];
            let expected = colours[f as usize];
            let error = (0..3)
                .map(|k| (got[k] as f64 - expected[k]).abs())
                .fold(0.0, f64::max);
            assert!(
                error < 1e-6,
                "pixel ({x}, {y}): {got:?}, expected {expected:?} at uv ({u}, {v}) → ({uu}, {vv})"
            );
            worst = worst.max(error);
            checked += 1;
            per_colour[f as usize] += 1;
            for (k, (_, map)) in misreadings.iter().enumerate() {
                let (a, b) = map(u, v, c, s);
                contradicted[k] += (checker(a, b).0 != f) as usize;
            }
            // World instead of object uv: the translation ignored.
            let (a, b) = documented(px, pz, c, s);
            contradicted[4] += (checker(a, b).0 != f) as usize;
        }
    }
    eprintln!(
        "uv transform: {checked} of {} pixels checked ({per_colour:?} per colour), max error {worst:.2e}; misreadings contradicted in {contradicted:?} of them",
        n * n
    );
    assert!(
        checked as u32 > n * n * 8 / 10,
        "only {checked} pixels checked"
    );
    assert!(per_colour.iter().all(|&c| c > 500), "{per_colour:?}");
    for (k, name) in [
        "clockwise",
        "no offset",
        "repeat after rotation",
        "offset before repeat",
        "world uv",
    ]
    .iter()
    .enumerate()
    {
        assert!(
            contradicted[k] * 20 > checked,
            "the image does not tell the docs' transform from '{name}'"
        );
    }
}

const SPOT_SIZE: u32 = 64;

/// Spot cone edges. A spot light at (0, 2, 0) along −y with cone_deg 30 and soft_edge_deg
/// 10 over the plane y = 0 (diffuse [1, 0.5, 0.25], no ambient light, no attenuation), seen
/// straight down from (0, 5, 0) (up −z, fov 40°: pixel (x, y) sees p = (5 sx, 0, −5 sy),
/// tan 20°). At p, with d = √(|p|² + 4) its distance to the light, the angle θ from the axis
/// has cos θ = 2/d, and N·L = cos θ too, so the pixel is kd · spot · cos θ with
/// spot = 1 for θ ≤ 20° (cone − soft edge), 0 for θ ≥ 30°, and between them the smoothstep
/// in cos: s = (cos θ − cos 30°)/(cos 20° − cos 30°), spot = s²(3 − 2s). Every pixel is
/// checked: within 10⁻⁶ inside, 10⁻⁷ outside (0), 10⁻⁵ in the rim, where the smoothstep's
/// slope, up to 1.5/(cos 20° − cos 30°) ≈ 20, magnifies f32 errors in cos θ. Each region
/// must hold many pixels, and the rim pixels must tell the smoothstep in cos from a
/// smoothstep in the angle and from a linear ramp in cos.
#[test]
fn spot_cone_is_full_inside_zero_outside_and_smoothstep_in_cos_between() {
    let n = SPOT_SIZE;
    let scene = parse(&format!(
        r#"
        [camera]
        position = [0, 5, 0]
        look_at = [0, 0, 0]
        up = [0, 0, -1]
        fov_deg = 40
        width = {n}
        height = {n}
        [materials.m]
        diffuse = [1, 0.5, 0.25]
        [[objects]]
        type = "plane"
        material = "m"
        [[lights]]
        type = "spot"
        position = [0, 2, 0]
        direction = [0, -1, 0]
        cone_deg = 30
        soft_edge_deg = 10
        "#
    ));
    let Some(image) = render_exact(&scene, n) else {
        return;
    };
    let image = image.mean();
    let tan = (20f64).to_radians().tan();
    let (cos_inner, cos_outer) = ((20f64).to_radians().cos(), (30f64).to_radians().cos());
    let kd = [1.0, 0.5, 0.25];
    let smoothstep = |s: f64| {
        let s = s.clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    };
    let (mut counts, mut worst, mut told_apart) = ([0; 3], [0.0f64; 3], [0; 2]);
    for y in 0..n {
        for x in 0..n {
            let sx = (2.0 * (x as f64 + 0.5) / n as f64 - 1.0) * tan;
            let sy = (1.0 - 2.0 * (y as f64 + 0.5) / n as f64) * tan;
            let (px, pz) = (5.0 * sx, -5.0 * sy);
            let cos = 2.0 / (px * px + pz * pz + 4.0).sqrt();
            let angle = cos.acos().to_degrees();
            let (region, spot) = if angle <= 20.0 {
                (0, 1.0)
            } else if angle >= 30.0 {
                (2, 0.0)
            } else {
                (1, smoothstep((cos - cos_outer) / (cos_inner - cos_outer)))
            };
            let got = image[(y * n + x) as usize];
            let error = (0..3)
                .map(|k| (got[k] as f64 - kd[k] * spot * cos).abs())
                .fold(0.0, f64::max);
            assert!(
                error < [1e-6, 1e-5, 1e-7][region],
                "pixel ({x}, {y}) at {angle:.3}° from the axis: {got:?}, expected {:?}",
                kd.map(|k| k * spot * cos)
            );
            counts[region] += 1;
            worst[region] = worst[region].max(error);
            if region == 1 {
                let in_angle = smoothstep((30.0 - angle) / 10.0);
                let linear = (cos - cos_outer) / (cos_inner - cos_outer);
                for (k, other) in [in_angle, linear].into_iter().enumerate() {
                    told_apart[k] += ((got[0] as f64 - other * cos).abs() > 1e-3) as usize;
                }
            }
        }
    }
    eprintln!(
        "spot: pixels inside / rim / outside {counts:?}, max errors {:.2e} / {:.2e} / {:.2e}; rim pixels that rule out smoothstep-in-angle / linear-in-cos {told_apart:?}",
        worst[0], worst[1], worst[2]
    );
    assert!(counts.iter().all(|&c| c > 300), "{counts:?}");
    assert!(
        told_apart.iter().all(|&k| k * 2 > counts[1]),
        "{told_apart:?} of {}",
        counts[1]
    );
}

/// A mirroring `scale` turns a mesh's winding inside out while its vertex normals stay
/// outward; the loader swaps two vertices of each placed triangle (and instances carry the
/// determinant's sign), so a smooth mesh mirrored in x renders as the mirror image of the
/// unmirrored one. Camera and light sit on the plane x = 0 and the pixel centres are
/// symmetric about it, so the two images agree pixel for pixel but for rays that graze a
/// silhouette. Before the fix the mirrored smooth teapot got only ambient light on most of
/// its pixels.
#[test]
fn a_mirrored_smooth_mesh_renders_as_the_mirror_image() {
    let teapot = crate::common::repo_path("scenes/assets/teapot.obj");
    let scene = |sx: f64, instanced: bool| {
        let object = |extra: &str| {
            format!(
                "[[objects]]\ntype = \"mesh\"\nfile = \"{}\"\nmaterial = \"m\"\nsmooth = true\n{extra}\n",
                teapot.display()
            )
        };
        let mut text = String::from(
            "[camera]\nposition = [0, 2, 6]\nlook_at = [0, 0.7, 0]\n[render]\nbackground = [0.1, 0.2, 0.3]\n\
             [materials.m]\ndiffuse = [0.8, 0.7, 0.6]\nspecular = [0.3, 0.3, 0.3]\nshininess = 20\n\
             [[lights]]\ntype = \"point\"\nposition = [0, 5, 5]\nintensity = 1\n\
             [[lights]]\ntype = \"ambient\"\nintensity = 0.05\n",
        );
        text.push_str(&object(&format!("scale = [{sx}, 1, 1]")));
        if instanced {
            // A second placement, out of sight, makes the file an instanced mesh.
            text.push_str(&object("translate = [0, -100, 0]"));
        }
        parse(&text)
    };
    let size = 64usize;
    for instanced in [false, true] {
        let Some(plain) = render_exact(&scene(1.0, instanced), size as u32) else {
            return;
        };
        let mirrored = render_exact(&scene(-1.0, instanced), size as u32).unwrap();
        assert_eq!(
            scene(-1.0, instanced).instanced_meshes.is_empty(),
            !instanced
        );
        let (a, b) = (plain.mean(), mirrored.mean());
        let mut differing = 0;
        for y in 0..size {
            for x in 0..size {
                let p = a[y * size + x];
                let q = b[y * size + size - 1 - x];
                if (0..3).any(|c| (p[c] - q[c]).abs() > 1e-3 * p[c].max(q[c]).max(0.1)) {
                    differing += 1;
                }
            }
        }
        // Grazing rays at the silhouette may go either way: allow 1 % of the pixels.
        assert!(
            differing <= size * size / 100,
            "instanced {instanced}: {differing} of {} pixels differ from the mirror image",
            size * size
        );
    }
}
