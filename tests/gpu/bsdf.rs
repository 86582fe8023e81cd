//! The path integrator's material sampling against its own densities: for each lobe and
//! for mixtures as `scatter` draws them, a million directions binned over the sphere are
//! held by a χ² test to the counts `scatter_pdf` predicts (its integral over each bin by
//! quadrature), the approach of Mitsuba's and pbrt's BSDF tests. Only directions above the
//! surface count: those below carry nothing, and near −v the reflection's Jacobian has a
//! singularity the quadrature would miss. A density that is not the
//! sampler's leaves MIS unbiased but wastes its samples; a sampler whose draws are lost
//! (Ward's half vector facing away) must leave them out of the density too.

use crate::gpu;
use prism::Prepared;
use prism::gpu::{Feature, Features};
use prism::render::probe::ProbeConstants;
use std::f64::consts::PI;

/// Bins over the upper hemisphere: equal-area bands of cos θ about +z, and sectors of φ.
const BANDS: usize = 16;
const SECTORS: usize = 32;
/// Quadrature points per bin along each axis.
const SUB: usize = 12;
const SAMPLES: u32 = 1 << 20;

fn probe(body: &str, n: u32) -> Option<Vec<[f32; 4]>> {
    let gpu = gpu()?;
    let dir = crate::common::repo_path("scenes");
    let scene = prism::scene::parse_str(
        "[camera]\nwidth = 1\nheight = 1\n",
        &dir.join("t.toml"),
        &dir,
    )
    .unwrap();
    let prepared = Prepared::new(scene);
    let constants = ProbeConstants::new(&prepared.scene, &prepared.gpu, &crate::single_pixel());
    let features = Features::default().with(Feature::Anisotropic);
    Some(prism::render::probe::probe(gpu, features, &constants, body, n).expect("probe"))
}

/// The WGSL that sets up material `m`, the view direction `v` and the tangent `t` about
/// the normal +z.
struct Case {
    name: &'static str,
    material: &'static str,
    view_deg: f64,
}

fn setup(case: &Case) -> String {
    let a = case.view_deg.to_radians();
    format!(
        "var m: Material;
        m.alpha = 1.0;
        {}
        let n = vec3f(0.0, 0.0, 1.0);
        let v = vec3f({}, 0.0, {});
        let t = normalize(vec3f(1.0, 0.3, 0.0));",
        case.material,
        a.sin(),
        a.cos()
    )
}

/// The bin of a unit direction.
fn bin(d: [f32; 3]) -> usize {
    let band = ((d[2] as f64 * BANDS as f64) as usize).min(BANDS - 1);
    let phi = (d[1] as f64).atan2(d[0] as f64).rem_euclid(2.0 * PI);
    let sector = ((phi / (2.0 * PI) * SECTORS as f64) as usize).min(SECTORS - 1);
    band * SECTORS + sector
}

