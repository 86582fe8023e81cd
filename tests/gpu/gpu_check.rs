//! `tools/gpu_check.sh --quick` runs green on this adapter and leaves its figures in one
//! folder; a failing step is reported, not hidden.

use crate::common::*;
use crate::gpu;
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};

/// Runs the quick check into `out` with `prism` and `gpu_tests` as the binaries.
fn quick_check(out: &std::path::Path, prism: &str, gpu_tests: &str) -> std::process::Output {
    let child = Command::new(repo_path("tools/gpu_check.sh"))
        .arg("--quick")
        .arg(out)
        .env("PRISM", prism)
        .env("PRISM_GPU_TESTS", gpu_tests)
        // The other tests share the machine: timeouts 5× the quick check's own.
        .env("GPU_CHECK_SCALE", "5")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("run tools/gpu_check.sh");
    wait_output_within(child, 660)
}

fn summary(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_quick_gpu_check_runs_every_step_and_writes_its_summary() {
    if gpu().is_none() {
        return;
    }
    let out = scratch_dir("gpu_check", "quick");
    let this_binary = std::env::current_exe().unwrap();
    let run = quick_check(
        &out,
        env!("CARGO_BIN_EXE_prism"),
        this_binary.to_str().unwrap(),
    );
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "gpu_check failed:\n{log}");
    let s = summary(&out);
    let steps = s["steps"].as_array().unwrap();
    let names: Vec<&str> = steps.iter().map(|r| r["step"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "build",
            "info",
            "gpu_tests",
            "trace",
            "suite",
            "specialise",
            "showcase",
            "workgroups",
            "headline"
        ]
    );
    for r in &steps[1..] {
        assert_eq!(r["verdict"], "passed", "{r}");
    }
    assert!(
        s["adapter"]
            .as_str()
            .unwrap()
            .contains(&gpu().unwrap().info.name)
    );
    // The GPU tests it ran passed and were more than none.
    let tests = std::fs::read_to_string(out.join("gpu_tests.log")).unwrap();
    assert!(tests.contains("test result: ok. 2 passed"), "{tests}");
    // Every render left its figures, the error runs reached their target.
    assert!(s["headline"]["bunny"]["mrays_per_s"].as_f64().unwrap() > 0.0);
    for key in ["soft_shadows_r1", "glass_sphere"] {
        let r = &s["time_to_error"][key];
        assert_eq!(r["stopped_by"], "target_error", "{key}: {r}");
        assert!(r["estimated_rmse"].as_f64().unwrap() <= 0.01);
    }
    let sweep = s["render_workgroups"].as_object().unwrap();
    assert_eq!(sweep.len(), 4);
    // The sweep renders one image: its error estimate is the same under every workgroup.
    let estimates: Vec<f64> = sweep
        .values()
        .map(|r| r["estimated_rmse"].as_f64().unwrap())
        .collect();
    assert!(
        estimates.iter().all(|&e| e == estimates[0]),
        "{estimates:?}"
    );
    assert!(!s["trace"].as_array().unwrap().is_empty());
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| headline | passed |"), "{md}");
}

#[test]
fn a_failing_step_fails_the_check_and_is_named_in_the_summary() {
    let out = scratch_dir("gpu_check", "failing");
    // A "prism" that fails every command, and GPU tests that pass.
    let run = quick_check(&out, "/bin/false", "/bin/true");
    assert_eq!(
        run.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let s = summary(&out);
    let verdict = |name: &str| {
        s["steps"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["step"] == name)
            .unwrap()["verdict"]
            .clone()
    };
    assert_eq!(verdict("info"), "failed");
    assert_eq!(verdict("showcase"), "failed");
    assert_eq!(verdict("gpu_tests"), "passed");
    assert!(s["showcase"].is_null());
}
