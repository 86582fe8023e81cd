//! Shared test helpers: a seeded RNG, scene loading, random rays, and the shared GPU.

#![allow(dead_code)]

pub mod image_compare;

use glam::DVec3;
use std::path::{Path, PathBuf};

/// SplitMix64: small, seeded, good enough for test inputs.
pub struct TestRng(u64);

impl TestRng {
    pub fn new(seed: u64) -> TestRng {
        TestRng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    pub fn unit_vector(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

/// A fresh folder for one test's files: `prism-PREFIX-PID-NAME` in the temp folder (the
/// process id keeps concurrent test binaries apart; spaces in `name` become `_`).
pub fn scratch_dir(prefix: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "prism-{prefix}-{}-{}",
        std::process::id(),
        name.replace(' ', "_")
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn repo_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

pub fn load_scene(rel: &str) -> prism::scene::Scene {
    prism::scene::load(&repo_path(rel)).unwrap_or_else(|e| panic!("{e}"))
}

/// Rays from a sphere around the scene towards random points inside it: origins and unit
/// directions in f32-representable f64 so GPU and oracle get the very same rays.
pub fn random_rays(rng: &mut TestRng, center: DVec3, radius: f64, n: usize) -> Vec<(DVec3, DVec3)> {
    (0..n)
        .map(|_| {
            let o = center + rng.unit_vector() * radius * 1.5;
            let target = center + rng.unit_vector() * radius * rng.f64();
            let d = (target - o).normalize();
            (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3())
        })
        .collect()
}

/// A scene string with `n` random triangles in the unit cube, plus one of each shape.
pub fn triangle_soup_scene(dir: &Path, n: usize, seed: u64) -> prism::scene::Scene {
    let mut rng = TestRng::new(seed);
    let mut obj = String::new();
    for i in 0..n {
        let c = DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        for _ in 0..3 {
            let p = c + rng.unit_vector() * rng.range(0.02, 0.2);
            obj.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        obj.push_str(&format!("f {} {} {}\n", 3 * i + 1, 3 * i + 2, 3 * i + 3));
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("soup.obj"), obj).unwrap();
    let scene = r#"
        [[objects]]
        type = "mesh"
        file = "soup.obj"
        [[objects]]
        type = "sphere"
        center = [0.3, -0.2, 0.1]
        radius = 0.35
        [[objects]]
        type = "box"
        translate = [-0.5, 0.4, -0.3]
        rotate = [20, 35, -10]
        scale = [0.3, 0.15, 0.25]
        [[objects]]
        type = "plane"
        point = [0, -1.2, 0]
        normal = [0.1, 1, 0.05]
    "#;
    prism::scene::parse_str(scene, &dir.join("soup.toml"), dir).unwrap()
}

/// Child processes with a deadline: a hung child (a preview that never opens, a render that
/// never ends) fails its test with what it printed instead of hanging the suite.
pub trait RunBounded {
    /// Like [`std::process::Command::output`], but the child (and the process group it
    /// leads, so xvfb-run's children too) is killed after `seconds`, and the test fails.
    fn output_within(&mut self, seconds: u64) -> std::process::Output;
}

impl RunBounded for std::process::Command {
    fn output_within(&mut self, seconds: u64) -> std::process::Output {
        use std::os::unix::process::CommandExt;
        use std::process::Stdio;
        let child = self
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {:?}: {e}", self.get_program()));
        wait_output_within(child, seconds)
    }
}

/// Waits for `child` (its piped stdout and stderr read meanwhile) for at most `seconds`;
/// past that it kills the child's process group and fails the test with its stderr.
pub fn wait_output_within(mut child: std::process::Child, seconds: u64) -> std::process::Output {
    fn drain(
        pipe: Option<impl std::io::Read + Send + 'static>,
    ) -> std::thread::JoinHandle<Vec<u8>> {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut pipe) = pipe {
                pipe.read_to_end(&mut bytes).ok();
            }
            bytes
        })
    }
    let stdout = drain(child.stdout.take());
    let stderr = drain(child.stderr.take());
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for a child") {
            break status;
        }
        if std::time::Instant::now() > deadline {
            kill_group(child.id());
            child.kill().ok();
            child.wait().ok();
            let err = stderr.join().unwrap_or_default();
            panic!(
                "child {} still running after {seconds} s; killed. Its stderr:\n{}",
                child.id(),
                String::from_utf8_lossy(&err)
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    std::process::Output {
        status,
        stdout: stdout.join().unwrap_or_default(),
        stderr: stderr.join().unwrap_or_default(),
    }
}

/// SIGKILL to the process group `pid` leads (children started with `process_group(0)`).
pub fn kill_group(pid: u32) {
    std::process::Command::new("kill")
        .args(["-KILL", "--", &format!("-{pid}")])
        .status()
        .ok();
}
