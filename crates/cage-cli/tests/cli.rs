//! The `cage` binary: exit codes, JSON output, pictures, refusing to overwrite.

use std::path::PathBuf;
use std::process::Command;

fn cage() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cage"))
}

fn scene(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/scenes")
        .join(format!("{name}.toml"))
}

/// A path `name` in a fresh temporary folder, removed with everything in it when the
/// returned guard drops (at the end of the test).
fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::Builder::new()
        .prefix("cage-cli-")
        .tempdir()
        .unwrap();
    let p = d.path().join(name);
    (d, p)
}

#[test]
fn check_succeeds_on_every_scene() {
    for s in [
        "wam-easy",
        "wam-harder",
        "puma-cupboard",
        "manus-door",
        "panda-drawer",
    ] {
        let out = cage().arg("check").arg(scene(s)).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{s}: {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            text.contains("DOF") && text.contains("collision-free") && text.contains("seed grasp"),
            "{s}: {text}"
        );
    }
}

#[test]
fn check_json_is_machine_readable() {
    let out = cage()
        .args(["check", "--format", "json"])
        .arg(scene("puma-cupboard"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["robot"]["dof"], 6);
    assert_eq!(v["robot"]["joints"].as_array().unwrap().len(), 6);
    assert_eq!(v["home"]["in_collision"], false);
    assert!(v["seed_grasp"]["clearance"].as_f64().unwrap() > 0.0);
    assert!(!v["collision"]["allowed"].as_array().unwrap().is_empty());
}

#[test]
fn fk_prints_every_link_and_checks_length() {
    let out = cage()
        .arg("fk")
        .arg(scene("puma-cupboard"))
        .args([
            "--format", "json", "--q", "0", "0.1", "0.2", "0.3", "0.4", "0.5",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["links"].as_array().unwrap().len(), 10);
    let bad = cage()
        .arg("fk")
        .arg(scene("puma-cupboard"))
        .args(["--q", "0,0.1"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("expected 6") && err.contains("got 2"), "{err}");
}

#[test]
fn colliding_configuration_is_a_negative_result() {
    // A copy of the Puma scene whose home tips the upper arm into the pedestal: exit 1, the
    // colliding pair named.
    let text = std::fs::read_to_string(scene("puma-cupboard")).unwrap();
    let text = text.replace(
        "preshape = { claw_finger_left_joint = 0.0 }",
        "preshape = { claw_finger_left_joint = 0.0 }\nhome = [0.0, -0.7, 0.0, 0.0, 0.0, 0.0]",
    );
    assert!(
        text.contains("home = [0.0, -0.7"),
        "the scene edit did not apply"
    );
    let dir = scene("puma-cupboard").parent().unwrap().to_path_buf();
    let p = dir.join(format!("tmp-colliding-{}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    let out = cage().arg("check").arg(&p).output().unwrap();
    std::fs::remove_file(&p).ok();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("IN COLLISION") && stdout.contains("puma_base"),
        "{stdout}"
    );
}

#[test]
fn bad_input_exits_2_with_the_file_named() {
    let out = cage()
        .args(["check", "/nonexistent/x.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.toml"));
    let out = cage()
        .args(["check", "--format", "json", "/nonexistent/x.toml"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["error"]["kind"], "io");
}

#[test]
fn a_bundled_scene_is_named_without_its_path_and_a_wrong_name_lists_them() {
    let out = cage().args(["check", "manus-door"]).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("scene manus-door"));
    let out = cage().args(["plan", "manus-dor"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("manus-dor") && err.contains("wam-easy") && !err.contains("caused by"),
        "{err}"
    );
}

#[test]
fn render_writes_png_and_svg_and_never_overwrites_silently() {
    let (_png_tmp, png) = tmp("wam.png");
    std::fs::remove_file(&png).ok();
    let out = cage()
        .args(["render", "--seed", "-o"])
        .arg(&png)
        .arg(scene("wam-easy"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let again = cage()
        .args(["render", "-o"])
        .arg(&png)
        .arg(scene("wam-easy"))
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(
        std::fs::read(&png).unwrap(),
        bytes,
        "the existing picture was changed"
    );
    let (_svg_tmp, svg) = tmp("manus.svg");
    let out = cage()
        .args(["render", "--force", "--view", "top", "--rho", "0.5", "-o"])
        .arg(&svg)
        .arg(scene("manus-door"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.matches("<polygon").count() > 10);
    let bad = cage()
        .args(["render", "--force", "--rho", "5", "-o"])
        .arg(&svg)
        .arg(scene("manus-door"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("door_hinge"));
}

#[test]
fn ik_finds_the_seed_grasp_and_reports_unreachable_poses() {
    let out = cage()
        .arg("ik")
        .arg(scene("puma-cupboard"))
        .args([
            "--seed-grasp",
            "--all",
            "--collision-free",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["solver"], "analytic");
    let sols = v["solutions"].as_array().unwrap();
    assert!(!sols.is_empty() && sols.iter().all(|q| q.as_array().unwrap().len() == 6));
    // Each solution puts the tip where `fk` says the seed grasp is.
    let q: Vec<String> = sols[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().to_string())
        .collect();
    let fk = cage()
        .arg("fk")
        .arg(scene("puma-cupboard"))
        .arg("--format")
        .arg("json")
        .arg("--q")
        .args(&q)
        .output()
        .unwrap();
    let f: serde_json::Value = serde_json::from_slice(&fk.stdout).unwrap();
    let tip = &f["tip"];
    let want = cage()
        .arg("check")
        .arg(scene("puma-cupboard"))
        .args(["--format", "json"])
        .output()
        .unwrap();
    let c: serde_json::Value = serde_json::from_slice(&want.stdout).unwrap();
    let xyz = c["seed_grasp"]["pose_in_world"]["xyz"].as_array().unwrap();
    for k in 0..3 {
        assert!((tip[k][3].as_f64().unwrap() - xyz[k].as_f64().unwrap()).abs() < 1e-6);
    }
    let far = cage()
        .arg("ik")
        .arg(scene("panda-drawer"))
        .args(["--pose", "3", "0", "0.4", "0", "1", "0", "0"])
        .output()
        .unwrap();
    assert_eq!(far.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&far.stdout).contains("no solution"));
    let bad = cage()
        .arg("ik")
        .arg(scene("panda-drawer"))
        .args(["--pose", "0.5", "0", "0.4", "0", "0", "0", "0"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("quaternion"));
    let m = cage()
        .arg("ik")
        .arg(scene("panda-drawer"))
        .args([
            "--matrix", "1", "0", "0", "0.5", "0", "-1", "0", "0", "0", "0", "-1", "0.4", "0", "0",
            "0", "1",
        ])
        .output()
        .unwrap();
    assert_eq!(
        m.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&m.stderr)
    );
}

#[test]
fn grasps_writes_reuses_and_refuses_to_overwrite() {
    let (_out_tmp, out) = tmp("puma.grasps.json");
    let (_img_tmp, img) = tmp("puma.grasps.png");
    std::fs::remove_file(&out).ok();
    std::fs::remove_file(&img).ok();
    let args = |extra: &[&str]| {
        let mut c = cage();
        c.arg("grasps")
            .arg(scene("puma-cupboard"))
            .arg("-o")
            .arg(&out)
            .args(["--seed", "2", "--size", "50", "--contact-size", "20", "-q"])
            .args(extra);
        c
    };
    let first = args(&["--image", img.to_str().unwrap()]).output().unwrap();
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let text = String::from_utf8_lossy(&first.stdout);
    assert!(
        text.contains("explored") && text.contains("contact"),
        "{text}"
    );
    assert_eq!(&std::fs::read(&img).unwrap()[1..4], b"PNG");
    let bytes = std::fs::read(&out).unwrap();
    // The same request reuses the file; a different seed is refused without --force.
    let again = args(&["--format", "json"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(v["reused"], true);
    let mut other = cage();
    other
        .arg("grasps")
        .arg(scene("puma-cupboard"))
        .arg("-o")
        .arg(&out)
        .args(["--seed", "3", "--size", "50", "--contact-size", "20", "-q"]);
    let refused = other.output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--force"));
    assert_eq!(std::fs::read(&out).unwrap(), bytes, "the file was changed");
    // One thread gives the same bytes.
    std::fs::remove_file(&out).ok();
    let one = args(&["--threads", "1"]).output().unwrap();
    assert_eq!(one.status.code(), Some(0));
    assert_eq!(std::fs::read(&out).unwrap(), bytes);
}

#[test]
fn plan_validates_writes_and_reports_failures() {
    let out = cage()
        .args(["plan", "--format", "json"])
        .arg(scene("manus-door"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "solved");
    assert_eq!(v["valid"], true);
    // The rigid baseline fails here: exit 1 with the reason.
    let out = cage()
        .args(["plan", "--planner", "fixed"])
        .arg(scene("manus-door"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("held rigidly"));
    // A plan file, never overwritten silently; CSV with a header.
    let (_f_tmp, f) = tmp("plan.csv");
    let _ = std::fs::remove_file(&f);
    let run = |extra: &[&str]| {
        cage()
            .arg("plan")
            .arg(scene("panda-drawer"))
            .arg("-o")
            .arg(&f)
            .args(extra)
            .output()
            .unwrap()
    };
    assert_eq!(run(&[]).status.code(), Some(0));
    assert!(
        std::fs::read_to_string(&f)
            .unwrap()
            .starts_with("step,drawer_slide,panda_joint1")
    );
    let again = run(&[]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(run(&["--force"]).status.code(), Some(0));
    // Bad input: an unknown planner, a bad time.
    for bad in [&["--planner", "rrt"][..], &["--time-limit", "soon"][..]] {
        let out = cage()
            .arg("plan")
            .arg(scene("panda-drawer"))
            .args(bad)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn experiment_writes_tables_figures_resumes_and_refuses_other_experiments() {
    let (_dir_tmp, dir) = tmp("exp-manus");
    let _ = std::fs::remove_dir_all(&dir);
    let run = |extra: &[&str]| {
        cage()
            .arg("experiment")
            .arg(scene("manus-door"))
            .args([
                "--grid",
                "3",
                "3",
                "2",
                "--max-expansions",
                "400",
                "--time-limit",
                "0",
                "-q",
            ])
            .arg("-o")
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let first = run(&[]);
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let text = String::from_utf8_lossy(&first.stdout);
    assert!(
        text.contains("Table I") && text.contains("Table II"),
        "{text}"
    );
    for f in [
        "experiment.json",
        "records.jsonl",
        "summary.md",
        "feasibility.png",
        "feasibility.svg",
        "times.png",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let records = std::fs::read_to_string(dir.join("records.jsonl")).unwrap();
    assert_eq!(records.lines().count(), 18 * 3);
    // Again: refused without --resume; with it, nothing is redone and the records stay.
    assert_eq!(run(&[]).status.code(), Some(2));
    // Simulate an interruption: drop the last trial's records and cut a line in half.
    let lines: Vec<&str> = records.lines().collect();
    let kept = lines[..lines.len() - 4].join("\n") + "\n" + &lines[lines.len() - 4][..20];
    std::fs::write(dir.join("records.jsonl"), kept).unwrap();
    assert_eq!(run(&["--resume"]).status.code(), Some(0));
    let strip = |t: &str| -> Vec<serde_json::Value> {
        let mut v: Vec<serde_json::Value> = t
            .lines()
            .map(|l| {
                let mut x: serde_json::Value = serde_json::from_str(l).unwrap();
                x["seconds"] = 0.into();
                x
            })
            .collect();
        v.sort_by_key(|x| (x["trial"].as_u64(), x["planner"].as_str().map(String::from)));
        v
    };
    let resumed = std::fs::read_to_string(dir.join("records.jsonl")).unwrap();
    assert_eq!(strip(&resumed), strip(&records), "resumed = uninterrupted");
    // A different experiment in the same folder: refused, then replaced with --force.
    let other = |extra: &[&str]| {
        cage()
            .arg("experiment")
            .arg(scene("manus-door"))
            .args(["--grid", "2", "2", "1", "--seed", "5", "-q"])
            .arg("-o")
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = other(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different experiment"));
    assert_eq!(other(&["--force"]).status.code(), Some(0));
    // Bad input.
    for bad in [&["--trials", "0"][..], &["--planners", "discrete,rrt"][..]] {
        let out = cage()
            .arg("experiment")
            .arg(scene("manus-door"))
            .args(bad)
            .arg("-o")
            .arg(tmp("exp-bad").1)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn place_ranks_feasible_placements() {
    let out = cage()
        .args([
            "place", "--grid", "4", "4", "2", "--top", "3", "--format", "json",
        ])
        .arg(scene("manus-door"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert!(!v.is_empty() && v.len() <= 3);
    let c: Vec<f64> = v
        .iter()
        .map(|r| r["clearance"].as_f64().unwrap_or(f64::INFINITY))
        .collect();
    assert!(
        c.windows(2).all(|w| w[0] >= w[1]),
        "most robust first: {c:?}"
    );
}

#[test]
fn a_post_in_the_doors_swing_makes_check_and_plan_say_invalid_task() {
    // The Manus door with a post where its lever passes at about 25 degrees.
    let s = cage_core::scene::Scene::load(scene("manus-door"), &Default::default()).unwrap();
    let h = s
        .object
        .task_frame(&[0.45], &mut s.object.data())
        .translation
        .vector;
    let text = std::fs::read_to_string(scene("manus-door")).unwrap().replacen(
        "[task]",
        &format!(
            "[[obstacles]]\nname = \"post\"\nbox = [0.12, 0.12, 2.0]\npose = {{ xyz = [{}, {}, 1.0] }}\n\n[task]",
            h.x, h.y
        ),
        1,
    );
    let dir = scene("manus-door").parent().unwrap().to_path_buf();
    let p = dir.join(format!("tmp-post-{}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    let check = cage().arg("check").arg(&p).output().unwrap();
    let plans: Vec<_> = ["discrete", "randomized", "fixed"]
        .iter()
        .map(|k| {
            cage()
                .args(["plan", "--planner", k, "--grasps"])
                .arg(scene("manus-door").with_extension("grasps.json"))
                .arg(&p)
                .output()
                .unwrap()
        })
        .collect();
    std::fs::remove_file(&p).ok();
    let stdout = String::from_utf8_lossy(&check.stdout);
    assert_eq!(check.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("INVALID") && stdout.contains("`post`"),
        "{stdout}"
    );
    for out in plans {
        let text = String::from_utf8_lossy(&out.stdout);
        let err = String::from_utf8_lossy(&out.stderr);
        // The grasp file was made for the scene without the post: same hand and object, so
        // it fits; the planner then refuses the task.
        assert_eq!(out.status.code(), Some(1), "{text}{err}");
        assert!(
            text.contains("invalid task") && text.contains("post"),
            "{text}{err}"
        );
    }
}

#[test]
fn plan_with_a_start_and_an_end_plans_the_whole_task() {
    let (_out_file_tmp, out_file) = tmp("task.json");
    let out = cage()
        .args([
            "plan",
            "--start-q",
            "0",
            "0",
            "0",
            "0",
            "0",
            "0",
            "--end",
            "home",
            "-o",
        ])
        .arg(&out_file)
        .arg(scene("puma-cupboard"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for k in ["free", "approach", "caging", "retreat", "validated"] {
        assert!(text.contains(k), "{text}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    assert_eq!(v["format"], "cage-task");
    // Timed: the trajectory file, validated.
    let (_traj_tmp, traj) = tmp("traj.csv");
    let out = cage()
        .arg("plan")
        .arg(scene("puma-cupboard"))
        .args(["--start-q", "0", "0", "0", "0", "0", "0", "--trajectory"])
        .arg(&traj)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(
        text.contains("trajectory:") && text.contains("within the position"),
        "{text}"
    );
    let csv = std::fs::read_to_string(&traj).unwrap();
    assert!(
        csv.starts_with("t,segment,stage,kind,item,cupboard_hinge,puma_joint1"),
        "{}",
        &csv[..80]
    );
    assert!(csv.lines().count() > 100);
    std::fs::remove_file(&traj).ok();
    // free, approach, close_hand, caging, open_hand, retreat, free: the Puma's claw opens.
    let kinds: Vec<&str> = v["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["kind"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "free",
            "approach",
            "close_hand",
            "caging",
            "open_hand",
            "retreat",
            "free"
        ]
    );
    std::fs::remove_file(&out_file).ok();
    // Bad input: exit 2 naming it.
    for bad in [
        &["--start-q", "0", "0"][..],
        &["--start-q", "0", "0", "0", "0", "0", "0", "--end", "there"][..],
    ] {
        let out = cage()
            .arg("plan")
            .arg(scene("puma-cupboard"))
            .args(bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert!(
            err.contains("start configuration") || err.contains("--end"),
            "{err}"
        );
    }
}

#[test]
fn task_plans_the_scenes_stages_and_writes_only_when_valid() {
    let (_traj_tmp, traj) = tmp("cup.json");
    let (_task_tmp, task) = tmp("cup-task.csv");
    let (_pic_tmp, pic) = tmp("cup.svg");
    let out = cage()
        .arg("task")
        .arg(scene("wam-cabinet-cup"))
        .arg("-o")
        .arg(&traj)
        .arg("--plan")
        .arg(&task)
        .arg("--picture")
        .arg(&pic)
        .args(["--view", "side"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for k in [
        "5 stages solved",
        "pick",
        "lift",
        "place",
        "release",
        "validated",
        "trajectory:",
    ] {
        assert!(text.contains(k), "{k}: {text}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&traj).unwrap()).unwrap();
    assert_eq!(v["format"], "cage-trajectory");
    assert_eq!(v["items"][0], "mug");
    assert_eq!(v["stages"].as_array().unwrap().len(), 5);
    let csv = std::fs::read_to_string(&task).unwrap();
    assert!(
        csv.starts_with("segment,stage,kind,item,right_door_hinge"),
        "{}",
        &csv[..60]
    );
    assert!(
        std::fs::read_to_string(&pic)
            .unwrap()
            .contains("let go of the mug")
    );
    // Never overwritten silently.
    let out = cage()
        .arg("task")
        .arg(scene("wam-cabinet-cup"))
        .arg("-o")
        .arg(&traj)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    for p in [&traj, &task, &pic] {
        std::fs::remove_file(p).ok();
    }
    // A bad stage: exit 2 naming it, nothing written.
    let (_dir_tmp, dir) = tmp("stages");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(scene("wam-cabinet-cup"))
        .unwrap()
        .replace("kind = \"release\"", "kind = \"drop\"")
        .replace(
            "\"../",
            &format!(
                "\"{}/",
                scene("x").parent().unwrap().parent().unwrap().display()
            ),
        );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let out_file = dir.join("traj.json");
    let out = cage()
        .arg("task")
        .arg(&bad)
        .arg("-o")
        .arg(&out_file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("stages[2]") && err.contains("drop"), "{err}");
    assert!(!out_file.exists());
    std::fs::remove_dir_all(&dir).ok();
}
