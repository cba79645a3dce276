//! A planning problem built in code, as a controller would: no scene file.
//!
//! The WAM from its bundled URDF, the cabinet from its URDF, a table box; a grasp set grown
//! around a seed grasp; each planner; every plan re-checked by the validator.
//!
//! Run: `cargo run --release --example embed`
use std::collections::HashMap;
use std::path::PathBuf;

use cage::collision::Obstacle;
use cage::grasp::{GraspOptions, GraspSet, NoProgress};
use cage::math::{pose_from_xyz_quat_wxyz, pose_from_xyz_rpy};
use cage::model::{LoadOptions, RobotModel, RobotOptions};
use cage::object::ArticulatedObject;
use cage::planning::{
    PlanRequest, PlannerKind, PlannerSettings, Termination, ValidationOptions, plan, validate,
};
use cage::problem::Problem;

fn main() -> cage::Result<()> {
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets");
    // The fingers stay at their preshape while planning.
    let preshape: HashMap<String, f64> = [
        ("bh_finger1_joint", 0.75),
        ("bh_finger2_joint", 0.75),
        ("bh_finger3_joint", 1.3),
        ("bh_spread1", 0.0),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let robot = RobotModel::from_urdf_file(
        assets.join("robots/wam/wam.urdf"),
        &RobotOptions {
            base_link: "wam_pedestal".into(),
            tip_link: "bh_grasp".into(),
            hand_links: None,
            load: LoadOptions {
                frozen: preshape,
                ..Default::default()
            },
        },
    )?;
    let cabinet_pose = pose_from_xyz_rpy(
        [0.9651, -0.52206, 0.75285],
        [0.0, 0.0, std::f64::consts::FRAC_PI_2],
    );
    let cabinet = ArticulatedObject::from_urdf_file(
        assets.join("objects/cabinet.urdf"),
        &["right_door_hinge".to_string()],
        "right_handle",
        cabinet_pose,
        &LoadOptions::default(),
    )?;
    let table = Obstacle::cuboid(
        "table",
        pose_from_xyz_rpy([0.9651, -0.52206, 0.37], [0.0; 3]),
        [0.72, 0.46, 0.74],
    )?;
    let problem = Problem::builder("wam-in-code")
        .robot(robot, pose_from_xyz_rpy([0.2, 0.3, 0.0], [0.0; 3]))
        .object(cabinet)
        .obstacle(table)
        .task(vec![0.0], vec![std::f64::consts::FRAC_PI_2], 0.05)
        .build()?;
    // Palm facing the door, fingers 1-2 above the bar.
    let seed_grasp = pose_from_xyz_quat_wxyz(
        [0.03, 0.0, 0.008],
        [
            std::f64::consts::FRAC_1_SQRT_2,
            0.0,
            -std::f64::consts::FRAC_1_SQRT_2,
            0.0,
        ],
    )?;
    let grasps = GraspSet::generate(
        &problem,
        &seed_grasp,
        &GraspOptions::default(),
        0,
        &NoProgress,
    )?;
    println!(
        "grasp set: {} grasps, {} contact",
        grasps.grasps.len(),
        grasps.contact.len()
    );
    let settings = PlannerSettings::default();
    let mut all_solved = true;
    for kind in PlannerKind::ALL {
        let p = plan(
            &problem,
            &grasps,
            &PlanRequest::new(kind, &settings),
            &Termination::new(None, None),
        )?;
        let valid = validate(&problem, &grasps, &p, &ValidationOptions::from(&settings));
        let ok = p.status.is_solved() && valid.is_valid();
        all_solved &= ok;
        println!(
            "{kind}: {} ({} steps, {} grasp switches, {:.1} ms){}",
            if ok { "solved" } else { p.status.name() },
            p.steps.len(),
            p.grasp_switches(),
            p.stats.seconds * 1e3,
            if p.status.is_solved() && !valid.is_valid() {
                format!(" INVALID: {valid}")
            } else {
                String::new()
            }
        );
    }
    if !all_solved {
        std::process::exit(1);
    }
    Ok(())
}