/// χ² of observed against expected counts, bins expected below 5 pooled, as the
/// Wilson–Hilferty normal deviate of the statistic (about N(0, 1) when they agree).
fn chi2_deviate(observed: &[f64], expected: &[f64]) -> (f64, usize) {
    let (mut stat, mut cells) = (0.0, 0usize);
    let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
    for (&o, &e) in observed.iter().zip(expected) {
        if e < 5.0 {
            pooled_o += o;
            pooled_e += e;
            continue;
        }
        stat += (o - e) * (o - e) / e;
        cells += 1;
    }
    if pooled_e >= 5.0 {
        stat += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
        cells += 1;
    } else if pooled_o > 20.0 {
        // Draws where the density says almost none may fall.
        return (f64::INFINITY, cells);
    }
    let k = (cells - 1) as f64;
    let z = ((stat / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    (z, cells)
}

fn check(case: &Case) {
    let setup = setup(case);
    let draws = probe(
        &format!(
            "fn probe(i: u32) -> vec4f {{
                {setup}
                let bits = pcg4d(vec4u(i, 0x9e3779b9u, 0x632be5abu, 0x85ebca6bu));
                let r = vec4f(bits >> vec4u(8u)) * (1.0 / 16777216.0);
                var media: Media;
                let s = scatter(m, -v, n, n, t, media, 0u, r.x, r.zw);
                // Mirror draws are a delta the density leaves out; lost draws have no
                // direction; draws below the surface carry nothing.
                let continuous = !s.specular && dot(s.direction, s.direction) > 0.5 && s.direction.z > 0.0;
                return vec4f(s.direction, select(0.0, 1.0, continuous));
            }}"
        ),
        SAMPLES,
    );
    let Some(draws) = draws else { return };
    let (rows, cols) = (BANDS * SUB, SECTORS * SUB);
    let density = probe(
        &format!(
            "fn probe(i: u32) -> vec4f {{
                {setup}
                let row = i / {cols}u;
                let col = i % {cols}u;
                let z = (f32(row) + 0.5) / {rows}.0;
                let phi = 2.0 * PI * (f32(col) + 0.5) / {cols}.0;
                let r = sqrt(max(1.0 - z * z, 0.0));
                let l = vec3f(r * cos(phi), r * sin(phi), z);
                return vec4f(scatter_pdf(m, n, v, l, t), 0.0, 0.0, 0.0);
            }}"
        ),
        (rows * cols) as u32,
    )
    .expect("probe ran above");
    let cell = (1.0 / rows as f64) * (2.0 * PI / cols as f64);
    let mut expected = vec![0.0; BANDS * SECTORS + 1];
    for row in 0..rows {
        for col in 0..cols {
            let p = density[row * cols + col][0] as f64;
            expected[(row / SUB) * SECTORS + col / SUB] += p * cell * SAMPLES as f64;
        }
    }
    let mass: f64 = expected.iter().sum::<f64>() / SAMPLES as f64;
    let mut observed = vec![0.0; BANDS * SECTORS + 1];
    for d in &draws {
        if d[3] > 0.5 {
            observed[bin([d[0], d[1], d[2]])] += 1.0;
        } else {
            observed[BANDS * SECTORS] += 1.0;
        }
    }
    // The last bin: draws with no density (mirror, lost), expected as the mass left over.
    expected[BANDS * SECTORS] = (1.0 - mass).max(0.0) * SAMPLES as f64;
    let (z, cells) = chi2_deviate(&observed, &expected);
    eprintln!(
        "{}: χ² deviate {z:.2} over {cells} bins, mass {mass:.4}",
        case.name
    );
    // z > 4: about 3e-5 by chance.
    assert!(
        z < 4.0,
        "{}: χ² deviate {z:.2} over {cells} bins (density mass {mass:.5})",
        case.name
    );
    assert!(
        mass <= 1.0 + 1e-3,
        "{}: the density integrates to {mass}",
        case.name
    );
}

#[test]
fn lambert_draws_follow_its_density() {
    check(&Case {
        name: "lambert",
        material: "m.diffuse = vec3f(0.8);",
        view_deg: 30.0,
    });
}

#[test]
fn phong_lobe_draws_follow_its_density() {
    check(&Case {
        name: "phong 20 + lambert",
        material: "m.diffuse = vec3f(0.3, 0.2, 0.1); m.specular = vec3f(0.5); m.shininess = 20.0;",
        view_deg: 40.0,
    });
    check(&Case {
        name: "phong 150 at 70°",
        material: "m.specular = vec3f(0.9); m.shininess = 150.0;",
        view_deg: 70.0,
    });
}

#[test]
fn ward_lobe_draws_follow_its_density() {
    check(&Case {
        name: "ward 0.15 x 0.4 + lambert",
        material: "m.diffuse = vec3f(0.2); m.specular = vec3f(0.6); m.anisotropy = vec2f(0.15, 0.4);",
        view_deg: 50.0,
    });
    check(&Case {
        name: "ward 0.5 x 0.2 at 80°",
        material: "m.specular = vec3f(0.8); m.anisotropy = vec2f(0.5, 0.2);",
        view_deg: 80.0,
    });
}

#[test]
fn a_mirror_share_is_left_out_of_the_density() {
    // Half the draws go to the mirror: the continuous part's density integrates to half.
    check(&Case {
        name: "lambert + mirror",
        material: "m.diffuse = vec3f(0.4); m.reflectivity = vec3f(0.4);",
        view_deg: 20.0,
    });
}
